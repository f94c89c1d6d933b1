"""Geometric feasibility reference: can the arm reach the goal at all without touching clutter?

For one layout (fixed obstacle centres and radius) and one or more goals, this module says
whether a collision-free path exists from the arm's start pose to the goal region (end
effector strictly within ``task.success_radius`` of the goal) for the configured arm: its
link lengths, capsule radius, joint limits and start pose. It is the reference against which
a controller's failures can be called avoidable or not, in the manner of the
original lab's planner (OpenRAVE, movable obstacles ignored).

Geometry. The arm moves in the plane z = 0; link k is a capsule of radius ``arm.radius``
around the segment from joint k to joint k+1; obstacles are vertical capsules, i.e. discs of
radius ``r`` in the plane. A link is clear of an obstacle when the distance from the
obstacle's centre to the link's segment is at least ``arm.radius + r``. All three links are
checked against every obstacle. Self-collision is not modelled (the simulator does not
model it either: the arm is one multibody without self-collision).

Method (3-joint arms only; other arms are refused with a :class:`ConfigError`):

- A joint-space grid of step ``resolution_deg`` on every joint, anchored at the start pose
  (so the start is a node exactly) and clipped to the joint limits.
- A breadth-first flood fill over the 6 neighbours of each node (one joint moves one step)
  from the start node.
- A node is free when every link's clearance is positive.
- An edge is used only when it is *certified* collision-free over its whole length, not just
  at its ends. Along an edge, joint j turns and links k ≥ j turn rigidly about joint j,
  so every point of link k moves at most ``rho_jk · Δθ`` (``rho_jk``: the largest distance
  of link k's points from joint j, unchanged along the edge), and link k's clearance is
  ``rho_jk``-Lipschitz in the angle. A stretch [t0, t1] of the edge is therefore clear when
  ``d_k(t0) + d_k(t1) > rho_jk (t1 − t0)`` for every moving link. Stretches that fail the test
  are bisected (clearances computed exactly at the midpoint) until every piece passes, a
  sample is in collision, or the pieces are so short that the bound leaves less than
  ``graze_tolerance`` of clearance unaccounted for. (At 1.5° steps the tip moves up to 2 cm
  between neighbouring nodes, more than an obstacle's diameter, so a node-only check would
  pass through obstacles; see the tests.)
- The goal is reached when the end effector comes strictly within ``success_radius`` of the
  goal anywhere along a certified edge (the tip's circular arc about the turning joint is
  checked in closed form) or at the start.

What the answer guarantees:

- ``feasible=True`` is sound: the returned path (grid nodes joined by single-joint
  rotations, last piece possibly a partial edge) is collision-free at every point, not only
  at the samples, up to floating-point rounding, and its end is within the success radius.
- ``feasible=False`` is complete only up to resolution: no path exists *on this grid*
  whose edges keep more than ``graze_tolerance`` of clearance. A real path through a passage
  narrower than the grid can resolve (e.g. a gap only a millimetre wider than the arm
  needs, at an angle the grid does not hit) can be missed. The answer is therefore a
  conservative estimate of the feasible share (a lower bound on the lab's kind of planner).
- Ignored: dynamics, contact and pushing, movable obstacles (a movable layout is treated
  as empty, as the lab's planner ignored them), and the controllers' own limits.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np

from clutterbench.errors import ConfigError
from worlds.planar.arm import PlanarArm
from worlds.planar.clutter import Layout

__all__ = ["FeasibilityResult", "METHOD", "arm_clearances", "check_feasibility",
           "check_feasibility_goals", "layout_feasibility"]

#: Recorded with every result: what produced the answer.
METHOD = "joint_grid_bfs6_certified_edges"

#: ``parent_dir`` of a node the flood fill has not reached.
_UNSEEN = -2
#: Stored link-2 clearances are float32 rounded down by this much, so they stay lower bounds
#: (float32 rounding of values below 1 m is under 6e-8 m) [m].
_FLOAT32_MARGIN = 1e-7


@dataclass(frozen=True)
class FeasibilityResult:
    """The answer for one layout and one goal.

    Attributes:
        feasible: a certified collision-free path from the start pose to the goal region
            exists on the grid (see the module docstring for what this guarantees).
        method: the search that produced it (:data:`METHOD`).
        resolution_deg: the grid step on every joint [deg].
        graze_tolerance: edges passing closer than this to an obstacle may be refused [m].
        n_nodes: grid nodes inside the joint limits.
        n_reached: free nodes connected to the start that the flood fill reached before it
            stopped; when infeasible, the whole free component of the start.
        seconds: wall time of the search (for several goals searched together: of the
            shared search) [s].
        path: joint angles from the start to a configuration inside the goal region,
            shape (n, 3) [rad]; consecutive rows differ in one joint by at most one grid
            step and the straight joint-space motion between them is collision-free.
            None when infeasible or not asked for.
    """

    feasible: bool
    method: str
    resolution_deg: float
    graze_tolerance: float
    n_nodes: int
    n_reached: int
    seconds: float
    path: np.ndarray | None = None


# ---------------------------------------------------------------------------- kernels


@numba.njit(cache=True)
def _segment_point_distance(ax: float, ay: float, bx: float, by: float,
                            px: float, py: float) -> float:
    """Distance from point p to the segment a-b [m]."""
    abx, aby = bx - ax, by - ay
    apx, apy = px - ax, py - ay
    t = (apx * abx + apy * aby) / (abx * abx + aby * aby)
    t = min(max(t, 0.0), 1.0)
    dx, dy = apx - t * abx, apy - t * aby
    return math.sqrt(dx * dx + dy * dy)


@numba.njit(cache=True)
def _joint_points(lengths: np.ndarray, base_angle: float, q0: float, q1: float,
                  q2: float, out: np.ndarray) -> None:
    """Joint 0..2 and end-effector positions of a 3-link arm into ``out`` (4, 2) [m]."""
    th = base_angle + q0
    out[0, 0] = 0.0
    out[0, 1] = 0.0
    out[1, 0] = lengths[0] * math.cos(th)
    out[1, 1] = lengths[0] * math.sin(th)
    th += q1
    out[2, 0] = out[1, 0] + lengths[1] * math.cos(th)
    out[2, 1] = out[1, 1] + lengths[1] * math.sin(th)
    th += q2
    out[3, 0] = out[2, 0] + lengths[2] * math.cos(th)
    out[3, 1] = out[2, 1] + lengths[2] * math.sin(th)


@numba.njit(cache=True)
def _link_clearances(points: np.ndarray, centers: np.ndarray, radius_sum: float,
                     first_link: int, out: np.ndarray) -> None:
    """Clearance of links ``first_link``..2 (segment-to-centre distance minus
    ``radius_sum``, minimised over obstacles) into ``out`` (3,) [m]; ``points`` (4, 2)."""
    for k in range(first_link, 3):
        best = np.inf
        ax, ay, bx, by = points[k, 0], points[k, 1], points[k + 1, 0], points[k + 1, 1]
        for i in range(centers.shape[0]):
            d = _segment_point_distance(ax, ay, bx, by, centers[i, 0], centers[i, 1])
            if d < best:
                best = d
        out[k] = best - radius_sum


@numba.njit(cache=True)
def _clearances_many(lengths: np.ndarray, base_angle: float, q: np.ndarray,
                     centers: np.ndarray, radius_sum: float) -> np.ndarray:
    """Per-link clearances of n configurations q (n, 3) [rad], shape (n, 3) [m]."""
    out = np.empty((q.shape[0], 3))
    pts = np.empty((4, 2))
    row = np.empty(3)
    for n in range(q.shape[0]):
        _joint_points(lengths, base_angle, q[n, 0], q[n, 1], q[n, 2], pts)
        _link_clearances(pts, centers, radius_sum, 0, row)
        out[n, :] = row
    return out


@numba.njit(cache=True)
def _fill_column(c2: np.ndarray, base: int, n2: int, p2x: float, p2y: float,
                 alpha0: float, h: float, L2: float, centers: np.ndarray,
                 radius_sum: float, cap: float, cos_steps: np.ndarray,
                 sin_steps: np.ndarray) -> None:
    """Link-2 clearances of every node of one (i0, i1) column into ``c2[base:base + n2]``.

    Link 2 starts at p2 and points at world angle alpha0 + i2·h. Values are capped at
    ``cap``, and each obstacle is evaluated only at the i2 where it can come within ``cap``
    (an angular window about its bearing), so every stored value is a lower bound of
    min(true clearance, cap), which is all the edge test needs.
    """
    for i2 in range(n2):
        c2[base + i2] = cap
    near = radius_sum + cap
    reach = L2 + near
    ca, sa = math.cos(alpha0), math.sin(alpha0)
    two_pi = 2.0 * math.pi
    for i in range(centers.shape[0]):
        dx, dy = centers[i, 0] - p2x, centers[i, 1] - p2y
        rho2 = dx * dx + dy * dy
        if rho2 >= reach * reach:
            continue  # beyond the tip by more than `near`
        u = dx * ca + dy * sa  # obstacle along link 2 at i2 = 0
        v = -dx * sa + dy * ca  # across it
        lo_k, hi_k = 0, n2 - 1
        ranges = 1
        if rho2 > near * near:
            # Farther than `near` from joint 2: within `near` of the link only while its
            # bearing from the link is below asin(near / rho) (one step of margin each side).
            rho = math.sqrt(rho2)
            w = math.asin(near / rho)
            bearing = math.atan2(v, u)
            ranges = 0
            for wrap in (-two_pi, 0.0, two_pi):
                k0 = max(0, int(math.floor((bearing + wrap - w) / h)) - 1)
                k1 = min(n2 - 1, int(math.ceil((bearing + wrap + w) / h)) + 1)
                if k0 <= k1:
                    lo_k, hi_k = k0, k1
                    ranges += 1
            if ranges == 0:
                continue
            if ranges > 1:  # both wraps hit the range (wide window): evaluate all of it
                lo_k, hi_k = 0, n2 - 1
        for i2 in range(lo_k, hi_k + 1):
            # Turning the link by i2·h turns the obstacle by -i2·h in the link's frame.
            along = u * cos_steps[i2] + v * sin_steps[i2]
            if along <= 0.0:
                d = math.sqrt(rho2)
            elif along >= L2:
                d = math.sqrt(rho2 - 2.0 * L2 * along + L2 * L2)
            else:
                d = abs(v * cos_steps[i2] - u * sin_steps[i2])
            d -= radius_sum + _FLOAT32_MARGIN
            if d < c2[base + i2]:
                c2[base + i2] = d


@numba.njit(cache=True)
def _edge_refined(lengths: np.ndarray, base_angle: float, qa: np.ndarray, joint: int,
                  step: float, da: np.ndarray, db: np.ndarray, rho: np.ndarray,
                  centers: np.ndarray, radius_sum: float, cap: float, max_depth: int,
                  stack_t: np.ndarray, stack_d: np.ndarray, stack_depth: np.ndarray,
                  near: np.ndarray, n_near: np.ndarray, q: np.ndarray, pts: np.ndarray
                  ) -> bool:
    """Whether the motion of ``joint`` from qa (3,) by ``step`` [rad], the other joints
    fixed, is collision-free over its whole length, by bisection.

    ``da``, ``db`` (3,): lower bounds of the link clearances at both ends; ``rho`` (3,):
    Lipschitz constant of each link's clearance in the angle [m/rad] (links k ≥ joint
    move). A stretch [t0, t1] (fractions of the edge) is clear when, for every moving link,
    d(t0) + d(t1) > rho·|step|·(t1 − t0); otherwise its midpoint is computed exactly and
    both halves are examined, down to ``max_depth`` halvings. Midpoints are computed
    against the obstacles that can come within ``cap`` of the link during the edge only
    (the others keep more than that throughout), with values capped at ``cap``.

    Work arrays: ``stack_t`` (D, 2), ``stack_d`` (D, 2, 3), ``stack_depth`` (D,) with
    D > max_depth + 1; ``near`` (3, n_obstacles) int64 and ``n_near`` (3,) int64 for the
    obstacles near each link; ``q`` (3,); ``pts`` (4, 2).
    """
    h = abs(step)
    # Obstacles that can matter: within cap of link k at some point of the edge, i.e.
    # within cap + rho_k·h of it at the start (no point of the link moves farther).
    _joint_points(lengths, base_angle, qa[0], qa[1], qa[2], pts)
    for k in range(joint, 3):
        n_near[k] = 0
        limit = cap + rho[k] * h
        for i in range(centers.shape[0]):
            d = _segment_point_distance(pts[k, 0], pts[k, 1], pts[k + 1, 0], pts[k + 1, 1],
                                        centers[i, 0], centers[i, 1]) - radius_sum
            if d < limit:
                near[k, n_near[k]] = i
                n_near[k] += 1
    q[0], q[1], q[2] = qa[0], qa[1], qa[2]
    stack_t[0, 0], stack_t[0, 1] = 0.0, 1.0
    for k in range(3):
        stack_d[0, 0, k] = da[k]
        stack_d[0, 1, k] = db[k]
    stack_depth[0] = 0
    top = 1
    while top > 0:
        top -= 1
        t0, t1 = stack_t[top, 0], stack_t[top, 1]
        depth = stack_depth[top]
        ok = True
        for k in range(joint, 3):
            if stack_d[top, 0, k] + stack_d[top, 1, k] <= rho[k] * h * (t1 - t0):
                ok = False
        if ok:
            continue
        if depth >= max_depth:
            return False  # passes within the tolerance of an obstacle: refused (conservative)
        tm = 0.5 * (t0 + t1)
        q[joint] = qa[joint] + step * tm
        _joint_points(lengths, base_angle, q[0], q[1], q[2], pts)
        # Replace this stretch by its two halves, the first half on top.
        stack_t[top + 1, 0], stack_t[top + 1, 1] = t0, tm
        stack_t[top, 0] = tm
        for k in range(3):
            stack_d[top + 1, 0, k] = stack_d[top, 0, k]
        for k in range(joint, 3):
            best = cap
            for n in range(n_near[k]):
                i = near[k, n]
                d = _segment_point_distance(pts[k, 0], pts[k, 1], pts[k + 1, 0],
                                            pts[k + 1, 1], centers[i, 0], centers[i, 1])
                best = min(best, d - radius_sum)
            if best <= 0.0:
                return False  # a configuration in collision: the edge is blocked for certain
            stack_d[top + 1, 1, k] = best
            stack_d[top, 0, k] = best
        stack_depth[top] = depth + 1
        stack_depth[top + 1] = depth + 1
        top += 2
    return True


@numba.njit(cache=True)
def _arc_goal_hit(pivot_x: float, pivot_y: float, tip_ax: float, tip_ay: float,
                  tip_bx: float, tip_by: float, step: float, gx: float, gy: float,
                  success_radius: float) -> float:
    """Fraction t ∈ [0, 1] of an edge at which the tip, turning about the pivot by
    ``step`` [rad] from tip_a to tip_b, is closest to the goal, when it comes strictly
    within ``success_radius`` there; -1 when it never does."""
    da = math.hypot(tip_ax - gx, tip_ay - gy)
    db = math.hypot(tip_bx - gx, tip_by - gy)
    vx, vy = tip_ax - pivot_x, tip_ay - pivot_y
    r_tip = math.hypot(vx, vy)
    # Every point of the arc is within half its length of an end: far from both, no hit.
    if min(da, db) >= success_radius + 0.5 * r_tip * abs(step):
        return -1.0
    best_t, best_d = 0.0, da
    if db < best_d:
        best_t, best_d = 1.0, db
    wx, wy = gx - pivot_x, gy - pivot_y
    phi = math.atan2(vx * wy - vy * wx, vx * wx + vy * wy)  # tip_a to goal about the pivot
    t = phi / step
    if 0.0 < t < 1.0:
        d = abs(math.hypot(wx, wy) - r_tip)
        if d < best_d:
            best_t, best_d = t, d
    if best_d < success_radius:
        return best_t
    return -1.0


@numba.njit(cache=True)
def _link_tables(lengths: np.ndarray, base_angle: float, q_first: np.ndarray, n0: int,
                 n1: int, h: float, centers: np.ndarray, radius_sum: float, cap: float
                 ) -> tuple:
    """Links 0 and 1 over the grid of joints 0 and 1 (link 0 depends on joint 0 only, link
    1 on joints 0 and 1): th0 (n0,) [rad], the elbow p1 (n0, 2) [m] and link 0's capped
    clearance c0 (n0,) [m]; th1, cos th1, sin th1 (n0, n1), the wrist p2 (n0, n1, 2) [m], its
    distance from the base r2 (n0, n1) [m] and link 1's capped clearance c1 (n0, n1) [m]."""
    L0, L1 = lengths[0], lengths[1]
    p1 = np.empty((n0, 2))
    c0 = np.empty(n0)
    th0 = np.empty(n0)
    for i0 in range(n0):
        th0[i0] = base_angle + q_first[0] + i0 * h
        p1[i0, 0], p1[i0, 1] = L0 * math.cos(th0[i0]), L0 * math.sin(th0[i0])
        best = cap
        for i in range(centers.shape[0]):
            d = _segment_point_distance(0.0, 0.0, p1[i0, 0], p1[i0, 1],
                                        centers[i, 0], centers[i, 1]) - radius_sum
            best = min(best, d)
        c0[i0] = best
    th1 = np.empty((n0, n1))
    cos1 = np.empty((n0, n1))
    sin1 = np.empty((n0, n1))
    p2 = np.empty((n0, n1, 2))
    r2 = np.empty((n0, n1))  # |p2|
    c1 = np.empty((n0, n1))
    for i0 in range(n0):
        for i1 in range(n1):
            th = th0[i0] + q_first[1] + i1 * h
            th1[i0, i1], cos1[i0, i1], sin1[i0, i1] = th, math.cos(th), math.sin(th)
            x, y = p1[i0, 0] + L1 * cos1[i0, i1], p1[i0, 1] + L1 * sin1[i0, i1]
            p2[i0, i1, 0], p2[i0, i1, 1], r2[i0, i1] = x, y, math.hypot(x, y)
            best = cap
            for i in range(centers.shape[0]):
                d = _segment_point_distance(p1[i0, 0], p1[i0, 1], x, y,
                                            centers[i, 0], centers[i, 1]) - radius_sum
                best = min(best, d)
            c1[i0, i1] = best
    return th0, p1, c0, th1, cos1, sin1, p2, r2, c1


@numba.njit(cache=True)
def _tip(p2: np.ndarray, cos1: np.ndarray, sin1: np.ndarray, cos_q2: np.ndarray,
         sin_q2: np.ndarray, L2: float, i0: int, i1: int, i2: int) -> tuple[float, float]:
    """The tip at grid node (i0, i1, i2) [m]: the wrist plus link 2 at th1 + q2, by the
    angle-sum formulas on the tabulated sines and cosines."""
    tx = p2[i0, i1, 0] + L2 * (cos1[i0, i1] * cos_q2[i2] - sin1[i0, i1] * sin_q2[i2])
    ty = p2[i0, i1, 1] + L2 * (sin1[i0, i1] * cos_q2[i2] + cos1[i0, i1] * sin_q2[i2])
    return tx, ty


@numba.njit(cache=True)
def _flood_fill(lengths: np.ndarray, base_angle: float, q_first: np.ndarray,
                n_steps: np.ndarray, start: np.ndarray, h: float, centers: np.ndarray,
                radius_sum: float, goals: np.ndarray, success_radius: float,
                tolerance: float, parent_dir: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int]:
    """Breadth-first flood fill of the certified free grid from the start node.

    Args:
        lengths: link lengths (3,) [m]; base_angle: world angle of the arm at q = 0 [rad].
        q_first: joint angles of grid index 0 on each joint, (3,) [rad].
        n_steps: grid nodes on each joint, (3,); node index (i0·n1 + i1)·n2 + i2.
        start: grid indices of the start pose, (3,).
        h: grid step [rad]; radius_sum: arm radius + obstacle radius [m].
        goals: (g, 2) [m]; success_radius [m]; tolerance: graze tolerance [m].
        parent_dir: (n_nodes,) int8, all ``_UNSEEN`` on entry; filled, for every reached
            node, with the direction it was entered by (2·joint, +1 if the joint
            decreased), -1 for the start.

    Returns:
        for each goal (g,): the reached node whose outgoing edge enters the goal region
        (-1 if none), that edge's direction (coded like ``parent_dir``) and the fraction of
        the edge at which the region is entered; then the number of reached nodes and of
        edges that needed bisection.
    """
    n0, n1, n2 = n_steps[0], n_steps[1], n_steps[2]
    n_nodes = n0 * n1 * n2
    L0, L1, L2 = lengths[0], lengths[1], lengths[2]
    # Stored clearances are capped: no single-edge test ever needs more than the longest
    # lever (the whole arm about joint 0) times one step.
    cap = (L0 + L1 + L2) * h
    n_goals = goals.shape[0]
    goal_gate = success_radius + cap
    end_node = np.full(n_goals, -1, dtype=np.int64)
    end_dir = np.full(n_goals, -1, dtype=np.int64)
    end_t = np.zeros(n_goals)

    # Link 0 depends on joint 0 only and link 1 on joints 0 and 1: tabulate them.
    th0, p1, c0, th1, cos1, sin1, p2, r2, c1 = _link_tables(
        lengths, base_angle, q_first, n0, n1, h, centers, radius_sum, cap)
    cos_steps = np.empty(n2)  # of i2·h
    sin_steps = np.empty(n2)
    cos_q2 = np.empty(n2)  # of the joint-2 angle
    sin_q2 = np.empty(n2)
    for i2 in range(n2):
        cos_steps[i2], sin_steps[i2] = math.cos(i2 * h), math.sin(i2 * h)
        cos_q2[i2] = math.cos(q_first[2] + i2 * h)
        sin_q2[i2] = math.sin(q_first[2] + i2 * h)
    # float32 and int32 halve the memory the flood fill walks through (it is memory-bound).
    c2 = np.empty(n_nodes, dtype=np.float32)
    column_done = np.zeros(n0 * n1, dtype=np.bool_)
    queue = np.empty(n_nodes, dtype=np.int32)

    # Bisection depth at which a stretch whose ends both keep `tolerance` of clearance
    # passes the edge test for the longest lever: rho·h / 2^depth < 2·tolerance.
    max_depth = 1
    while cap / (1 << max_depth) >= 2.0 * tolerance and max_depth < 60:
        max_depth += 1
    stack_t = np.empty((max_depth + 2, 2))
    stack_d = np.empty((max_depth + 2, 2, 3))
    stack_depth = np.empty(max_depth + 2, dtype=np.int64)
    near_work = np.empty((3, centers.shape[0]), dtype=np.int64)
    n_near_work = np.zeros(3, dtype=np.int64)
    q_work = np.empty(3)
    pts_work = np.empty((4, 2))

    s0, s1, s2 = start[0], start[1], start[2]
    col = s0 * n1 + s1
    _fill_column(c2, col * n2, n2, p2[s0, s1, 0], p2[s0, s1, 1], th1[s0, s1] + q_first[2],
                 h, L2, centers, radius_sum, cap, cos_steps, sin_steps)
    column_done[col] = True
    s = col * n2 + s2
    if not (c0[s0] > 0.0 and c1[s0, s1] > 0.0 and c2[s] > 0.0):
        return end_node, end_dir, end_t, 0, 0
    parent_dir[s] = -1
    queue[0] = s
    head, tail = 0, 1
    n_found, n_refined = 0, 0
    tx, ty = _tip(p2, cos1, sin1, cos_q2, sin_q2, L2, s0, s1, s2)
    for g in range(n_goals):
        if math.hypot(tx - goals[g, 0], ty - goals[g, 1]) < success_radius:
            end_node[g], end_dir[g], end_t[g] = s, 0, 0.0
            n_found += 1
    qa = np.empty(3)
    da = np.empty(3)
    db = np.empty(3)
    rho = np.zeros(3)
    index = np.empty(3, dtype=np.int64)
    strides = np.array([n1 * n2, n2, 1], dtype=np.int64)
    while head < tail and n_found < n_goals:
        u = queue[head]
        head += 1
        i0 = u // (n1 * n2)
        i1 = (u // n2) % n1
        i2 = u % n2
        qa[0], qa[1], qa[2] = q_first[0] + i0 * h, q_first[1] + i1 * h, q_first[2] + i2 * h
        p1x, p1y, p2x, p2y = p1[i0, 0], p1[i0, 1], p2[i0, i1, 0], p2[i0, i1, 1]
        tax, tay = _tip(p2, cos1, sin1, cos_q2, sin_q2, L2, i0, i1, i2)
        da[0], da[1], da[2] = c0[i0], c1[i0, i1], c2[u]
        # Levers about each joint (distances from the pivot do not change as it turns):
        # rho[joint][k] = largest distance of link k's points from joint `joint`.
        lever_00, lever_01 = L0, max(L0, r2[i0, i1])
        lever_02 = max(r2[i0, i1], math.hypot(tax, tay))
        lever_12 = max(L1, math.hypot(tax - p1x, tay - p1y))
        # Along any edge from u the tip stays within reach·h of its place at u: only goals
        # within success_radius of that disc need the arc test.
        near_goal = False
        for g in range(n_goals):
            if end_node[g] < 0:
                gx, gy = goals[g, 0] - tax, goals[g, 1] - tay
                if gx * gx + gy * gy < goal_gate * goal_gate:
                    near_goal = True
        for direction in range(6):
            joint = direction // 2
            sign = 1 - 2 * (direction % 2)
            index[0], index[1], index[2] = i0, i1, i2
            index[joint] += sign
            if index[joint] < 0 or index[joint] >= n_steps[joint]:
                continue
            v = u + sign * strides[joint]
            if parent_dir[v] != _UNSEEN:
                continue
            j0, j1, j2 = index[0], index[1], index[2]
            if not (c0[j0] > 0.0 and c1[j0, j1] > 0.0):
                continue
            col = j0 * n1 + j1
            if not column_done[col]:
                _fill_column(c2, col * n2, n2, p2[j0, j1, 0], p2[j0, j1, 1],
                             th1[j0, j1] + q_first[2], h, L2, centers, radius_sum, cap,
                             cos_steps, sin_steps)
                column_done[col] = True
            if not c2[v] > 0.0:
                continue
            db[0], db[1], db[2] = c0[j0], c1[j0, j1], c2[v]
            if joint == 0:
                rho[0], rho[1], rho[2] = lever_00, lever_01, lever_02
                pivot_x, pivot_y = 0.0, 0.0
            elif joint == 1:
                rho[0], rho[1], rho[2] = 0.0, L1, lever_12
                pivot_x, pivot_y = p1x, p1y
            else:
                rho[0], rho[1], rho[2] = 0.0, 0.0, L2
                pivot_x, pivot_y = p2x, p2y
            certified = True
            for k in range(joint, 3):
                if da[k] + db[k] <= rho[k] * h:
                    certified = False
            if not certified:
                n_refined += 1
                certified = _edge_refined(lengths, base_angle, qa, joint, sign * h, da, db,
                                          rho, centers, radius_sum, cap, max_depth,
                                          stack_t, stack_d, stack_depth, near_work,
                                          n_near_work, q_work, pts_work)
            if not certified:
                continue
            parent_dir[v] = direction
            queue[tail] = v
            tail += 1
            if not near_goal:
                continue
            # The goal region along this certified edge: the tip turns on an arc about the
            # pivot, from the tip at u to the tip at v.
            tbx, tby = _tip(p2, cos1, sin1, cos_q2, sin_q2, L2, j0, j1, j2)
            for g in range(n_goals):
                if end_node[g] >= 0:
                    continue
                t = _arc_goal_hit(pivot_x, pivot_y, tax, tay, tbx, tby, sign * h,
                                  goals[g, 0], goals[g, 1], success_radius)
                if t >= 0.0:
                    end_node[g], end_dir[g], end_t[g] = u, direction, t
                    n_found += 1
    return end_node, end_dir, end_t, tail, n_refined


# ---------------------------------------------------------------------------- API


def _require_three_joints(arm: PlanarArm) -> None:
    if arm.m != 3:
        raise ConfigError(
            "world.arm.link_lengths", arm.link_lengths.tolist(),
            f"the feasibility reference is a joint-grid search for 3-joint arms; this arm "
            f"has {arm.m} joints (a grid over more joints is too large, and no sampling "
            "planner is wired in)",
        )


def _grid(arm: PlanarArm, q_start: np.ndarray, h: float
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid anchored at the start: index 0 angles (3,) [rad], node counts (3,), start (3,)."""
    below = np.floor((q_start - arm.q_min) / h + 1e-9).astype(np.int64)
    above = np.floor((arm.q_max - q_start) / h + 1e-9).astype(np.int64)
    return q_start - below * h, below + above + 1, below


def check_feasibility_goals(
    arm: PlanarArm,
    q_start: np.ndarray,
    centers: np.ndarray,
    obstacle_radius: float,
    goals: np.ndarray,
    success_radius: float,
    *,
    resolution_deg: float = 1.5,
    graze_tolerance: float = 5e-5,
    with_path: bool = True,
) -> list[FeasibilityResult]:
    """Feasibility of several goals among the same obstacles, from one shared flood fill.

    Args:
        arm: a 3-joint arm (link lengths, capsule radius, joint limits).
        q_start: start pose, shape (3,) [rad]; must lie within the joint limits.
        centers: fixed obstacle centres, shape (n, 2) [m].
        obstacle_radius: radius of every obstacle [m].
        goals: shape (g, 2) [m].
        success_radius: the goal region is the open disc of this radius [m].
        resolution_deg: grid step on every joint [deg].
        graze_tolerance: edges that pass within this of an obstacle may be refused [m].
        with_path: also return each feasible goal's path.

    Returns:
        one :class:`FeasibilityResult` per goal, in order.

    Raises:
        ConfigError: for an arm that does not have 3 joints (key ``world.arm.link_lengths``),
            a start outside the limits or non-positive sizes.
    """
    _require_three_joints(arm)
    q_start = np.asarray(q_start, dtype=float).reshape(3)
    if not arm.within_limits(q_start):
        raise ConfigError("world.arm.q0_deg", np.degrees(q_start).tolist(),
                          "outside the joint limits")
    for key, value in (("resolution_deg", resolution_deg), ("graze_tolerance", graze_tolerance),
                       ("task.success_radius", success_radius),
                       ("world.obstacle_radius", obstacle_radius)):
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(key, value, "must be a positive number")
    centers = np.ascontiguousarray(np.asarray(centers, dtype=float).reshape(-1, 2))
    goals = np.ascontiguousarray(np.asarray(goals, dtype=float).reshape(-1, 2))
    h = math.radians(resolution_deg)
    q_first, n_steps, start = _grid(arm, q_start, h)
    n_nodes = int(np.prod(n_steps))
    t0 = time.perf_counter()
    parent_dir = np.full(n_nodes, _UNSEEN, dtype=np.int8)
    end_node, end_dir, end_t, n_reached, _ = _flood_fill(
        np.ascontiguousarray(arm.link_lengths), float(arm.base_angle), q_first, n_steps,
        start, h, centers, float(arm.radius + obstacle_radius), goals,
        float(success_radius), float(graze_tolerance), parent_dir,
    )
    seconds = time.perf_counter() - t0
    results = []
    for g in range(len(goals)):
        feasible = bool(end_node[g] >= 0)
        path = None
        if feasible and with_path:
            path = _path(int(end_node[g]), int(end_dir[g]), float(end_t[g]), parent_dir,
                         q_first, n_steps, h)
        results.append(FeasibilityResult(
            feasible=feasible, method=METHOD, resolution_deg=float(resolution_deg),
            graze_tolerance=float(graze_tolerance), n_nodes=n_nodes,
            n_reached=int(n_reached), seconds=seconds, path=path,
        ))
    return results


def _path(end_node: int, end_dir: int, end_t: float, parent_dir: np.ndarray,
          q_first: np.ndarray, n_steps: np.ndarray, h: float) -> np.ndarray:
    """Joint angles (n, 3) [rad] from the start to the goal configuration."""
    strides = np.array([n_steps[1] * n_steps[2], n_steps[2], 1])
    nodes = [end_node]
    while parent_dir[nodes[-1]] >= 0:
        d = int(parent_dir[nodes[-1]])
        sign = 1 - 2 * (d % 2)
        nodes.append(nodes[-1] - sign * int(strides[d // 2]))
    nodes.reverse()
    idx = np.array([[n // strides[0], (n // strides[1]) % n_steps[1], n % n_steps[2]]
                    for n in nodes])
    q = q_first + idx * h
    if end_t > 0.0:  # the goal region is entered part-way along the edge leaving end_node
        last = q[-1].copy()
        last[end_dir // 2] += (1 - 2 * (end_dir % 2)) * end_t * h
        q = np.vstack([q, last])
    return q


def check_feasibility(
    arm: PlanarArm,
    q_start: np.ndarray,
    centers: np.ndarray,
    obstacle_radius: float,
    goal: np.ndarray,
    success_radius: float,
    **kwargs: float | bool,
) -> FeasibilityResult:
    """Feasibility of one goal (2,) [m]; see :func:`check_feasibility_goals`."""
    return check_feasibility_goals(arm, q_start, centers, obstacle_radius,
                                   np.asarray(goal, dtype=float).reshape(1, 2),
                                   success_radius, **kwargs)[0]  # type: ignore[arg-type]


def layout_feasibility(
    arm: PlanarArm,
    q_start: np.ndarray,
    layout: Layout,
    success_radius: float,
    goals: np.ndarray | None = None,
    **kwargs: float | bool,
) -> list[FeasibilityResult]:
    """Feasibility of a :class:`~worlds.planar.clutter.Layout`'s goal (or of ``goals`` (g, 2)
    among its obstacles). Movable obstacles are ignored, as the original lab's planner
    ignored them: a movable layout is searched as an empty world."""
    centers = np.zeros((0, 2)) if layout.movable else layout.centers
    goal_points = layout.goal if goals is None else goals
    return check_feasibility_goals(arm, q_start, centers, layout.radius,
                                   np.asarray(goal_points, dtype=float).reshape(-1, 2),
                                   success_radius, **kwargs)  # type: ignore[arg-type]


def arm_clearances(arm: PlanarArm, q: np.ndarray, centers: np.ndarray,
                   obstacle_radius: float) -> np.ndarray:
    """Clearance of every link (distance from its segment to the nearest obstacle centre
    minus ``arm.radius + obstacle_radius``; negative when they overlap) for configurations
    q (n, 3) or (3,) [rad]; shape (n, 3) or (3,) [m]. The search's own collision check."""
    _require_three_joints(arm)
    q_arr = np.asarray(q, dtype=float)
    out = _clearances_many(np.ascontiguousarray(arm.link_lengths), float(arm.base_angle),
                           np.ascontiguousarray(q_arr.reshape(-1, 3)),
                           np.ascontiguousarray(np.asarray(centers, dtype=float).reshape(-1, 2)),
                           float(arm.radius + obstacle_radius))
    return out.reshape(q_arr.shape)
