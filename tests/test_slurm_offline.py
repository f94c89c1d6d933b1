"""``+preset=slurm`` without Slurm: the same sweep through submitit's local executor
(``hydra/launcher=submitit_local``: one job per cell, each a process tree of its own, as on
a cluster's nodes), one job killed hard mid-run (as ``scancel -9`` or a node crash would),
then resumed by the same command: the store ends with the trials a local run stores."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from campaign_helpers import stored

pytestmark = pytest.mark.slow

#: Two cells of 6 trials; each trial is flushed as it ends, so a killed job keeps some.
SWEEP = ["-m", "controller=naive", "world.n_objects=80", "task.f_threshold=5,25",
         "campaign.n_trials=6", "task.timeout=5", "campaign.progress=false",
         "store.flush_every=1"]
SUBMITIT = ["+preset=slurm", "hydra/launcher=submitit_local", "hydra.launcher.cpus_per_task=1"]


def _campaign(store: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "campaign", *SWEEP, *extra, f"store.path={store}"]


def _tree(pid: int) -> list[int]:
    """``pid`` and every process below it (Linux's /proc children lists)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        for task in Path(f"/proc/{p}/task").glob("*"):
            try:
                todo += [int(c) for c in (task / "children").read_text().split()]
            except OSError:
                pass
    return out


def _records(store: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    trials, forces = stored(store)
    return trials.drop(columns=["attempts"]), forces


def test_a_killed_job_resumes_to_the_local_runs_trials(tmp_path):
    local = tmp_path / "local"
    subprocess.run(_campaign(local, "executor.n_jobs=1"), check=True, capture_output=True,
                   timeout=600)

    store = tmp_path / "submitit"
    jobs = store / "hydra" / "submitit"
    first = subprocess.Popen(_campaign(store, *SUBMITIT), stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    killed = None
    deadline = time.monotonic() + 300
    while killed is None and time.monotonic() < deadline and first.poll() is None:
        # A job's folder is named by its pid; kill the first job once some trials are stored.
        pids = sorted(int(d.name) for d in jobs.glob("*") if d.name.isdigit()) \
            if jobs.is_dir() else []
        if pids and len(list((store / "trials").glob("*.parquet"))) >= 1:
            killed = pids[0]
            for p in _tree(killed):
                try:
                    os.kill(p, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        time.sleep(0.05)
    out = first.communicate(timeout=600)[0]
    assert killed is not None, f"no job to kill before the sweep ended:\n{out}"
    assert first.returncode != 0, out  # the launcher reports the dead job
    kept, _ = stored(store)
    assert 1 <= len(kept) < 12  # some of the killed job's trials were stored, not all

    second = subprocess.run(_campaign(store, *SUBMITIT), capture_output=True, text=True,
                            timeout=600)
    assert second.returncode == 0, second.stdout + second.stderr
    a, b = _records(local), _records(store)
    assert len(a[0]) == 12
    pd.testing.assert_frame_equal(a[0], b[0])
    pd.testing.assert_frame_equal(a[1], b[1])
