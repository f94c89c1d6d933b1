"""PyBullet, imported once for the whole project without its build-time banner.

PyBullet's C module prints ``pybullet build time: ...`` on stderr when it is imported, in
every process (each worker's too), two or three times per command. The project imports it
only through here, with the process's stderr (file descriptor 2, where the C code writes)
pointed at the null device for the duration of the import: a failing import still raises
its ImportError, and nothing else is hidden.
"""

from __future__ import annotations

import os
from types import ModuleType

__all__ = ["p"]


def _import_quietly() -> ModuleType:
    try:
        saved = os.dup(2)
    except OSError:  # no stderr to redirect: import it as it is
        import pybullet

        return pybullet
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)
    return pybullet


p = _import_quietly()
