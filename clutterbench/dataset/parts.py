"""The part files of a results dataset: how they are named, listed, read and written.

A table is a folder of Parquet part files ``part-<writer>-<seq>.parquet``. Every part is
written to a hidden temporary name beside its place, flushed to disk and renamed into place
(:func:`atomic_path`), so a reader never sees half a file; every part carries Parquet page
checksums, verified whenever it is read. A batch of trials is a ``forces`` part (and, where
the world measures ground truth, a ``truth`` part) and a ``trials`` part of the same name,
renamed in that order: **a samples part counts only beside its trials twin**
(:func:`committed_forces`, :func:`committed_samples`); a lone one is what a crash between
the renames leaves. The trials part names the samples tables written beside it, and counts
only while each of them is there (:func:`trial_parts`): a batch is whole, or absent.
"""

from __future__ import annotations

import contextlib
import os
import re
import socket
import uuid
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from clutterbench.errors import DatasetError

from .schema import (
    FEASIBILITY,
    FEASIBILITY_SCHEMA,
    FORCES,
    FORCES_SCHEMA,
    PREDICTION,
    PREDICTION_SCHEMA,
    SCHEMA_VERSION,
    TRAJECTORIES,
    TRAJECTORIES_SCHEMA,
    TRIALS,
    TRIALS_SCHEMA,
    TRUTH,
    TRUTH_SCHEMA,
    FeasibilityRow,
    PredictionRow,
    TrialRow,
    dataset_provenance,
    declared_twins,
    read_provenance,
    with_twins,
)

__all__ = [
    "PART_RE", "TMP_RE", "SAMPLE_TABLES", "list_parts", "twins_of", "trial_parts",
    "incomplete_trial_parts", "committed_forces",
    "committed_samples", "check_version", "read_part", "read_truth", "truth_table",
    "read_trajectories", "trajectories_table",
    "read_part_schema",
    "iter_part_batches", "read_parts", "read_trials", "first_of_each", "read_forces",
    "atomic_path",
    "write_parquet", "write_text", "forces_table", "write_part", "PartWriter",
]

#: Names of the parts a :class:`PartWriter` writes (host, pid, 6 hex digits, sequence).
PART_RE = re.compile(r"part-[A-Za-z0-9_.-]+-[0-9]+-[0-9a-f]{6}-[0-9]{5,}\.parquet")
#: Their temporary names while being written.
TMP_RE = re.compile(r"\.tmp-" + PART_RE.pattern)

_SIDE_TABLES: dict[str, tuple[type, pa.Schema]] = {
    FEASIBILITY: (FeasibilityRow, FEASIBILITY_SCHEMA),
    PREDICTION: (PredictionRow, PREDICTION_SCHEMA),
}

_PART_GLOB = "part-*.parquet"  # what a reader lists; temporary files start with "."


def list_parts(root: str | Path, table: str) -> list[Path]:
    """The part files of one table of the dataset at ``root``, sorted by name: regular
    files named ``part-*.parquet`` (in-flight ``.tmp-`` files and anything else a user put
    in the folder are not parts). Empty when the table has no folder."""
    folder = Path(root) / table
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.glob(_PART_GLOB) if p.is_file())


#: The tables whose parts are written with, and count only beside, a trials part.
SAMPLE_TABLES = (FORCES, TRUTH, TRAJECTORIES)


def _readable(f: Path) -> bool:
    """Whether part ``f`` exists and ends as a whole Parquet file does (its footer's magic
    bytes; a truncated part's do not). Four bytes read, not the footer: this runs for every
    twin whenever a store is read. Damage inside a page is found when the part is read."""
    try:
        with open(f, "rb") as fh:
            fh.seek(-4, os.SEEK_END)
            return fh.read(4) == b"PAR1"
    except OSError:  # missing, or shorter than four bytes
        return False


def incomplete_trial_parts(root: str | Path) -> list[tuple[Path, list[str]]]:
    """The trials parts that do not count, each with the twin tables it lacks: a part
    counts only when every samples table its batch was written with (its declared twins,
    :func:`~clutterbench.dataset.schema.declared_twins`) still holds a readable part of its
    name. A batch missing a twin (moved out after a damage message, truncated, lost) is
    absent as a whole, so the campaign runs its trials again and no reader sees a trial
    with some of its samples gone. Parts written before twins were declared need only
    their forces twin. A trials part whose own footer cannot be read is not judged here:
    reading it names it as damaged."""
    out = []
    for f in list_parts(root, TRIALS):
        try:
            schema = pq.read_schema(f)
        except (OSError, pa.ArrowException):
            continue  # damaged itself: read_part names it
        twins = declared_twins(schema)
        missing = [t for t in (twins if twins is not None else (FORCES,))
                   if not _readable(Path(root) / t / f.name)]
        if missing:
            out.append((f, missing))
    return out


def trial_parts(root: str | Path) -> list[Path]:
    """The trials parts that count (:func:`incomplete_trial_parts` says which do not),
    sorted by name."""
    left_out = {f for f, _ in incomplete_trial_parts(root)}
    return [f for f in list_parts(root, TRIALS) if f not in left_out]


def committed_samples(root: str | Path, table: str) -> list[Path]:
    """The parts of a samples table (:data:`SAMPLE_TABLES`) that count: those whose trials
    twin (same name) counts (:func:`trial_parts`)."""
    committed = {p.name for p in trial_parts(root)}
    return [f for f in list_parts(root, table) if f.name in committed]


def committed_forces(root: str | Path) -> list[Path]:
    """The forces parts that count: those whose trials twin (same name) exists."""
    return committed_samples(root, FORCES)


def twins_of(f: Path) -> list[Path]:
    """The other parts of the batch that part ``f`` belongs to (a trials part and its
    samples parts share one name): those that exist, trials first. Empty for a part of a
    side table (feasibility, prediction), which has no twins."""
    table = f.parent.name
    if table not in (TRIALS, *SAMPLE_TABLES):
        return []
    root = f.parent.parent
    return [root / t / f.name for t in (TRIALS, *SAMPLE_TABLES)
            if t != table and (root / t / f.name).exists()]


def _damaged(f: Path, err: Exception) -> DatasetError:
    """The error for a part that cannot be read, saying what to do about it: move it out
    with every twin of its batch, so that its trials are absent (and rerun), never
    present with some of their samples missing."""
    twins = twins_of(f)
    if f.parent.name in (TRIALS, *SAMPLE_TABLES):
        what = ("Move it" + "".join(f", {t.parent.name}/{t.name}" for t in twins[:-1])
                + (f" and {twins[-1].parent.name}/{twins[-1].name}" if twins else "")
                + " out of the store together (one batch of trials: its rows and samples); "
                "readers then read the rest, and rerunning the campaign runs those trials "
                "again")
    else:
        what = ("Move it out of the store: readers then read the rest, and rerunning its "
                "command computes what it held again")
    return DatasetError(f"{f}: damaged or unreadable Parquet part ({err}). {what}")


def check_version(f: Path, schema: pa.Schema) -> pa.Schema:
    """``schema`` (of part ``f``) when this code can read it: a part whose provenance names
    a schema version newer than :data:`SCHEMA_VERSION` is refused (DatasetError naming the
    part and both versions); older versions, and parts without provenance, read as today.
    """
    doc = read_provenance(schema) or {}
    version = doc.get("schema_version")
    if isinstance(version, int) and not isinstance(version, bool) and version > SCHEMA_VERSION:
        raise DatasetError(
            f"{f}: written with dataset schema version {version}, newer than this code's "
            f"{SCHEMA_VERSION}; read it with the clutterbench that wrote it (its provenance "
            f"names version {doc.get('version')!r}), or move it out of the store")
    return schema


def read_part(f: Path, columns: Sequence[str] | None = None,
              filters: pc.Expression | None = None) -> pa.Table:
    """One part file (only ``columns``, only rows matching ``filters``), its page checksums
    verified (parts written before checksums existed are read unchecked).

    Raises:
        DatasetError: the part is damaged or unreadable, or of a newer schema version
            (:func:`check_version`), naming it and what to do.
    """
    try:
        table = pq.read_table(f, columns=None if columns is None else list(columns),
                              filters=filters, page_checksum_verification=True)
    except (OSError, pa.ArrowException) as err:
        raise _damaged(f, err) from err
    check_version(f, table.schema)
    return table


def read_part_schema(f: Path) -> pa.Schema:
    """The schema of one part (its footer only); a damaged part, or one of a newer schema
    version, raises DatasetError."""
    try:
        schema = pq.read_schema(f)
    except (OSError, pa.ArrowException) as err:
        raise _damaged(f, err) from err
    return check_version(f, schema)


def iter_part_batches(f: Path, columns: Sequence[str], batch_size: int
                      ) -> Iterator[pa.RecordBatch]:
    """The record batches of one part, page checksums verified (bounded memory for the
    forces table's millions of rows); a damaged part raises DatasetError."""
    try:
        pf = pq.ParquetFile(f, page_checksum_verification=True)
    except (OSError, pa.ArrowException) as err:
        raise _damaged(f, err) from err
    check_version(f, pf.schema_arrow)
    try:
        yield from pf.iter_batches(batch_size=batch_size, columns=list(columns))
    except (OSError, pa.ArrowException) as err:
        raise _damaged(f, err) from err


def read_parts(root: str | Path, table: str, columns: Sequence[str] | None = None
               ) -> pa.Table | None:
    """Every part of one table concatenated (only ``columns``), or None when it has none;
    of the trials table, the parts that count (:func:`trial_parts`).

    Types are unified across parts (the first prediction parts, written through pandas,
    hold ``large_string`` where later ones hold ``string``)."""
    files = trial_parts(root) if table == TRIALS else list_parts(root, table)
    if not files:
        return None
    return pa.concat_tables([read_part(f, columns) for f in files],
                            promote_options="permissive")


def read_trials(root: str | Path, columns: Sequence[str] | None = None) -> pa.Table:
    """All stored trial rows (only ``columns``); an empty table of the schema when none."""
    cols = list(columns or TRIALS_SCHEMA.names)
    found = read_parts(root, TRIALS, columns)
    return TRIALS_SCHEMA.empty_table().select(cols) if found is None else found


def first_of_each(keys: Sequence[str] | np.ndarray) -> np.ndarray:
    """The dataset's rule for a trial stored more than once (concurrent writers of an older
    version): the first row of each key, in the order :func:`read_trials` gives (parts by
    name, rows in order), is the trial's; the repeats are dropped.

    Returns a boolean mask, shape (len(keys),), True at each key's first row.
    """
    keys = np.asarray(keys, dtype=object)
    first = np.zeros(len(keys), bool)
    if len(keys):
        first[np.unique(keys, return_index=True)[1]] = True
    return first


def read_forces(root: str | Path, keys: Sequence[str] | None = None) -> pa.Table:
    """Force samples of committed trials (:func:`committed_forces`), only of ``keys`` if
    given."""
    return _read_samples(root, FORCES, FORCES_SCHEMA, keys)


def read_truth(root: str | Path, keys: Sequence[str] | None = None) -> pa.Table:
    """Ground-truth samples of committed trials (:data:`TRUTH_SCHEMA`), only of ``keys`` if
    given; empty for a store whose worlds measure none (planar)."""
    return _read_samples(root, TRUTH, TRUTH_SCHEMA, keys)


def read_trajectories(root: str | Path, keys: Sequence[str] | None = None) -> pa.Table:
    """Trajectories of committed trials (:data:`TRAJECTORIES_SCHEMA`), only of ``keys`` if
    given; empty for trials run without ``store.trajectories``."""
    return _read_samples(root, TRAJECTORIES, TRAJECTORIES_SCHEMA, keys)


def _read_samples(root: str | Path, table: str, schema: pa.Schema,
                  keys: Sequence[str] | None) -> pa.Table:
    """The committed parts of a samples table (only rows of ``keys`` if given); an empty
    table of ``schema`` when there are none. Parts written before a column existed (truth
    parts without ``taxels``) read with it null."""
    files = committed_samples(root, table)
    if not files:
        return schema.empty_table()
    filt = None if keys is None else pc.field("trial_key").isin(list(keys))
    out = pa.concat_tables([read_part(f, filters=filt) for f in files],
                           promote_options="permissive")
    for fld in schema:  # a column no part has yet (a store of FORCES_VERSION 1 parts)
        if fld.name not in out.column_names:
            out = out.append_column(fld, pa.nulls(out.num_rows, fld.type))
    return out.select(schema.names)


@contextlib.contextmanager
def atomic_path(dest: Path) -> Iterator[Path]:
    """A hidden temporary path beside ``dest`` to write to; once the block ends without an
    exception its data is flushed to disk and the file renamed to ``dest`` in one step (the
    data must be on disk before the name is, or a power cut could leave a named empty file).
    On an exception the temporary file is removed and ``dest`` left as it was; an OSError
    that names no file (pyarrow's) is raised again naming ``dest``."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(f".tmp-{dest.name}")
    try:
        yield tmp
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, dest)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        if err.filename is None and err.errno is not None:  # pyarrow names no file
            raise OSError(err.errno, os.strerror(err.errno), str(dest)) from err
        raise
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_parquet(table: pa.Table, dest: Path) -> Path:
    """Write ``table`` to ``dest`` atomically, zstd-compressed, with page checksums."""
    with atomic_path(dest) as tmp:
        pq.write_table(table, tmp, compression="zstd", write_page_checksum=True)
    return dest


def write_text(dest: Path, text: str) -> Path:
    """Write ``text`` to ``dest`` atomically (see :func:`atomic_path`)."""
    with atomic_path(dest) as tmp:
        tmp.write_text(text)
    return dest


def _key_column(keys: Sequence[str], counts: np.ndarray) -> pa.DictionaryArray:
    """The dictionary-encoded ``trial_key`` column: ``counts[i]`` rows of ``keys[i]``."""
    idx = np.repeat(np.arange(len(keys), dtype=np.int32), counts)
    return pa.DictionaryArray.from_arrays(pa.array(idx, pa.int32()),
                                          pa.array(list(keys), pa.string()))


_FORCE_FIELDS = (("force", np.float32), ("tick", np.int32), ("link", np.int16),
                 ("taxel", np.int32), ("s", np.float32))


class _Bare:
    """Forces without their tick, link, taxel or place (those columns null)."""

    def __init__(self, force: np.ndarray) -> None:
        self.force = force
        self.tick = self.link = self.taxel = self.s = None


def forces_table(keys: Sequence[str], samples: Sequence[Any]) -> pa.Table:
    """The forces table of some trials: ``samples[i]`` belong to ``keys[i]``, each a
    :class:`worlds.record.ForceSamples` (or anything with its five arrays), or a bare array
    of forces (n_i,) [N], whose tick, link, taxel and place are then null."""
    if len(keys) != len(samples):
        raise ValueError(f"{len(keys)} trial keys for {len(samples)} sample arrays")
    # A bare array is the forces alone.
    samples = [smp if hasattr(smp, "force") else _Bare(np.asarray(smp)) for smp in samples]
    counts = np.array([np.size(smp.force) for smp in samples], dtype=np.int64)
    columns: dict[str, Any] = {"trial_key": _key_column(keys, counts)}
    for name, dtype in _FORCE_FIELDS:
        parts, mask = [], []
        for smp, n in zip(samples, counts, strict=True):
            arr = getattr(smp, name)
            if arr is None:
                parts.append(np.zeros(n, dtype))
                mask.append(np.ones(n, bool))
            else:
                parts.append(np.asarray(arr, dtype).ravel())
                mask.append(np.zeros(n, bool))
        values = np.concatenate(parts) if parts else np.zeros(0, dtype)
        nulls = np.concatenate(mask) if mask else np.zeros(0, bool)
        columns[name] = pa.array(values, FORCES_SCHEMA.field(name).type,
                                 mask=nulls if nulls.any() else None)
    return pa.table(columns, schema=FORCES_SCHEMA)


def trajectories_table(keys: Sequence[str], logs: Sequence[Any], step_times: Sequence[Any]
                       ) -> pa.Table:
    """The trajectories table of some trials: ``logs[i]`` (a :class:`worlds.record.StepLog`,
    or None: not recorded) and ``step_times[i]`` (its ticks' controller step times [s]) of
    ``keys[i]``."""
    if not len(keys) == len(logs) == len(step_times):
        raise ValueError(f"{len(keys)} trial keys for {len(logs)} logs and "
                         f"{len(step_times)} step-time arrays")
    real = [(lg, np.asarray(st, float)) for lg, st in zip(logs, step_times, strict=True)
            if lg is not None]
    counts = np.array([0 if lg is None else len(lg.t) for lg in logs], dtype=np.int64)

    def join(values: list[np.ndarray], dtype: Any) -> np.ndarray:
        return np.concatenate(values).astype(dtype) if values else np.zeros(0, dtype)

    def lists(name: str) -> pa.Array:
        rows = [np.asarray(getattr(lg, name), float) for lg, _ in real]
        flat = join([r.ravel() for r in rows], np.float64)
        width = [r.shape[1] if r.ndim == 2 else 0 for r in rows]
        offsets = np.concatenate([[0], np.cumsum(np.repeat(width, [len(r) for r in rows]))])
        return pa.ListArray.from_arrays(pa.array(offsets.astype(np.int32)), pa.array(flat))

    return pa.table(
        {"trial_key": _key_column(keys, counts),
         "tick": pa.array(join([np.arange(len(lg.t)) for lg, _ in real], np.int32)),
         "t": pa.array(join([lg.t for lg, _ in real], np.float64)),
         "q": lists("q"), "qdot": lists("qdot"), "q_eq": lists("q_eq"), "x_ee": lists("x_ee"),
         "goal_distance": pa.array(join([lg.distance for lg, _ in real], np.float64)),
         "contacts": pa.array(join([np.array([len(c) for c in lg.contacts], np.int16)
                                    for lg, _ in real], np.int16)),
         "step_time": pa.array(join([st[:len(lg.t)] for lg, st in real], np.float64)),
         "solved": pa.array(join([lg.solved for lg, _ in real], bool))},
        schema=TRAJECTORIES_SCHEMA)


def truth_table(keys: Sequence[str], samples: Sequence[Any]) -> pa.Table:
    """The truth table of some trials: ``samples[i]`` (a :class:`worlds.record.TruthSamples`
    or None: no samples) belong to ``keys[i]``."""
    if len(keys) != len(samples):
        raise ValueError(f"{len(keys)} trial keys for {len(samples)} truth samples")
    counts = np.array([0 if s is None else len(s) for s in samples], dtype=np.int64)
    real = [s for s in samples if s is not None and len(s)]

    def join(name: str, dtype: Any) -> np.ndarray:
        return (np.concatenate([np.asarray(getattr(s, name), dtype) for s in real])
                if real else np.zeros(0, dtype))

    body = pa.array(join("body", object), pa.string()).dictionary_encode()
    return pa.table(
        {"trial_key": _key_column(keys, counts),
         "tick": pa.array(join("tick", np.int32), pa.int32()),
         "body": body.cast(TRUTH_SCHEMA.field("body").type),
         "force": pa.array(join("force", np.float32), pa.float32()),
         "taxels": pa.array(join("taxels", np.int16), pa.int16()),
         "taxel_max": pa.array(join("taxel_max", np.float32), pa.float32())},
        schema=TRUTH_SCHEMA)


def write_part(root: str | Path, table_name: str, name: str, table: pa.Table,
               metadata: Mapping[str, str]) -> Path:
    """Write one part ``<root>/<table_name>/<name>`` with schema ``metadata``; returns it."""
    dest = Path(root) / table_name / name
    return write_parquet(table.replace_schema_metadata(dict(metadata)), dest)


def _trials_table(rows: Sequence[TrialRow | Mapping[str, Any]]) -> pa.Table:
    """The trials table of ``rows``; a dict row must have exactly the schema's columns
    (``pa.Table.from_pylist`` would silently drop an extra key and null a missing one)."""
    dicts = [r.as_dict() if isinstance(r, TrialRow) else r for r in rows]
    names = set(TRIALS_SCHEMA.names)
    for r in dicts:
        if r.keys() != names:
            missing, extra = sorted(names - set(r)), sorted(set(r) - names)
            raise DatasetError(f"trial row {r.get('trial_key')!r} does not match the trials "
                               f"schema: missing {missing}, unknown {extra}")
    return pa.Table.from_pylist(dicts, schema=TRIALS_SCHEMA)


class PartWriter:
    """Writes parts into one dataset directory under names unique to this process, so any
    number of processes (and hosts) may write into the same dataset at once.

    Args:
        root: the dataset directory (``store.path``).
        config: the run's description, stored in every part's provenance metadata.
    """

    def __init__(self, root: str | Path, config: Mapping[str, Any] | None = None) -> None:
        self.root = Path(root)
        self.writer = f"{socket.gethostname()}-{os.getpid()}-{uuid.uuid4().hex[:6]}"
        self.metadata = dataset_provenance(dict(config or {}))
        self._seq = 0

    def _next_name(self) -> str:
        self._seq += 1
        return f"part-{self.writer}-{self._seq:05d}.parquet"

    def write_batch(self, rows: Sequence[TrialRow | Mapping[str, Any]],
                    forces: Sequence[Any], truth: Sequence[Any] | None = None,
                    trajectories: Sequence[Any] | None = None) -> Path:
        """One batch of trials and their force samples (``forces[i]`` of ``rows[i]``: see
        :func:`forces_table`), their ground truth (``truth[i]``, a
        :class:`worlds.record.TruthSamples` or None) and their trajectories
        (``trajectories[i]``: a ``(StepLog, step_times)`` pair or None): the forces part
        first, the truth and trajectories parts (when any trial has some), then their
        trials twin, which makes the others count; returns the trials part."""
        if len(rows) != len(forces):
            raise ValueError(f"{len(rows)} trial rows for {len(forces)} force arrays")
        trials = _trials_table(rows)
        keys = trials.column("trial_key").to_pylist()
        ftable = forces_table(keys, forces)
        name = self._next_name()
        write_part(self.root, FORCES, name, ftable, self.metadata)
        twins = [FORCES]
        if truth is not None and any(t is not None and len(t) for t in truth):
            write_part(self.root, TRUTH, name, truth_table(keys, truth), self.metadata)
            twins.append(TRUTH)
        if trajectories is not None and any(t is not None for t in trajectories):
            logs = [None if t is None else t[0] for t in trajectories]
            times = [np.zeros(0) if t is None else t[1] for t in trajectories]
            write_part(self.root, TRAJECTORIES, name, trajectories_table(keys, logs, times),
                       self.metadata)
            twins.append(TRAJECTORIES)
        # The trials part names its twins: it counts only while each of them is there.
        return write_part(self.root, TRIALS, name, trials, with_twins(self.metadata, twins))

    def write(self, table_name: str, rows: Sequence[FeasibilityRow | PredictionRow]) -> Path:
        """One part of an optional table (``feasibility``, ``prediction``) from rows of its
        row class; returns it."""
        if table_name not in _SIDE_TABLES:
            raise ValueError(f"{table_name!r} is not an optional table; choose one of "
                             f"{sorted(_SIDE_TABLES)} (trials and forces: write_batch)")
        row_class, schema = _SIDE_TABLES[table_name]
        wrong = [type(r).__name__ for r in rows if not isinstance(r, row_class)]
        if wrong:
            raise TypeError(f"{table_name} rows must be {row_class.__name__}, not {wrong[0]}")
        table = pa.Table.from_pylist([r.as_dict() for r in rows], schema=schema)
        return write_part(self.root, table_name, self._next_name(), table, self.metadata)
