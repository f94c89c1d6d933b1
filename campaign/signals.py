"""Stopping a campaign cleanly on SIGTERM (what Slurm and most schedulers send) or SIGINT.

:func:`stop_on_signals` turns SIGTERM into a :class:`Interrupted` (a ``KeyboardInterrupt``,
so every layer treats it like Ctrl-C) and lets the writer mark *critical sections*: a
signal arriving while a batch is being written waits until the batch is whole, so a stop
never leaves a half-written batch or a stored trial whose claim is still held.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from types import FrameType

__all__ = ["Interrupted", "StoppedError", "SignalGuard", "stop_on_signals"]


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGINT arrived; ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@dataclass
class StoppedError(Exception):
    """A cell was stopped by a signal after writing what had finished."""

    signum: int
    label: str
    kept: int  # trials of this run written before stopping
    lost: int  # trials of this run not finished (run again on resume)
    store: str

    def __str__(self) -> str:
        return (f"stopped by {signal.Signals(self.signum).name} in cell '{self.label}': "
                f"{self.kept} finished trial(s) of this run kept in {self.store}, "
                f"{self.lost} unfinished; run the same command again to resume")

    @property
    def exit_code(self) -> int:
        return 128 + self.signum  # the shell's convention: 143 for SIGTERM, 130 for SIGINT


class SignalGuard:
    """Raises :class:`Interrupted` on a signal, except inside :meth:`critical`."""

    def __init__(self) -> None:
        self._depth = 0
        self._pending: int | None = None

    def handler(self, signum: int, frame: FrameType | None) -> None:
        if self._depth:
            self._pending = signum
            return
        raise Interrupted(signum)

    @property
    def pending(self) -> int | None:
        """A signal that arrived in a critical section and was not delivered yet."""
        return self._pending

    @contextlib.contextmanager
    def critical(self, deliver: bool = True) -> Iterator[None]:
        """Defer signals; on leaving, raise a deferred one when ``deliver``, else keep it in
        :attr:`pending` (for code already stopping or finishing)."""
        self._depth += 1
        try:
            yield
        finally:
            self._depth -= 1
            if deliver and not self._depth and self._pending is not None:
                signum, self._pending = self._pending, None
                raise Interrupted(signum)


@contextlib.contextmanager
def stop_on_signals() -> Iterator[SignalGuard]:
    """Install the guard's handler for SIGTERM and SIGINT (main thread only; elsewhere,
    e.g. in a thread of a test, the guard is inert)."""
    guard = SignalGuard()
    if threading.current_thread() is not threading.main_thread():
        yield guard
        return
    old = {s: signal.signal(s, guard.handler) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield guard
    finally:
        for s, h in old.items():
            signal.signal(s, h)
