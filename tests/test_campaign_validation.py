"""Bad input is refused at start-up naming the key, before anything is written; the exit
status tells what happened."""

from __future__ import annotations

import dataclasses
import math
import os

import pytest
from campaign_helpers import FAST, run_app

from campaign.store import ResultStore
from clutterbench.errors import ConfigError
from worlds.params import TaskParams, WorldParams
from worlds.planar.params import ArmParams

_ARM_LISTS = [f.name for f in dataclasses.fields(ArmParams) if f.name != "radius"]
_WORLD_FLOATS = [f.name for f in dataclasses.fields(WorldParams)
                 if isinstance(getattr(WorldParams(), f.name), float)]
_WORLD_PAIRS = ["region_x", "region_y", "goal_r", "goal_theta_deg"]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("name", _ARM_LISTS)
def test_every_arm_list_refuses_non_finite_entries(name, bad):
    world = WorldParams()
    values = list(getattr(world.arm, name))
    values[0] = bad
    setattr(world.arm, name, values)
    with pytest.raises(ConfigError, match=f"world.arm.{name}") as err:
        world.validate()
    assert err.value.key == f"world.arm.{name}"


@pytest.mark.parametrize("bad", [math.nan, math.inf, 0.0, -0.01])
def test_arm_radius_must_be_a_positive_finite_number(bad):
    world = WorldParams()
    world.arm.radius = bad
    with pytest.raises(ConfigError) as err:
        world.validate()
    assert err.value.key == "world.arm.radius"


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("name", _WORLD_FLOATS)
def test_every_world_number_refuses_non_finite_values(name, bad):
    world = WorldParams(**{name: bad})
    with pytest.raises(ConfigError) as err:
        world.validate()
    assert err.value.key == f"world.{name}"


@pytest.mark.parametrize("bad", [math.nan, math.inf])
@pytest.mark.parametrize("name", _WORLD_PAIRS)
@pytest.mark.parametrize("where", [0, 1])
def test_every_world_range_refuses_non_finite_ends(name, bad, where):
    pair = list(getattr(WorldParams(), name))
    pair[where] = bad
    with pytest.raises(ConfigError) as err:
        WorldParams(**{name: pair}).validate()
    assert err.value.key == f"world.{name}"


@pytest.mark.parametrize("draws", [0, -1, 5])
def test_max_placement_draws_below_the_obstacle_count_is_refused(draws):
    with pytest.raises(ConfigError) as err:
        WorldParams(n_objects=20, max_placement_draws=draws).validate()
    assert err.value.key == "world.max_placement_draws"


@pytest.mark.parametrize("name", ["f_threshold", "success_radius", "max_force", "timeout",
                                  "stuck_window"])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_every_task_number_refuses_non_finite_values(name, bad):
    with pytest.raises(ConfigError) as err:
        TaskParams(**{name: bad}).validate()
    assert err.value.key in (f"task.{name}", "task.max_force")  # inf f_thr: max_force ≤ it


def test_defaults_are_valid():
    WorldParams().validate()
    TaskParams().validate()


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("world.arm.masses=[nan,2.3,1.32]", "world.arm.masses"),
        ("world.arm.masses=[inf,2.3,1.32]", "world.arm.masses"),
        ("world.arm.inertia_zz=[nan,0.024175,0.010525]", "world.arm.inertia_zz"),
        ("world.arm.com=[nan,0.167,0.144]", "world.arm.com"),
        ("world.region_x=[0.2,inf]", "world.region_x"),
        ("world.max_placement_draws=0", "world.max_placement_draws"),
        ("campaign.name=..", "campaign.name"),
        ("store.flush_seconds=inf", "store.flush_seconds"),
        ("world.no_such_key=1", "no_such_key"),  # refused by Hydra itself
    ],
)
def test_bad_value_exits_2_naming_the_key_and_writes_nothing(tmp_path, override, key):
    store = tmp_path / "ds"
    res = run_app(store, *FAST, override, check=False)
    assert res.returncode == 2, res.stderr
    assert key in res.stderr
    assert not store.exists()  # not even Hydra's run folder


def test_store_path_that_is_a_file_exits_2(tmp_path):
    store = tmp_path / "ds"
    store.write_text("not a folder")
    res = run_app(store, *FAST, check=False)
    assert res.returncode == 2 and "store.path" in res.stderr and "is a file" in res.stderr
    assert store.read_text() == "not a folder"


def test_read_only_store_is_refused_before_running_and_keeps_what_is_stored(
        tmp_path, monkeypatch):
    store = tmp_path / "ds"
    run_app(store, *FAST, "campaign.n_trials=1")
    before = sorted(p.name for p in (store / "trials").iterdir())
    real_access = os.access
    # The tests may run as root, whom permission bits do not stop; a read-only mount
    # would (access(2) reports EROFS), so pretend the store's folders are on one.
    monkeypatch.setattr(os, "access", lambda p, mode: False if str(p).startswith(str(store))
                        else real_access(p, mode))
    with pytest.raises(ConfigError, match="not writable") as err:
        ResultStore(store).check_writable()
    assert err.value.key == "store.path"
    assert sorted(p.name for p in (store / "trials").iterdir()) == before


def test_one_bad_cell_of_a_sweep_is_found_before_the_first_cell_runs(tmp_path):
    store = tmp_path / "ds"
    res = run_app(store, "-m", *FAST, "task.f_threshold=5,-1", check=False)
    assert res.returncode == 2, res.stderr
    assert "task.f_threshold=-1" in res.stderr and "no cell was run" in res.stderr
    assert not store.exists()


def test_a_failing_summary_exits_3_not_0(tmp_path):
    store = tmp_path / "ds"
    store.mkdir()
    (store / "report").write_text("a file where the report folder goes")
    res = run_app(store, *FAST, "campaign.n_trials=1", check=False)
    assert res.returncode == 3, res.stderr
    assert "summary failed" in res.stderr
    assert len(list((store / "trials").glob("part-*.parquet"))) == 1  # the trial is kept


def test_a_failing_summary_after_error_rows_still_exits_non_zero(tmp_path):
    store = tmp_path / "ds"
    store.mkdir()
    (store / "report").write_text("a file where the report folder goes")
    res = run_app(store, *FAST, "campaign.n_trials=1", "campaign.faults.raise_at=[0]",
                  check=False)
    assert res.returncode == 3, res.stderr
    assert "1 trial(s) ended in an error" in res.stderr


@pytest.mark.parametrize(("override", "says"), [
    ("+campaign.n_trail=2", "campaign.n_trail=2: is not a key of the configuration; did you "
                            "mean campaign.n_trials?"),
    ("+world.arm.radiuss=1", "did you mean world.arm.radius?"),
    ("+task.nosuch=3", "task.nosuch=3: is not a key of the configuration; task has "
                       "f_threshold"),
    # The params node has its schema (naive_schema, from NaiveParams): the same rule.
    ("+controller.params.sped=1", "controller.params.sped=1: is not a key of the "
                                  "configuration; did you mean controller.params.speed?"),
    ("+world.space.n_leafs=3", "did you mean world.space.n_leaves?"),
])
@pytest.mark.parametrize("plus", [True, False])
def test_a_key_that_no_schema_declares_is_refused_naming_the_nearest(tmp_path, override, says,
                                                                     plus):
    """Hydra's '+key' adds a key even to a structured config (and Hydra's own refusal of a
    typo suggests it): the campaign must refuse it, not run with the default. Without the
    '+', Hydra refuses the key itself; its message is replaced by the same one, with the
    nearest key (clutterbench.entry.unknown_key_message)."""
    store = tmp_path / "s"
    res = run_app(store, *FAST, "campaign.n_trials=1", override if plus else override[1:],
                  check=False)
    assert res.returncode == 2, res.stderr
    assert says in res.stderr, res.stderr
    assert not store.exists()


def test_a_parameter_schema_chosen_as_the_controller_is_refused(tmp_path):
    """``controller=naive_schema`` is an option of the group (the schema the controller
    configs are composed over) but names no controller: refused, naming controller.name."""
    store = tmp_path / "s"
    res = run_app(store, *FAST[1:], "controller=naive_schema", "campaign.n_trials=1",
                  check=False)
    assert res.returncode == 2, res.stderr
    assert "controller.name='???': not set: choose a controller config" in res.stderr
    assert not store.exists()


def test_a_sweep_naming_a_missing_config_option_is_refused_and_writes_nothing(tmp_path):
    """``-m controller=dynamic_mpc,naiv``: one line, status 2, no Hydra folder left behind
    and no warning with a site-packages path."""
    store = tmp_path / "s"
    res = run_app(store, "-m", "controller=dynamic_mpc,naiv", "campaign.progress=false",
                  check=False)
    assert res.returncode == 2, res.stderr
    assert "Could not find 'controller/naiv'" in res.stderr
    assert "UserWarning" not in res.stderr and "site-packages" not in res.stderr
    assert not store.exists()
