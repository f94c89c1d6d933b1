"""The controllers model the joint impedance gains the simulated arm runs with (Eq. 1): one
source (``world.arm``), and a controller with other gains refused, naming both keys."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_module

from campaign import identity
from campaign.cell import plan_cell
from campaign.config import register_configs
from clutterbench.errors import ConfigError
from controllers.params import MODEL_GAINS
from controllers.registry import CONTROLLERS, make_controller
from worlds.planar.arm import PlanarArm
from worlds.planar.params import ArmParams, paper_arm

#: Every registered controller whose parameters model a gain.
MODELLING = sorted(name for name, (_, cls) in CONTROLLERS.items()
                   if {f.name for f in dataclasses.fields(cls)} & set(MODEL_GAINS))
#: The modelled K_p and K_d of a built controller, by controller.
MODELLED: dict[str, Callable] = {
    "dynamic_mpc": lambda c: (c.K_p, c.K_d),
    "quasistatic_mpc": lambda c: (c.K_j, None),
    "quasistatic_mpc_paper": lambda c: (c.core.K_j, None),
}
STIFF, DAMP = [60.0, 40.0, 30.0], [20.0, 12.0, 9.0]


def _compose(*overrides: str):
    register_configs()
    with initialize_config_module(config_module="conf", version_base="1.3"):
        return compose("config", overrides=list(overrides))


def test_the_three_mpcs_model_the_gains() -> None:
    assert MODELLING == sorted(MODELLED)


@pytest.mark.parametrize("name", MODELLING)
def test_unset_gains_are_the_arms_own(name: str) -> None:
    arm = ArmParams(Kp=STIFF, Kd=DAMP).build()
    K_p, K_d = MODELLED[name](make_controller(name, {}, arm, 5.0, 0.01))
    np.testing.assert_array_equal(K_p, np.diag(STIFF))
    if K_d is not None:
        np.testing.assert_array_equal(K_d, np.diag(DAMP))


@pytest.mark.parametrize("name", MODELLING)
def test_the_arms_own_gains_given_explicitly_are_accepted(name: str) -> None:
    arm = ArmParams(Kp=STIFF).build()
    K_p, _ = MODELLED[name](make_controller(name, {"Kp": [60, 40, 30]}, arm, 5.0, 0.01))
    np.testing.assert_array_equal(K_p, np.diag(STIFF))


@pytest.mark.parametrize("name", MODELLING)
def test_other_gains_than_the_arms_are_refused_naming_both(name: str) -> None:
    with pytest.raises(ConfigError) as err:
        make_controller(name, {"Kp": [30.0, 20.0, 15.0]}, ArmParams(Kp=STIFF).build(), 5.0,
                        0.01)
    assert err.value.key == "controller.params.Kp" and err.value.value == [30.0, 20.0, 15.0]
    assert "world.arm.Kp=[60.0, 40.0, 30.0]" in str(err.value)


def test_other_damping_than_the_arms_is_refused() -> None:
    with pytest.raises(ConfigError) as err:
        make_controller("dynamic_mpc", {"Kd": [15.0, 10.0, 8.0]},
                        ArmParams(Kd=DAMP).build(), 5.0, 0.01)
    assert err.value.key == "controller.params.Kd"
    assert "world.arm.Kd=[20.0, 12.0, 9.0]" in str(err.value)


@pytest.mark.parametrize("name", MODELLING)
def test_an_arm_without_gains_needs_them_given(name: str) -> None:
    a = paper_arm()
    bare = PlanarArm(link_lengths=a.link_lengths, masses=a.masses, com=a.com,
                     inertia_zz=a.inertia_zz, q_min=a.q_min, q_max=a.q_max)
    with pytest.raises(ConfigError) as err:
        make_controller(name, {}, bare, 5.0, 0.01)
    assert err.value.key == "controller.params.Kp" and "carries no Kp" in str(err.value)
    given = {"Kp": STIFF, "Kd": DAMP} if name == "dynamic_mpc" else {"Kp": STIFF}
    K_p, _ = MODELLED[name](make_controller(name, given, bare, 5.0, 0.01))
    np.testing.assert_array_equal(K_p, np.diag(STIFF))


@pytest.mark.parametrize("field", ["Kp", "Kd"])
def test_the_arm_refuses_gains_that_are_not_one_positive_number_per_joint(field: str) -> None:
    with pytest.raises(ConfigError) as err:
        ArmParams(**{field: [30.0, 20.0]}).build()
    assert err.value.key == f"world.arm.{field}" and "needs 3 entries" in str(err.value)
    with pytest.raises(ConfigError) as err:
        ArmParams(**{field: [30.0, 0.0, 15.0]}).build()
    assert err.value.key == f"world.arm.{field}" and "positive" in str(err.value)


# ---------------------------------------------------------------- campaigns
@pytest.mark.parametrize("name", MODELLING)
def test_a_sweep_over_the_arms_gains_moves_the_model_with_it(name: str, tmp_path) -> None:
    """``world.arm.Kp=...`` alone changes the simulated arm and the model together (the
    controller configs interpolate ``${world.arm.Kp}``), and the trial keys with them."""
    plan = plan_cell(_compose(f"controller={name}", "world.arm.Kp=[60,40,30]",
                              "world.arm.Kd=[20,12,9]"), tmp_path / "a")
    params = plan.specs[0].controller_params
    assert params["Kp"] == STIFF and params.get("Kd", DAMP) == DAMP
    default = plan_cell(_compose(f"controller={name}"), tmp_path / "b")
    assert default.specs[0].controller_params["Kp"] == [30.0, 20.0, 15.0]
    assert {s.key for s in plan.specs}.isdisjoint(s.key for s in default.specs)


@pytest.mark.parametrize("name", MODELLING)
def test_a_campaign_with_a_stale_model_is_refused_before_anything_is_written(
        name: str, tmp_path) -> None:
    store = tmp_path / "store"
    cfg = _compose(f"controller={name}", "world.arm.Kp=[60,40,30]",
                   "controller.params.Kp=[30,20,15]")
    with pytest.raises(ConfigError) as err:
        plan_cell(cfg, store)
    assert err.value.key == "controller.params.Kp" and err.value.value == [30.0, 20.0, 15.0]
    assert "world.arm.Kp=[60.0, 40.0, 30.0]" in str(err.value)
    assert not store.exists()


#: Trial 0's key in shipped configurations under controller revision 3 (issue 39: a failed
#: dynamic-MPC solve no longer holds q_eq; controllers/revision.py), which changed every key;
#: dynamic MPC's also hold its new parameters rho_*. Stored campaigns resume only while these
#: stay the same.
KEYS = {
    ("dynamic_mpc", False): "ac97371248da76358660748c2492a7f7",
    ("quasistatic_mpc", False): "a458c6c2dd3297862d043d8fd22c4857",
    ("quasistatic_mpc_paper", False): "5da2726fd11947c48925327288c86663",
    ("naive", False): "30f782a05677b4140963ccafd1a8de73",
    ("dynamic_mpc", True): "faf477b593f2a8da76dee7084bd534ff",
    ("quasistatic_mpc", True): "04a52d31c48ff07bac66c2d3c3af51da",
    ("quasistatic_mpc_paper", True): "e99a5915695ad92f24c9f56c308a673c",
    ("naive", True): "70f5a49bb9c50e816d613e94e3cf1deb",
}
#: The same keys under revision 2 (when the QP solver became part of every key; commit
#: 5ab0e09): revision 2's stores hold these. (Revision 1's, e.g. dynamic_mpc's e5ac50a7…,
#: name piqp trials.)
REVISION_2_KEYS = {
    ("dynamic_mpc", False): "9ad8047b2cc4d8b92d11051948bfab36",
    ("quasistatic_mpc", False): "4104aee9a7bf6ca203b3ba8897a200e6",
    ("quasistatic_mpc_paper", False): "c05d6dbbc80c51e74df865a6f3ea9acf",
    ("naive", False): "c5d6c6828fe777087d7d4c6b744ce708",
    ("dynamic_mpc", True): "b1769311d743c7630db1263a4c926226",
    ("quasistatic_mpc", True): "fbcd05725224ead3748ab4b49adf255d",
    ("quasistatic_mpc_paper", True): "6dcb15e7adf5ec3b0383559510cacfed",
    ("naive", True): "507a43c35500e3bc232380032b1cdc21",
}


def _key(name: str, paper: bool, store: Path) -> str:
    """Default config at 20 objects and 5 N; ``+preset=paper`` at 80 objects and 25 N."""
    cell = ["world.n_objects=80", "task.f_threshold=25"] if paper else \
        ["world.n_objects=20", "task.f_threshold=5"]
    cfg = _compose(*(["+preset=paper"] if paper else []), f"controller={name}", *cell,
                   "campaign.n_trials=1")
    return plan_cell(cfg, store).specs[0].key


@pytest.mark.parametrize(("name", "paper"), sorted(KEYS))
def test_trial_keys_of_the_shipped_configurations_are_unchanged(name: str, paper: bool,
                                                                tmp_path) -> None:
    assert _key(name, paper, tmp_path / "s") == KEYS[name, paper] != REVISION_2_KEYS[
        name, paper]


@pytest.mark.parametrize(("name", "paper"), sorted(k for k in KEYS if k[0] != "dynamic_mpc"))
def test_revision_3_changed_only_the_revision_in_the_other_controllers_keys(
        name: str, paper: bool, tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Under revision 2's number, the controllers whose parameters revision 3 left alone get
    revision 2's keys back: the new keys differ by the revision and nothing else."""
    monkeypatch.setattr(identity, "CONTROLLER_REVISION", 2)
    assert _key(name, paper, tmp_path / "s") == REVISION_2_KEYS[name, paper]


