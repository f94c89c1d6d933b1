"""The files that say which process holds a trial, and whether that process still runs.

Two kinds of marker, one liveness rule:

- a *claim*, ``<store>/.claims/<trial_key>`` (:class:`campaign.store.ResultStore`), holds
  the :func:`owner_tag` of the campaign process that will run the trial;
- an *in-flight marker*, ``<folder>/<host>-<pid>`` (:func:`write_inflight`, left by a
  worker while it runs a trial), holds the trial's key and the worker's owner tag, so that
  the parent can tell which trial killed a worker that died.

An owner tag is ``host pid start``: the start time tells a reused pid from the process that
wrote the tag. Processes of other hosts cannot be checked and count as alive. Text that is
not such a tag (:func:`parse_tag` gives None: garbage, a truncated write) cannot name a
live process and counts as dead.
"""

from __future__ import annotations

import contextlib
import os
import socket
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["CLAIMS", "INFLIGHT", "owner_tag", "parse_tag", "owner_alive", "inflight_name",
           "write_inflight", "dead_inflight", "clear_dead_inflight"]

#: Folder of a store's claims, one file per claimed trial key.
CLAIMS = ".claims"
#: Folder of the in-flight markers of a store's (or a tuning run's) workers.
INFLIGHT = ".inflight"


def _proc_start(pid: int) -> str | None:
    """Start time of a process of this host (clock ticks since boot), to tell a reused pid
    from the process that wrote a tag; None when unknown (no /proc, process gone)."""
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
    """``host pid start`` of a process (this one by default)."""
    pid = os.getpid() if pid is None else pid
    return f"{socket.gethostname()} {pid} {_proc_start(pid) or '?'}"


def parse_tag(tag: str) -> tuple[str, int, str] | None:
    """(host, pid, start) of an :func:`owner_tag`, or None when ``tag`` is not one: exactly
    three fields, a non-empty host, a decimal pid, a decimal start time or ``?``."""
    fields = tag.strip().split(" ")
    if len(fields) != 3:
        return None
    host, pid, start = fields
    if not host or not (pid.isascii() and pid.isdigit()):
        return None
    if start != "?" and not (start.isascii() and start.isdigit()):
        return None
    return host, int(pid), start


def owner_alive(tag: str) -> bool:
    """Whether the process named by an :func:`owner_tag` may still run: a tag of another
    host counts as alive; one of this host is dead when its pid is gone or now belongs to a
    process started at another time. Text that is no tag (:func:`parse_tag`) is dead: no
    process of any version writes such a tag."""
    parsed = parse_tag(tag)
    if parsed is None:
        return False
    host, pid, start = parsed
    if host != socket.gethostname():
        return True
    if not _pid_alive(pid):
        return False
    now = _proc_start(pid)
    return start == "?" or now is None or now == start


def inflight_name(pid: int | None = None) -> str:
    """File name of a worker process's in-flight marker: ``<host>-<pid>``."""
    return f"{socket.gethostname()}-{os.getpid() if pid is None else pid}"


def write_inflight(folder: Path, key: str) -> Path:
    """Leave this process's in-flight marker for trial ``key``; returns its path."""
    marker = folder / inflight_name()
    folder.mkdir(parents=True, exist_ok=True)
    marker.write_text(f"{key}\n{owner_tag()}")
    return marker


def _marker_owner(name: str, text: str) -> tuple[str, str] | None:
    """(trial key, owner tag) of a marker file, or None when it is not one of this host.

    Markers written before they held a tag (the key alone) are judged by their pid only.
    """
    host, _, pid = name.rpartition("-")
    if host != socket.gethostname() or not pid.isdigit():
        return None
    key, _, tag = text.partition("\n")
    return key, (tag or f"{host} {pid} ?")


def dead_inflight(folder: Path) -> dict[str, Path]:
    """trial key → marker file, for the markers of this host's processes that no longer
    run (pid gone or reused)."""
    out: dict[str, Path] = {}
    if not folder.is_dir():
        return out
    for f in folder.iterdir():
        try:
            text = f.read_text()
        except (OSError, UnicodeDecodeError):
            continue
        owner = _marker_owner(f.name, text)
        if owner is not None and not owner_alive(owner[1]):
            out[owner[0]] = f
    return out


def clear_dead_inflight(folder: Path) -> None:
    """Forget the markers left by processes of an earlier, interrupted run."""
    for f in dead_inflight(folder).values():
        with contextlib.suppress(OSError):
            f.unlink()


#: Parents this worker process watches (one thread each): the event is set once the parent
#: is gone.
_watching: dict[str, threading.Event] = {}
_WATCH_PERIOD = 1.0  # [s]


class ParentGoneError(RuntimeError):
    """The campaign that sent this trial is gone: nobody will store its result."""


def in_dask_worker() -> bool:
    """Whether this code runs in a task of a Dask worker (a process the campaign may not
    own: an existing cluster's)."""
    distributed = sys.modules.get("distributed")  # a loky worker never imports it
    if distributed is None:
        return False
    try:
        distributed.get_worker()
    except ValueError:
        return False
    return True


def watch_parent(parent: str, *, exit_process: bool = True) -> threading.Event:
    """Watch the process named by the owner tag ``parent`` (the campaign, tuner or
    feasibility run that sent this trial); the event returned is set soon after it is gone,
    e.g. killed with SIGKILL: nobody would store the trial's result, and it would hold a
    core. With ``exit_process`` this worker process then exits (status 70): a pool the
    campaign started (loky's). Without it (a Dask worker, perhaps of a cluster the user
    runs) the process lives on and the trial that checks the event abandons itself
    (:func:`abandon_when_gone`). "" watches nothing (an event never set)."""
    if not parent:
        return threading.Event()
    event = _watching.get(parent)
    if event is not None:
        return event
    event = _watching[parent] = threading.Event()

    def loop() -> None:
        while owner_alive(parent):
            time.sleep(_WATCH_PERIOD)
        event.set()
        if exit_process:
            os._exit(70)

    threading.Thread(target=loop, name="clutterbench-parent-watch", daemon=True).start()
    return event


def abandon_when_gone(gone: threading.Event) -> Callable[..., None]:
    """A tick probe (:data:`worlds.trial.TickProbe`) that ends the trial, raising
    :class:`ParentGoneError`, at the first tick after ``gone`` is set."""

    def probe(*_: Any) -> None:
        if gone.is_set():
            raise ParentGoneError("the campaign that sent this trial is gone; abandoned")

    return probe
