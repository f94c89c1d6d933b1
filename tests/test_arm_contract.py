"""The contract every spatial arm meets, whatever its description (a YAML of its own, or a
URDF file's): every ``conf/arm/*.yaml`` of a 3-D world kind is found here, so that a new
arm is tested without editing any test.

- its model (Pinocchio) is the simulator's (PyBullet, loading the same text): mass matrix
  and gravity torques within 1e-9 at random poses, contact-point Jacobians within 1e-7 (the
  point is given to PyBullet in a frame it reports only as a rounded quaternion);
- its taxels lie on what the simulator collides: a ray cast at each taxel, from outside
  along its normal, meets the arm there;
- each 3-D controller reaches a goal in free space with no solver failure;
- a foliage trial runs (no error row).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
import yaml
from campaign_helpers import run_app
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf

from campaign.config import register_configs
from clutterbench import dataset
from worlds.params import WorldParams
from worlds.registry import WORLD_KINDS
from worlds.spatial.arm import SpatialArm
from worlds.spatial.kind import SpatialKind
from worlds.spatial.scene import load_arm
from worlds.spatial.skin import Skin3D

ROOT = Path(__file__).resolve().parents[1]
#: Every arm option of a 3-D world kind.
SPATIAL_ARMS = sorted(
    f.stem for f in (ROOT / "conf" / "arm").glob("*.yaml")
    if isinstance(WORLD_KINDS.get(yaml.safe_load(f.read_text()).get("kind")), SpatialKind))


def _world(arm: str) -> WorldParams:
    register_configs()
    with initialize_config_module(config_module="conf", version_base="1.3"):
        cfg = compose("config", overrides=["+preset=foliage", f"arm={arm}"])
    world = OmegaConf.to_object(cfg.world)
    assert isinstance(world, WorldParams)
    return world


@pytest.fixture(scope="module", params=SPATIAL_ARMS)
def arm(request) -> SpatialArm:
    model = _world(request.param).validate()
    assert isinstance(model, SpatialArm)
    return model


@pytest.fixture(scope="module")
def bullet(arm):
    cid = p.connect(p.DIRECT)
    p.setGravity(0, 0, -arm.params.gravity, physicsClientId=cid)
    body = load_arm(cid, arm)
    yield cid, body
    p.disconnect(cid)


def test_the_shipped_arms_are_found():
    assert {"darci", "iiwa", "panda"} <= set(SPATIAL_ARMS)


def test_the_model_is_the_simulator_s(arm, bullet):
    cid, body = bullet
    m = arm.m
    rng = np.random.default_rng(0)
    zeros = [0.0] * m
    for _ in range(10):
        q = rng.uniform(arm.q_min, arm.q_max)
        M_sim = np.array(p.calculateMassMatrix(body, q.tolist(), physicsClientId=cid))
        np.testing.assert_allclose(arm.mass_matrix(q), M_sim, rtol=0, atol=1e-9)
        G_sim = np.array(p.calculateInverseDynamics(body, q.tolist(), zeros, zeros,
                                                    physicsClientId=cid))
        np.testing.assert_allclose(arm.gravity_torques(q), G_sim, rtol=0, atol=1e-9)
        for j, qj in enumerate(q):
            p.resetJointState(body, j, float(qj), 0.0, physicsClientId=cid)
        pos, rot = arm.link_frames(q)
        links = np.arange(m)
        world = pos + np.einsum("nij,nj->ni", rot, rng.normal(0.0, 0.05, (m, 3)))
        J = arm.point_jacobians(q, links, world)
        for j in links:
            # PyBullet takes the point from the URDF link frame's origin, along the axes of
            # the link's inertial frame (the principal axes of a full inertia tensor, which
            # it diagonalises: measured, the Panda's; the link frame's for a diagonal one).
            state = p.getLinkState(body, int(j), computeForwardKinematics=True,
                                   physicsClientId=cid)
            R = np.array(p.getMatrixFromQuaternion(state[1])).reshape(3, 3)
            local = R.T @ (world[j] - np.asarray(state[4]))
            lin, _ = p.calculateJacobian(body, int(j), local.tolist(), q.tolist(), zeros,
                                         zeros, physicsClientId=cid)
            # To the simulator's quaternion rounding of the inertial frame (~1e-8 m).
            np.testing.assert_allclose(J[j], np.array(lin), rtol=0, atol=1e-7)


def test_the_taxels_lie_on_what_the_simulator_collides(arm, bullet):
    _taxels_on_the_collision_surface(arm, *bullet)


#: Per-link capsule radii for the iiwa [m]: the median distance of each link's collision
#: mesh (pybullet_data kuka_iiwa/meshes/link_<j+1>.stl) from its body axis, rounded.
IIWA_LINK_RADII = [0.085, 0.072, 0.068, 0.068, 0.068, 0.069, 0.044]


def test_per_link_radii_are_what_the_simulator_collides_and_the_skin_lies_on():
    world = _world("iiwa")
    world.arm.link_radii = list(IIWA_LINK_RADII)
    arm = world.validate()
    assert isinstance(arm, SpatialArm)
    cid = p.connect(p.DIRECT)
    try:
        body = load_arm(cid, arm)
        for j in range(arm.m):  # every iiwa link has length: one capsule each
            (shape,) = p.getCollisionShapeData(body, j, physicsClientId=cid)
            # A capsule's dimensions are (height, radius, 0) in PyBullet's report.
            assert shape[2] == p.GEOM_CAPSULE
            assert shape[3][1] == pytest.approx(IIWA_LINK_RADII[j], abs=1e-12), j
        _taxels_on_the_collision_surface(arm, cid, body)
    finally:
        p.disconnect(cid)
    # Unused per-link radii leave the arm's trials their keys; used ones change them.
    plain = _world("iiwa")
    assert "link_radii" not in plain.identity()["arm"]
    assert world.identity()["arm"]["link_radii"] == IIWA_LINK_RADII


def _taxels_on_the_collision_surface(arm: SpatialArm, cid: int, body: int) -> None:
    q = arm.params.q0
    for j, qj in enumerate(q):
        p.resetJointState(body, j, float(qj), 0.0, physicsClientId=cid)
    skin = Skin3D.build(arm, spacing=0.02)
    wpos, wnormal = skin.frames(*arm.link_frames(q))
    rng = np.random.default_rng(1)
    pick = rng.choice(len(skin), size=min(300, len(skin)), replace=False)
    starts = wpos[pick] + 0.03 * wnormal[pick]
    ends = wpos[pick] - 0.005 * wnormal[pick]
    hits = p.rayTestBatch(starts.tolist(), ends.tolist(), physicsClientId=cid)
    met = np.array([h[0] == body for h in hits])
    where = np.array([h[3] for h in hits])
    own = np.array([h[1] == int(skin.link[t]) for h, t in zip(hits, pick, strict=True)])
    assert met.all(), f"{(~met).sum()} rays missed the arm"
    # A ray that meets another link first: its taxel lies under the neighbour's capsule,
    # which overlaps this one at their joint, so within a radius of the link's ends.
    lengths = np.linalg.norm(arm.segments, axis=1)[skin.link[pick]]
    s = skin.s[pick]
    at_joint = (s <= arm.radius + 1e-9) | (s >= lengths - arm.radius - 1e-9)
    assert at_joint[~own].all(), s[~own & ~at_joint]
    assert own.mean() > 0.5
    err = np.linalg.norm(where[own] - wpos[pick][own], axis=1)
    assert err.max() < 1e-3, f"taxels up to {err.max() * 1e3:.2f} mm off the capsules"


@pytest.mark.parametrize("arm_name", SPATIAL_ARMS)
def test_each_controller_reaches_in_free_space_and_a_foliage_trial_runs(arm_name, tmp_path):
    free = tmp_path / "free"
    run_app(free, "+preset=foliage", f"arm={arm_name}", "campaign.n_trials=1",
            "world.space.n_trunks=0", "world.space.n_leaves=0", "campaign.progress=false")
    rows = dataset.read_trials(free).to_pylist()
    assert len(rows) == 2  # the preset's two controllers
    for r in rows:
        assert r["outcome"] == "success", (r["controller"], r["outcome"], r["error"])
        assert r["solver_failures"] == 0, r["controller"]
    clutter = tmp_path / "foliage"
    run_app(clutter, "+preset=foliage", f"arm={arm_name}", "campaign.n_trials=1",
            "campaign.progress=false")
    rows = dataset.read_trials(clutter).to_pylist()
    assert len(rows) == 2 and all(r["outcome"] != "error" for r in rows)
    assert all(r["n_steps"] > 0 for r in rows)
    # A stored trial of the arm replays from its row bit for bit (the world it stores,
    # the file's hash included, rebuilds the arm).
    res = subprocess.run([sys.executable, "-m", "campaign.trial_app", f"store.path={clutter}",
                          "trial.key=all"], capture_output=True, text=True, timeout=600,
                         cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "2 of 2 stored trials" in res.stdout and "bit for bit" in res.stdout
