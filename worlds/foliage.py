"""Seeded 3-D clutter for a spatial arm: fixed trunks, compliant leaves and a goal (§7.1, §7.3).

Trunks are vertical cylinders standing on the ground; each leaf is a thin box on a stem
rising from an anchor on the ground, free to tip about two horizontal axes against
torsional springs (:mod:`worlds.spatial_scene` builds them). Placement is rejection
sampling with a fixed budget: trunk and anchor centres at least ``spacing`` apart in x–y,
every obstacle clear of the goal and of the arm in its start pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clutterbench.errors import PlacementError
from worlds.spatial_arm import SpatialArm
from worlds.spatial_params import SpaceParams

__all__ = ["SpaceLayout", "make_space_layout", "sample_space_goal", "arm_segments"]


@dataclass(frozen=True)
class SpaceLayout:
    """One 3-D environment.

    Attributes:
        trunks: trunk axes' x–y positions, (n_t, 2) [m].
        anchors: leaf anchors' x–y positions on the ground, (n_l, 2) [m].
        stems: each leaf's stem length, (n_l,) [m].
        yaw: each leaf's orientation about z, (n_l,) [rad].
        goal: the goal, (3,) [m].
    """

    trunks: np.ndarray
    anchors: np.ndarray
    stems: np.ndarray
    yaw: np.ndarray
    goal: np.ndarray


def sample_space_goal(rng: np.random.Generator, space: SpaceParams, base: np.ndarray
                      ) -> np.ndarray:
    """A goal uniform in the x–y annular sector (radius goal_r from the base's vertical axis,
    angle goal_theta_deg about +x) and uniform in goal_z above the ground, (3,) [m]."""
    (r0, r1), (t0, t1), (z0, z1) = space.goal_r, space.goal_theta_deg, space.goal_z
    # Uniform over the area (the paper sampled x and y uniformly over the semicircle).
    r = np.sqrt(rng.uniform(r0 * r0, r1 * r1))
    th = np.deg2rad(rng.uniform(t0, t1))
    z = space.ground_z + rng.uniform(z0, z1)
    return np.array([base[0] + r * np.cos(th), base[1] + r * np.sin(th), z])


def arm_segments(arm: SpatialArm, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The arm's body axes at pose q in the world: segment starts and ends, (s, 3) [m]."""
    pos, rot = arm.link_frames(q)
    keep = np.linalg.norm(arm.segments, axis=1) > 1e-9
    ends = pos + np.einsum("lij,lj->li", rot, arm.segments)
    return pos[keep], ends[keep]


def _segment_points(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """41 points along each segment a→b (a, b: (s, 3)), (41 s, 3) [m]: dense enough (under
    1 cm apart on the arm's links) for the clearance test."""
    ts = np.linspace(0.0, 1.0, 41)
    return (a[:, None, :] + ts[None, :, None] * (b - a)[:, None, :]).reshape(-1, 3)


def _column_gap(c: np.ndarray, top: float, ground: float, pts: np.ndarray) -> float:
    """Distance from the vertical segment at x–y ``c`` (from ``ground`` to ``top``, sampled
    every 5 mm) to the nearest of the points ``pts`` (k, 3) [m]."""
    zs = np.linspace(ground, top, max(2, int((top - ground) / 0.005)))
    col = np.column_stack([np.full_like(zs, c[0]), np.full_like(zs, c[1]), zs])
    return float(np.min(np.linalg.norm(col[:, None, :] - pts[None, :, :], axis=-1)))


def make_space_layout(space: SpaceParams, arm: SpatialArm, seed: int) -> SpaceLayout:
    """The environment of one trial from one seed: the goal, then trunks and leaves.

    Raises:
        PlacementError: the budget of draws ran out (too dense for the spacing).
    """
    rng = np.random.default_rng(seed)
    base = np.asarray(arm.params.base_xyz, dtype=float)
    goal = sample_space_goal(rng, space, base)
    arm_pts = _segment_points(*arm_segments(arm, arm.params.q0))  # the start pose, once
    leaf_reach = 0.5 * float(np.hypot(space.leaf_size[0], space.leaf_size[1]))
    n = space.n_trunks + space.n_leaves
    placed = np.zeros((n, 2))
    count = draws = 0
    (x0, x1), (y0, y1) = space.region_x, space.region_y
    s0, s1 = space.stem_length
    stems = rng.uniform(s0, s1, space.n_leaves)
    while count < n:
        if draws >= space.max_placement_draws:
            raise PlacementError("world.space.max_placement_draws", space.max_placement_draws,
                                 draws, f"placed {count} of {n} trunks and leaves")
        draws += 1
        c = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
        if count and np.min(np.sum((placed[:count] - c) ** 2, axis=1)) < space.spacing**2:
            continue
        trunk = count < space.n_trunks
        top = space.ground_z + (space.trunk_height if trunk
                                else stems[count - space.n_trunks] + leaf_reach)
        size = space.trunk_radius if trunk else leaf_reach
        # Clear of the goal (horizontally, within the obstacle's height) and of the arm.
        if goal[2] <= top + size and np.hypot(*(c - goal[:2])) < size + space.goal_clearance:
            continue
        gap = _column_gap(c, top, space.ground_z, arm_pts)
        if gap < size + arm.radius + space.start_clearance:
            continue
        placed[count] = c
        count += 1
    return SpaceLayout(trunks=placed[:space.n_trunks], anchors=placed[space.n_trunks:],
                       stems=stems, yaw=rng.uniform(0, np.pi, space.n_leaves), goal=goal)
