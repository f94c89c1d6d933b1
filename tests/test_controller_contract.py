"""The contract every controller keeps, run over every entry of
``controllers.registry.CONTROLLERS``: a controller added there (one line) is covered by all
of these tests without editing this file.

What each controller must do, whatever its method: build from its defaults and its YAML,
refuse an unknown parameter naming it, stand still at the goal, return finite steps of the
arm's size within its own bound, leave the observation untouched, hold q_eq when its solver
fails, forget a trial on ``reset()``, and never import the simulator. Tests of one method
(its maths against references) stay in that controller's own test file.
"""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import (
    attribute_docs,
    controller_conf,
    controller_node,
    fail_every_solve,
    random_contacts,
)
from omegaconf import OmegaConf
from spatial_helpers import darci_params

from clutterbench.errors import ConfigError
from controllers.base import Command, Controller, Observation
from controllers.params import MODEL_GAINS
from controllers.registry import CONTROLLERS, SCHEMAS, make_controller, make_params
from worlds.params import WorldParams
from worlds.planar.params import ArmParams, paper_arm
from worlds.spatial.params import SpatialArmParams

ARM = paper_arm()
GOAL = np.array([0.6, 0.0])
CONF = Path(__file__).resolve().parents[1] / "conf" / "controller"
NAMES = sorted(CONTROLLERS)


def make(name: str) -> Controller:
    """Controller ``name`` with its defaults, on the paper's arm, at f_thr = 5 N and 100 Hz
    (the one place these tests build a controller)."""
    return make_controller(name, {}, ARM, 5.0, 0.01)


def random_observation(rng: np.random.Generator, n: int) -> Observation:
    """q inside the limits, small q̇ and q_eq offsets, n taxels on the arm's surface pressed
    with 0.5-12 N."""
    q = rng.uniform(ARM.q_min + 0.15, ARM.q_max - 0.15)
    return Observation(t=0.0, q=q, qdot=rng.normal(0, 0.02, ARM.m),
                       q_eq=q + rng.normal(0, 0.01, ARM.m), x_ee=ARM.fk(q),
                       goal=GOAL + rng.normal(0, 0.05, 2),
                       contacts=random_contacts(rng, ARM, q, n, 12.0))


def observations(seed: int, count: int) -> list[Observation]:
    """``count`` random observations with 0 to 5 contacts."""
    rng = np.random.default_rng(seed)
    return [random_observation(rng, n=i % 6) for i in range(count)]


@pytest.mark.parametrize("name", NAMES)
def test_registry_builds_it_with_defaults(name: str) -> None:
    ctl = make(name)
    assert isinstance(ctl, CONTROLLERS[name][0]) and isinstance(ctl, Controller)
    assert ctl.name == name


#: Every ``controller=<file>`` choice of the package.
FILES = sorted(CONF.glob("*.yaml"))


def _own_params(path: Path) -> dict:
    """The ``params`` a controller YAML and the YAMLs it extends (its defaults list, other
    than its schema) write out, unresolved; the file's own last."""
    raw = yaml.safe_load(path.read_text())
    params: dict = {}
    for entry in raw.get("defaults", []):
        if isinstance(entry, str) and entry != "_self_" and not entry.endswith("_schema"):
            params |= _own_params(path.parent / f"{entry}.yaml")
    return params | (raw.get("params") or {})


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_yaml_holds_only_what_differs_from_the_dataclass_defaults(path: Path) -> None:
    """The parameter dataclass is the one home of every default: a YAML is composed over
    its kind's schema and writes out only the values that differ from the dataclass's, and
    the modelled gains as links to the world's arm (``${world.arm.Kp}``, so that the trial
    key records them)."""
    raw = yaml.safe_load(path.read_text())
    kind = raw.get("kind") or raw["name"]
    defaults = dataclasses.asdict(CONTROLLERS[kind][1]())
    assert raw["defaults"][-1] == "_self_"
    assert OmegaConf.get_type(controller_node(path.stem).params) is SCHEMAS[kind]
    for key, value in (raw.get("params") or {}).items():
        assert key in defaults, f"{path.name}: {key} is no parameter of {kind}"
        if key in MODEL_GAINS:
            assert value == f"${{world.arm.{key}}}", path.name
        elif value == f"${{world.arm.{key}}}":  # the arm's own limit (tau_max)
            continue
        else:
            assert value != defaults[key], f"{path.name}: {key}: {value} is the default"
    gains = [g for g in MODEL_GAINS if g in defaults]
    assert all(_own_params(path)[g] == f"${{world.arm.{g}}}" for g in gains), path.name


def _arm_links(path: Path) -> set[str]:
    """The arm's fields a config links to (``${world.arm.Kp}``, ``${world.arm.tau_max}``)."""
    return {k for k, v in _own_params(path).items() if v == f"${{world.arm.{k}}}"}


def _arm_for(path: Path) -> ArmParams | SpatialArmParams:
    """An arm that has every field the config links to: the default planar arm, or the
    7-DoF arm's for a config that plans with the arm's torque limit (§7.2)."""
    planar = {f.name for f in dataclasses.fields(ArmParams)}
    return ArmParams() if _arm_links(path) <= planar else darci_params()


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_composed_config_is_the_dataclass_defaults_with_the_yaml_overrides(path: Path) -> None:
    """What ``--cfg job`` shows and a trial runs: every parameter, in the dataclass's
    order, with its default unless a YAML of the chain sets it; the gains are the arm's."""
    links = _arm_links(path)
    arm_params = _arm_for(path)
    conf = controller_conf(path, WorldParams(arm=arm_params))
    assert conf["name"] == path.stem
    kind = conf.get("kind") or conf["name"]
    cls = CONTROLLERS[kind][1]
    assert list(conf["params"]) == [f.name for f in dataclasses.fields(cls)]
    arm = dataclasses.asdict(arm_params)
    own = {k: arm[k] if k in links else v for k, v in _own_params(path).items()}
    assert conf["params"] == dataclasses.asdict(cls()) | own
    assert make_params(kind, conf["params"]) == cls(**own)


@pytest.mark.parametrize("name", NAMES)
def test_every_parameter_is_documented_in_its_dataclass(name: str) -> None:
    """The dataclass's docstring (``Attributes:``) is where each parameter's meaning, unit
    and source live now that the YAMLs no longer list them: every field has an entry, and
    every numeric one a unit in brackets."""
    cls = CONTROLLERS[name][1]
    docs = attribute_docs(cls)
    for f in dataclasses.fields(cls):
        assert f.name in docs, f"{cls.__name__}.{f.name} is not documented"
        if f.metadata.get("kind") is not str:
            assert re.search(r"\[[^\]]+\]", docs[f.name]), f"{f.name}: no unit: {docs[f.name]}"


def test_every_controller_config_selects_a_registered_controller() -> None:
    """Every ``controller=<file>`` choice (tuned configs included) builds."""
    files = sorted(CONF.glob("*.yaml"))
    assert {f.stem for f in files} >= set(CONTROLLERS)
    for path in files:
        conf = controller_conf(path, WorldParams(arm=_arm_for(path)))
        assert conf["name"] == path.stem, path.name
        make_params(conf.get("kind") or conf["name"], conf["params"])


@pytest.mark.parametrize("name", NAMES)
def test_unknown_parameter_is_refused_naming_it(name: str) -> None:
    with pytest.raises(ConfigError) as err:
        make_params(name, {"no_such_knob": 1.0})
    assert err.value.key == "controller.params.no_such_knob"


@pytest.mark.parametrize("name", NAMES)
def test_goal_reached_at_rest_means_no_motion(name: str) -> None:
    q = np.deg2rad([-40.0, 80.0, 120.0])
    obs = Observation(t=0.0, q=q, qdot=np.zeros(3), q_eq=q, x_ee=ARM.fk(q), goal=ARM.fk(q))
    cmd = make(name).step(obs)
    assert cmd.solved and np.all(np.abs(cmd.dq_eq) < 1e-6)


@pytest.mark.parametrize("name", NAMES)
def test_random_observations_give_bounded_finite_steps(name: str) -> None:
    ctl = make(name)
    dq_max = getattr(ctl.params, "dq_max", np.inf)  # the controller's own bound, if it has one
    for obs in observations(42, 20):
        cmd = ctl.step(obs)
        assert isinstance(cmd, Command)
        assert cmd.dq_eq.shape == (ARM.m,) and np.all(np.isfinite(cmd.dq_eq))
        assert cmd.build_time > 0 and cmd.solve_time >= 0
        # Random taxels can pinch a link from both sides, which may be infeasible: then the
        # controller must hold q_eq.
        assert cmd.solved or np.all(cmd.dq_eq == 0.0)
        assert np.all(np.abs(cmd.dq_eq) <= dq_max + 1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_step_leaves_the_observation_unchanged(name: str) -> None:
    """The testbed reuses what it observed (q_eq is its own state): a controller reads it."""
    ctl = make(name)
    for obs in observations(7, 6):
        before = {f.name: np.array(getattr(obs, f.name), copy=True)
                  for f in dataclasses.fields(obs) if f.name != "contacts"}
        contacts = {f.name: np.array(getattr(obs.contacts, f.name), copy=True)
                    for f in dataclasses.fields(obs.contacts)}
        ctl.step(obs)
        for key, value in before.items():
            np.testing.assert_array_equal(getattr(obs, key), value, err_msg=key)
        for key, value in contacts.items():
            np.testing.assert_array_equal(getattr(obs.contacts, key), value, err_msg=key)


@pytest.mark.parametrize("name", NAMES)
def test_reset_forgets_the_previous_trial(name: str) -> None:
    """After ``reset()`` a used controller answers a trial exactly as a new one does (no
    warm start, history or counter carried over)."""
    used = make(name)
    for obs in observations(1, 8):
        used.step(obs)
    used.reset()
    fresh = make(name)
    for obs in observations(2, 8):
        a, b = used.step(obs), fresh.step(obs)
        np.testing.assert_array_equal(a.dq_eq, b.dq_eq)
        assert (a.solved, a.status) == (b.solved, b.status)


@pytest.mark.parametrize("solver", ["daqp", "piqp"])
@pytest.mark.parametrize("name", NAMES)
def test_solver_failure_holds_q_eq_or_lets_go(name: str, solver: str,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """A controller whose solver fails says so in its status (the trial counts these steps
    as solver failures): the quasistatic MPCs hold q_eq (Δq_eq = 0); dynamic MPC, whose
    elastic QP fails too, moves q_eq straight toward q by at most Δq_max
    (``fallback:DAQP_ITERLIMIT``: the rows were consistent). One that solves nothing is not
    affected."""
    calls, status = fail_every_solve(monkeypatch, solver)
    qp_controller = "solver" in {f.name for f in dataclasses.fields(CONTROLLERS[name][1])}
    ctl = make_controller(name, {"solver": solver} if qp_controller else None, ARM, 5.0, 0.01)
    obs = random_observation(np.random.default_rng(0), n=2)
    cmd = ctl.step(obs)
    assert (calls[0] > 0) == qp_controller
    if not qp_controller:
        assert cmd.solved
        return
    assert not cmd.solved
    if name != "dynamic_mpc":
        assert cmd.status == status and np.all(cmd.dq_eq == 0.0)
        return
    assert cmd.status == f"fallback:{status}" and calls[0] == 2  # the QP, then the elastic
    gap = obs.q - obs.q_eq
    lam = min(1.0, 0.1 / np.abs(gap).max())
    np.testing.assert_allclose(cmd.dq_eq, lam * gap, rtol=1e-12)
    assert np.abs(cmd.dq_eq).max() <= 0.1 + 1e-15 and np.any(cmd.dq_eq != 0.0)


def test_controllers_never_import_the_simulator() -> None:
    """Importing the registry imports every controller; none may pull in PyBullet."""
    code = "import sys, controllers.registry; print('pybullet' in sys.modules)"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True, cwd=Path(__file__).resolve().parents[1])
    assert res.stdout.strip() == "False"


@pytest.mark.parametrize("name", ["dynamic_mpc", "quasistatic_mpc", "quasistatic_mpc_paper"])
def test_perturb_scales_every_command_and_nothing_else(name: str) -> None:
    """controller.params.perturb = ε: each command is the unperturbed one times (1 + ε),
    to the last bit of that product, and the status is the same (the noise floor of the
    re-baseline rule, docs/benchmarks.md)."""
    plain = make_controller(name, {}, ARM, 5.0, 0.01)
    scaled = make_controller(name, {"perturb": 1e-7}, ARM, 5.0, 0.01)
    for obs in observations(3, 6):
        a, b = plain.step(obs), scaled.step(obs)
        np.testing.assert_array_equal(b.dq_eq, np.asarray(a.dq_eq) * (1.0 + 1e-7))
        assert (a.solved, a.status) == (b.solved, b.status)
        assert np.any(a.dq_eq != b.dq_eq) or not np.any(a.dq_eq)
