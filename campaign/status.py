"""The exit status of ``clutter-campaign``, one meaning per code (README, "Faults").

Hydra exits with 1 for its own errors and turns exceptions of callbacks into warnings, so
the app and its callback record what happened here, and :func:`campaign.app.main` decides
the process's exit status from it.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["OK", "TRIAL_ERRORS", "BAD_CONFIG", "INTERNAL", "RunStatus", "STATUS"]

OK = 0  #: every trial ran (or was stored already) and the summary was written
TRIAL_ERRORS = 1  #: the run completed, but some trials are stored as error rows
BAD_CONFIG = 2  #: invalid configuration or command line; nothing was written
INTERNAL = 3  #: an internal failure (a bug, a damaged store, a failing summary)
# 128 + signal number (130 SIGINT, 143 SIGTERM): stopped by a signal; finished trials kept.

_RANK = {OK: 0, TRIAL_ERRORS: 1, BAD_CONFIG: 2, INTERNAL: 3}


@dataclass
class RunStatus:
    """The worst thing that happened in this process; never goes back to a better code."""

    code: int | None = None  # None: nothing recorded by the app (e.g. Hydra refused first)

    def note(self, code: int) -> int:
        if self.code is None or _RANK.get(code, 4) > _RANK.get(self.code, 4):
            self.code = code
        return self.code


STATUS = RunStatus()
