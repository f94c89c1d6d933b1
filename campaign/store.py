"""The results dataset: Parquet part files, written atomically, read with pyarrow.

Layout and schema: ``docs/dataset.md``. A batch is one ``forces`` part and one ``trials``
part with the same name. Each is written to a hidden temporary file and renamed into
place, forces first: a trial counts as stored once its ``trials`` part exists, so a crash
loses at most the batch in flight. A forces part left without its trials twin by such a
crash is removed by the next run (:meth:`ResultStore.remove_orphans`).
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import time
import uuid
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from campaign.identity import SCHEMA_VERSION
from clutterbench import __version__
from clutterbench.errors import DatasetError

__all__ = ["TRIALS_SCHEMA", "FORCES_SCHEMA", "ResultStore"]

TRIALS_SCHEMA = pa.schema(
    [
        ("trial_key", pa.string()),
        ("campaign", pa.string()),
        ("trial_index", pa.int64()),
        ("layout_seed", pa.int64()),
        ("goal_index", pa.int64()),
        ("testbed_revision", pa.int64()),
        ("n_objects", pa.int64()),
        ("movable", pa.bool_()),
        ("f_threshold", pa.float64()),
        ("controller", pa.string()),
        ("controller_kind", pa.string()),
        ("controller_params", pa.string()),
        ("world_params", pa.string()),
        ("task_params", pa.string()),
        ("outcome", pa.string()),
        ("success", pa.bool_()),
        ("duration", pa.float64()),
        ("time_to_complete", pa.float64()),
        ("path_length", pa.float64()),
        ("final_distance", pa.float64()),
        ("max_force", pa.float64()),
        ("n_force_samples", pa.int64()),
        ("n_steps", pa.int64()),
        ("solver_failures", pa.int64()),
        ("step_time_median", pa.float64()),
        ("step_time_p99", pa.float64()),
        ("step_time_max", pa.float64()),
        ("build_time_median", pa.float64()),
        ("solve_time_median", pa.float64()),
        ("wall_time", pa.float64()),
        ("error", pa.string()),
        ("attempts", pa.int64()),
        ("version", pa.string()),
    ]
)

FORCES_SCHEMA = pa.schema([("trial_key", pa.dictionary(pa.int32(), pa.string())),
                           ("force", pa.float32())])

_ORPHAN_AGE = 120.0  # [s] a lone forces part younger than this may belong to a live writer


def _source_revision() -> str | None:
    """The git commit of the running code (with ``-dirty`` for local edits), if known.

    Trial keys do not include it (a code change does not invalidate stored trials), so the
    files record it: a reader can tell which code produced which part.
    """
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "-C", str(here), "describe", "--always", "--dirty"],
                             capture_output=True, text=True, timeout=5, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


class ResultStore:
    """One dataset directory; any number of processes may write to it at once."""

    def __init__(self, path: str | Path, metadata: dict[str, Any] | None = None) -> None:
        self.path = Path(path)
        self.trials_dir = self.path / "trials"
        self.forces_dir = self.path / "forces"
        self.inflight_dir = self.path / ".inflight"
        self._writer = f"{socket.gethostname()}-{os.getpid()}-{uuid.uuid4().hex[:6]}"
        self._seq = 0
        self._meta = {
            "clutterbench": json.dumps(
                {"schema_version": SCHEMA_VERSION, "version": __version__,
                 "source": _source_revision(), **(metadata or {})},
                sort_keys=True, default=str,
            )
        }

    # ------------------------------------------------------------------ reading
    def parts(self, table: str = "trials") -> list[Path]:
        folder = self.path / table
        return sorted(folder.glob("part-*.parquet")) if folder.is_dir() else []

    def read_trials(self, columns: list[str] | None = None) -> pa.Table:
        """All stored trial rows (only ``columns``, if given)."""
        files = self.parts("trials")
        if not files:
            return TRIALS_SCHEMA.empty_table().select(columns or TRIALS_SCHEMA.names)
        try:
            tables = [pq.read_table(f, columns=columns) for f in files]
        except (OSError, pa.ArrowInvalid) as err:
            raise DatasetError(f"cannot read the trials of {self.path}: {err}") from err
        return pa.concat_tables(tables)

    def stored_outcomes(self) -> dict[str, str]:
        """trial_key → outcome of every stored trial (the last row wins)."""
        t = self.read_trials(["trial_key", "outcome"])
        return dict(zip(t["trial_key"].to_pylist(), t["outcome"].to_pylist(), strict=True))

    def read_forces(self, keys: list[str] | None = None) -> pa.Table:
        """Force samples, only of committed trials; optionally only of ``keys``."""
        committed = {p.name for p in self.parts("trials")}
        files = [f for f in self.parts("forces") if f.name in committed]
        if not files:
            return FORCES_SCHEMA.empty_table()
        filt = None if keys is None else pa.compute.field("trial_key").isin(keys)
        return pa.concat_tables([pq.read_table(f, filters=filt) for f in files])

    # ------------------------------------------------------------------ writing
    def write_batch(self, rows: list[dict[str, Any]], forces: list[np.ndarray]) -> Path:
        """Write one batch of trials and their force samples; returns the trials part."""
        if len(rows) != len(forces):
            raise ValueError("one force array per row")
        self._seq += 1
        name = f"part-{self._writer}-{self._seq:05d}.parquet"
        counts = np.array([f.size for f in forces], dtype=np.int64)
        keys = pa.array([r["trial_key"] for r in rows], pa.string())
        idx = np.repeat(np.arange(len(rows), dtype=np.int32), counts)
        ftable = pa.table(
            {"trial_key": pa.DictionaryArray.from_arrays(pa.array(idx, pa.int32()), keys),
             "force": pa.array(np.concatenate(forces).astype(np.float32) if len(forces)
                               else np.zeros(0, np.float32))},
            schema=FORCES_SCHEMA,
        ).replace_schema_metadata(self._meta)
        ttable = pa.Table.from_pylist(rows, schema=TRIALS_SCHEMA).replace_schema_metadata(
            self._meta)
        self._atomic_write(ftable, self.forces_dir / name)
        self._atomic_write(ttable, self.trials_dir / name)
        return self.trials_dir / name

    @staticmethod
    def _atomic_write(table: pa.Table, dest: Path) -> None:
        dest.parent.mkdir(parents=True, exist_ok=True)
        tmp = dest.with_name(f".tmp-{dest.name}")
        pq.write_table(table, tmp, compression="zstd")
        with open(tmp, "rb") as fh:  # the data must be on disk before the name is
            os.fsync(fh.fileno())
        os.replace(tmp, dest)

    def drop_keys(self, keys: set[str]) -> None:
        """Rewrite (atomically) every part holding one of ``keys`` without those trials,
        e.g. error rows about to be replaced by a retry."""
        if not keys:
            return
        for tpart in self.parts("trials"):
            t = pq.read_table(tpart)
            keep = ~np.isin(np.asarray(t["trial_key"].to_pylist(), dtype=object), list(keys))
            if keep.all():
                continue
            fpart = self.forces_dir / tpart.name
            if fpart.exists():
                f = pq.read_table(fpart)
                fkeep = ~np.isin(np.asarray(f["trial_key"].to_pylist(), dtype=object),
                                 list(keys))
                self._atomic_write(f.filter(pa.array(fkeep)), fpart)
            self._atomic_write(t.filter(pa.array(keep)), tpart)

    def remove_orphans(self, min_age: float = _ORPHAN_AGE) -> list[Path]:
        """Delete forces parts (and temporary files) that a crashed writer left behind."""
        removed = []
        committed = {p.name for p in self.parts("trials")}
        now = time.time()
        for folder in (self.forces_dir, self.trials_dir):
            if not folder.is_dir():
                continue
            for f in folder.iterdir():
                stale = now - f.stat().st_mtime > min_age
                lone = folder == self.forces_dir and f.name not in committed
                if stale and (f.name.startswith(".tmp-") or lone):
                    f.unlink(missing_ok=True)
                    removed.append(f)
        return removed
