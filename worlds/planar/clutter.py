"""Random clutter and goals (docs/design.md §1, paper §6 and Jain et al. 2013).

Obstacles are vertical cylinders of radius ``r`` whose centres are uniform in a rectangle,
at least ``spacing_radii·r`` apart, clear of the arm in its start pose and (unless
``goal_clearance`` is off, as in the original campaign) of the goal. Goals are uniform in
an annular sector around +x from joint 0, or, in ``grid`` mode, the original campaign's
fixed goals, several trials per layout. Placement is rejection sampling with a fixed
budget of draws, so it never loops forever.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clutterbench.errors import PlacementError
from worlds.params import WorldParams
from worlds.planar.arm import PlanarArm

__all__ = ["Layout", "make_layout", "grid_goals", "sample_goal", "sample_obstacles",
           "segment_distances"]


@dataclass(frozen=True)
class Layout:
    """One environment: obstacle centres (n, 2) [m], their radius [m], the goal (2,) [m]."""

    centers: np.ndarray
    radius: float
    goal: np.ndarray
    movable: bool = False


def segment_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of every point to every segment, shape (n_points, n_segments) [m].

    ``points`` (n, 2); segment k runs from ``a[k]`` to ``b[k]``, both (s, 2).
    """
    ab = b - a  # (s, 2)
    ap = points[:, None, :] - a[None, :, :]  # (n, s, 2)
    t = np.clip(np.einsum("nsk,sk->ns", ap, ab) / np.einsum("sk,sk->s", ab, ab), 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=-1)


def sample_goal(rng: np.random.Generator, params: WorldParams) -> np.ndarray:
    """A goal uniform in r ∈ goal_r and θ ∈ goal_theta_deg (around +x), shape (2,) [m]."""
    (r0, r1), (t0, t1) = params.goal_r, params.goal_theta_deg
    r = rng.uniform(r0, r1)
    th = np.deg2rad(rng.uniform(t0, t1))
    return np.array([r * np.cos(th), r * np.sin(th)])


def grid_goals(params: WorldParams) -> np.ndarray:
    """The grid goals ``world.goal_grid`` ([r, θ_deg] from joint 0) as points, (g, 2) [m]."""
    g = np.asarray(params.goal_grid, dtype=float).reshape(-1, 2)
    th = np.deg2rad(g[:, 1])
    return np.column_stack([g[:, 0] * np.cos(th), g[:, 0] * np.sin(th)])


def sample_obstacles(
    rng: np.random.Generator,
    params: WorldParams,
    arm: PlanarArm,
    goals: np.ndarray,
    q0: np.ndarray,
) -> np.ndarray:
    """Obstacle centres obeying every placement rule, shape (n_objects, 2) [m].

    Draws candidates in batches (vectorised checks against the goals and the start pose),
    then accepts them one by one against those already placed.

    Args:
        goals: the goals to keep clear when ``params.goal_clearance``, (g, 2) or (2,) [m].
        q0: the start pose to keep clear, (m,) [rad]; or several, (s, m), all kept clear
            (the §5 experiment's one layout for every start configuration).

    Raises:
        PlacementError: when ``max_placement_draws`` candidates did not yield ``n_objects``.
    """
    n, r = params.n_objects, params.obstacle_radius
    clear = r + arm.radius  # obstacle surface must not touch the arm or cover the goal
    spacing = params.spacing_radii * r
    goal_pts = np.asarray(goals, dtype=float).reshape(-1, 2)
    poses = [arm.joint_positions(q) for q in np.atleast_2d(np.asarray(q0, dtype=float))]
    seg_a = np.concatenate([p[:-1] for p in poses])
    seg_b = np.concatenate([p[1:] for p in poses])
    placed = np.zeros((n, 2))
    count = draws = 0
    batch = max(64, 4 * n)
    (x0, x1), (y0, y1) = params.region_x, params.region_y
    while count < n:
        if draws >= params.max_placement_draws:
            raise PlacementError(
                "world.n_objects", n, draws,
                f"placed only {count} obstacles; lower world.n_objects or "
                "world.spacing_radii, widen world.region_x/region_y, or raise "
                "world.max_placement_draws",
            )
        cand = np.column_stack(
            [rng.uniform(x0, x1, size=batch), rng.uniform(y0, y1, size=batch)]
        )
        draws += batch
        if params.goal_clearance:
            ok = np.linalg.norm(cand[:, None] - goal_pts[None], axis=2).min(axis=1) >= clear
        else:
            ok = np.ones(len(cand), dtype=bool)
        ok &= segment_distances(cand, seg_a, seg_b).min(axis=1) >= clear
        for c in cand[ok]:
            if count and np.min(np.sum((placed[:count] - c) ** 2, axis=1)) < spacing**2:
                continue
            placed[count] = c
            count += 1
            if count == n:
                break
    return placed


def make_layout(params: WorldParams, arm: PlanarArm, seed: int, goal_index: int = 0) -> Layout:
    """The environment of one trial from one seed.

    ``uniform`` goal mode: the goal, then the obstacles, from the seed. ``grid`` mode: the
    obstacles from the seed (clear of every grid goal when ``goal_clearance``), and grid
    goal ``goal_index``; the same seed gives the same obstacles for every goal.
    """
    rng = np.random.default_rng(seed)
    if params.goal_mode == "grid":
        goals = grid_goals(params)
        if not 0 <= goal_index < len(goals):
            raise IndexError(f"goal_index {goal_index} outside the {len(goals)} grid goals")
        centers = sample_obstacles(rng, params, arm, goals, params.arm.q0)
        goal = goals[goal_index]
    else:
        if goal_index != 0:
            raise IndexError(f"goal_index {goal_index}: uniform goal mode has one goal")
        goal = sample_goal(rng, params)
        centers = sample_obstacles(rng, params, arm, goal, params.arm.q0)
    return Layout(centers=centers, radius=params.obstacle_radius, goal=goal,
                  movable=params.movable)
