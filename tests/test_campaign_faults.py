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

from campaign.kernels import is_compile_note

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


def _children(pid: int) -> set[int]:
    """Every descendant process of ``pid`` (from /proc)."""
    kids: dict[int, list[int]] = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                ppid = int(open(f"/proc/{d}/stat").read().rpartition(")")[2].split()[1])
            except OSError:
                continue
            kids.setdefault(ppid, []).append(int(d))
    out, todo = set(), [pid]
    while todo:
        for c in kids.get(todo.pop(), []):
            out.add(c)
            todo.append(c)
    return out


def _alive(pids: set[int]) -> set[int]:
    left = set()
    for p in pids:
        try:
            state = open(f"/proc/{p}/stat").read().rpartition(")")[2].split()[0]
        except OSError:
            continue
        if state != "Z":
            left.add(p)
    return left


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_keeps_finished_trials_stops_workers_and_says_how_to_resume(tmp_path, sig):
    store = tmp_path / "ds"
    cmd = [sys.executable, "-m", "campaign", f"store.path={store}", *CELL,
           "campaign.n_trials=12", "store.flush_every=100", "store.flush_seconds=1000"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    seen: set[str] = set()  # trials started, from the workers' in-flight markers
    while time.time() < deadline and len(seen) < 4:  # 2 workers: at least 2 have finished
        for m in (store / ".inflight").glob("*") if (store / ".inflight").is_dir() else []:
            try:
                seen.add(m.read_text().partition("\n")[0])  # the trial key
            except OSError:
                pass
        time.sleep(0.05)
    workers = _children(proc.pid)
    proc.send_signal(sig)  # only the parent, as a scheduler would
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + sig, err
    lines = [ln for ln in err.splitlines()
             if ln.startswith("clutter-campaign:") and not is_compile_note(ln)]
    assert len(lines) == 1 and "kept in" in lines[0] and "to resume" in lines[0]
    assert "Traceback" not in err
    kept = int(lines[0].split(" finished trial(s)")[0].rsplit(" ", 1)[-1])
    n = len(stored(store)[0])
    assert n == kept and 1 <= n < 12  # the unflushed finished trials were written
    time.sleep(3)
    assert not _alive(workers), "a worker outlived its campaign"
    assert not [p for p in (store / ".claims").iterdir() if p.name != ".lock"]
    res = run_app(store, *CELL, "campaign.n_trials=12")
    assert f"{12 - n} run, {n} already stored" in res.stdout


def test_workers_exit_when_the_campaign_is_killed(tmp_path):
    store = tmp_path / "ds"
    cmd = [sys.executable, "-m", "campaign", f"store.path={store}", *CELL,
           "campaign.n_trials=40"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    # Wait until workers run trials (their in-flight markers), however long the one-time
    # kernel compile before them takes on a cold cache: a fixed sleep raced with it.
    deadline = time.time() + 300
    workers: set[int] = set()
    while time.time() < deadline and proc.poll() is None:
        workers = _children(proc.pid)
        inflight = store / ".inflight"
        if workers and inflight.is_dir() and any(inflight.iterdir()):
            break
        time.sleep(0.1)
    assert workers and proc.poll() is None
    proc.kill()  # SIGKILL of the parent only: no handler runs
    proc.wait()
    deadline = time.time() + 20
    while time.time() < deadline and _alive(workers):
        time.sleep(0.5)
    assert not _alive(workers), "workers outlived their campaign"


def test_orphan_clean_up_touches_only_the_stores_own_files(tmp_path):
    from campaign.store import ResultStore

    store = tmp_path / "ds"
    run_app(store, *FAST, "campaign.n_trials=1")
    forces = store / "forces"
    part = next(forces.glob("part-*.parquet"))
    lone = forces / part.name.replace("-00001.", "-00009.")
    tmp = store / "trials" / f".tmp-{part.name}"
    user = [forces / "README.txt", forces / "notes.parquet", forces / "part-mine.parquet"]
    for f in [lone, tmp, *user]:
        f.write_bytes(part.read_bytes())
    (forces / "sub").mkdir()
    old = time.time() - 1000
    for f in [lone, tmp, *user, forces / "sub"]:
        os.utime(f, (old, old))
    removed = ResultStore(store).remove_orphans()
    assert sorted(removed) == sorted([lone, tmp])
    assert all(f.exists() for f in user) and (forces / "sub").is_dir() and part.exists()
    run_app(store, *FAST, "campaign.n_trials=2")  # a run with a sub-folder there works
