"""Paper §5: the linear model's prediction error is well below the actual motion; the
experiment writes straight into a store, where the report reads it."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
from synthetic_dataset import write_tiny

from analysis.load import load_dataset
from campaign.prediction import PredictionSetup, run_experiment, sample_setup, summarise
from clutterbench import dataset
from clutterbench.errors import ConfigError
from worlds.params import WorldParams
from worlds.planar.clutter import segment_distances


def test_setup_objects_clear_every_start_pose_and_goal():
    world = WorldParams(n_objects=20)
    arm = world.validate()
    starts, goals, centers = sample_setup(np.random.default_rng(3), world, arm, 10, 5)
    assert starts.shape == (10, 3) and goals.shape == (5, 2) and centers.shape == (20, 2)
    clear = world.obstacle_radius + arm.radius
    for q in starts:
        P = arm.joint_positions(q)
        assert segment_distances(centers, P[:-1], P[1:]).min() >= clear
    assert np.linalg.norm(centers[:, None] - goals[None], axis=2).min() >= clear


@pytest.mark.slow
def test_prediction_error_is_well_below_actual_change(tmp_path):
    store = write_tiny(tmp_path / "ds")  # a store with trials: the report reads both
    table = run_experiment(store, PredictionSetup(n_starts=2, n_goals=1, n_objects=80,
                                                  every=10, max_ticks=600, seed=1),
                           progress=False)
    parts = dataset.list_parts(store, dataset.PREDICTION)
    assert len(parts) == 1
    meta = dataset.read_provenance(dataset.read_part_schema(parts[0]))
    assert meta is not None and meta["config"]["every"] == 10
    assert meta["schema_version"] == dataset.SCHEMA_VERSION
    loaded = load_dataset(store).prediction
    assert loaded is not None and len(loaded) == len(table)
    s = summarise(table)
    assert set(s["setting"]) == {"free", "contact"}
    contact = table[table["setting"] == "contact"]
    assert (contact["contacts"] > 0).mean() > 0.1  # the arm really worked in contact
    # As in the paper, statistics pool every tick of a setting. (Ticks with the arm pressed
    # and nearly still have errors of the order of their tiny actual change: friction holds
    # the arm where the frictionless contact model lets it slide.)
    for _setting, rows in s.groupby("setting"):
        # Every horizon step: median error at most a fifth of the median actual change
        # (the paper's Figs. 8 and 10 show the same ordering).
        assert (rows["error_median"] < 0.2 * rows["actual_change_median"]).all(), rows
        # Errors grow along the horizon, as the paper reports.
        assert rows["error_median"].iloc[-1] >= rows["error_median"].iloc[0]


@pytest.mark.slow
def test_a_second_experiment_replaces_the_first_only_when_asked(tmp_path):
    tiny = PredictionSetup(n_starts=1, n_goals=1, n_objects=5, every=5, max_ticks=20)
    store = write_tiny(tmp_path / "ds")
    first = run_experiment(store, tiny, progress=False)
    (part,) = dataset.list_parts(store, dataset.PREDICTION)
    with pytest.raises(ConfigError, match="replace=true"):
        run_experiment(store, tiny, progress=False)
    assert dataset.list_parts(store, dataset.PREDICTION) == [part]
    again = run_experiment(store, tiny, replace=True, progress=False)
    (new,) = dataset.list_parts(store, dataset.PREDICTION)
    assert new != part
    assert again.equals(first)  # deterministic: the same setup gives the same rows


def test_console_script_refuses_a_bad_value_naming_it(tmp_path):
    res = subprocess.run([sys.executable, "-m", "campaign.prediction", f"store.path={tmp_path}",
                          "prediction.every=0"], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 2 and "prediction.every" in res.stderr
    assert not (tmp_path / dataset.PREDICTION).exists()


def test_console_script_refuses_a_store_path_that_is_a_file_before_any_reach(tmp_path):
    file = tmp_path / "trials.parquet"
    file.write_text("not a store")
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "campaign.prediction", f"store.path={file}"],
                         capture_output=True, text=True, timeout=120)
    # Refused at once: the experiment's reaches take minutes (110 s with the defaults).
    assert time.perf_counter() - t0 < 30
    assert res.returncode == 2, res.stderr
    line = res.stderr.strip()
    assert line == (f"clutter-prediction: error: store.path={str(file)!r}: is a file, not a "
                    "folder; pass a campaign's store (it holds trials/)")
    assert file.read_text() == "not a store"


@pytest.mark.parametrize("case, says", [
    ("missing", "no such folder"),
    ("no trials", "holds no trials/: not a campaign's store"),
    ("read-only", "is not writable"),
])
def test_a_store_that_cannot_take_the_table_is_refused_before_any_reach(tmp_path, monkeypatch,
                                                                       case, says):
    import os

    import campaign.prediction as prediction

    store = tmp_path / "ds"
    if case == "no trials":
        store.mkdir()
    elif case == "read-only":
        write_tiny(store)
        real = os.access
        # The tests may run as root, whom permission bits do not stop: pretend the store
        # is on a read-only mount (access(2) answers EROFS there, for root too).
        monkeypatch.setattr(os, "access", lambda p, mode: False
                            if str(p).startswith(str(store)) else real(p, mode))

    def no_reach(*args, **kwargs):
        raise AssertionError("a reach ran before the store was checked")

    monkeypatch.setattr(prediction, "sample_setup", no_reach)
    with pytest.raises(ConfigError, match=says) as err:
        run_experiment(store, progress=False)
    assert err.value.key == "store.path"
    assert not (store / dataset.PREDICTION).exists()
