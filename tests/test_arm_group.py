"""Arms are a config group: ``arm=planar3`` (the default, the paper's arm: stored trials
keep their keys) or ``arm=darci`` (a spatial arm), each type-checked by its own schema."""

from __future__ import annotations

import dataclasses
import json

import pytest
import yaml
from campaign_helpers import run_app, stored
from hydra import compose, initialize_config_module
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from campaign.cell import plan_cell
from campaign.config import register_configs
from worlds.params import WorldParams
from worlds.planar.params import ArmParams
from worlds.spatial.params import SpatialArmParams


def _compose(*overrides: str):
    register_configs()
    with initialize_config_module(config_module="conf", version_base="1.3"):
        return compose("config", overrides=list(overrides))


def test_the_default_arm_is_the_papers_planar_arm_and_keeps_the_keys(tmp_path):
    default, planar = _compose(), _compose("arm=planar3")
    assert OmegaConf.get_type(default.world.arm) is ArmParams
    world = OmegaConf.to_object(default.world)
    assert isinstance(world, WorldParams) and world.arm == ArmParams()
    # The same trials: the group changes where the numbers come from, not what they are.
    keys = [s.key for s in plan_cell(default, tmp_path / "a").specs]
    assert keys == [s.key for s in plan_cell(planar, tmp_path / "b").specs]
    # A WorldParams made in code gets the same arm.
    assert WorldParams().arm == ArmParams()


def test_darci_composes_its_yaml_under_the_spatial_schema():
    cfg = _compose("arm=darci")
    assert OmegaConf.get_type(cfg.world.arm) is SpatialArmParams
    arm = OmegaConf.to_object(cfg.world).arm
    doc = yaml.safe_load(open("conf/arm/darci.yaml"))
    doc.pop("defaults")
    assert dataclasses.asdict(arm) == {**dataclasses.asdict(SpatialArmParams()), **doc}
    # Controllers model the arm's own gains (the ${world.arm.Kp} links).
    assert list(cfg.controller.params.Kp) == doc["Kp"]


@pytest.mark.parametrize("override, says", [
    ("world.arm.radius=abc", "could not be converted to Float"),  # the spatial schema's type
    ("world.arm.link_lengths=[1,2]", "Key 'link_lengths' not in 'SpatialArmParams'"),
])
def test_darci_overrides_are_checked_by_its_schema(override, says):
    with pytest.raises(ConfigCompositionException) as err:
        _compose("arm=darci", override)
    assert says in str(err.value.__cause__)


def test_the_tuner_refuses_planar_groups_in_a_3d_world_naming_the_key(tmp_path):
    from campaign.tune.app import run
    from campaign.tune.config import register_tune_configs
    from clutterbench.errors import ConfigError

    register_tune_configs()
    with initialize_config_module(config_module="conf", version_base="1.3"):
        cfg = compose("tune", overrides=["arm=darci", f"output.path={tmp_path / 'out'}"])
    with pytest.raises(ConfigError) as err:
        run(cfg, command="pytest")
    # conf/tune.yaml's planar training set (20 and 80 objects) names counts a 3-D world
    # does not have: refused, pointing at the 3-D preset, before anything is written.
    assert err.value.key == "training.groups.0.n_objects" and err.value.value == 20
    assert "56 bodies" in str(err.value) and "+preset=tune_foliage" in str(err.value)
    assert not (tmp_path / "out").exists()


def test_a_spatial_campaign_runs_and_ignores_the_planar_knobs(tmp_path):
    store = tmp_path / "s"
    cell = ["arm=darci", "controller=naive", "task.f_threshold=5", "task.timeout=2",
            "campaign.progress=false", "campaign.n_trials=2"]
    res = run_app(store, *cell, "world.n_objects=20")
    assert "naive | 56 obj 3-D | 5 N: 2 run" in res.stdout, res.stdout
    trials, _ = stored(store)
    assert len(trials) == 2 and set(trials["n_objects"]) == {56}  # 6 trunks + 50 leaves
    world = json.loads(trials["world_params"].iloc[0])
    assert world["arm"]["name"] == "darci" and "space" in world and "n_objects" not in world
    assert set(trials["outcome"]) <= {"success", "timeout", "force_limit", "stuck"}
    # world.n_objects is the planar clutter's knob: the same spatial trials, already stored.
    res = run_app(store, *cell, "world.n_objects=80")
    assert "0 run, 2 already stored" in res.stdout, res.stdout
