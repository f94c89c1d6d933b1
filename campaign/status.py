"""The exit status of ``clutter-campaign``, one meaning per code (README, "Faults").

Hydra exits with 1 for its own errors and turns exceptions of callbacks into warnings, so
the app and its callback record what happened here, and :func:`campaign.app.main` decides
the process's exit status from it.
"""

from __future__ import annotations

from dataclasses import dataclass

from clutterbench.entry import BUSY as _BUSY
from clutterbench.entry import DISK_FULL as _DISK_FULL

__all__ = ["OK", "TRIAL_ERRORS", "BAD_CONFIG", "INTERNAL", "LEFT_TO_OTHERS", "DISK_FULL",
           "RunStatus", "STATUS", "worse"]

OK = 0  #: every trial of the run is stored (or was already) and the summary was written
TRIAL_ERRORS = 1  #: the run completed, but some trials are stored as error rows
BAD_CONFIG = 2  #: invalid configuration or command line; nothing was written
INTERNAL = 3  #: an internal failure (a bug, a damaged store, a failing summary)
#: the run completed, but some trials were left to another live process that claimed them
#: (not stored yet: rerun after it ends to check)
LEFT_TO_OTHERS = _BUSY
#: no space left on a device (shared by every command, :data:`clutterbench.entry.DISK_FULL`)
DISK_FULL = _DISK_FULL
# 128 + signal number (130 SIGINT, 143 SIGTERM): stopped by a signal; finished trials kept.

# Worse ranks higher; a signal's status outranks every other.
_RANK = {OK: 0, TRIAL_ERRORS: 1, LEFT_TO_OTHERS: 2, BAD_CONFIG: 3, DISK_FULL: 4, INTERNAL: 5}


def worse(a: int, b: int) -> int:
    """The worse of two exit statuses."""
    return b if _RANK.get(b, 6) > _RANK.get(a, 6) else a


@dataclass
class RunStatus:
    """The worst thing that happened in this process; never goes back to a better code."""

    code: int | None = None  # None: nothing recorded by the app (e.g. Hydra refused first)

    def note(self, code: int) -> int:
        self.code = code if self.code is None else worse(self.code, code)
        return self.code


STATUS = RunStatus()
