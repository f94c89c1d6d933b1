"""World kinds as data (worlds/registry.py, worlds/spatial/spaces.py): every arm names its
kind, the kind stays out of the trials' identity, the registry refuses what a kind does not
run in one line naming the command and the kind, and the ``arm`` group offers arms only."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from hydra import compose, initialize_config_module
from hydra.errors import ConfigCompositionException
from spatial_helpers import darci_params

from campaign.cell import plan_cell
from campaign.config import register_configs
from campaign.store import ResultStore
from campaign.worker import trial_row
from clutterbench.errors import ConfigError
from worlds.params import WorldParams
from worlds.planar.kind import PLANAR
from worlds.planar.params import ArmParams
from worlds.registry import WORLD_KINDS, require, stored_kind, world_kind
from worlds.spatial.kind import SPATIAL, URDF
from worlds.spatial.params import SpaceParams
from worlds.spatial.spaces import SPACES, space_kind

ROOT = Path(__file__).resolve().parents[1]
ARMS = sorted(p.stem for p in (ROOT / "conf" / "arm").glob("*.yaml"))
SPACE_FILES = sorted((ROOT / "conf" / "space").glob("*.yaml"))


def _compose(*overrides: str):
    register_configs()
    with initialize_config_module(config_module="conf", version_base="1.3"):
        return compose("config", overrides=list(overrides))


def test_each_registry_line_is_the_kind_it_names():
    assert WORLD_KINDS == {"planar": PLANAR, "spatial": SPATIAL, "urdf": URDF}
    for name, kind in WORLD_KINDS.items():
        assert kind.name == name and dataclasses.is_dataclass(kind.schema)
        assert "kind" in {f.name for f in dataclasses.fields(kind.schema)}
    for name, space in SPACES.items():
        assert space.name == name


@pytest.mark.parametrize("arm", ARMS)
def test_every_arm_option_names_its_kind_and_composes_under_its_schema(arm):
    doc = yaml.safe_load((ROOT / "conf" / "arm" / f"{arm}.yaml").read_text())
    assert doc["kind"] in WORLD_KINDS, f"conf/arm/{arm}.yaml names no world kind"
    world = _compose(f"arm={arm}").world
    from omegaconf import OmegaConf

    world = OmegaConf.to_object(world)
    assert world.kind is WORLD_KINDS[doc["kind"]]
    assert type(world.arm) is world.kind.schema


@pytest.mark.parametrize("path", SPACE_FILES, ids=lambda p: p.stem)
def test_every_space_option_names_a_registered_3d_kind(path):
    assert yaml.safe_load(path.read_text())["kind"] in SPACES


def test_the_arm_group_offers_arms_only():
    """``arm=<TAB>`` and the options a wrong name is told: the conf/arm YAMLs, no schema."""
    with pytest.raises(ConfigCompositionException) as err:
        _compose("arm=nonexistent")
    message = str(err.value)
    listed = message.split("Available options in 'arm':")[1].split("Config search path")[0]
    assert listed.split() == ARMS, message


@pytest.mark.slow
def test_the_campaign_tells_a_wrong_arm_the_arms_only(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    res = subprocess.run([sys.executable, "-m", "campaign", f"store.path={tmp_path / 's'}",
                          "arm=nonexistent"], capture_output=True, text=True, timeout=120,
                         env=env, cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    assert f"Available options in 'arm': {', '.join(ARMS)}" in res.stderr
    assert "schema" not in res.stderr


def test_the_kind_is_the_arms_and_stays_out_of_the_identity():
    planar, spatial = WorldParams(), WorldParams(arm=darci_params())
    assert world_kind(planar) is PLANAR and world_kind(spatial) is SPATIAL
    for world in (planar, spatial):
        ident = world.identity()
        assert "kind" not in ident["arm"]
        # A stored world is read back as the same kind, with the same identity.
        back = WorldParams.from_identity(ident)
        assert back.kind is world.kind and back.identity() == ident
    assert "space" not in planar.identity() and "n_objects" not in spatial.identity()


def test_a_stored_arm_is_recognised_by_its_fields():
    assert stored_kind(dataclasses.asdict(ArmParams())) is PLANAR
    assert stored_kind({}) is PLANAR  # the default arm
    assert stored_kind(WorldParams(arm=darci_params()).identity()["arm"]) is SPATIAL
    with pytest.raises(ConfigError, match="world_params.arm.*no world kind"):
        stored_kind({"wheels": 4})


def test_an_arm_naming_another_or_no_kind_is_refused():
    with pytest.raises(ConfigError, match="world.arm.kind.*one of planar, spatial"):
        WorldParams(arm=dataclasses.replace(ArmParams(), kind="wheeled")).validate()
    with pytest.raises(ConfigError, match="world.arm.kind.*ArmParams"):
        WorldParams(arm=dataclasses.replace(ArmParams(), kind="spatial")).validate()


def test_every_kind_runs_the_tuner():
    for world in (WorldParams(), WorldParams(arm=darci_params())):
        assert require(world, "clutter-tune") is world.kind


def test_every_kind_animates_its_trials():
    for world in (WorldParams(), WorldParams(arm=darci_params())):
        assert require(world, "clutter-trial trial.out") is world.kind


@pytest.mark.parametrize("command", ["clutter-feasibility", "clutter-prediction"])
def test_the_registry_refuses_a_command_the_kind_does_not_run(command):
    assert require(WorldParams(), command) is PLANAR
    with pytest.raises(ConfigError) as err:
        require(WorldParams(arm=darci_params()), command)
    text = str(err.value)
    assert err.value.key == "arm" and err.value.value == "darci"
    assert command in text and "'spatial'" in text and "planar arms only" in text
    assert "\n" not in text


def test_an_unknown_3d_kind_is_refused_naming_the_kinds():
    with pytest.raises(ConfigError, match="world.space.kind.*one of foliage, posts"):
        space_kind(SpaceParams(kind="forest"))


def test_feasibility_refuses_a_spatial_store_in_one_line_exit_2(tmp_path):
    """A store of spatial trials: ``clutter-feasibility`` names itself and the kind, exit
    status 2, and writes nothing."""
    cfg = _compose("arm=darci", "controller=naive", "campaign.n_trials=2")
    store = tmp_path / "store"
    plan = plan_cell(cfg, store)
    rows = [trial_row(s, None, "not run", 0.0) for s in plan.specs]
    ResultStore(store).write_batch(rows, [np.zeros(0, np.float32)] * len(rows))
    before = sorted(p.relative_to(store) for p in store.rglob("*"))
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    res = subprocess.run([sys.executable, "-m", "campaign.feasibility", f"store.path={store}"],
                         capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, res.stderr
    assert "clutter-feasibility" in lines[0] and "'spatial'" in lines[0], lines[0]
    assert sorted(p.relative_to(store) for p in store.rglob("*")) == before
