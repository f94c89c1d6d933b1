"""The benchmarks share one vocabulary of flags (benchmarks/flags.py); the old spellings are
refused, naming the new one."""

from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("bench_flags", ROOT / "benchmarks" / "flags.py")
assert _spec is not None and _spec.loader is not None
flags = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(flags)


def _parser(one: bool = False) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="bench")
    flags.add_f_threshold(ap)
    flags.add_solvers(ap, "solvers", one=one)
    flags.add_resamples(ap, 100)
    return ap


def test_the_shared_flags_parse():
    args = _parser().parse_args(["--f-threshold", "25", "--solvers", "daqp", "piqp",
                                 "--resamples", "7"])
    assert (args.f_threshold, args.solvers, args.resamples) == (25.0, ["daqp", "piqp"], 7)
    defaults = _parser().parse_args([])
    assert (defaults.f_threshold, defaults.solvers, defaults.resamples) == (5.0, [], 100)
    assert _parser(one=True).parse_args(["--solvers", "piqp"]).solvers == ["piqp"]


@pytest.mark.parametrize(("old", "new"), sorted(flags.RENAMED.items()))
def test_an_old_flag_is_refused_naming_the_new_one(capsys, old, new):
    with pytest.raises(SystemExit) as err:
        _parser().parse_args([old, "5"])
    assert err.value.code == 2
    assert f"{old} is now {new}" in capsys.readouterr().err
