"""Several processes on the same cell: claims keep every trial to one writer (issue 11)."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest
from campaign_helpers import FAST, run_app, stored

from analysis import load_dataset
from campaign.markers import owner_tag
from campaign.store import ResultStore

CELL = [*FAST, "campaign.n_trials=6", "executor.n_jobs=1", "store.flush_every=1"]


def test_claim_is_exclusive_and_released(tmp_path):
    store = ResultStore(tmp_path / "ds")
    mine, busy = store.claim(["a", "b"])
    assert mine == {"a", "b"} and busy == {}
    assert (store.claims_dir / "a").read_text() == owner_tag()
    again, _ = store.claim(["a"])  # a process's own claim stays its own
    assert again == {"a"}
    store.release(["a"])
    assert not (store.claims_dir / "a").exists() and (store.claims_dir / "b").exists()


def test_claim_of_a_live_process_is_honoured_and_of_a_dead_one_taken_over(tmp_path):
    store = ResultStore(tmp_path / "ds")
    store.claims_dir.mkdir(parents=True)
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (store.claims_dir / "live").write_text(owner_tag(sleeper.pid))
        dead = subprocess.Popen([sys.executable, "-c", "pass"])
        dead.wait()
        (store.claims_dir / "dead").write_text(owner_tag(dead.pid).replace(" ?", " 1"))
        # Same pid as the live one but another start time: the pid was reused.
        (store.claims_dir / "reused").write_text(
            f"{owner_tag(sleeper.pid).rsplit(' ', 1)[0]} 1")
        mine, busy = store.claim(["live", "dead", "reused"])
        assert mine == {"dead", "reused"}
        assert busy == {"live": owner_tag(sleeper.pid)}
    finally:
        sleeper.kill()
        sleeper.wait()


def test_a_trial_claimed_by_a_live_process_is_left_to_it(tmp_path):
    store = tmp_path / "ds"
    run_app(store, *FAST, "campaign.n_trials=1")  # learn trial 0's key
    key = stored(store)[0]["trial_key"].iloc[0]
    ResultStore(store).drop_keys({key})
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    try:
        claims = store / ".claims"
        (claims / key).write_text(owner_tag(sleeper.pid))
        out = run_app(store, *FAST, "campaign.n_trials=3")
        assert "2 run, 0 already stored" in out.stdout
        assert "1 left to another live process" in out.stdout
        assert key not in set(stored(store)[0]["trial_key"])
        assert (claims / key).read_text() == owner_tag(sleeper.pid)  # not ours to release
    finally:
        sleeper.kill()
        sleeper.wait()
    # Once its owner is gone the claim is stale: the next run takes it over and runs it.
    out = run_app(store, *FAST, "campaign.n_trials=3")
    assert "1 run, 2 already stored" in out.stdout
    assert not any(p.name != ".lock" for p in (store / ".claims").iterdir())


@pytest.mark.slow
def test_two_campaigns_on_the_same_cell_run_every_trial_once(tmp_path):
    store = tmp_path / "ds"
    cmd = [sys.executable, "-m", "campaign", f"store.path={store}", *CELL]
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=env) for _ in range(2)]
    outs = [p.communicate(timeout=600) for p in procs]
    for p, (_out, err) in zip(procs, outs, strict=True):
        assert p.returncode == 0, err
    trials, forces = stored(store)
    assert sorted(trials["trial_index"]) == list(range(6))  # each trial exactly once
    assert not trials["trial_key"].duplicated().any()
    load_dataset(store)  # the report accepts the store
    # Each process reports how many trials it ran: between them, every trial exactly once.
    ran = [int(re.search(r"(\d+) run, ", out).group(1)) for out, _ in outs]
    assert sum(ran) == 6, outs
