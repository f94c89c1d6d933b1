"""The benchmarks' one vocabulary of flags: the force threshold is ``--f-threshold`` (as
``task.f_threshold``), QP solvers ``--solvers``, bootstrap replicates ``--resamples`` (as
``report.n_resamples``). The old spellings (``--threshold``, ``--solver``, ``--boot``) are
refused, naming the new one (exit status 2, argparse's)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

__all__ = ["add_f_threshold", "add_solvers", "add_resamples", "RENAMED"]


#: Old flag → the one that replaced it (refused, naming it).
RENAMED = {"--threshold": "--f-threshold", "--solver": "--solvers", "--boot": "--resamples"}


class _Renamed(argparse.Action):
    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        parser.error(f"{option_string} is now {RENAMED[str(option_string)]}")


def _refuse(ap: argparse.ArgumentParser, old: str) -> None:
    ap.add_argument(old, action=_Renamed, nargs="*", help=argparse.SUPPRESS)


def add_f_threshold(ap: argparse.ArgumentParser, default: float = 5.0) -> None:
    """``--f-threshold F``: the task's force threshold f_thr [N] (``--threshold`` refused)."""
    ap.add_argument("--f-threshold", type=float, default=default, metavar="F",
                    help=f"force threshold f_thr [N] (default {default:g})")
    _refuse(ap, "--threshold")


def add_solvers(ap: argparse.ArgumentParser, help: str, *, one: bool = False,
                default: Sequence[str | None] = ()) -> None:
    """``--solvers NAME ...``: QP solvers (controllers/solvers.py); ``one``: exactly one
    name (``--solver`` refused)."""
    ap.add_argument("--solvers", nargs=1 if one else "*", default=list(default),
                    metavar="NAME", help=help)
    _refuse(ap, "--solver")


def add_resamples(ap: argparse.ArgumentParser, default: int) -> None:
    """``--resamples N``: bootstrap replicates (``--boot`` refused)."""
    ap.add_argument("--resamples", type=int, default=default,
                    help=f"bootstrap replicates (default {default})")
    _refuse(ap, "--boot")
