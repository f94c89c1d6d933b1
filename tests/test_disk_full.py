"""A full disk anywhere ends a command with one line naming the path and what was kept and
lost, status 5 (clutterbench.entry.DISK_FULL), no traceback; the next run recovers (issue
30). ENOSPC is injected by tests/inject_enospc.py, the way the real failures arrive."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import pytest
from campaign_helpers import FAST, run_app, stored
from synthetic_dataset import tiny_frames

from analysis.synthetic import write_dataset
from campaign.kernels import is_compile_note
from clutterbench.entry import DISK_FULL, REFUSED, exit_on_error

INJECT = Path(__file__).with_name("inject_enospc.py")
CELL = [*FAST, "store.flush_every=1", "executor.n_jobs=1"]


def _full_run(where: str, n: int, module: str, *args: str) -> tuple[int, str]:
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    res = subprocess.run([sys.executable, str(INJECT), where, str(n), module, *args],
                         capture_output=True, text=True, timeout=300, env=env)
    lines = [ln for ln in res.stderr.splitlines()
             if not ln.startswith("pybullet build time") and "UserWarning" not in ln
             and not ln.startswith("  ") and not is_compile_note(ln)]
    assert "Traceback" not in res.stderr, res.stderr
    assert len(lines) == 1, res.stderr
    return res.returncode, lines[0]


def _no_temporary_files(store: Path) -> None:
    left = [p for p in store.rglob(".tmp-*")]
    assert not left, left


def test_full_disk_at_a_flush_keeps_the_written_batches_and_the_rerun_completes(tmp_path):
    store = tmp_path / "ds"
    # The first batch (forces and trials parts) is written; the second's forces part fails.
    code, line = _full_run("parquet", 2, "campaign", f"store.path={store}", *CELL,
                           "campaign.n_trials=3")
    assert code == DISK_FULL == 5
    assert line.startswith(f"clutter-campaign: error: {store / 'forces'}/part-")
    assert "No space left on device (disk full)" in line
    assert "1 of its 3 trials are stored" in line and "2 trials not stored are lost" in line
    assert "run the same command again" in line
    assert len(stored(store)[0]) == 1
    _no_temporary_files(store)
    out = run_app(store, *CELL, "campaign.n_trials=3")  # space is back: it recovers
    assert "2 run, 1 already stored" in out.stdout
    trials = stored(store)[0]
    assert sorted(trials["trial_index"]) == [0, 1, 2]
    assert not [p for p in (store / ".claims").iterdir() if p.name != ".lock"]


def test_full_disk_when_claiming_leaves_no_empty_claim(tmp_path):
    store = tmp_path / "ds"
    code, line = _full_run("claim", 0, "campaign", f"store.path={store}", *CELL,
                           "campaign.n_trials=2")
    assert code == DISK_FULL
    assert line.startswith(f"clutter-campaign: error: {store / '.claims'}/")
    assert "0 of its 2 trials are stored" in line
    assert sorted(p.name for p in (store / ".claims").iterdir()) == [".lock"]
    out = run_app(store, *CELL, "campaign.n_trials=2")
    assert "2 run, 0 already stored" in out.stdout


def test_full_disk_in_hydras_run_folder(tmp_path):
    store = tmp_path / "ds"
    code, line = _full_run("hydra", 0, "campaign", f"store.path={store}", *CELL,
                           "campaign.n_trials=1")
    assert code == DISK_FULL
    assert line.startswith(f"clutter-campaign: error: {store / 'hydra'}/")
    assert "Hydra's run folder could not be written" in line
    assert not (store / "trials").exists()
    run_app(store, *CELL, "campaign.n_trials=1")
    assert len(stored(store)[0]) == 1


def test_full_disk_during_the_report_keeps_the_previous_one(tmp_path):
    trials, forces = tiny_frames()
    root = write_dataset(tmp_path / "ds", trials, forces)
    args = [f"store.path={root}", "report.n_resamples=50"]
    subprocess.run([sys.executable, "-m", "analysis", *args], check=True,
                   capture_output=True, timeout=300)
    before = (root / "report" / "report.md").read_bytes()
    code, line = _full_run("figure", 0, "analysis", *args)
    assert code == DISK_FULL
    assert line.startswith(f"clutter-report: error: {root / 'report'}: No space left")
    assert "the previous report, if any, is intact" in line
    assert (root / "report" / "report.md").read_bytes() == before
    assert not [p for p in root.iterdir() if p.name.startswith(".tmp-report")]


def test_exit_on_error_names_a_full_disk_and_a_path_that_cannot_be_used(capsys):
    with pytest.raises(SystemExit) as exc, exit_on_error("clutter-x", kept="all kept",
                                                        where="/some/out"):
        raise OSError(errno.ENOSPC, "Error writing bytes")  # as pyarrow: no file named
    assert exc.value.code == DISK_FULL
    assert capsys.readouterr().err == (
        "clutter-x: error: /some/out: No space left on device (disk full); all kept; free "
        "some space and run the same command again\n")
    with pytest.raises(SystemExit) as exc, exit_on_error("clutter-x"):
        raise PermissionError(errno.EACCES, "Permission denied", "/ro/file")
    assert exc.value.code == REFUSED
    assert capsys.readouterr().err == "clutter-x: error: /ro/file: Permission denied\n"
    with pytest.raises(OSError, match="Bad file"), exit_on_error("clutter-x"):
        raise OSError(errno.EBADF, "Bad file descriptor")  # a bug: passes with its traceback
