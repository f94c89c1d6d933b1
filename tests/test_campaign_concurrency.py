"""Several processes on the same cell: claims keep every trial to one writer."""

from __future__ import annotations

import errno
import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from campaign_helpers import FAST, run_app, stored

from analysis import load_dataset
from campaign.markers import owner_tag
from campaign.status import LEFT_TO_OTHERS
from campaign.store import CLAIM_GRACE, ResultStore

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
        out = run_app(store, *FAST, "campaign.n_trials=3", check=False)
        assert "2 run, 0 already stored" in out.stdout
        assert "1 left to another live process" in out.stdout
        # Not every trial of the run is stored: a status of its own, not 0.
        assert out.returncode == LEFT_TO_OTHERS == 4, out.stderr
        assert "1 trial(s) were left to another live process" in out.stderr
        assert key not in set(stored(store)[0]["trial_key"])
        assert (claims / key).read_text() == owner_tag(sleeper.pid)  # not ours to release
    finally:
        sleeper.kill()
        sleeper.wait()
    # Once its owner is gone the claim is stale: the next run takes it over and runs it.
    out = run_app(store, *FAST, "campaign.n_trials=3")
    assert out.returncode == 0
    assert "1 run, 2 already stored" in out.stdout
    assert not any(p.name != ".lock" for p in (store / ".claims").iterdir())


def _aged(path, seconds):
    t = time.time() - seconds
    os.utime(path, (t, t))


def test_claim_is_linked_whole_into_place(tmp_path, monkeypatch):
    store = ResultStore(tmp_path / "ds")
    links = []
    real_link = os.link

    def link(src, dst):  # the claim appears only by the link, already holding its tag
        links.append((Path(src).read_text(), Path(dst).exists()))
        real_link(src, dst)

    monkeypatch.setattr(os, "link", link)
    mine, _ = store.claim(["a", "b"])
    assert mine == {"a", "b"}
    assert links == [(owner_tag(), False), (owner_tag(), False)]
    assert sorted(p.name for p in store.claims_dir.iterdir()) == [".lock", "a", "b"]


def test_a_claim_whose_write_fails_leaves_nothing(tmp_path, monkeypatch):
    store = ResultStore(tmp_path / "ds")
    real_fsync = os.fsync

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OSError, match="No space"):
        store.claim(["a"])
    monkeypatch.setattr(os, "fsync", real_fsync)
    assert sorted(p.name for p in store.claims_dir.iterdir()) == [".lock"]  # no empty claim
    assert store.claim(["a"])[0] == {"a"}  # space back: the trial is claimed as usual


def test_claims_without_an_owner_tag_are_taken_over_and_named(tmp_path):
    store = ResultStore(tmp_path / "ds")
    c = store.claims_dir
    c.mkdir(parents=True)
    (c / "garbage").write_text("garbage!!")  # once read as another host's, alive forever
    (c / "binary").write_bytes(b"\x00\xff\xfe")  # once a UnicodeDecodeError
    (c / "two-fields").write_text(f"{socket.gethostname()} 12")
    (c / "old-empty").write_bytes(b"")
    _aged(c / "old-empty", 2 * 86400)
    (c / "young-empty").write_bytes(b"")  # may be being written by an older version
    _aged(c / "young-empty", CLAIM_GRACE / 2)
    (c / "other-host").write_text("elsewhere.example 123 456")  # unknowable: alive
    mine, busy = store.claim(["garbage", "binary", "two-fields", "old-empty", "young-empty",
                              "other-host"])
    assert mine == {"garbage", "binary", "two-fields", "old-empty"}
    assert set(busy) == {"young-empty", "other-host"}
    notes = dict(n.split(": ", 1) for n in store.taken_over)
    assert set(notes) == {"garbage", "binary", "two-fields", "old-empty"}
    assert notes["old-empty"] == "empty, 2 days old"
    assert notes["binary"] == "not text"
    assert notes["garbage"].startswith("not an owner tag (b'garbage!!')")
    for key in mine:  # now ours, whole
        assert (c / key).read_text() == owner_tag()
    store.release(mine | {"young-empty"})  # never releases another's claim
    assert sorted(p.name for p in c.iterdir()) == [".lock", "other-host", "young-empty"]


def test_release_ignores_a_claim_that_is_not_text(tmp_path):
    store = ResultStore(tmp_path / "ds")
    store.claims_dir.mkdir(parents=True)
    (store.claims_dir / "k").write_bytes(b"\xff\xfe")
    store.release(["k"])
    assert (store.claims_dir / "k").exists()


def test_a_broken_claim_no_longer_blocks_its_trial(tmp_path):
    store = tmp_path / "ds"
    run_app(store, *FAST, "campaign.n_trials=2")  # learn the keys
    keys = sorted(stored(store)[0]["trial_key"])
    ResultStore(store).drop_keys(set(keys))
    claims = store / ".claims"
    (claims / keys[0]).write_text("garbage!!")
    (claims / keys[1]).write_bytes(b"")  # what a full disk left: created, never written
    _aged(claims / keys[1], 2 * 86400)
    out = run_app(store, *FAST, "campaign.n_trials=2", check=False)
    assert out.returncode == 0, out.stderr
    assert "2 run, 0 already stored" in out.stdout
    assert "took over 2 claim(s)" in out.stderr and "that no live process can hold" in out.stderr
    assert f"{keys[1]}: empty, 2 days old" in out.stderr
    assert sorted(stored(store)[0]["trial_key"]) == keys
    assert not any(p.name != ".lock" for p in claims.iterdir())


@pytest.mark.slow
def test_two_campaigns_on_the_same_cell_run_every_trial_once(tmp_path):
    store = tmp_path / "ds"
    cmd = [sys.executable, "-m", "campaign", f"store.path={store}", *CELL]
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=env) for _ in range(2)]
    outs = [p.communicate(timeout=600) for p in procs]
    for p, (out, err) in zip(procs, outs, strict=True):
        # 4: it left trials to the other, not yet stored when it ended.
        assert p.returncode in (0, LEFT_TO_OTHERS), err
        if p.returncode == LEFT_TO_OTHERS:
            assert "left to another live process" in out and "rerun after it" in out
    trials, forces = stored(store)
    assert sorted(trials["trial_index"]) == list(range(6))  # each trial exactly once
    assert not trials["trial_key"].duplicated().any()
    load_dataset(store)  # the report accepts the store
    # Each process reports how many trials it ran: between them, every trial exactly once.
    ran = [int(re.search(r"(\d+) run, ", out).group(1)) for out, _ in outs]
    assert sum(ran) == 6, outs
    again = run_app(store, *CELL)  # both ended: all is stored, status 0
    assert "0 run, 6 already stored" in again.stdout
