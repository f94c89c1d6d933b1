"""The campaign's store: one results dataset directory that many processes write at once.

The format (tables, part files, the atomic write, the forces-beside-trials rule) belongs to
:mod:`clutterbench.dataset`; this module adds what a running campaign needs on top of it.
A crash loses at most the batch in flight, and a forces part left without its trials twin
by such a crash is removed by the next run (:meth:`ResultStore.remove_orphans`).

Several processes may run the same cell at once (a re-launched sweep, a requeued Slurm
job): before running a trial a writer *claims* it, linking a whole ``.claims/<trial_key>``
into place (:meth:`ResultStore.claim`), and releases the claim once the trial's batch is
stored. A claim held by a live process makes every other writer skip that trial; a claim
whose process is gone (same host, pid no longer running or reused) is taken over
(:mod:`campaign.markers`), and so is one that holds no owner tag at all (empty past a grace
period, unparsable, unreadable).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import stat
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from campaign.markers import CLAIMS, INFLIGHT, inflight_name, owner_alive, owner_tag, parse_tag
from clutterbench import dataset
from clutterbench.entry import short_path
from clutterbench.errors import ConfigError, DatasetError

__all__ = ["ResultStore"]

#: The store's own record of the optional samples tables it keeps, written by the first
#: campaign run that stores a trial in it: ``{"trajectories": true|false}``.
MANIFEST = "store.json"

_ORPHAN_AGE = 120.0  # [s] a lone forces part younger than this may belong to a live writer
#: [s] An empty claim younger than this may be one being written (by an earlier version,
#: which created claims before writing them); older, it is taken over.
CLAIM_GRACE = 60.0


def _age(seconds: float) -> str:
    if seconds >= 2 * 86400:
        return f"{seconds / 86400:.0f} days"
    if seconds >= 2 * 3600:
        return f"{seconds / 3600:.0f} h"
    return f"{seconds:.0f} s"


class ResultStore:
    """One dataset directory; any number of processes may write to it at once."""

    def __init__(self, path: str | Path, metadata: dict[str, Any] | None = None) -> None:
        self.path = Path(path)
        self.trials_dir = self.path / dataset.TRIALS
        self.forces_dir = self.path / dataset.FORCES
        self.inflight_dir = self.path / INFLIGHT
        self.claims_dir = self.path / CLAIMS
        self._parts = dataset.PartWriter(self.path, metadata)
        #: Claims the last :meth:`claim` took over because they held no owner tag, each as
        #: ``<key>: <why>``.
        self.taken_over: list[str] = []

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
    def write_batch(self, rows: Sequence[Mapping[str, Any]], forces: Sequence[Any],
                    truth: Sequence[Any] | None = None,
                    trajectories: Sequence[Any] | None = None) -> Path:
        """Write one batch of trials, their force samples, their ground truth (where a
        trial measured it) and their trajectories (where kept); returns the trials part
        (:meth:`clutterbench.dataset.PartWriter.write_batch`)."""
        return self._parts.write_batch(rows, forces, truth, trajectories)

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
            for table in dataset.SAMPLE_TABLES:
                fpart = self.path / table / tpart.name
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
        samples = [self.path / t for t in dataset.SAMPLE_TABLES]
        for folder in (*samples, self.trials_dir):
            if not folder.is_dir():
                continue
            for f in folder.iterdir():
                tmp = dataset.TMP_RE.fullmatch(f.name) is not None
                lone = (folder in samples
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

        A claim is written whole or not at all: the owner tag goes into a temporary file,
        which is then hard-linked to ``.claims/<key>`` (the link fails when the claim
        exists). An existing claim that holds no owner tag is taken over, and said so in
        :attr:`taken_over`: at once when its content cannot be a live process's
        (unparsable, not UTF-8, unreadable), after :data:`CLAIM_GRACE` seconds when it is
        empty (a writer of an earlier version creates it, then writes it).

        Returns the keys claimed (including those this process already held) and, for the
        others, the owner tag of the live process holding each.
        """
        mine: set[str] = set()
        busy: dict[str, str] = {}
        self.taken_over = []
        tag = owner_tag()
        with self._claims_lock():
            self._remove_stale_claim_tmp()
            tmp = self.claims_dir / f".tmp-{inflight_name()}"
            tmp.unlink(missing_ok=True)  # of an earlier process with this pid
            try:
                for key in keys:
                    f = self.claims_dir / key
                    for _ in range(3):
                        if self._create_claim(f, tmp, tag):
                            mine.add(key)
                            break
                        owner = self._judge_claim(f, tag)
                        if owner is None:  # gone meanwhile, or taken over: try again
                            continue
                        if owner == tag:
                            mine.add(key)
                        else:
                            busy[key] = owner
                        break
            finally:
                tmp.unlink(missing_ok=True)
        return mine, busy

    def _create_claim(self, f: Path, tmp: Path, tag: str) -> bool:
        """Create claim ``f`` holding ``tag``, whole; False when it exists already."""
        try:
            if not tmp.exists():  # written once, linked for every key
                with open(tmp, "wb") as fh:
                    fh.write(tag.encode())
                    fh.flush()
                    os.fsync(fh.fileno())
            os.link(tmp, f)
            return True
        except FileExistsError:
            return False
        except OSError as err:
            if err.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EMLINK):
                raise
        # A file system without hard links: create, then write (an empty claim left by a
        # crash in between is taken over after CLAIM_GRACE seconds).
        try:
            fd = os.open(f, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return False
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(tag.encode())
        except BaseException:
            f.unlink(missing_ok=True)
            raise
        return True

    def _judge_claim(self, f: Path, tag: str) -> str | None:
        """The owner tag of existing claim ``f`` when it is this process's or a live
        one's; None after removing a dead or broken claim (or when it vanished)."""
        reason = None
        try:
            raw = f.read_bytes()
            age = time.time() - f.stat().st_mtime
        except FileNotFoundError:  # released meanwhile
            return None
        except OSError as err:
            raw, age, reason = b"", 0.0, f"unreadable ({err.strerror or err})"
        if reason is None and not raw:
            if age < CLAIM_GRACE:
                return "(a claim being written)"
            reason = f"empty, {_age(age)} old"
        if reason is None:
            try:
                owner = raw.decode()
            except UnicodeDecodeError:
                owner, reason = "", "not text"
            if reason is None and parse_tag(owner) is None:
                reason = f"not an owner tag ({raw[:40]!r})"
            if reason is None:
                if owner == tag:
                    return owner
                if owner_alive(owner):
                    return owner
                f.unlink(missing_ok=True)  # its process is gone: take the claim over
                return None
        try:
            if f.is_dir() and not f.is_symlink():
                f.rmdir()
            else:
                f.unlink(missing_ok=True)
        except OSError as err:
            raise DatasetError(
                f"{f}: a claim that is no owner tag ({reason}) cannot be removed "
                f"({err.strerror or err}); delete it when no campaign runs on this store"
            ) from err
        self.taken_over.append(f"{f.name}: {reason}")
        return None

    def _remove_stale_claim_tmp(self) -> None:
        """Temporary claim files of writers killed before they linked them."""
        now = time.time()
        for f in self.claims_dir.glob(".tmp-*"):
            with contextlib.suppress(OSError):
                if now - f.lstat().st_mtime > _ORPHAN_AGE:
                    f.unlink()

    def release(self, keys: Iterable[str]) -> None:
        """Give up this process's claims on ``keys`` (after their trials are stored)."""
        tag = owner_tag().encode()
        for key in keys:
            f = self.claims_dir / key
            try:
                if f.read_bytes() == tag:
                    f.unlink()
            except FileNotFoundError:
                pass

    # ------------------------------------------------------------------ what it keeps
    def kept_trajectories(self) -> bool | None:
        """Whether the store keeps every trial's trajectory (``store.trajectories``): as its
        :data:`MANIFEST` says, or, for a store written before the manifest existed, whether
        any of its batches holds trajectories; None for a store without trials yet.

        Raises:
            DatasetError: a manifest that cannot be read.
        """
        manifest = self.path / MANIFEST
        if manifest.exists():
            try:
                doc = json.loads(manifest.read_text())
                kept = doc["trajectories"]
                if not isinstance(kept, bool):
                    raise TypeError(f"trajectories is {kept!r}, not true or false")
            except (OSError, ValueError, KeyError, TypeError) as err:
                raise DatasetError(f"{manifest}: damaged store manifest ({err}); it "
                                   "records whether the store keeps trajectories: write "
                                   '{"trajectories": true} or false into it') from err
            return kept
        parts = dataset.trial_parts(self.path)
        if not parts:
            return None
        return any(dataset.TRAJECTORIES in (dataset.declared_twins(dataset.read_part_schema(p))
                                            or ()) for p in parts) or bool(
            dataset.committed_samples(self.path, dataset.TRAJECTORIES))

    def check_trajectories(self, wanted: bool) -> None:
        """Refuse a run whose ``store.trajectories`` differs from what the store keeps, so
        that its trials never mix with and without trajectories (nothing is written).

        Raises:
            ConfigError: naming ``store.trajectories``, what the store keeps and the way out.
        """
        kept = self.kept_trajectories()
        if kept is None or kept == wanted:
            return
        have = "keeps every trial's trajectory" if kept else "keeps no trajectories"
        raise ConfigError(
            "store.trajectories", wanted,
            f"the store {short_path(self.path)} {have} ({MANIFEST}), and its trials must "
            f"not mix with and without them: rerun with store.trajectories="
            f"{str(kept).lower()}, or choose another store.path")

    def record_trajectories(self, wanted: bool) -> None:
        """Write the :data:`MANIFEST` if the store has none (whole or not at all; a
        concurrent writer may win the race), then check ``wanted`` against it."""
        manifest = self.path / MANIFEST
        if not manifest.exists():
            kept = self.kept_trajectories()
            doc = {"trajectories": wanted if kept is None else kept}
            self.path.mkdir(parents=True, exist_ok=True)
            tmp = self.path / f".tmp-{inflight_name()}-{MANIFEST}"
            try:
                tmp.write_text(json.dumps(doc) + "\n")
                try:
                    os.link(tmp, manifest)  # fails when another writer made it first
                except FileExistsError:
                    pass
                except OSError:  # no hard links here: the first to create it writes it
                    with contextlib.suppress(FileExistsError):
                        fd = os.open(manifest, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
                        with os.fdopen(fd, "w") as fh:
                            fh.write(json.dumps(doc) + "\n")
            finally:
                tmp.unlink(missing_ok=True)
        self.check_trajectories(wanted)

    # ------------------------------------------------------------------ checks
    def check_writable(self) -> None:
        """Raise ConfigError naming ``store.path`` unless the store can be written here."""
        try:
            self._check_writable()
        except OSError as err:  # e.g. a name too long for the file system
            raise ConfigError("store.path", short_path(self.path),
                              f"cannot be used: {err.strerror}") from err

    def _check_writable(self) -> None:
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
