"""Reproducibility across executors, and surviving raised trials, dead workers and SIGKILL."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
from campaign_helpers import FAST, run_app, stored

pytestmark = pytest.mark.slow

# 80 objects and 10 s trials so that most trials meet the clutter.
CELL = ["controller=naive", "world.n_objects=80", "task.f_threshold=5", "task.timeout=10",
        "campaign.progress=false", "campaign.n_trials=6"]


def _same(a: tuple[pd.DataFrame, pd.DataFrame], b: tuple[pd.DataFrame, pd.DataFrame]) -> None:
    pd.testing.assert_frame_equal(a[0].drop(columns=["attempts"]),
                                  b[0].drop(columns=["attempts"]))
    pd.testing.assert_frame_equal(a[1], b[1])


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The cell run sequentially in one process (n_jobs=1)."""
    store = tmp_path_factory.mktemp("ref") / "ds"
    run_app(store, *CELL, "executor.n_jobs=1")
    return stored(store)


def test_two_local_workers_give_bit_identical_records(tmp_path, reference):
    run_app(tmp_path / "ds", *CELL, "executor.n_jobs=2")
    _same(stored(tmp_path / "ds"), reference)
    assert reference[0]["n_force_samples"].sum() > 0  # the comparison covers contact


def test_dask_local_cluster_gives_bit_identical_records(tmp_path, reference):
    out = run_app(tmp_path / "ds", *CELL, "executor=dask", "executor.n_jobs=2")
    assert "6 run" in out.stdout
    _same(stored(tmp_path / "ds"), reference)


def test_raising_trial_and_dying_worker_are_recorded_and_the_rest_completes(tmp_path):
    store = tmp_path / "ds"
    res = run_app(store, *CELL, "campaign.faults.raise_at=[1]", "campaign.faults.kill_at=[3]",
                  check=False)
    assert res.returncode == 1  # says that trials errored
    trials, _ = stored(store)
    assert sorted(trials["trial_index"]) == list(range(6))  # every trial exactly once
    err = trials.set_index("trial_index")
    assert err.loc[1, "outcome"] == "error" and "injected fault" in err.loc[1, "error"]
    assert err.loc[3, "outcome"] == "error" and "worker process died" in err.loc[3, "error"]
    assert err.loc[3, "attempts"] == 2  # retried once, in isolation
    others = err.drop(index=[1, 3])
    assert (others["outcome"] != "error").all()
    assert "1 worker deaths" in res.stdout or "worker deaths" in res.stdout


def test_retry_errors_reruns_only_the_error_rows(tmp_path):
    store = tmp_path / "ds"
    run_app(store, *FAST, "campaign.n_trials=3", "campaign.faults.raise_at=[0]", check=False)
    out = run_app(store, *FAST, "campaign.n_trials=3", "campaign.retry_errors=true")
    assert "1 run, 2 already stored" in out.stdout
    trials, _ = stored(store)
    assert len(trials) == 3 and (trials["outcome"] != "error").all()


def test_sigkill_mid_campaign_then_rerun_completes_exactly_once(tmp_path, reference):
    store = tmp_path / "ds"
    cmd = [sys.executable, "-m", "campaign", f"store.path={store}", *CELL,
           "store.flush_every=1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 120
    parts = store / "trials"
    while time.time() < deadline and len(list(parts.glob("part-*.parquet"))) < 2:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the app and its workers, all at once
    proc.wait()
    n_before = len(stored(store)[0])
    assert 2 <= n_before < 6, "the kill should land mid-campaign"
    out = run_app(store, *CELL)
    assert f"{6 - n_before} run, {n_before} already stored" in out.stdout
    _same(stored(store), reference)
