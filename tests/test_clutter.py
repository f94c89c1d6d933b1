"""Clutter and goal placement obey every rule, for any seed; bad parameters are refused."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from clutterbench.errors import ConfigError, PlacementError
from worlds.params import TaskParams, WorldParams
from worlds.planar.clutter import make_layout, sample_obstacles, segment_distances
from worlds.planar.params import ArmParams


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.sampled_from([0, 1, 20, 80, 150]))
def test_layout_obeys_placement_rules(seed, n):
    world = WorldParams(n_objects=n)
    arm = world.validate()
    lay = make_layout(world, arm, seed)
    r = world.obstacle_radius
    c = lay.centers
    assert c.shape == (n, 2)
    # Goal in the annular sector around +x.
    rg, thg = np.hypot(*lay.goal), np.degrees(np.arctan2(lay.goal[1], lay.goal[0]))
    assert 0.5 <= rg <= 0.7 and -30 <= thg <= 30
    if n == 0:
        return
    assert np.all((c[:, 0] >= 0.2) & (c[:, 0] <= 0.8) & (c[:, 1] >= -0.6) & (c[:, 1] <= 0.6))
    d = np.linalg.norm(c[:, None] - c[None], axis=-1) + np.eye(n) * 1e9
    assert d.min() >= 2 * r - 1e-12
    assert np.linalg.norm(c - lay.goal, axis=1).min() >= r + arm.radius
    P = arm.joint_positions(world.arm.q0)
    assert segment_distances(c, P[:-1], P[1:]).min() >= r + arm.radius


def test_same_seed_same_layout_and_seeds_differ():
    world = WorldParams(n_objects=80)
    arm = world.validate()
    a, b, other = (make_layout(world, arm, s) for s in (7, 7, 8))
    np.testing.assert_array_equal(a.centers, b.centers)
    np.testing.assert_array_equal(a.goal, b.goal)
    assert not np.array_equal(a.centers, other.centers)


def test_goal_does_not_depend_on_clutter_density():
    """Matched trials: one seed gives one goal at every density."""
    goals = []
    for n in (0, 20, 80):
        world = WorldParams(n_objects=n)
        goals.append(make_layout(world, world.validate(), 3).goal)
    np.testing.assert_array_equal(goals[0], goals[1])
    np.testing.assert_array_equal(goals[0], goals[2])


def test_segment_distance_closed_form():
    d = segment_distances(np.array([[0.0, 1.0], [2.0, 0.0], [-1.0, 0.0]]),
                          np.array([[0.0, 0.0]]), np.array([[1.0, 0.0]]))
    np.testing.assert_allclose(d[:, 0], [1.0, 1.0, 1.0])


@pytest.mark.parametrize(
    ("params", "key"),
    [
        (WorldParams(obstacle_radius=-0.01), "world.obstacle_radius"),
        (WorldParams(n_objects=-3), "world.n_objects"),
        (WorldParams(n_objects=5000), "world.n_objects"),  # cannot fit in the region
        (WorldParams(goal_r=[0.5, 0.9]), "world.goal_r"),  # outside the 0.818 m reach
        (WorldParams(goal_r=[0.7, 0.5]), "world.goal_r"),
        (WorldParams(region_x=[0.8]), "world.region_x"),
        (WorldParams(contact_stiffness=0.0), "world.contact_stiffness"),
        (WorldParams(control_dt=0.0105), "world.control_dt"),
        (WorldParams(friction=float("nan")), "world.friction"),
        (WorldParams(arm=ArmParams(q0_deg=[-50.0, 70.0, 170.0])), "world.arm.q0_deg"),
        (WorldParams(arm=ArmParams(Kp=[30.0, -1.0, 15.0])), "world.arm.Kp"),
        (WorldParams(arm=ArmParams(masses=[1.0, 1.0])), "world.arm.masses"),
    ],
)
def test_bad_world_parameters_name_the_key(params, key):
    with pytest.raises(ConfigError) as err:
        params.validate()
    assert err.value.key == key
    assert key in str(err.value)


@pytest.mark.parametrize(
    ("params", "key"),
    [
        (TaskParams(f_threshold=-5.0), "task.f_threshold"),
        (TaskParams(timeout=0.0), "task.timeout"),
        (TaskParams(f_threshold=150.0), "task.max_force"),
    ],
)
def test_bad_task_parameters_name_the_key(params, key):
    with pytest.raises(ConfigError, match=key):
        params.validate()


def test_placement_gives_up_instead_of_looping_forever():
    # Under the packing bound, but the goal and arm exclusions leave too little room:
    # placement must stop after its budget with an error naming the parameter.
    world = WorldParams(n_objects=150, obstacle_radius=0.02, region_x=[0.2, 0.5],
                        region_y=[-0.3, 0.3], max_placement_draws=20000)
    arm = world.validate()
    with pytest.raises(PlacementError, match="world.n_objects") as err:
        make_layout(world, arm, 0)
    assert err.value.attempts >= 20000


def test_obstacles_clear_several_start_poses_and_one_pose_is_the_campaigns():
    """Several start poses (the §5 experiment) are all kept clear; one pose given as
    (1, m) draws exactly the obstacles of the same pose given as (m,)."""
    world = WorldParams(n_objects=40)
    arm = world.validate()
    goal = np.array([0.6, 0.1])
    poses = np.deg2rad([[-50.0, 70.0, 145.0], [90.0, 0.0, 0.0], [60.0, 20.0, 10.0]])
    several = sample_obstacles(np.random.default_rng(5), world, arm, goal, poses)
    clear = world.obstacle_radius + arm.radius
    for q in poses:
        P = arm.joint_positions(q)
        assert segment_distances(several, P[:-1], P[1:]).min() >= clear
    one = sample_obstacles(np.random.default_rng(5), world, arm, goal, poses[0])
    np.testing.assert_array_equal(
        one, sample_obstacles(np.random.default_rng(5), world, arm, goal, poses[:1]))
    assert not np.array_equal(one, several)  # the other poses did reject candidates
