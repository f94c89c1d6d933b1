"""The geometric feasibility reference (worlds/planar/feasibility.py) on layouts of known answer,
and its collision check and paths against the simulator's."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from clutterbench.errors import ConfigError
from worlds.params import WorldParams
from worlds.planar.arm import PlanarArm
from worlds.planar.clutter import Layout, make_layout, segment_distances
from worlds.planar.feasibility import (
    METHOD,
    arm_clearances,
    check_feasibility,
    layout_feasibility,
)
from worlds.planar.params import paper_arm
from worlds.planar.scene import Scene

R_OBS = 0.01
H = math.radians(1.5)


def _q0() -> np.ndarray:
    return WorldParams().arm.q0


def _dense(path: np.ndarray, arm: PlanarArm, max_move: float = 2e-5) -> np.ndarray:
    """The path's straight joint-space pieces sampled so that no point of the arm moves more
    than ``max_move`` [m] between samples (the whole arm's reach bounds every lever)."""
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(1, math.ceil(arm.reach * np.abs(b - a).sum() / max_move))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a + t * (b - a))
    return np.vstack(out)


def _independent_min_clearance(arm: PlanarArm, qs: np.ndarray, centers: np.ndarray) -> float:
    """Smallest clearance along configurations qs (n, 3), from worlds.planar.clutter's distances
    (a separate implementation from the search's kernels), vectorised over qs."""
    th = arm.base_angle + np.cumsum(qs, axis=1)
    steps = arm.link_lengths * np.stack([np.cos(th), np.sin(th)], axis=-1).transpose(2, 0, 1)
    joints = np.concatenate([np.zeros((2, len(qs), 1)), np.cumsum(steps, axis=2)], axis=2)
    a = joints[:, :, :-1].reshape(2, -1).T
    b = joints[:, :, 1:].reshape(2, -1).T
    return float(segment_distances(centers, a, b).min()) - arm.radius - R_OBS


def _assert_path_valid(arm: PlanarArm, path: np.ndarray, centers: np.ndarray,
                       goal: np.ndarray, success_radius: float) -> None:
    assert np.allclose(path[0], _q0())
    steps = np.abs(np.diff(path, axis=0))
    # One joint per piece, at most one grid step.
    assert np.all((steps > 1e-12).sum(axis=1) == 1)
    assert steps.max() <= H + 1e-9
    assert np.all(path >= arm.q_min - 1e-12) and np.all(path <= arm.q_max + 1e-12)
    dense = _dense(path, arm)
    # Samples at most 0.02 mm apart: clearance above 0.01 mm at all of them means the
    # whole path is clear (the search refuses edges only within 0.05 mm of an obstacle).
    assert _independent_min_clearance(arm, dense, centers) > 1e-5
    assert np.hypot(*(arm.fk(path[-1]) - goal)) < success_radius


# ------------------------------------------------------------------ a gap by a millimetre


def _gap_node(arm: PlanarArm) -> np.ndarray:
    """A grid node (start + whole steps) whose tip is 0.35-0.44 m out at x > 0.2 m and whose
    last link lies nearly along the tip's circle about joint 0 (possible only within
    sqrt((L0 + L1)² − L2²) = 0.445 m), so that turning joint 0 slides the tip along the
    link's own axis into a gap across it: such a gap can be entered on the grid."""
    q0 = _q0()
    k = np.stack(np.meshgrid(np.arange(-20, 120), np.arange(-88, 62), np.arange(-96, 10),
                             indexing="ij"), axis=-1).reshape(-1, 3)
    q = q0 + H * k
    q = q[np.all((q >= arm.q_min) & (q <= arm.q_max), axis=1)]
    th = arm.base_angle + np.cumsum(q, axis=1)  # link angles (n, 3)
    L = arm.link_lengths
    tip = np.stack([(L * np.cos(th)).sum(1), (L * np.sin(th)).sum(1)], axis=1)
    r = np.hypot(*tip.T)
    ok = (r > 0.35) & (r < 0.44) & (tip[:, 0] > 0.2)
    link = np.stack([np.cos(th[:, 2]), np.sin(th[:, 2])], axis=1)
    tangent = np.stack([-tip[:, 1], tip[:, 0]], axis=1) / r[:, None]
    # Either sense: the tip leads whichever way joint 0 turns.
    misalign = np.where(ok, np.arccos(np.clip(np.abs((link * tangent).sum(1)), 0, 1)), np.inf)
    best = int(np.argmin(misalign))
    assert misalign[best] < math.radians(3.0), math.degrees(misalign[best])
    return q[best]


def _gap_layout(arm: PlanarArm, q_gap: np.ndarray, half_gap: float) -> tuple[np.ndarray,
                                                                               np.ndarray]:
    """A wall across the last link at q_gap with a gap of ``2·half_gap`` between the two
    centres beside the tip; returns (centres (n, 2), goal (2,) = the tip at q_gap)."""
    pts = arm.joint_positions(q_gap)
    tip = pts[-1]
    d = (pts[-1] - pts[-2]) / np.linalg.norm(pts[-1] - pts[-2])
    n = np.array([-d[1], d[0]])
    # The two gap obstacles, then the wall continued 4 cm apart (closed: < 2·(r_a + r_o)).
    offsets = [half_gap + 0.04 * k for k in range(4)]
    centers = [tip + s * o * n for o in offsets for s in (1.0, -1.0)]
    return np.array(centers), tip


def test_gap_one_millimetre_wider_than_needed_is_passed():
    arm = paper_arm()
    q_gap = _gap_node(arm)
    needed = arm.radius + R_OBS  # half the centre spacing the last link needs
    centers, goal = _gap_layout(arm, q_gap, needed + 5e-4)
    # 2 mm: the tip must really enter the gap (see the narrower test for why).
    res = check_feasibility(arm, _q0(), centers, R_OBS, goal, 0.002)
    assert res.feasible
    _assert_path_valid(arm, res.path, centers, goal, 0.002)


def test_gap_one_millimetre_narrower_than_needed_is_refused():
    arm = paper_arm()
    q_gap = _gap_node(arm)
    needed = arm.radius + R_OBS
    half = needed - 5e-4
    centers, goal = _gap_layout(arm, q_gap, half)
    e = 0.002
    # Certain without any planner: a tip within e of the gap's centre is at most
    # sqrt(e² + half²) from the nearer of the two gap obstacles, less than the clearance
    # the tip's capsule needs, so no configuration at all reaches the goal region.
    assert math.hypot(e, half) < needed
    res = check_feasibility(arm, _q0(), centers, R_OBS, goal, e)
    assert not res.feasible
    assert res.n_reached > 1000  # the arm was free to move; only the goal is out of reach


# ------------------------------------------------------------------ walled in, inside


def _ring(center: np.ndarray, radius: float, n: int, skip: tuple[int, ...] = ()) -> np.ndarray:
    ang = np.pi + 2 * np.pi * np.arange(n) / n  # index 0 faces joint 0 (from +x goals)
    pts = center + radius * np.column_stack([np.cos(ang), np.sin(ang)])
    return np.delete(pts, list(skip), axis=0)


def test_goal_walled_in_is_refused_and_an_opened_wall_is_passed():
    arm = paper_arm()
    goal = np.array([0.6, 0.0])
    ring = _ring(goal, 0.06, 16)
    # Closed for certain: neighbouring centres are closer than 2·(r_a + r_o), so the arm's
    # axis, which must cross the ring's polygon to reach the inside, would pass within
    # r_a + r_o of a centre; and the inside has room for the tip (0.06 m > r_a + r_o).
    spacing = np.linalg.norm(ring[1] - ring[0])
    assert spacing < 2 * (arm.radius + R_OBS)
    res = check_feasibility(arm, _q0(), ring, R_OBS, goal, 0.02)
    assert not res.feasible
    assert res.n_reached > 1000
    # Three obstacles fewer on the side facing the arm: a 6.5 cm opening for a 3 cm arm.
    opened = _ring(goal, 0.06, 16, skip=(15, 0, 1))
    res = check_feasibility(arm, _q0(), opened, R_OBS, goal, 0.02)
    assert res.feasible
    _assert_path_valid(arm, res.path, opened, goal, 0.02)


def test_goal_inside_an_obstacle_is_refused():
    arm = paper_arm()
    goal = np.array([0.6, 0.1])
    # The tip would have to come within 2 cm of this centre; it needs 2.5 cm.
    centers = np.array([goal, [0.4, -0.3]])
    res = check_feasibility(arm, _q0(), centers, R_OBS, goal, 0.02)
    assert not res.feasible
    # And with the covering obstacle moved 1 cm off the goal, it is reachable.
    res = check_feasibility(arm, _q0(), centers + [[0.0, 0.02], [0.0, 0.0]], R_OBS, goal,
                            0.02)
    assert res.feasible


def test_result_records_method_and_resolution():
    arm = paper_arm()
    res = check_feasibility(arm, _q0(), np.zeros((0, 2)), R_OBS, np.array([0.6, 0.0]), 0.02,
                            resolution_deg=2.0)
    assert res.feasible and res.method == METHOD and res.resolution_deg == 2.0
    assert res.n_nodes == 151 * 113 * 80 and 0 < res.n_reached <= res.n_nodes
    assert res.seconds > 0


def test_other_arms_are_refused_naming_the_key():
    arm2 = PlanarArm(link_lengths=np.array([0.4, 0.4]), masses=np.ones(2), com=np.full(2, 0.2),
                     inertia_zz=np.full(2, 0.01), q_min=np.full(2, -2.0),
                     q_max=np.full(2, 2.0))
    with pytest.raises(ConfigError) as err:
        check_feasibility(arm2, np.zeros(2), np.zeros((0, 2)), R_OBS, np.array([0.5, 0]), 0.02)
    assert err.value.key == "world.arm.link_lengths"


def test_movable_obstacles_are_ignored():
    arm = paper_arm()
    goal = np.array([0.6, 0.0])
    fixed = Layout(_ring(goal, 0.06, 16), R_OBS, goal, movable=False)
    movable = Layout(fixed.centers, R_OBS, goal, movable=True)
    assert not layout_feasibility(arm, _q0(), fixed, 0.02)[0].feasible
    assert layout_feasibility(arm, _q0(), movable, 0.02)[0].feasible


# ------------------------------------------------------------------ against the simulator


def test_path_replayed_in_the_simulator_touches_nothing():
    world = WorldParams(n_objects=80)
    arm = world.validate()
    for seed in range(40):  # the first feasible layout
        layout = make_layout(world, arm, seed)
        res = layout_feasibility(arm, world.arm.q0, layout, 0.02)[0]
        if res.feasible:
            break
    assert res.feasible
    sc = Scene.build(world, arm, layout)
    dense = _dense(res.path, arm, 5e-4)
    worst = np.inf
    for q in dense:
        sc.reset_arm(q)
        p.performCollisionDetection(physicsClientId=sc.cid)
        # Bullet keeps contact points up to its breaking threshold (2 cm) apart: a
        # contact is a point at negative or zero distance.
        contacts = p.getContactPoints(bodyA=sc.arm_id, physicsClientId=sc.cid)
        assert all(c[8] > 0 for c in contacts)
        for body in sc.obstacle_ids:
            near = p.getClosestPoints(sc.arm_id, body, 0.05, physicsClientId=sc.cid)
            worst = min([worst] + [c[8] for c in near])
    assert worst > 0  # the simulator measured the near misses, and all were misses
    assert np.hypot(*(arm.fk(dense[-1]) - layout.goal)) < 0.02


def test_collision_check_agrees_with_the_simulator():
    world = WorldParams(n_objects=80)
    arm = world.validate()
    layout = make_layout(world, arm, 11)
    sc = Scene.build(world, arm, layout)
    rng = np.random.default_rng(5)
    qs = rng.uniform(arm.q_min, arm.q_max, size=(300, 3))
    mine = arm_clearances(arm, qs, layout.centers, layout.radius).min(axis=1)
    theirs = np.empty(len(qs))
    for n, q in enumerate(qs):
        sc.reset_arm(q)
        d = [c[8] for body in sc.obstacle_ids
             for c in p.getClosestPoints(sc.arm_id, body, 2.0, physicsClientId=sc.cid)]
        theirs[n] = min(d)
    # Both in contact and clear configurations were drawn.
    assert (mine < 0).sum() > 30 and (mine > 0).sum() > 30
    np.testing.assert_allclose(mine, theirs, atol=1e-5)
