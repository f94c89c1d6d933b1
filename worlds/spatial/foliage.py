"""Seeded 3-D worlds for a spatial arm: foliage (§7.1, §7.3) or posts (§8).

Foliage (``world.space.kind=foliage``): trunks are vertical cylinders standing on the
ground; each leaf is a thin box on a stem rising from an anchor on the ground, free to tip
about two horizontal axes against torsional springs (:mod:`worlds.spatial.scene` builds
them). Placement is rejection sampling with a fixed budget: trunk and anchor centres at
least ``spacing`` apart in x–y, every obstacle clear of the goal and of the arm in its start
pose.

Posts (``kind=posts``): the paper's force–torque posts, each placed against a point of the
arm in its start pose (``world.space.posts``), so that "in contact mid-forearm on the right"
is a line of config; a seed perturbs the start pose and each post's place along the arm.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from clutterbench.errors import ConfigError, PlacementError
from worlds.spatial.arm import SpatialArm
from worlds.spatial.params import SpaceParams

__all__ = ["SpaceLayout", "make_space_layout", "make_foliage_layout", "make_post_layout",
           "sample_space_goal", "arm_segments", "check_posts"]


@dataclass(frozen=True)
class SpaceLayout:
    """One 3-D environment.

    Attributes:
        trunks: trunk axes' x–y positions, (n_t, 2) [m].
        anchors: leaf anchors' x–y positions on the ground, (n_l, 2) [m].
        stems: each leaf's stem length, (n_l,) [m].
        yaw: each leaf's orientation about z, (n_l,) [rad].
        goal: the goal, (3,) [m].
        posts: posts' x–y positions, (n_p, 2) [m].
        q_start: the arm's start pose, (m,) [rad]; None: the arm's ``q0``.
    """

    trunks: np.ndarray
    anchors: np.ndarray
    stems: np.ndarray
    yaw: np.ndarray
    goal: np.ndarray
    posts: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    q_start: np.ndarray | None = None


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
    """The environment of one trial from one seed, of the world's kind (foliage or posts)."""
    if space.kind == "posts":
        return make_post_layout(space, arm, seed)
    return make_foliage_layout(space, arm, seed)


def check_posts(space: SpaceParams, arm: SpatialArm, prefix: str = "world.space") -> None:
    """Each post names a link of ``arm`` with a body and a fraction in [0, 1]; raises
    ConfigError naming ``<prefix>.posts``."""
    lengths = np.linalg.norm(arm.segments, axis=1)
    for post in space.posts:
        link, along = int(post[0]), float(post[1])
        if post[0] != link or not 0 <= link < arm.m or lengths[link] < 1e-9:
            bodies = [i for i in range(arm.m) if lengths[i] >= 1e-9]
            raise ConfigError(f"{prefix}.posts", [list(x) for x in space.posts],
                              f"link {post[0]} is not one of the arm's links with a body "
                              f"{bodies}")
        if not 0.0 <= along <= 1.0:
            raise ConfigError(f"{prefix}.posts", [list(x) for x in space.posts],
                              f"'along' {along} is not a fraction of the link in [0, 1]")


#: Perturbations drawn for one post arrangement before giving up (a seed whose draws all
#: put a post into the arm).
POST_DRAWS = 100


def _place_posts(space: SpaceParams, arm: SpatialArm, q: np.ndarray, shifts: np.ndarray
                 ) -> np.ndarray:
    """The posts' x–y centres against the arm in pose ``q``, each moved ``shifts[i]`` [m]
    along its link's heading, (n_p, 2) [m]."""
    pos, rot = arm.link_frames(q)
    posts = np.zeros((len(space.posts), 2))
    for i, (link, along, side, gap, ahead) in enumerate(space.posts):
        li = int(link)
        axis = rot[li] @ arm.segments[li]
        point = pos[li] + along * axis
        u = axis[:2] / max(float(np.hypot(*axis[:2])), 1e-9)  # the link's heading in x–y
        left = np.array([-u[1], u[0]])  # ẑ × u
        posts[i] = (point[:2] + (ahead + shifts[i]) * u
                    + side * (arm.radius + space.post_radius + gap) * left)
    return posts


def _post_cut(space: SpaceParams, arm: SpatialArm, q: np.ndarray, posts: np.ndarray
              ) -> tuple[int, float] | None:
    """The first post that cuts into the arm in pose ``q`` and by how much [m], or None. A
    post may touch the link it stands beside (gap ≥ 0), or press in by −gap, but no more,
    and nowhere else: a misplaced post would start the trial pressed into the arm."""
    pts = _segment_points(*arm_segments(arm, q))
    for i, post in enumerate(space.posts):
        allowed = arm.radius + space.post_radius + min(float(post[3]), 0.0) - 0.005
        gap = _column_gap(posts[i], space.ground_z + space.post_height, space.ground_z, pts)
        if gap < allowed:
            return i, allowed + 0.005 - gap
    return None


def make_post_layout(space: SpaceParams, arm: SpatialArm, seed: int) -> SpaceLayout:
    """The §8 arrangement of one trial: the start pose perturbed (uniform ±
    ``start_jitter_deg`` per joint, inside the limits), each post placed against it as
    ``space.posts`` says and shifted uniformly ± ``post_jitter`` along its link, drawn
    again while a post would cut into the arm (:data:`POST_DRAWS` at most); the goal is
    ``goal_offset`` from the hand in the unperturbed pose (the same for every trial).

    Raises:
        ConfigError: ``world.space.posts`` when no draw keeps every post out of the arm.
    """
    rng = np.random.default_rng(seed)
    params = arm.params
    q0 = params.q0
    jitter = np.deg2rad(space.start_jitter_deg)
    lo, hi = np.deg2rad(params.q_min_deg), np.deg2rad(params.q_max_deg)
    for _ in range(POST_DRAWS):
        q_start = np.clip(q0 + rng.uniform(-jitter, jitter, arm.m), lo, hi)
        shifts = rng.uniform(-space.post_jitter, space.post_jitter, len(space.posts))
        posts = _place_posts(space, arm, q_start, shifts)
        cut = _post_cut(space, arm, q_start, posts)
        if cut is None:
            break
    else:
        assert cut is not None
        i, depth = cut
        raise ConfigError("world.space.posts", [list(x) for x in space.posts],
                          f"post {i} at {posts[i].round(3).tolist()} cuts into the arm in "
                          f"its start pose by {depth:.3f} m (in all {POST_DRAWS} draws of "
                          f"layout seed {seed}); lower world.space.post_height, move it or "
                          "perturb less")
    goal = arm.fk(q0) + np.asarray(space.goal_offset, dtype=float)
    none = np.zeros((0, 2))
    return SpaceLayout(trunks=none, anchors=none, stems=np.zeros(0), yaw=np.zeros(0),
                       goal=goal, posts=posts, q_start=q_start)


def _cuts_into(c: np.ndarray, stem: float, placed: np.ndarray, stems: np.ndarray,
               space: SpaceParams, leaf_reach: float) -> bool:
    """Whether a leaf at x–y ``c`` on a stem of ``stem`` would start inside a trunk or
    another leaf (their footprints overlap and their heights differ by less than a leaf's
    thickness and 1 cm). Bodies that start interpenetrating are pushed apart by the
    simulator at the first step (and, within one leaf body, never collide at all)."""
    d = np.hypot(*(placed - c).T) if len(placed) else np.zeros(0)
    nt = min(space.n_trunks, len(placed))
    if np.any(d[:nt] < leaf_reach + space.trunk_radius + 0.005):
        return True
    near = d[nt:] < 2 * leaf_reach
    close = np.abs(stems[:len(placed) - nt] - stem) < space.leaf_size[2] + 0.01
    return bool(np.any(near & close))


def make_foliage_layout(space: SpaceParams, arm: SpatialArm, seed: int) -> SpaceLayout:
    """The foliage of one trial from one seed: the goal, then trunks and leaves.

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
        if not trunk and _cuts_into(c, stems[count - space.n_trunks], placed[:count],
                                    stems, space, leaf_reach):
            continue
        placed[count] = c
        count += 1
    return SpaceLayout(trunks=placed[:space.n_trunks], anchors=placed[space.n_trunks:],
                       stems=stems, yaw=rng.uniform(0, np.pi, space.n_leaves), goal=goal)
