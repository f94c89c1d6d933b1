"""Run a console command with a full disk simulated at one place (tests only).

    python tests/inject_enospc.py WHERE N MODULE [ARGS...]

WHERE: ``parquet`` (every Parquet write after the first N fails, as pyarrow fails: an
OSError naming no file), ``claim`` (linking a claim into place), ``hydra`` (creating a
folder under a ``hydra`` folder: Hydra's run folder), ``figure`` (saving a figure).
"""

from __future__ import annotations

import errno
import os
import pathlib
import runpy
import sys

where, n, module = sys.argv[1], int(sys.argv[2]), sys.argv[3]
sys.argv = [module, *sys.argv[4:]]
calls = 0


def _full(filename: str | None = None) -> OSError:
    if filename is None:
        return OSError(errno.ENOSPC, "Error writing bytes to file. Detail: [errno 28] No "
                       "space left on device")
    return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), filename)


def _count() -> bool:
    global calls
    calls += 1
    return calls > n


if where == "parquet":
    import pyarrow.parquet as pq

    real_write = pq.write_table

    def write_table(table, dest, *a, **k):
        if _count():
            raise _full()
        return real_write(table, dest, *a, **k)

    pq.write_table = write_table
elif where == "claim":
    real_link = os.link

    def link(src, dst, *a, **k):
        if _count():
            raise _full(str(dst))
        return real_link(src, dst, *a, **k)

    os.link = link
elif where == "hydra":
    real_mkdir = pathlib.Path.mkdir

    def mkdir(self, *a, **k):
        if "hydra" in self.parts and _count():
            raise _full(str(self))
        return real_mkdir(self, *a, **k)

    pathlib.Path.mkdir = mkdir  # type: ignore[method-assign]
elif where == "figure":
    import matplotlib.figure

    real_savefig = matplotlib.figure.Figure.savefig

    def savefig(self, *a, **k):
        if _count():
            raise _full()
        return real_savefig(self, *a, **k)

    matplotlib.figure.Figure.savefig = savefig  # type: ignore[method-assign]
else:
    raise SystemExit(f"inject_enospc: unknown place {where!r}")

runpy.run_module(module, run_name="__main__", alter_sys=True)
