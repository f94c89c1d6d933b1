"""Read a results dataset (``docs/dataset.md``) into what the report needs, and nothing more.

Only the needed columns are read. The forces table, which can hold tens of millions of rows,
becomes two flat numpy arrays (force, trial row) without building a DataFrame: each record
batch's ``trial_key`` dictionary (a few hundred keys) is mapped to trial rows once, then its
int32 indices are mapped with one fancy-index.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.dataset as pads
import pyarrow.parquet as pq

from clutterbench.errors import DatasetError

from .schema import (
    DEFAULT_SETTING_COLUMNS,
    FORCE_COLUMNS,
    FORCES_DIR,
    METADATA_KEY,
    PREDICTION_COLUMNS,
    PREDICTION_DIR,
    REQUIRED_SETTING_COLUMNS,
    REVISION_COLUMN,
    TRIAL_COLUMNS,
    TRIALS_DIR,
    UNVERSIONED_REVISION,
)

__all__ = ["GroupedForces", "Dataset", "load_dataset", "read_grouped_forces", "part_files"]


@dataclass(frozen=True)
class GroupedForces:
    """The contact-force samples of the dataset, split by group (a cell of the report).

    Attributes:
        force: per group, its samples' forces, shape (n_g,) float32 [N].
        trial: per group, each sample's row in :attr:`Dataset.trials`, shape (n_g,) int32.
        n_orphans: samples whose ``trial_key`` has no row in the trials table (a writer that
            died between its two files); dropped and reported.
        n_excluded: samples of trials mapped to no group (error trials); dropped.
    """

    force: list[np.ndarray]
    trial: list[np.ndarray]
    n_orphans: int = 0
    n_excluded: int = 0

    @property
    def n_samples(self) -> int:
        return sum(len(f) for f in self.force)


@dataclass(frozen=True)
class Dataset:
    """The parts of a results dataset the report reads.

    Attributes:
        path: the dataset directory (``store.path``).
        trials: one row per trial, only the columns the report needs; row i is trial row i.
        forces_files: the forces table's part files (read by :func:`read_grouped_forces`).
        setting_columns: the trial columns that define a setting, in label order.
        prediction: the §5 prediction table, or None when the dataset has none.
        metadata: the distinct ``clutterbench`` JSON documents of the trial files' schemas,
            keyed by (schema_version, version), for the report's provenance note.
        testbed_revision: the testbed revision of every trial in ``trials``.
        other_revision_keys: keys of the stored trials of other revisions, left out (their
            force samples are counted as excluded, not as orphans).
    """

    path: Path
    trials: pd.DataFrame
    forces_files: list[Path]
    setting_columns: tuple[str, ...]
    prediction: pd.DataFrame | None = None
    metadata: dict[tuple[str, str], dict[str, Any]] = field(default_factory=dict)
    testbed_revision: int = 1
    other_revision_keys: frozenset[str] = frozenset()


def part_files(folder: Path) -> list[Path]:
    """The Parquet part files of one table, sorted; hidden (``.tmp-*``) files are in-flight
    writes and are skipped, as are ``_``-prefixed side files."""
    if not folder.is_dir():
        return []
    return sorted(
        p for p in folder.glob("*.parquet") if not p.name.startswith((".", "_")) and p.is_file()
    )


def _check_columns(files: Sequence[Path], needed: Sequence[str]) -> list[pa.Schema]:
    """Read each file's schema (footer only) and raise on the first missing column.

    Checked per file because a pyarrow dataset silently fills a column that one file lacks
    with nulls.
    """
    schemas = []
    for f in files:
        try:
            schema = pq.read_schema(f)
        except (OSError, pa.ArrowException) as exc:
            raise DatasetError(f"{f}: not a readable Parquet file ({exc})") from exc
        missing = [c for c in needed if c not in schema.names]
        if missing:
            raise DatasetError(
                f"{f}: missing column(s) {', '.join(missing)} (see docs/dataset.md); "
                "was it written by another clutterbench version?"
            )
        schemas.append(schema)
    return schemas


def _table_files(root: Path, name: str, *, required: bool) -> list[Path]:
    folder = root / name
    files = part_files(folder)
    if required and not folder.is_dir():
        raise DatasetError(f"{folder}: missing table directory '{name}/' (see docs/dataset.md)")
    return files


def _metadata(schemas: Sequence[pa.Schema]) -> dict[tuple[str, str], dict[str, Any]]:
    found: dict[tuple[str, str], dict[str, Any]] = {}
    for s in schemas:
        raw = (s.metadata or {}).get(METADATA_KEY)
        if raw is None:
            continue
        try:
            doc = json.loads(raw)
        except ValueError:
            continue  # provenance only: an unreadable note must not stop the report
        if isinstance(doc, dict):
            key = (str(doc.get("schema_version", "?")), str(doc.get("version", "?")))
            found.setdefault(key, doc)
    return found


def _revisions(files: Sequence[Path], schemas: Sequence[pa.Schema]) -> pd.Series | None:
    """Testbed revision of every trial row, or None when no file has the column.

    Files written before the column existed hold revision-1 trials (docs/dataset.md).
    """
    if not any(REVISION_COLUMN in s.names for s in schemas):
        return None
    parts = []
    for f, s in zip(files, schemas, strict=True):
        if REVISION_COLUMN in s.names:
            col = pq.read_table(f, columns=[REVISION_COLUMN]).column(0).to_numpy(
                zero_copy_only=False)
            parts.append(np.where(pd.isna(col), UNVERSIONED_REVISION, col).astype(np.int64))
        else:
            parts.append(np.full(pq.read_metadata(f).num_rows, UNVERSIONED_REVISION, np.int64))
    return pd.Series(np.concatenate(parts) if parts else np.zeros(0, np.int64))


def _select_revision(trials: pd.DataFrame, revisions: pd.Series | None, root: Path,
                     wanted: int | None) -> tuple[pd.DataFrame, frozenset[str], int]:
    """Keep one testbed revision's trials; refuse to pool several.

    Returns the kept trials, the keys of the dropped ones and the revision reported.
    """
    rev = (pd.Series(UNVERSIONED_REVISION, index=trials.index) if revisions is None
           else revisions.set_axis(trials.index))
    counts = rev.value_counts().sort_index()
    if wanted is None:
        if len(counts) > 1:
            listing = ", ".join(f"revision {r}: {n} trials" for r, n in counts.items())
            raise DatasetError(
                f"{root / TRIALS_DIR}: trials of different testbed revisions ({listing}); "
                "results of different testbeds must not be pooled. Report one with "
                f"report.testbed_revision={int(counts.index.max())} (worlds/revision.py "
                "says what changed), or write the new campaign into a fresh store.path"
            )
        wanted = int(counts.index[0]) if len(counts) else UNVERSIONED_REVISION
    keep = (rev == wanted).to_numpy()
    if not keep.any():
        have = ", ".join(str(int(r)) for r in counts.index)
        raise DatasetError(
            f"{root / TRIALS_DIR}: no trials of testbed revision {wanted} "
            f"(the store holds revision {have}); check report.testbed_revision"
        )
    dropped = frozenset(trials.loc[~keep, "trial_key"].astype(str))
    return trials.loc[keep].reset_index(drop=True), dropped, wanted


def _read_trials(root: Path, setting_columns: Sequence[str], revision: int | None
                 ) -> tuple[pd.DataFrame, tuple, dict, frozenset[str], int]:
    files = _table_files(root, TRIALS_DIR, required=True)
    if not files:
        raise DatasetError(
            f"{root / TRIALS_DIR}: no trial files (part-*.parquet); nothing to report"
        )
    schemas = _check_columns(files, (*TRIAL_COLUMNS, *REQUIRED_SETTING_COLUMNS))
    # Optional setting columns (e.g. campaign) count only when every file has them.
    settings = tuple(
        c for c in setting_columns if all(c in s.names for s in schemas)
    ) or REQUIRED_SETTING_COLUMNS
    for c in REQUIRED_SETTING_COLUMNS:
        if c not in settings:
            settings = (*settings, c)
    columns = list(dict.fromkeys((*TRIAL_COLUMNS, *settings)))
    table = pads.dataset([str(f) for f in files], format="parquet").to_table(columns=columns)
    trials = table.to_pandas()
    for c in ("trial_key", "controller", "outcome", *settings):
        if trials[c].isna().any():
            raise DatasetError(f"{root / TRIALS_DIR}: column {c} has null values")
    dup = trials["trial_key"].duplicated()
    if dup.any():
        raise DatasetError(
            f"{root / TRIALS_DIR}: {int(dup.sum())} duplicated trial_key(s), e.g. "
            f"{trials.loc[dup, 'trial_key'].iloc[0]!r}; trial_key must be unique in a dataset"
        )
    trials["success"] = trials["success"].fillna(False).astype(bool)
    for c in ("time_to_complete", "max_force"):
        trials[c] = trials[c].astype("float64")
    trials, dropped, used = _select_revision(
        trials.reset_index(drop=True), _revisions(files, schemas), root, revision)
    return trials, settings, _metadata(schemas), dropped, used


def read_grouped_forces(
    dataset: Dataset, trial_group: np.ndarray, n_groups: int, batch_size: int = 1 << 20
) -> GroupedForces:
    """Stream the forces table and split its samples by the group of their trial.

    Peak memory stays near one copy of the samples (4 + 4 bytes each) because each record
    batch is split as it arrives; no DataFrame and no global sort are built.

    Args:
        dataset: the dataset, from :func:`load_dataset`.
        trial_group: group of each trial row, shape (n_trials,) int; -1 drops its samples.
        n_groups: number of groups.
        batch_size: rows per record batch read.
    """
    files = dataset.forces_files
    chunks_f: list[list[np.ndarray]] = [[] for _ in range(n_groups)]
    chunks_t: list[list[np.ndarray]] = [[] for _ in range(n_groups)]
    n_orphans = n_excluded = 0
    if files:
        other = sorted(dataset.other_revision_keys)
        # Trials of other testbed revisions get rows past the kept ones, mapped to no group.
        keys_index = pd.Index(np.concatenate([
            dataset.trials["trial_key"].astype(str).to_numpy(object),
            np.array(other, dtype=object)]))
        # Group id + 1, so that "orphan or excluded" (-1) becomes 0 and sorts first.
        group_of_row = np.concatenate([np.asarray(trial_group, np.int64) + 1,
                                       np.zeros(len(other) + 1, np.int64)])
        sort_dtype = np.int16 if n_groups < np.iinfo(np.int16).max else np.int32
        data = pads.dataset([str(f) for f in files], format="parquet")
        for batch in data.to_batches(columns=list(FORCE_COLUMNS), batch_size=batch_size):
            keys = batch.column("trial_key")
            if not pa.types.is_dictionary(keys.type):
                keys = pc.dictionary_encode(keys)
            # Dictionary (a few hundred strings) -> trial row, then indices -> rows by gather.
            lookup = keys_index.get_indexer(keys.dictionary.to_pylist())
            lookup = np.append(lookup, -1).astype(np.int32)  # index -1 (null key) -> orphan
            idx = keys.indices.fill_null(-1).to_numpy(zero_copy_only=False)
            rows = lookup[idx]
            values = batch.column("force")
            if values.null_count:
                raise DatasetError(f"{dataset.path / FORCES_DIR}: column force has null values")
            force = values.to_numpy(zero_copy_only=False).astype(np.float32, copy=False)
            group = group_of_row[rows].astype(sort_dtype)  # rows == -1 picks the appended 0
            n_orphans += int(np.count_nonzero(rows < 0))
            counts = np.bincount(group, minlength=n_groups + 1)
            n_excluded += int(counts[0])
            bounds = np.concatenate([[0], np.cumsum(counts)])
            if np.count_nonzero(counts) == 1:  # one group (a writer's file): no sort needed
                fs, ts = force, rows
            else:
                # A stable sort of 16-bit keys is a radix sort: linear in the batch size.
                order = np.argsort(group, kind="stable")
                fs, ts = force[order], rows[order]
            for g in np.flatnonzero(counts[1:]):
                lo, hi = bounds[g + 1], bounds[g + 2]
                # Copies, not views: a group's chunks can then be freed once joined.
                chunks_f[g].append(fs[lo:hi].copy())
                chunks_t[g].append(ts[lo:hi].copy())
        n_excluded -= n_orphans
    force_by_group, trial_by_group = [], []
    for k in range(n_groups):  # join group by group, so peak memory is one group over
        force_by_group.append(_join(chunks_f[k], np.float32))
        trial_by_group.append(_join(chunks_t[k], np.int32))
        chunks_f[k] = chunks_t[k] = []
    return GroupedForces(force_by_group, trial_by_group, n_orphans, n_excluded)


def _join(chunks: list[np.ndarray], dtype: type) -> np.ndarray:
    if not chunks:
        return np.empty(0, dtype)
    return chunks[0] if len(chunks) == 1 else np.concatenate(chunks)


def _read_prediction(root: Path) -> pd.DataFrame | None:
    files = _table_files(root, PREDICTION_DIR, required=False)
    if not files:
        return None
    _check_columns(files, PREDICTION_COLUMNS)
    table = pads.dataset([str(f) for f in files], format="parquet").to_table(
        columns=list(PREDICTION_COLUMNS)
    )
    return table.to_pandas()


def load_dataset(
    path: str | Path, setting_columns: Sequence[str] = DEFAULT_SETTING_COLUMNS,
    testbed_revision: int | None = None,
) -> Dataset:
    """Read the trials and (optional) prediction tables of a dataset directory, and check the
    forces table's columns (its samples are streamed later by :func:`read_grouped_forces`).

    Args:
        path: the dataset directory (``store.path``), holding ``trials/`` and ``forces/``.
        setting_columns: trial columns that define a setting; optional ones missing from the
            dataset are skipped, the schema's (n_objects, movable, f_threshold) are required.
        testbed_revision: report only this testbed revision's trials; None requires the
            dataset to hold a single revision.

    Raises:
        DatasetError: the directory, a table or a column is missing, trial keys repeat, or
            trials of several testbed revisions would be pooled.
    """
    root = Path(path)
    if not root.is_dir():
        raise DatasetError(
            f"{root}: no such dataset directory; pass store.path=<dir> pointing at a "
            "campaign's results (it holds trials/ and forces/)"
        )
    trials, settings, meta, dropped, revision = _read_trials(root, setting_columns,
                                                             testbed_revision)
    # A forces part counts only beside its trials twin: a writer renames forces first, so a
    # lone one is what a crash between the two renames leaves (docs/dataset.md).
    committed = {p.name for p in _table_files(root, TRIALS_DIR, required=True)}
    forces_files = [f for f in _table_files(root, FORCES_DIR, required=True)
                    if f.name in committed]
    _check_columns(forces_files, FORCE_COLUMNS)
    return Dataset(root, trials, forces_files, settings, _read_prediction(root), meta,
                   revision, dropped)
