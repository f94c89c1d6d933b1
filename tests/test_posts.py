"""The §8 post worlds (world.space.kind=posts) and the ground truth, checked by asking the
simulator: a post stands where its line of config says (a ray cast from the arm's axis),
the ground truth of a post pressing on a frictionless arm equals the skin's readings of it
(two computations of one force), dense foliage is held whole and starts without any two
bodies inside each other."""

from __future__ import annotations

import dataclasses

import numpy as np
import pybullet as p
import pytest
from spatial_helpers import darci_params

from clutterbench.errors import ConfigError
from worlds.params import TaskParams, WorldParams
from worlds.spatial.foliage import LEAVES_PER_BODY
from worlds.spatial.params import SpaceParams
from worlds.spatial.scene import SpatialScene
from worlds.spatial.skin import Skin3D
from worlds.spatial.spaces import make_space_layout
from worlds.spatial.trial import SpatialWorld, truth_forces

FOREARM, HAND = 4, 6


def _world(**space) -> WorldParams:
    return WorldParams(arm=darci_params(),
                       space=SpaceParams(name="t", kind="posts", **space))


def _axis_point(arm, q, link: int, along: float) -> tuple[np.ndarray, np.ndarray]:
    pos, rot = arm.link_frames(q)
    axis = rot[link] @ arm.segments[link]
    return pos[link] + along * axis, axis


@pytest.mark.parametrize("side,gap", [(1, 0.02), (-1, 0.0), (1, 0.05)])
def test_a_post_stands_beside_its_link_at_its_gap(side, gap):
    world = _world(posts=[[FOREARM, 0.6, side, gap, 0.0]], post_jitter=0.0)
    arm = world.validate()
    layout = make_space_layout(world.space, arm, 3)
    scene = SpatialScene.build_world(world, arm, layout)
    point, axis = _axis_point(arm, layout.q_start, FOREARM, 0.6)
    u = axis[:2] / np.hypot(*axis[:2])
    left = np.array([-u[1], u[0], 0.0])
    # A horizontal ray from the forearm's axis toward the post's side, the arm out of the
    # world: it must meet the post's surface at the arm's radius plus the gap.
    for j in range(-1, arm.m):
        p.setCollisionFilterGroupMask(scene.arm_id, j, 0, 0, physicsClientId=scene.cid)
    hit = p.rayTest(point.tolist(), (point + side * left).tolist(),
                    physicsClientId=scene.cid)[0]
    assert hit[0] == scene.post_ids[0]
    assert hit[2] == pytest.approx(arm.radius + gap, abs=1e-3)


def test_the_start_pose_and_posts_are_seeded_and_perturbed():
    world = _world(posts=[[HAND, 1.0, 1, 0.01, 0.0]], start_jitter_deg=2.0, post_jitter=0.02)
    arm = world.validate()
    a, b, c = (make_space_layout(world.space, arm, s) for s in (5, 5, 6))
    assert np.array_equal(a.q_start, b.q_start) and np.array_equal(a.posts, b.posts)
    assert not np.array_equal(a.q_start, c.q_start)
    assert np.all(np.abs(np.rad2deg(a.q_start - arm.params.q0)) <= 2.0 + 1e-9)
    assert np.array_equal(a.goal, c.goal)  # the goal is the arrangement's, not the seed's


def test_a_post_that_cuts_into_the_arm_or_names_no_link_is_refused():
    with pytest.raises(ConfigError, match="world.space.posts.*cuts into the arm"):
        # Beside the forearm but tall enough to stand in the shoulder's way.
        _world(posts=[[FOREARM, 0.6, 1, 0.02, 0.0]], post_height=1.0).validate()
    with pytest.raises(ConfigError, match="world.space.posts.*link 3 is not"):
        _world(posts=[[3, 0.5, 1, 0.02, 0.0]]).validate()
    with pytest.raises(ConfigError, match="world.space.posts.*side"):
        _world(posts=[[FOREARM, 0.5, 0, 0.02, 0.0]]).validate()
    with pytest.raises(ConfigError, match="world.space.kind"):
        WorldParams(arm=darci_params(), space=SpaceParams(kind="forest")).validate()
    with pytest.raises(ConfigError, match="world.space.posts"):
        _world(posts=[]).validate()


def test_ground_truth_of_a_post_on_a_frictionless_arm_equals_the_skins_reading():
    """Pressing the forearm sideways into a post: with no friction the post's resultant
    (the ground truth, from the contact points' forces per body) is the sum of the
    simulator's normal forces (read here straight from getContactPoints) up to the cosines
    between the contact normals, and the skin's taxels (contacts assigned to their nearest
    taxel, the part along its radial normal) read the same newtons to within 2 %."""
    world = dataclasses.replace(_world(posts=[[FOREARM, 0.6, 1, 0.0, 0.0]],
                                       post_jitter=0.0), friction=0.0)
    arm = world.validate()
    layout = make_space_layout(world.space, arm, 0)
    scene = SpatialScene.build_world(world, arm, layout)
    skin = Skin3D.build(arm, world.taxel_spacing, 0.0)
    q_eq = layout.q_start.copy()
    scene.reset_arm(q_eq)
    q_eq[2] -= 0.15  # turn the upper arm: the forearm swings into the post
    tw = SpatialWorld(scene, skin, arm)
    seen = 0
    for _ in range(60):
        q, _ = tw.step(q_eq, 10)
        _, reading, contacts = tw.sense(q)
        bf = tw.truth()
        bodies, f = bf.bodies, bf.force
        if f.size:
            seen += 1
            assert bodies == ["post0"]
            # One body: its taxels are all the skin's pressed ones.
            on = reading > skin.noise_threshold
            assert bf.taxels[0] == on.sum() and bf.taxel_max[0] == reading.max()
            normal = sum(c[9] for c in p.getContactPoints(bodyA=scene.arm_id,
                                                           physicsClientId=scene.cid))
            assert 0.98 * normal - 1e-9 <= f[0] <= normal + 1e-9
            assert f[0] == pytest.approx(float(reading.sum()), rel=0.02, abs=1e-6)
    assert seen > 30
    assert f[0] > 1.0  # a real push, not a graze


def test_truth_forces_sum_each_bodys_contacts():
    force = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [3.0, 0.0, 4.0]])
    bodies, f = truth_forces(force, [(7, -1), (7, -1), (9, 3)])
    assert bodies == [(7, -1), (9, 3)]
    assert f == pytest.approx([np.sqrt(5.0), 5.0])


def test_dense_foliage_is_held_whole_and_starts_without_interpenetration():
    """80 leaves (160 links, more than PyBullet holds in one multibody) in bodies of at
    most LEAVES_PER_BODY; the simulator holds every one (check_built's counts and rays),
    and at rest no leaf touches another body: none starts inside another."""
    space = SpaceParams(n_trunks=8, n_leaves=80, leaf_size=[0.12, 0.07, 0.004], spacing=0.05,
                        max_placement_draws=80000)
    world = WorldParams(arm=darci_params(), space=space)
    arm = world.validate()
    layout = make_space_layout(space, arm, 2)
    scene = SpatialScene.build_world(world, arm, layout)
    assert len(scene.leaf_ids) == -(-80 // LEAVES_PER_BODY)
    assert sum(p.getNumJoints(b, physicsClientId=scene.cid) for b in scene.leaf_ids) == 160
    p.performCollisionDetection(physicsClientId=scene.cid)
    for b in scene.leaf_ids:
        touching = [c for c in p.getContactPoints(bodyA=b, physicsClientId=scene.cid)
                    if c[2] != scene.ground_id and c[8] < 0.0]
        assert touching == []


def test_a_post_trial_stores_ground_truth_per_tick_above_the_noise_threshold():
    from controllers.registry import make_controller
    from worlds.spatial.trial import run_spatial_trial

    world = dataclasses.replace(_world(posts=[[FOREARM, 0.6, -1, 0.02, 0.0]],
                                       goal_offset=[0.0, -0.3, 0.0]), control_dt=0.04,
                                noise_threshold=0.2)
    arm = world.validate()
    task = TaskParams(f_threshold=5.0, success_radius=0.04, timeout=3.0)
    layout = make_space_layout(world.space, arm, 1)
    ctrl = make_controller("naive", {}, arm, task.f_threshold, world.control_dt)
    rec = run_spatial_trial(world, task, layout, ctrl, arm=arm)
    assert len(rec.truth) > 0
    assert set(rec.truth.body) <= {"post0", "ground"}
    assert np.all(rec.truth.force > world.noise_threshold)
    assert np.all(np.diff(rec.truth.tick) >= 0) and rec.truth.tick.max() < rec.n_steps + 1
    assert rec.max_force_truth == pytest.approx(float(rec.truth.force.max()), rel=1e-6)


def test_perturbed_posts_never_start_inside_the_arm_by_the_simulators_account():
    """§8.1's right-to-left post stands 2 cm from the forearm, perturbed ± 3 cm along it and
    the start pose ± 2°: a draw that would put it into the upper arm is drawn again. Asked of
    the simulator, over 25 seeds: the post and the arm are never closer than 0."""
    world = _world(posts=[[FOREARM, 0.6, 1, 0.02, 0.0]], start_jitter_deg=2.0,
                   post_jitter=0.03, goal_offset=[0.0, 0.3, 0.0])
    arm = world.validate()
    for seed in range(25):
        layout = make_space_layout(world.space, arm, seed)
        scene = SpatialScene.build_world(world, arm, layout)
        scene.reset_arm(layout.q_start)
        close = p.getClosestPoints(scene.arm_id, scene.post_ids[0], 0.0,
                                   physicsClientId=scene.cid)
        assert not close, (seed, [c[8] for c in close])
