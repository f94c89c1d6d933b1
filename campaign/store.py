"""The results dataset: Parquet part files, written atomically, read with pyarrow.

Layout and schema: ``docs/dataset.md``. A batch is one ``forces`` part and one ``trials``
part with the same name. Each is written to a hidden temporary file and renamed into
place, forces first: a trial counts as stored once its ``trials`` part exists, so a crash
loses at most the batch in flight. A forces part left without its trials twin by such a
crash is removed by the next run (:meth:`ResultStore.remove_orphans`).

Several processes may run the same cell at once (a re-launched sweep, a requeued Slurm
job): before running a trial a writer *claims* it, creating ``.claims/<trial_key>`` with
``O_EXCL``, and releases the claim once the trial's batch is stored. A claim held by a live
process makes every other writer skip that trial; a claim whose process is gone (same host,
pid no longer running or reused) is taken over.

Every part is written with Parquet page checksums, verified whenever it is read.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import socket
import stat
import subprocess
import time
import uuid
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from campaign.identity import SCHEMA_VERSION
from clutterbench import __version__
from clutterbench.errors import ConfigError, DatasetError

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

#: Names of the files this store writes (parts, and their temporary names); the clean-up
#: never touches anything else a user may have put in the folders.
PART_RE = re.compile(r"part-[A-Za-z0-9_.-]+-[0-9]+-[0-9a-f]{6}-[0-9]{5,}\.parquet")
_TMP_RE = re.compile(r"\.tmp-" + PART_RE.pattern)


def _proc_start(pid: int) -> str | None:
    """Start time of a process of this host (clock ticks since boot), to tell a reused pid
    from the process that wrote a claim; None when unknown (no /proc, process gone)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rpartition(")")[2].split()[19]  # field 22 of proc(5), after "comm"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def owner_tag(pid: int | None = None) -> str:
    """``host pid start`` of a process: what a claim file holds."""
    pid = os.getpid() if pid is None else pid
    return f"{socket.gethostname()} {pid} {_proc_start(pid) or '?'}"


def owner_alive(tag: str) -> bool:
    """Whether the process named by an :func:`owner_tag` may still run. Processes of other
    hosts cannot be checked and count as alive."""
    host, _, rest = tag.strip().partition(" ")
    pid_s, _, start = rest.partition(" ")
    if host != socket.gethostname() or not pid_s.isdigit():
        return host != socket.gethostname()  # a malformed tag of this host: dead
    pid = int(pid_s)
    if not _pid_alive(pid):
        return False
    now = _proc_start(pid)
    return start in ("?", "") or now is None or now == start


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
        self.claims_dir = self.path / ".claims"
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
        if not folder.is_dir():
            return []
        return sorted(p for p in folder.glob("part-*.parquet") if p.is_file())

    @staticmethod
    def _read(f: Path, **kw: Any) -> pa.Table:
        """One part, its page checksums verified; a damaged one is named with what to do."""
        try:
            return pq.read_table(f, page_checksum_verification=True, **kw)
        except (OSError, pa.ArrowException) as err:
            raise DatasetError(
                f"{f}: damaged Parquet part ({err}). Move it and its twin of the same name "
                f"in {'forces' if f.parent.name == 'trials' else 'trials'}/ out of the "
                "store; the next run of the campaign runs its trials again") from err

    def read_trials(self, columns: list[str] | None = None) -> pa.Table:
        """All stored trial rows (only ``columns``, if given)."""
        files = self.parts("trials")
        if not files:
            return TRIALS_SCHEMA.empty_table().select(columns or TRIALS_SCHEMA.names)
        return pa.concat_tables([self._read(f, columns=columns) for f in files])

    def read_table(self, table_name: str, columns: list[str] | None = None) -> pa.Table | None:
        """All parts of a side table (``write_table``), or None when it has none."""
        files = self.parts(table_name)
        return pa.concat_tables([self._read(f, columns=columns) for f in files]) if files \
            else None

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
        return pa.concat_tables([self._read(f, filters=filt) for f in files])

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

    def write_table(self, table_name: str, table: pa.Table) -> Path:
        """Write one part of a side table (e.g. ``feasibility``) atomically; returns it.

        Side tables hold rows keyed by ``trial_key`` that are computed after the trials
        (docs/dataset.md); they are read by the report only beside stored trials.
        """
        if table_name in ("trials", "forces") or not table_name.isidentifier():
            raise ValueError(f"{table_name!r} is not a side table name")
        self._seq += 1
        dest = self.path / table_name / f"part-{self._writer}-{self._seq:05d}.parquet"
        self._atomic_write(table.replace_schema_metadata(self._meta), dest)
        return dest

    @staticmethod
    def _atomic_write(table: pa.Table, dest: Path) -> None:
        dest.parent.mkdir(parents=True, exist_ok=True)
        tmp = dest.with_name(f".tmp-{dest.name}")
        pq.write_table(table, tmp, compression="zstd", write_page_checksum=True)
        with open(tmp, "rb") as fh:  # the data must be on disk before the name is
            os.fsync(fh.fileno())
        os.replace(tmp, dest)

    def drop_keys(self, keys: set[str]) -> None:
        """Rewrite (atomically) every part holding one of ``keys`` without those trials,
        e.g. error rows about to be replaced by a retry."""
        if not keys:
            return
        for tpart in self.parts("trials"):
            t = self._read(tpart)
            keep = ~np.isin(np.asarray(t["trial_key"].to_pylist(), dtype=object), list(keys))
            if keep.all():
                continue
            fpart = self.forces_dir / tpart.name
            if fpart.exists():
                f = self._read(fpart)
                fkeep = ~np.isin(np.asarray(f["trial_key"].to_pylist(), dtype=object),
                                 list(keys))
                self._atomic_write(f.filter(pa.array(fkeep)), fpart)
            self._atomic_write(t.filter(pa.array(keep)), tpart)

    def remove_orphans(self, min_age: float = _ORPHAN_AGE) -> list[Path]:
        """Delete forces parts (and temporary files) that a crashed writer left behind.

        Only regular files named as this store names its own (:data:`PART_RE`) are
        candidates; anything else in the folders is left alone.
        """
        removed = []
        committed = {p.name for p in self.parts("trials")}
        now = time.time()
        for folder in (self.forces_dir, self.trials_dir):
            if not folder.is_dir():
                continue
            for f in folder.iterdir():
                tmp = _TMP_RE.fullmatch(f.name) is not None
                lone = (folder == self.forces_dir and PART_RE.fullmatch(f.name) is not None
                        and f.name not in committed)
                if not (tmp or lone):
                    continue
                try:
                    st = f.lstat()
                except FileNotFoundError:  # another writer removed or renamed it
                    continue
                if stat.S_ISREG(st.st_mode) and now - st.st_mtime > min_age:
                    f.unlink(missing_ok=True)
                    removed.append(f)
        return removed

    # ------------------------------------------------------------------ claims
    @contextlib.contextmanager
    def _claims_lock(self) -> Iterator[None]:
        """Serialise claim-taking between the processes of this host (flock), so that two
        writers taking over the same stale claim cannot both win."""
        self.claims_dir.mkdir(parents=True, exist_ok=True)
        with open(self.claims_dir / ".lock", "a") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)

    def claim(self, keys: Iterable[str]) -> tuple[set[str], dict[str, str]]:
        """Claim trials for this process.

        Returns the keys claimed (including those this process already held) and, for the
        others, the owner tag of the live process holding each.
        """
        mine, busy = set(), {}
        tag = owner_tag()
        with self._claims_lock():
            for key in keys:
                f = self.claims_dir / key
                for _ in range(2):
                    try:
                        fd = os.open(f, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
                    except FileExistsError:
                        try:
                            owner = f.read_text()
                        except FileNotFoundError:  # released meanwhile: try again
                            continue
                        if owner == tag:
                            mine.add(key)
                        elif owner_alive(owner):
                            busy[key] = owner
                        else:  # its process is gone: take the claim over
                            f.unlink(missing_ok=True)
                            continue
                        break
                    with os.fdopen(fd, "w") as fh:
                        fh.write(tag)
                    mine.add(key)
                    break
        return mine, busy

    def release(self, keys: Iterable[str]) -> None:
        """Give up this process's claims on ``keys`` (after their trials are stored)."""
        tag = owner_tag()
        for key in keys:
            f = self.claims_dir / key
            try:
                if f.read_text() == tag:
                    f.unlink()
            except FileNotFoundError:
                pass

    # ------------------------------------------------------------------ checks
    def check_writable(self) -> None:
        """Raise ConfigError naming ``store.path`` unless the store can be written here."""
        p = self.path
        if p.exists() and not p.is_dir():
            raise ConfigError("store.path", str(p), "is a file, not a folder; choose a "
                              "folder for the dataset")
        probe = p
        while not probe.exists():
            probe = probe.parent
        if not probe.is_dir():
            raise ConfigError("store.path", str(p), f"{probe} is a file, not a folder")
        for sub in (p, self.trials_dir, self.forces_dir, self.inflight_dir, self.claims_dir):
            if sub.exists() and not os.access(sub, os.W_OK | os.X_OK):
                raise ConfigError("store.path", str(p), f"{sub} is not writable (read-only "
                                  "store?); the report can still read it")
        if not p.exists() and not os.access(probe, os.W_OK | os.X_OK):
            raise ConfigError("store.path", str(p), f"cannot create it: {probe} is not "
                              "writable")
