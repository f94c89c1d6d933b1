"""An existing Dask cluster is the user's: a campaign runs its trials on it (even on one
thread), leaves its workers running, and refuses, in one line and before any trial, a
cluster that cannot run trials safely. And ``executor.n_jobs=1`` still runs every trial in a
worker process, so a trial that kills its process is an error row, not a dead campaign."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from campaign_helpers import run_app, stored

pytestmark = pytest.mark.slow

CELL = ["controller=naive", "world.n_objects=20", "task.f_threshold=5", "task.timeout=2",
        "campaign.progress=false", "campaign.n_trials=3"]


class Cluster:
    """A scheduler and workers started as separate processes, as a user starts them."""

    def __init__(self, root: Path) -> None:
        self.file = root / "scheduler.json"
        self.procs: list[subprocess.Popen] = []
        self.workers: list[subprocess.Popen] = []
        self._start([sys.executable, "-m", "distributed.cli.dask_scheduler", "--port", "0",
                     "--no-dashboard", "--scheduler-file", str(self.file)])
        for _ in range(300):
            if self.file.exists() and self.file.stat().st_size:
                break
            time.sleep(0.1)
        self.address = json.loads(self.file.read_text())["address"]

    def _start(self, cmd: list[str]) -> subprocess.Popen:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.procs.append(proc)
        return proc

    def add_worker(self, nthreads: int = 1) -> subprocess.Popen:
        from distributed import Client

        n = len(self.workers)
        # --no-nanny: a worker that exits stays dead (a nanny would hide it by a restart).
        proc = self._start([sys.executable, "-m", "distributed.cli.dask_worker", self.address,
                            "--nthreads", str(nthreads), "--no-nanny", "--no-dashboard"])
        self.workers.append(proc)
        with Client(self.address, timeout=30) as client:
            client.wait_for_workers(n + 1, timeout=60)
        return proc

    def tasks_run(self, prefix: str) -> int:
        """How many tasks of ``prefix`` the scheduler has seen finish."""
        from distributed import Client

        def count(dask_scheduler, prefix=prefix):  # runs in the scheduler
            tp = dask_scheduler.task_prefixes.get(prefix)
            # Counts of transitions into each state: a finished task went to memory once
            # (and was forgotten once its client left).
            return 0 if tp is None else int(tp.state_counts.get("memory", 0))

        with Client(self.address, timeout=30) as client:
            return int(client.run_on_scheduler(count))

    def close(self) -> None:
        for proc in reversed(self.procs):
            proc.kill()
            proc.wait()


@pytest.fixture
def cluster(tmp_path) -> Iterator[Cluster]:
    c = Cluster(tmp_path)
    try:
        yield c
    finally:
        c.close()


def test_a_one_thread_cluster_runs_the_trials_and_outlives_two_campaigns(cluster, tmp_path):
    worker = cluster.add_worker(nthreads=1)
    store = tmp_path / "ds"
    run_app(store, *CELL, "executor=dask", f"executor.address={cluster.address}")
    # Not bypassed: the trials ran as tasks on the cluster, not in the campaign's process.
    assert cluster.tasks_run("run_spec") == 3
    time.sleep(3.0)  # past the workers' watch of the campaign (1 s period)
    assert worker.poll() is None, f"the campaign's end killed the worker ({worker.returncode})"
    run_app(store, *CELL, "campaign.seed=1", "executor=dask",
            f"executor.address={cluster.address}")
    assert cluster.tasks_run("run_spec") == 6
    time.sleep(3.0)
    assert worker.poll() is None
    trials, _ = stored(store)
    assert len(trials) == 6 and (trials["outcome"] != "error").all()


def test_a_worker_of_two_threads_is_refused_before_any_trial(cluster, tmp_path):
    cluster.add_worker(nthreads=2)
    store = tmp_path / "ds"
    res = run_app(store, *CELL, "executor=dask", f"executor.address={cluster.address}",
                  check=False)
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    line = res.stderr.strip().splitlines()[-1]
    assert line.startswith("clutter-campaign: error: executor.address=") and "2 threads" in line
    assert "--nthreads 1" in line
    assert cluster.tasks_run("run_spec") == 0
    # Nothing of the store was touched: no part, no claim, no manifest.
    assert not store.exists() or not [p for p in store.rglob("*") if p.is_file()]


def test_an_unreachable_scheduler_is_refused_in_one_line_within_15_s(tmp_path):
    t0 = time.perf_counter()
    res = run_app(tmp_path / "ds", *CELL, "executor=dask", "executor.address=tcp://127.0.0.1:9",
                  check=False)
    elapsed = time.perf_counter() - t0
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    line = res.stderr.strip().splitlines()[-1]
    assert line.startswith("clutter-campaign: error: executor.address='tcp://127.0.0.1:9'")
    assert "no Dask scheduler answered within 10 s" in line
    assert "%" not in res.stderr  # refused before the progress bar
    assert elapsed < 15 + 10  # the documented 10 s, plus the app's start-up


def test_one_local_worker_makes_a_killing_trial_an_error_row(tmp_path):
    store = tmp_path / "ds"
    res = run_app(store, *CELL, "executor.n_jobs=1", "campaign.faults.kill_at=[1]",
                  check=False)
    assert res.returncode == 1, res.stderr  # errors stored; the campaign itself lived
    trials, _ = stored(store)
    by_index = trials.set_index("trial_index")
    assert sorted(by_index.index) == [0, 1, 2]
    assert by_index.loc[1, "outcome"] == "error"
    assert "worker process died" in by_index.loc[1, "error"]
    assert (by_index.drop(index=1)["outcome"] != "error").all()


def test_a_killed_campaign_s_trial_is_abandoned_and_the_worker_lives_on(cluster, tmp_path):
    from distributed import Client

    worker = cluster.add_worker(nthreads=1)
    store = tmp_path / "ds"
    # One long trial: the naive controller pushes into 80 objects until a 2 000 s timeout
    # (minutes of wall time), far longer than the checks below wait.
    cmd = [sys.executable, "-m", "campaign", "controller=naive", "world.n_objects=80",
           "task.f_threshold=5", "task.timeout=2000", "task.max_force=1e6",
           "campaign.progress=false",
           "campaign.n_trials=1", "executor=dask", f"executor.address={cluster.address}",
           f"store.path={store}"]
    run = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def executing() -> int:
        with Client(cluster.address, timeout=30) as client:
            counts = client.run(lambda dask_worker: dask_worker.state.executing_count)
        return int(sum(counts.values()))

    deadline = time.monotonic() + 120
    while not list((store / ".inflight").glob("*")) and time.monotonic() < deadline:
        time.sleep(0.1)  # the trial has started on the worker (its in-flight marker)
    assert list((store / ".inflight").glob("*")), "the trial never started"
    time.sleep(2.0)
    assert executing() == 1  # the trial runs on the worker
    run.kill()
    run.wait()
    # The worker's watch (1 s period) sees the campaign gone; the trial ends at its next tick.
    t0 = time.monotonic()
    while executing() and time.monotonic() - t0 < 15:
        time.sleep(0.2)
    assert executing() == 0, "the killed campaign's trial still runs on the worker"
    assert time.monotonic() - t0 < 15
    assert worker.poll() is None, f"the worker died with the campaign ({worker.returncode})"
