"""The evaluation log: one small Parquet file per cost evaluation, written atomically.

``<output>/evaluations/eval-<index>.parquet`` holds one row: the evaluation's index, its key
(hash of the training setting and the parameter values), the searched values (one column
each), every cost term summed over the trials, the total, success and error counts, the
per-trial outcomes (a list column, and JSON with each trial's details) and the wall time.
Each file is written with the dataset's atomic write (:func:`clutterbench.dataset.write_parquet`:
a temporary name, flushed, renamed into place), so a killed tuner leaves whole evaluations
only. pandas reads the folder directly::

    pd.read_parquet("results/tune/default/evaluations")

The log is the tuner's memory: an evaluation whose key is in it is never run again.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import socket
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from campaign.tune.cost import TERMS
from clutterbench import dataset
from clutterbench.errors import ClutterbenchError, ConfigError, DatasetError

__all__ = ["EvaluationLog", "TuneBusyError", "log_schema", "run_lock"]

#: Lock file of a tuning run's output folder (held by the running tuner, flock).
LOCK = ".lock"


class TuneBusyError(ClutterbenchError):
    """Another tuner is running in the same output folder."""


@contextlib.contextmanager
def run_lock(out: Path, name: str) -> Iterator[None]:
    """Hold the lock of tuning run folder ``out`` for the ``with`` block: a second tuner of
    the same ``tune.name`` (output folder) on this host, or on another one sharing the
    folder over a file system with working ``flock``, is refused, naming the holder.

    Raises:
        TuneBusyError: the lock is held by another process.
    """
    out.mkdir(parents=True, exist_ok=True)
    fh = open(out / LOCK, "a+")
    try:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            raise TuneBusyError(
                f"tune.name={name!r}: another clutter-tune ({holder}) is running in {out}; "
                "wait for it to end (then rerun: it continues from the log) or choose "
                "another tune.name") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()} on {socket.gethostname()}")
        fh.flush()
        yield
    finally:
        fh.close()  # releases the lock


def log_schema(names: list[str]) -> pa.Schema:
    """Columns of the log for searched parameters ``names``."""
    return pa.schema(
        [("eval_index", pa.int64()), ("eval_key", pa.string()), ("setting_key", pa.string())]
        + [(n, pa.float64()) for n in names]
        + [("unit", pa.list_(pa.float64())), ("params_json", pa.string())]
        + [(f"cost_{t}", pa.float64()) for t in TERMS]
        + [("cost_total", pa.float64()), ("n_trials", pa.int64()), ("n_success", pa.int64()),
           ("n_errors", pa.int64()), ("mean_time_to_complete", pa.float64()),
           ("mean_duration", pa.float64()), ("force_cost", pa.float64()),
           ("outcomes", pa.list_(pa.string())), ("trials_json", pa.string()),
           ("wall_time", pa.float64()), ("finished_at", pa.string())]
    )


class EvaluationLog:
    """The evaluations of one output folder, all of one training setting.

    Args:
        path: the output folder.
        setting_key: hash of what makes costs comparable (world, task, training set,
            cost weights, base parameters). A folder holding another setting is refused.
        names: searched parameter names (columns of the log).
        metadata: JSON-able run description stored in every file's schema metadata.

    Raises:
        ConfigError: ``output.path`` when the folder holds evaluations of another setting.
    """

    def __init__(self, path: str | Path, setting_key: str, names: list[str],
                 metadata: dict[str, Any] | None = None) -> None:
        self.path = Path(path)
        self.dir = self.path / "evaluations"
        self.setting_key = setting_key
        self.schema = log_schema(names).with_metadata(
            dataset.provenance({"kind": "tuning-log", **(metadata or {})}))
        for tmp in self.dir.glob(".tmp-*") if self.dir.is_dir() else []:
            tmp.unlink(missing_ok=True)  # a killed writer's unfinished file
        self.frame = self.read()
        other = set(self.frame["setting_key"]) - {setting_key} if len(self.frame) else set()
        if other:
            raise ConfigError(
                "output.path", str(self.path),
                "holds evaluations of a different training setting (world, task, training "
                "set, cost weights or base parameters changed); choose another tune.name "
                "or output.path, or delete the folder")

    def files(self) -> list[Path]:
        return sorted(self.dir.glob("eval-*.parquet")) if self.dir.is_dir() else []

    def read(self) -> pd.DataFrame:
        """Every logged evaluation, sorted by index (an empty frame if none)."""
        files = self.files()
        if not files:
            return pd.DataFrame(columns=["eval_index", "eval_key", "setting_key", "cost_total"])
        frames = [self._read_file(f).to_pandas() for f in files]
        df = pd.concat(frames, ignore_index=True)
        return df.sort_values("eval_index", kind="stable").reset_index(drop=True)

    def _read_file(self, f: Path) -> pa.Table:
        """One evaluation file, its page checksums verified."""
        try:
            table = pq.read_table(f, page_checksum_verification=True)
        except (OSError, pa.ArrowException) as err:
            raise DatasetError(
                f"{f}: damaged or unreadable evaluation file ({err}). Move it out of "
                f"{self.dir} (or delete it) and rerun the same command: the tuner runs that "
                "evaluation again, under the same index, when the search reaches it") from err
        dataset.check_version(f, table.schema)
        return table

    def memo(self) -> dict[str, dict[str, Any]]:
        """eval_key → logged record, for evaluations that may be reused (no error trials:
        an evaluation hit by an error is never reused, it runs again)."""
        ok = self.frame[self.frame["n_errors"] == 0] if len(self.frame) else self.frame
        return {r["eval_key"]: r for r in ok.to_dict("records")}

    def index_of(self, key: str) -> int | None:
        """Index of the logged evaluation with ``key`` (None if not logged)."""
        if not len(self.frame):
            return None
        hit = self.frame.loc[self.frame["eval_key"] == key, "eval_index"]
        return int(hit.iloc[0]) if len(hit) else None

    def has_index(self, index: int) -> bool:
        """Whether an evaluation of index ``index`` is logged."""
        return bool(len(self.frame)) and bool((self.frame["eval_index"] == index).any())

    def next_index(self) -> int:
        return int(self.frame["eval_index"].max()) + 1 if len(self.frame) else 0

    def write(self, record: dict[str, Any]) -> Path:
        """Write one evaluation atomically and add it to :attr:`frame`."""
        dest = self.dir / f"eval-{int(record['eval_index']):06d}.parquet"
        table = pa.Table.from_pylist([record], schema=self.schema)
        dataset.write_parquet(table, dest)
        row = table.to_pandas()
        keep = self.frame[self.frame["eval_index"] != record["eval_index"]] \
            if len(self.frame) else None
        self.frame = (pd.concat([keep, row], ignore_index=True) if keep is not None
                      and len(keep) else row).sort_values("eval_index").reset_index(drop=True)
        return dest
