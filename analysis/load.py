"""Read a results dataset (``docs/dataset.md``) into what the report needs, and nothing more.

Only the needed columns are read. The forces table, which can hold tens of millions of rows,
becomes two flat numpy arrays (force, trial row) without building a DataFrame: each record
batch's ``trial_key`` dictionary (a few hundred keys) is mapped to trial rows once, then its
int32 indices are mapped with one fancy-index.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc

from clutterbench import dataset as ds
from clutterbench.errors import ConfigError, DatasetError

from .matched import clash_error, first_clash
from .schema import (
    DEFAULT_SETTING_COLUMNS,
    FEASIBILITY_COLUMNS,
    FEASIBILITY_DIR,
    FORCE_COLUMNS,
    FORCES_DIR,
    OPTIONAL_TRIAL_COLUMNS,
    PREDICTION_COLUMNS,
    PREDICTION_DIR,
    REQUIRED_SETTING_COLUMNS,
    REVISION_COLUMN,
    SAMPLES_COLUMN,
    TRIAL_COLUMNS,
    TRIALS_DIR,
    UNVERSIONED_REVISION,
)

__all__ = ["GroupedForces", "Dataset", "load_dataset", "read_grouped_forces"]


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
        unselected_keys: keys of the stored trials of controllers not selected
            (``controllers`` of :func:`load_dataset`), left out the same way.
        trial_files: per trial row, the name of the part file holding it (its forces are
            in the ``forces`` part of the same name).
        expected_samples: per trial row, its ``n_force_samples``; the forces read are
            checked against it. None for datasets without the column.
        duplicates: (part file name, trial_key) of the repeated rows dropped: the same
            deterministic trial stored twice (by concurrent writers of an older version);
            their force samples are left out too.
        feasible: per trial row, the feasibility reference's answer (True/False, NaN where
            the trial has none), or None when the dataset has no feasibility table.
        feasibility_method: method and resolution of those answers, for the notes.
        incomplete: trials parts left out because a twin table of their batch is missing
            or unreadable, each with those tables (their trials count as not stored: the
            campaign runs them again).
    """

    path: Path
    trials: pd.DataFrame
    forces_files: list[Path]
    setting_columns: tuple[str, ...]
    prediction: pd.DataFrame | None = None
    metadata: dict[tuple[str, str], dict[str, Any]] = field(default_factory=dict)
    testbed_revision: int = 1
    other_revision_keys: frozenset[str] = frozenset()
    trial_files: tuple[str, ...] = ()
    expected_samples: np.ndarray | None = None
    duplicates: frozenset[tuple[str, str]] = frozenset()
    feasible: pd.Series | None = None
    feasibility_method: str = ""
    unselected_keys: frozenset[str] = frozenset()
    incomplete: tuple[tuple[Path, tuple[str, ...]], ...] = ()


#: Trial columns that may differ between two runs of the same (deterministic) trial: wall
#: times, the attempt count, the package version that ran it.
_RUN_DEPENDENT = ("wall_time", "step_time_median", "step_time_p99", "step_time_max",
                  "build_time_median", "solve_time_median", "attempts", "version",
                  "environment")

def _check_columns(files: Sequence[Path], needed: Sequence[str]) -> list[pa.Schema]:
    """Read each file's schema (footer only) and raise on the first missing column.

    Checked per file because a pyarrow dataset silently fills a column that one file lacks
    with nulls.
    """
    schemas = []
    for f in files:
        schema = ds.read_part_schema(f)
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
    files = ds.list_parts(root, name)
    if required and not folder.is_dir():
        raise DatasetError(f"{folder}: missing table directory '{name}/' (see docs/dataset.md)")
    return files


def _metadata(schemas: Sequence[pa.Schema]) -> dict[tuple[str, str], dict[str, Any]]:
    found: dict[tuple[str, str], dict[str, Any]] = {}
    for s in schemas:
        doc = ds.read_provenance(s)  # None also for an unreadable note: must not stop us
        if doc is not None:
            key = (str(doc.get("schema_version", "?")), str(doc.get("version", "?")))
            found.setdefault(key, doc)
    return found


def _revisions(table: pa.Table, in_any_file: bool) -> pd.Series | None:
    """Testbed revision of every trial row, or None when no file has the column.

    Rows of files written before the column existed (null after the permissive concat)
    hold revision-1 trials (docs/dataset.md).
    """
    if not in_any_file:
        return None
    col = table.column(REVISION_COLUMN).to_numpy(zero_copy_only=False)
    return pd.Series(np.where(pd.isna(col), UNVERSIONED_REVISION, col).astype(np.int64))


def _select_revision(trials: pd.DataFrame, revisions: pd.Series | None, root: Path,
                     wanted: int | None
                     ) -> tuple[pd.DataFrame, frozenset[str], int, np.ndarray]:
    """Keep one testbed revision's trials; refuse to pool several.

    Returns the kept trials, the keys of the dropped ones, the revision reported, and which
    rows of ``trials`` were kept, (n,) bool.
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
    return trials.loc[keep].reset_index(drop=True), dropped, wanted, keep


def _drop_exact_duplicates(trials: pd.DataFrame, files: pd.Series, root: Path,
                           schemas: Sequence[pa.Schema], paths: Sequence[Path]
                           ) -> tuple[np.ndarray, frozenset[tuple[str, str]]]:
    """Rows to keep, and the (file, key) of repeats dropped.

    A trial is deterministic, so the same trial stored twice (two writers of the same cell,
    before claims existed) has equal rows but for wall times: the first is kept and the
    repeat reported. Repeats that differ otherwise are refused.
    """
    dup = trials["trial_key"].duplicated(keep=False).to_numpy()
    keep = np.ones(len(trials), bool)
    if not dup.any():
        return keep, frozenset()
    names = [c for c in schemas[0].names if all(c in s.names for s in schemas)
             and c not in _RUN_DEPENDENT]
    by_name = {p.name: p for p in paths}
    needed = sorted(set(files[dup]))
    full = pd.concat([ds.read_part(by_name[n], names).to_pandas().assign(_file=n)
                      for n in needed], ignore_index=True)
    full = full[full["trial_key"].isin(set(trials.loc[dup, "trial_key"]))]
    for key, rows in full.groupby("trial_key", sort=False):
        body = rows.drop(columns=["_file"]).astype(str)  # NaN == NaN as text
        if len(body.drop_duplicates()) > 1:
            diff = [c for c in body.columns if body[c].nunique() > 1]
            raise DatasetError(
                f"{root / TRIALS_DIR}: duplicated trial_key {key!r}, stored {len(rows)} times "
                f"with different {', '.join(diff)} (in {', '.join(sorted(set(rows['_file'])))}); "
                "trial_key must name one result. Move the parts of the run you do not want "
                "out of the store")
    first = ds.first_of_each(trials["trial_key"].to_numpy(object))
    keep = first
    dropped = frozenset(zip(files[~first], trials.loc[~first, "trial_key"], strict=True))
    return keep, dropped


class _TrialsRead(NamedTuple):
    """What :func:`_read_trials` found (see :class:`Dataset` for each field)."""

    trials: pd.DataFrame
    settings: tuple[str, ...]
    metadata: dict[tuple[str, str], dict[str, Any]]
    other_revision_keys: frozenset[str]
    revision: int
    part_of: pd.Series
    duplicates: frozenset[tuple[str, str]]


def _check_setting_columns(setting_columns: Sequence[str], schemas: Sequence[pa.Schema],
                           root: Path) -> None:
    """Refuse a setting column that no trials part has (``report.setting_columns``), naming
    the columns there are. The default ones that older stores lack are skipped instead."""
    have = list(dict.fromkeys(n for s in schemas for n in s.names))
    for c in setting_columns:
        if c not in have and c not in DEFAULT_SETTING_COLUMNS:
            raise ConfigError("report.setting_columns", list(setting_columns),
                              f"{c!r} is not a column of {root / TRIALS_DIR}; its columns "
                              f"are {', '.join(have)}")


def _read_trials(root: Path, setting_columns: Sequence[str], revision: int | None
                 ) -> _TrialsRead:
    _table_files(root, TRIALS_DIR, required=True)  # the folder must exist
    files = ds.trial_parts(root)  # whole batches only (a twin missing: left out)
    if not files:
        raise DatasetError(
            f"{root / TRIALS_DIR}: no trial files (part-*.parquet) whose batch is whole; "
            "nothing to report"
        )
    schemas = _check_columns(files, (*TRIAL_COLUMNS, *REQUIRED_SETTING_COLUMNS))
    _check_setting_columns(setting_columns, schemas, root)
    # Optional setting columns (e.g. campaign) count only when every file has them.
    settings = tuple(
        c for c in setting_columns if all(c in s.names for s in schemas)
    ) or REQUIRED_SETTING_COLUMNS
    for c in REQUIRED_SETTING_COLUMNS:
        if c not in settings:
            settings = (*settings, c)
    samples = all(SAMPLES_COLUMN in s.names for s in schemas)
    columns = list(dict.fromkeys((*TRIAL_COLUMNS, *settings,
                                  *((SAMPLES_COLUMN,) if samples else ()))))
    # The revision column is read with the rest from the files that have it (one read of
    # each file); the others' rows are filled with nulls by the permissive concat.
    versioned = [REVISION_COLUMN in s.names for s in schemas]
    extra = [] if REVISION_COLUMN in columns else [REVISION_COLUMN]
    # Likewise the optional columns (null for parts written before they existed).
    optional = [[c for c in OPTIONAL_TRIAL_COLUMNS if c in s.names and c not in columns]
                for s in schemas]
    # File by file, so that a damaged part is named (a dataset scan would not say which).
    tables = [ds.read_part(f, columns + (extra if v else []) + o)
              for f, v, o in zip(files, versioned, optional, strict=True)]
    table = pa.concat_tables(tables, promote_options="permissive")
    revisions = _revisions(table, any(versioned))
    trials = table.drop_columns([c for c in extra if c in table.column_names]).to_pandas()
    part_of = pd.Series(np.repeat([f.name for f in files], [t.num_rows for t in tables]))
    for c in ("trial_key", "controller", "outcome", *settings):
        if trials[c].isna().any():
            raise DatasetError(f"{root / TRIALS_DIR}: column {c} has null values")
    keep, repeats = _drop_exact_duplicates(trials, part_of, root, schemas, files)
    if not keep.all():
        trials = trials.loc[keep].reset_index(drop=True)
        part_of = part_of[keep].reset_index(drop=True)
        revisions = None if revisions is None else revisions[keep].reset_index(drop=True)
    trials["success"] = trials["success"].fillna(False).astype(bool)
    for c in ("time_to_complete", "max_force"):
        trials[c] = trials[c].astype("float64")
    # The revision's own row mask: looking the kept keys up again cost 157 s at 10⁵ rows
    # (numpy's isin on object arrays compares every pair).
    trials, dropped, used, kept = _select_revision(trials.reset_index(drop=True), revisions,
                                                   root, revision)
    part_of = part_of[kept].reset_index(drop=True)
    return _TrialsRead(trials, settings, _metadata(schemas), dropped, used, part_of, repeats)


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
    n_trials = len(dataset.trials)
    found = np.zeros(n_trials, np.int64)  # samples read per trial row
    if files:
        other = sorted(dataset.other_revision_keys | dataset.unselected_keys)
        # Trials of other testbed revisions get rows past the kept ones, mapped to no group;
        # so does one more row, for the samples of dropped repeated trials.
        keys_index = pd.Index(np.concatenate([
            dataset.trials["trial_key"].astype(str).to_numpy(object),
            np.array(other, dtype=object)]))
        repeat_row = len(keys_index)
        # Group id + 1, so that "orphan or excluded" (-1) becomes 0 and sorts first.
        group_of_row = np.concatenate([np.asarray(trial_group, np.int64) + 1,
                                       np.zeros(len(other) + 2, np.int64)])
        sort_dtype = np.int16 if n_groups < np.iinfo(np.int16).max else np.int32
        repeats: dict[str, set[str]] = {}
        for name, key in dataset.duplicates:
            repeats.setdefault(name, set()).add(key)
        for f in files:
            for batch in ds.iter_part_batches(f, FORCE_COLUMNS, batch_size):
                keys = batch.column("trial_key")
                if not pa.types.is_dictionary(keys.type):
                    keys = pc.dictionary_encode(keys)
                # Dictionary (a few hundred strings) -> trial row, then indices -> rows.
                words = keys.dictionary.to_pylist()
                lookup = keys_index.get_indexer(words)
                if f.name in repeats:  # this file's copy of a repeated trial: left out
                    lookup[np.isin(np.asarray(words, object), list(repeats[f.name]))] = (
                        repeat_row)
                lookup = np.append(lookup, -1).astype(np.int32)  # index -1 (null) -> orphan
                idx = keys.indices.fill_null(-1).to_numpy(zero_copy_only=False)
                rows = lookup[idx]
                values = batch.column("force")
                if values.null_count:
                    raise DatasetError(f"{f}: column force has null values")
                force = values.to_numpy(zero_copy_only=False).astype(np.float32, copy=False)
                group = group_of_row[rows].astype(sort_dtype)  # -1 picks the appended 0
                n_orphans += int(np.count_nonzero(rows < 0))
                mine = rows[(rows >= 0) & (rows < n_trials)]
                found += np.bincount(mine, minlength=n_trials)
                counts = np.bincount(group, minlength=n_groups + 1)
                n_excluded += int(counts[0])
                bounds = np.concatenate([[0], np.cumsum(counts)])
                if np.count_nonzero(counts) == 1:  # one group (a writer's file): no sort
                    fs, ts = force, rows
                else:
                    # A stable sort of 16-bit keys is a radix sort: linear in the batch.
                    order = np.argsort(group, kind="stable")
                    fs, ts = force[order], rows[order]
                for g in np.flatnonzero(counts[1:]):
                    lo, hi = bounds[g + 1], bounds[g + 2]
                    # Copies, not views: a group's chunks can then be freed once joined.
                    chunks_f[g].append(fs[lo:hi].copy())
                    chunks_t[g].append(ts[lo:hi].copy())
        n_excluded -= n_orphans
    _check_sample_counts(dataset, found)
    force_by_group, trial_by_group = [], []
    for k in range(n_groups):  # join group by group, so peak memory is one group over
        force_by_group.append(_join(chunks_f[k], np.float32))
        trial_by_group.append(_join(chunks_t[k], np.int32))
        chunks_f[k] = chunks_t[k] = []
    return GroupedForces(force_by_group, trial_by_group, n_orphans, n_excluded)


def _check_sample_counts(dataset: Dataset, found: np.ndarray) -> None:
    """Every trial's samples must all be there: a lost or truncated forces part would
    otherwise shift every force percentile of its cells without a sign."""
    expected = dataset.expected_samples
    if expected is None:
        return
    bad = np.flatnonzero(found != expected)
    if not bad.size:
        return
    i = int(bad[0])
    t = dataset.trials.iloc[i]
    part = dataset.trial_files[i] if dataset.trial_files else "?"
    forces = dataset.path / FORCES_DIR / part
    raise DatasetError(
        f"{forces}: trial {t['trial_key']} (trial_index {t['trial_index']}, controller "
        f"{t['controller']}) has {int(found[i]):,} force samples, its row in "
        f"{TRIALS_DIR}/{part} says {int(expected[i]):,}"
        + (f"; {bad.size - 1} more trial(s) disagree too" if bad.size > 1 else "")
        + (" (the forces part is missing)" if not forces.exists() else "")
        + f". Its force samples are lost: move {TRIALS_DIR}/{part} (and {FORCES_DIR}/{part} "
        "if present) out of the store and rerun the campaign, which runs those trials again")


def _join(chunks: list[np.ndarray], dtype: type) -> np.ndarray:
    if not chunks:
        return np.empty(0, dtype)
    return chunks[0] if len(chunks) == 1 else np.concatenate(chunks)


def _read_prediction(root: Path) -> pd.DataFrame | None:
    files = _table_files(root, PREDICTION_DIR, required=False)
    if not files:
        return None
    _check_columns(files, PREDICTION_COLUMNS)
    # Permissive: the first prediction parts (written through pandas) hold large_string.
    return pa.concat_tables([ds.read_part(f, PREDICTION_COLUMNS) for f in files],
                            promote_options="permissive").to_pandas()


def _read_feasibility(root: Path, trials: pd.DataFrame) -> tuple[pd.Series | None, str]:
    """The feasibility answers aligned with the trial rows, and how they were found."""
    files = _table_files(root, FEASIBILITY_DIR, required=False)
    if not files:
        return None, ""
    _check_columns(files, FEASIBILITY_COLUMNS)
    table = pa.concat_tables([ds.read_part(f, FEASIBILITY_COLUMNS) for f in files]).to_pandas()
    # Answers are deterministic: a trial answered twice (a rerun) has the same answer.
    answers = table.drop_duplicates("trial_key").set_index("trial_key")
    feasible = trials["trial_key"].map(answers["feasible"]).astype("object")
    methods = sorted({f"{m} at {r:g}°" for m, r in
                      answers[["method", "resolution_deg"]].itertuples(index=False)})
    return feasible.reset_index(drop=True), "; ".join(methods)


def _full_rows(root: Path, trials: pd.DataFrame, part_of: pd.Series, rows: Sequence[int]
               ) -> pd.DataFrame:
    """Every stored column of some trials (positions in ``trials``), read again from their
    parts: what the narrow read leaves out (their parameters, their environment)."""
    keys = trials["trial_key"].astype(str).iloc[list(rows)].tolist()
    names = set(part_of.iloc[list(rows)])
    files = [f for f in _table_files(root, TRIALS_DIR, required=True) if f.name in names]
    wanted = pc.field("trial_key").isin(keys)
    found = pd.concat([ds.read_part(f, filters=wanted).to_pandas() for f in files],
                      ignore_index=True)
    return found.drop_duplicates("trial_key").set_index("trial_key").loc[keys].reset_index()


def _refuse_clashes(root: Path, trials: pd.DataFrame, part_of: pd.Series,
                    settings: Sequence[str]) -> None:
    """Refuse valid trials of one controller name that share a setting, trial_index and
    layout_seed (two configurations under one name: they cannot be matched), naming what
    differs between them in every column the store holds."""
    clash = first_clash(trials, settings)
    if clash:
        raise clash_error(_full_rows(root, trials, part_of, clash), settings)


def _select_controllers(trials: pd.DataFrame, part_of: pd.Series, wanted: Sequence[str],
                        root: Path) -> tuple[pd.DataFrame, pd.Series, frozenset[str]]:
    """Keep the trials of the ``wanted`` controllers (all when empty); the others' keys."""
    if not wanted:
        return trials, part_of, frozenset()
    have = set(trials["controller"].astype(str))
    missing = [c for c in wanted if c not in have]
    if missing:
        raise DatasetError(
            f"{root / TRIALS_DIR}: no trials of controller(s) {', '.join(missing)} "
            f"(report.only); the store holds {', '.join(sorted(have))}")
    keep = trials["controller"].astype(str).isin(list(wanted)).to_numpy()
    left_out = frozenset(trials.loc[~keep, "trial_key"].astype(str))
    return (trials.loc[keep].reset_index(drop=True), part_of[keep].reset_index(drop=True),
            left_out)


def _check_incomplete(root: Path, stored: set[str]
                      ) -> tuple[tuple[Path, tuple[str, ...]], ...]:
    """The trials parts whose batch is not whole (:func:`ds.incomplete_trial_parts`), once
    every trial they hold is stored whole elsewhere (run again by the campaign): the report
    then notes them. A trial stored only in such a part is missing some of its samples, and
    the report refuses to go on without it rather than report a silent subset.

    Raises:
        DatasetError: naming the part, the tables its batch lacks and the way out.
    """
    found = tuple((f, tuple(m)) for f, m in ds.incomplete_trial_parts(root))
    for f, missing in found:
        keys = set(ds.read_part(f, ["trial_key"])["trial_key"].to_pylist())
        lost = sorted(keys - stored)
        if lost:
            raise DatasetError(
                f"{f}: its batch lacks its {', '.join(missing)} part (moved out or damaged), "
                f"so its {len(keys)} trial(s) count as not stored ({lost[0]}"
                f"{', ...' if len(lost) > 1 else ''}): rerun the campaign that wrote them, "
                "which runs them again, then report; or move this part out too to report "
                "without them")
    return found


def load_dataset(
    path: str | Path, setting_columns: Sequence[str] = DEFAULT_SETTING_COLUMNS,
    testbed_revision: int | None = None, controllers: Sequence[str] = (),
) -> Dataset:
    """Read the trials and (optional) prediction tables of a dataset directory, and check the
    forces table's columns (its samples are streamed later by :func:`read_grouped_forces`).

    Args:
        path: the dataset directory (``store.path``), holding ``trials/`` and ``forces/``.
        setting_columns: trial columns that define a setting; optional ones missing from the
            dataset are skipped, the schema's (n_objects, movable, f_threshold) are required.
        testbed_revision: report only this testbed revision's trials; None requires the
            dataset to hold a single revision.
        controllers: report only these controllers' trials (empty: every controller), so
            that times on shared successes are over these controllers alone.

    Raises:
        DatasetError: the directory, a table or a column is missing, trial keys repeat,
            trials of several testbed revisions would be pooled, a selected controller
            has no trials, or one controller name holds several trials of one setting,
            trial_index and layout_seed (naming the columns that differ between them).
        ConfigError: a setting column that no trials part has (``report.setting_columns``).
    """
    root = Path(path)
    if not root.is_dir():
        what = "a file, not a dataset directory" if root.exists() else "no such dataset directory"
        raise DatasetError(
            f"{root}: {what}; pass store.path=<dir> pointing at a campaign's results (it "
            "holds trials/ and forces/)"
        )
    if ds.list_parts(root, TRIALS_DIR):  # parts without forces/: say so, not "incomplete"
        _table_files(root, FORCES_DIR, required=True)
    read = _read_trials(root, setting_columns, testbed_revision)
    _table_files(root, FORCES_DIR, required=True)  # the folder must exist
    trials, part_of, unselected = _select_controllers(read.trials, read.part_of, controllers,
                                                      root)
    _refuse_clashes(root, trials, part_of, read.settings)
    # A forces part counts only beside its trials twin (docs/dataset.md).
    forces_files = ds.committed_forces(root)
    _check_columns(forces_files, FORCE_COLUMNS)
    expected = (trials[SAMPLES_COLUMN].fillna(0).to_numpy(np.int64)
                if SAMPLES_COLUMN in trials else None)
    feasible, method = _read_feasibility(root, trials)
    incomplete = _check_incomplete(root, set(read.trials["trial_key"]) | read.other_revision_keys)
    return Dataset(incomplete=incomplete, path=root, trials=trials, forces_files=forces_files,
                   setting_columns=read.settings, prediction=_read_prediction(root),
                   metadata=read.metadata, testbed_revision=read.revision,
                   other_revision_keys=read.other_revision_keys, trial_files=tuple(part_of),
                   expected_samples=expected, duplicates=read.duplicates, feasible=feasible,
                   feasibility_method=method, unselected_keys=unselected)

