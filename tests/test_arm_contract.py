"""The contract every spatial arm meets, whatever its description (a YAML of its own, or a
URDF file's): every ``conf/arm/*.yaml`` of a 3-D world kind is found here, so that a new
arm is tested without editing any test.

- its model (Pinocchio) is the simulator's (PyBullet, loading the same text): mass matrix
  and gravity torques within 1e-9 at random poses, contact-point Jacobians within 1e-7 (the
  point is given to PyBullet in a frame it reports only as a rounded quaternion);
- its taxels lie on what the simulator collides: a ray cast at each taxel, from outside
  along its normal, meets the arm there;
- each 3-D controller reaches a goal in free space with no solver failure;
- a foliage trial runs (no error row);
- every shipped post arrangement (conf/space/*.yaml of kind posts: §8.1's posts, §8.2's
  multi-contact tests) stands against it where its lines say, asked of the simulator with
  rays and contact points: beside the part each post names, at its side and gap, tall
  enough to be there, the touching ones touching, none cutting in; and the multi-contact
  preset runs (no error row, forces on the posts).
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
import yaml
from campaign_helpers import run_app
from spatial_helpers import composed_world, horizontal_heading, part_point

from clutterbench import dataset
from worlds.params import WorldParams
from worlds.registry import WORLD_KINDS
from worlds.spatial.arm import SpatialArm
from worlds.spatial.kind import SpatialKind
from worlds.spatial.scene import SpatialScene, load_arm
from worlds.spatial.skin import Skin3D
from worlds.spatial.spaces import make_space_layout

ROOT = Path(__file__).resolve().parents[1]
#: Every arm option of a 3-D world kind.
SPATIAL_ARMS = sorted(
    f.stem for f in (ROOT / "conf" / "arm").glob("*.yaml")
    if isinstance(WORLD_KINDS.get(yaml.safe_load(f.read_text()).get("kind")), SpatialKind))
#: Every shipped arrangement of posts (§8.1, §8.2), by its space option.
POST_SPACES = sorted(
    f.stem for f in (ROOT / "conf" / "space").glob("*.yaml")
    if yaml.safe_load(f.read_text()).get("kind") == "posts")


def _world(arm: str, *overrides: str) -> WorldParams:
    return composed_world(*(overrides or ["+preset=foliage"]), f"arm={arm}")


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


def test_the_shipped_arms_and_post_arrangements_are_found():
    assert {"darci", "iiwa", "panda"} <= set(SPATIAL_ARMS)
    assert {"post_left_to_right", "post_right_to_left", "multicontact_1", "multicontact_2",
            "multicontact_3"} <= set(POST_SPACES)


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


def _post_scene(arm_name: str, space: str, jitter: bool, seed: int = 0):
    """The arrangement ``space`` against arm ``arm_name`` as a campaign builds it (its
    perturbations off unless ``jitter``), in the simulator, the arm at its start pose."""
    world = _world(arm_name, "+preset=multicontact", f"space={space}")
    if not jitter:
        world = dataclasses.replace(world, space=dataclasses.replace(
            world.space, start_jitter_deg=0.0, post_jitter=0.0))
    arm = world.validate()
    layout = make_space_layout(world.space, arm, seed)
    scene = SpatialScene.build_world(world, arm, layout)
    scene.reset_arm(layout.q_start)
    return world, arm, layout, scene


def _collides(scene, body: int, on: bool) -> None:
    """Leave ``body`` (every link) out of the simulator's rays and contacts, or put it back."""
    for j in range(-1, p.getNumJoints(body, physicsClientId=scene.cid)):
        p.setCollisionFilterGroupMask(body, j, 1 if on else 0, -1 if on else 0,
                                      physicsClientId=scene.cid)


@pytest.mark.parametrize("space", POST_SPACES)
@pytest.mark.parametrize("arm_name", SPATIAL_ARMS)
def test_each_post_stands_where_its_line_says_by_the_simulators_rays(arm_name, space):
    """Unperturbed, for every post ``[part, along, side, gap, ahead]``: its point P on the
    part (walked on the model's frames), the post's foot F = P moved ``ahead`` along the
    heading. A horizontal ray from F to the post's side (the arm out of the world) meets
    that post at the link's radius plus the gap: the post is there, and rises at least to
    P's height. For a post beside the arm (ahead 0), a ray from the post's axis back to P
    (the posts out of the world) meets the arm at the post's radius plus the gap, on a link
    whose body P lies in: the post stands beside the part it names. A touching post (gap 0)
    is in contact: the simulator's closest points are within a millimetre (at a joint, where
    the next link may turn toward the post, within the placement's 5 mm of slack)."""
    world, arm, layout, scene = _post_scene(arm_name, space, jitter=False)
    cid, q = scene.cid, layout.q_start
    R = world.space.post_radius
    pos, rot = arm.link_frames(q)
    ends = pos + np.einsum("lij,lj->li", rot, arm.segments)
    for i, spec in enumerate(world.space.posts):
        point, link = part_point(arm, q, spec)
        r = float(arm.radii[link])  # the link's own capsule
        _, _, side, gap, ahead = spec
        u = horizontal_heading(arm, q, link)
        left = np.array([-u[1], u[0], 0.0])
        foot = point + ahead * np.array([u[0], u[1], 0.0])
        _collides(scene, scene.arm_id, False)
        hit = p.rayTest(foot.tolist(), (foot + side * left).tolist(), physicsClientId=cid)[0]
        _collides(scene, scene.arm_id, True)
        assert hit[0] == scene.post_ids[i], (i, spec, hit)
        assert hit[2] == pytest.approx(r + gap, abs=1e-3), (i, spec)
        if ahead != 0.0:
            continue
        centre = np.array(p.getBasePositionAndOrientation(scene.post_ids[i],
                                                          physicsClientId=cid)[0])
        centre[2] = point[2]
        for b in scene.post_ids:
            _collides(scene, b, False)
        hit = p.rayTest(centre.tolist(), point.tolist(), physicsClientId=cid)[0]
        for b in scene.post_ids:
            _collides(scene, b, True)
        within = {j for j in range(arm.m) if np.linalg.norm(arm.segments[j]) > 1e-9
                  and _to_segment(point, pos[j], ends[j]) <= arm.radii[j] + 1e-9}
        assert hit[0] == scene.arm_id and hit[1] in within, (i, spec, hit, within)
        assert link in within
        met = hit[2] * np.linalg.norm(point - centre)
        # At a joint (P within two links' bodies) the next link may turn toward the post
        # and come closer, by the placement's 5 mm of slack at most (DARCI's wrist).
        slack = 0.005 if len(within) > 1 else 1e-3
        assert R + gap - slack <= met <= R + gap + 1e-3, (i, spec, met, within)
        if gap == 0.0:
            close = p.getClosestPoints(scene.arm_id, scene.post_ids[i], 0.01,
                                       physicsClientId=cid)
            assert close and -slack <= min(c[8] for c in close) <= 1e-3, (i, spec)


def _to_segment(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    t = np.clip(np.dot(x - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(x - (a + t * (b - a))))


@pytest.mark.parametrize("space", POST_SPACES)
@pytest.mark.parametrize("arm_name", SPATIAL_ARMS)
def test_perturbed_posts_touch_where_they_should_and_cut_in_nowhere(arm_name, space):
    """As the trials run them (start pose and posts perturbed), over 5 seeds, by the
    simulator's closest points: no post is closer to the arm than its gap allows (a post
    pressed in by −gap, the others not at all, with the placement's 5 mm of slack), and
    every touching post beside the arm (gap 0, ahead 0) is within 2 mm of it."""
    for seed in range(5):
        world, arm, layout, scene = _post_scene(arm_name, space, jitter=True, seed=seed)
        for i, (_, _, _, gap, ahead) in enumerate(world.space.posts):
            close = p.getClosestPoints(scene.arm_id, scene.post_ids[i], 0.05,
                                       physicsClientId=scene.cid)
            nearest = min((c[8] for c in close), default=np.inf)
            assert nearest >= min(gap, 0.0) - 0.005 - 1e-6, (seed, i, nearest)
            if gap == 0.0 and ahead == 0.0:
                assert nearest <= 0.002, (seed, i, nearest)


@pytest.mark.parametrize("arm_name", SPATIAL_ARMS)
def test_the_multicontact_preset_runs_with_forces_on_the_posts(arm_name, tmp_path):
    store = tmp_path / "multicontact"
    run_app(store, "+preset=multicontact", f"arm={arm_name}", "campaign.n_trials=1",
            "task.timeout=1.0", "campaign.progress=false")
    rows = dataset.read_trials(store).to_pylist()
    assert sorted(r["world"] for r in rows) == ["multicontact_1", "multicontact_2",
                                                "multicontact_3"]
    assert all(r["outcome"] != "error" and r["n_steps"] > 0 for r in rows), rows
    truth = dataset.read_truth(store).to_pandas()
    assert truth["body"].astype(str).str.startswith("post").any()
    # The stored worlds hold link numbers, not the parts the arrangements name: rebuilt from
    # their rows, the trials replay bit for bit.
    res = subprocess.run([sys.executable, "-m", "campaign.trial_app", f"store.path={store}",
                          "trial.key=all"], capture_output=True, text=True, timeout=600,
                         cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "3 of 3 stored trials" in res.stdout and "bit for bit" in res.stdout
