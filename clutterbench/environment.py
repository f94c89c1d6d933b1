"""The numerical environment of a process: the builds that decide a trial's last bits.

A trial is bit-for-bit reproducible only on the same arithmetic: numpy's and scipy's
OpenBLAS (whose kernel is chosen by CPU at load time, or forced by ``OPENBLAS_CORETYPE``),
numba and its LLVM, PyBullet, piqp and DAQP. A last-digit change of one controller command
already changes about half of the trials (``benchmarks/check_same_records.py --perturb``),
so every trial row records this environment (column ``environment``, docs/dataset.md) and
the report says when a store mixes several.

The checking tools and everything else are pinned by ``requirements/lock.txt``; this module
names only what changes results.
"""

from __future__ import annotations

import functools
import json
import os
import platform
from importlib.metadata import PackageNotFoundError, version
from typing import Any

__all__ = ["BIT_PACKAGES", "numeric_environment", "environment_json"]

#: Distributions whose build changes trial bits (arithmetic, physics, solver, JIT, the
#: spatial arms' rigid-body model).
BIT_PACKAGES = ("numpy", "scipy", "numba", "llvmlite", "pybullet", "piqp", "daqp", "pin")


def _blas() -> list[str]:
    """Each BLAS library loaded in this process: ``file version kernel``, sorted."""
    # Import the users first: a BLAS counts once it is loaded, and numba's kernels call
    # scipy's (scipy.linalg.cython_blas), numpy's own calls numpy's.
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401
    import threadpoolctl

    found = []
    for lib in threadpoolctl.threadpool_info():
        if lib.get("user_api") != "blas":
            continue
        name = os.path.basename(str(lib.get("filepath", lib.get("prefix", "?"))))
        found.append(f"{name} {lib.get('internal_api', '?')} {lib.get('version', '?')} "
                     f"{lib.get('architecture', '?')}")
    return sorted(found)


@functools.cache
def numeric_environment() -> dict[str, Any]:
    """The versions of :data:`BIT_PACKAGES`, the BLAS libraries loaded (with the kernel each
    chose), Python and the machine, as a flat dict. Cached: it cannot change in a process."""
    env: dict[str, Any] = {}
    for name in BIT_PACKAGES:
        try:
            env[name] = version(name)
        except PackageNotFoundError:
            env[name] = None
    env["blas"] = _blas()
    env["openblas_coretype"] = os.environ.get("OPENBLAS_CORETYPE")
    env["python"] = platform.python_version()
    env["machine"] = platform.machine()
    return env


def environment_json() -> str:
    """:func:`numeric_environment` as canonical JSON (sorted keys): a trial row's
    ``environment`` value, equal for two processes exactly when their environments are."""
    return json.dumps(numeric_environment(), sort_keys=True, separators=(",", ":"))

