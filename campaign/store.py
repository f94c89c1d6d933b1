"""The campaign's store: one results dataset directory that many processes write at once.

The format (tables, part files, the atomic write, the forces-beside-trials rule) belongs to
:mod:`clutterbench.dataset`; this module adds what a running campaign needs on top of it.
A crash loses at most the batch in flight, and a forces part left without its trials twin
by such a crash is removed by the next run (:meth:`ResultStore.remove_orphans`).

Several processes may run the same cell at once (a re-launched sweep, a requeued Slurm
job): before running a trial a writer *claims* it, creating ``.claims/<trial_key>`` with
``O_EXCL``, and releases the claim once the trial's batch is stored. A claim held by a live
process makes every other writer skip that trial; a claim whose process is gone (same host,
pid no longer running or reused) is taken over (:mod:`campaign.markers`).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import stat
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from campaign.markers import CLAIMS, INFLIGHT, owner_alive, owner_tag
from clutterbench import dataset
from clutterbench.errors import ConfigError

__all__ = ["ResultStore"]

_ORPHAN_AGE = 120.0  # [s] a lone forces part younger than this may belong to a live writer


class ResultStore:
    """One dataset directory; any number of processes may write to it at once."""

    def __init__(self, path: str | Path, metadata: dict[str, Any] | None = None) -> None:
        self.path = Path(path)
        self.trials_dir = self.path / dataset.TRIALS
        self.forces_dir = self.path / dataset.FORCES
        self.inflight_dir = self.path / INFLIGHT
        self.claims_dir = self.path / CLAIMS
        self._parts = dataset.PartWriter(self.path, metadata)

    # ------------------------------------------------------------------ reading
    def parts(self, table: str = dataset.TRIALS) -> list[Path]:
        return dataset.list_parts(self.path, table)

    def read_trials(self, columns: list[str] | None = None) -> pa.Table:
        """All stored trial rows (only ``columns``, if given)."""
        return dataset.read_trials(self.path, columns)

    def stored_outcomes(self) -> dict[str, str]:
        """trial_key → outcome of every stored trial (of a repeated trial, its first row:
        :func:`clutterbench.dataset.first_of_each`, the report's rule too)."""
        t = self.read_trials(["trial_key", "outcome"])
        keys = t["trial_key"].to_pylist()
        first = dataset.first_of_each(keys)
        return {k: o for k, o, f in zip(keys, t["outcome"].to_pylist(), first, strict=True)
                if f}

    def read_forces(self, keys: list[str] | None = None) -> pa.Table:
        """Force samples, only of committed trials; optionally only of ``keys``."""
        return dataset.read_forces(self.path, keys)

    # ------------------------------------------------------------------ writing
    def write_batch(self, rows: Sequence[Mapping[str, Any]], forces: Sequence[np.ndarray]
                    ) -> Path:
        """Write one batch of trials and their force samples; returns the trials part."""
        return self._parts.write_batch(rows, forces)

    def drop_keys(self, keys: set[str]) -> None:
        """Rewrite (atomically) every part holding one of ``keys`` without those trials,
        e.g. error rows about to be replaced by a retry."""
        if not keys:
            return
        for tpart in self.parts(dataset.TRIALS):
            t = dataset.read_part(tpart)
            keep = ~np.isin(np.asarray(t["trial_key"].to_pylist(), dtype=object), list(keys))
            if keep.all():
                continue
            fpart = self.forces_dir / tpart.name
            if fpart.exists():
                f = dataset.read_part(fpart)
                fkeep = ~np.isin(np.asarray(f["trial_key"].to_pylist(), dtype=object),
                                 list(keys))
                dataset.write_parquet(f.filter(pa.array(fkeep)), fpart)
            dataset.write_parquet(t.filter(pa.array(keep)), tpart)

    def remove_orphans(self, min_age: float = _ORPHAN_AGE) -> list[Path]:
        """Delete forces parts (and temporary files) that a crashed writer left behind.

        Only regular files named as this store names its own (:data:`dataset.PART_RE`)
        are candidates; anything else in the folders is left alone.
        """
        removed = []
        committed = {p.name for p in self.parts(dataset.TRIALS)}
        now = time.time()
        for folder in (self.forces_dir, self.trials_dir):
            if not folder.is_dir():
                continue
            for f in folder.iterdir():
                tmp = dataset.TMP_RE.fullmatch(f.name) is not None
                lone = (folder == self.forces_dir
                        and dataset.PART_RE.fullmatch(f.name) is not None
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
