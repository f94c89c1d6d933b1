"""The controllers' one-time compilation, said out loud.

The controllers' per-tick kernels are numba functions cached on disk: the first run of a
code version on a machine compiles them (one to three minutes on 2 cores), later runs load
them in about a second. A campaign compiles them once in its own process before its
workers start (:func:`compile_first`), so that the workers load the cache instead of each
compiling, and so that the user reads why the first cell has not moved.
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path
from typing import Any

import controllers
import worlds.planar
from controllers.registry import compile_kernels

__all__ = ["compile_first", "kernels_cached", "is_compile_note", "NOTE_AFTER"]

#: Seconds after which a compilation still running is announced (a cache load and the
#: warm-up steps take about a second, more on a loaded machine).
NOTE_AFTER = 5.0

_NOTE_MARK = "numba kernels"  # in both lines compile_first may print


def is_compile_note(line: str) -> bool:
    """Whether a line of stderr is one of :func:`compile_first`'s (tests that count a
    command's lines of stderr leave them out)."""
    return _NOTE_MARK in line


def kernels_cached() -> bool:
    """Whether numba's on-disk cache holds, for every module whose kernels
    :func:`controllers.registry.compile_kernels` compiles (the controllers' and the arm
    model's, ``worlds/planar/arm.py``), an index newer than the module's source: then the workers
    load them in about a second and nothing needs compiling first. (numba keeps its cache
    in ``__pycache__`` beside the source; a cache elsewhere reads as cold, which costs one
    compile-or-load here, about 2 s.)"""
    sources = [*Path(next(iter(controllers.__path__))).glob("*.py"),
               Path(next(iter(worlds.planar.__path__))) / "arm.py"]
    for src in sources:
        if "cache=True" not in src.read_text(encoding="utf-8"):
            continue
        mtime = src.stat().st_mtime
        index = list((src.parent / "__pycache__").glob(f"{src.stem}.*.nbi"))
        if not any(f.stat().st_mtime >= mtime for f in index):
            return False
    return True


def compile_first(arm: Any, prog: str) -> float:
    """Compile (or load) every controller kernel for ``arm``'s kind, unless the cache is
    warm (:func:`kernels_cached`); when that takes longer than :data:`NOTE_AFTER`, say so
    on stderr while it runs and how long it took. Returns the seconds it took."""
    if kernels_cached():
        return 0.0
    done = threading.Event()
    t0 = time.perf_counter()

    def announce() -> None:
        if not done.wait(NOTE_AFTER):
            print(f"{prog}: compiling the controllers' numba kernels (once per machine and "
                  "code version, typically 1-3 min; later runs load them from numba's cache)"
                  " ...", file=sys.stderr, flush=True)

    note = threading.Thread(target=announce, daemon=True)
    note.start()
    try:
        compile_kernels(arm)
    finally:
        done.set()
        note.join()
    seconds = time.perf_counter() - t0
    if seconds > NOTE_AFTER:
        print(f"{prog}: numba kernels compiled in {seconds:.0f} s", file=sys.stderr,
              flush=True)
    return seconds
