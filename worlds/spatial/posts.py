"""Posts (§8), a 3-D world kind: the paper's force–torque posts, placed against the arm.

Each post stands against a point of the arm in its start pose (``world.space.posts``), so
that "in contact mid-forearm on the right" is a line of config (conf/space/post_*.yaml,
multicontact_*.yaml); a seed perturbs the start pose and each post's place along the arm.
The posts are vertical foam-covered rods on the ground: static cylinders whose cover is a
soft contact (``world.space.post_stiffness``, ``post_damping``). The goal is a fixed offset
from the hand in the unperturbed start pose. :data:`POSTS` is the kind as
:data:`worlds.spatial.spaces.SPACES` holds it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from clutterbench.errors import ConfigError
from worlds.bullet import p, static_body
from worlds.params import WorldParams
from worlds.spatial.arm import SpatialArm
from worlds.spatial.layout import Bodies, SpaceLayout, arm_segments, column_gap, segment_points
from worlds.spatial.params import SpaceParams

__all__ = ["POSTS", "Posts", "make_post_layout", "check_posts", "POST_DRAWS"]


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
    pts = segment_points(*arm_segments(arm, q))
    for i, post in enumerate(space.posts):
        allowed = arm.radius + space.post_radius + min(float(post[3]), 0.0) - 0.005
        gap = column_gap(posts[i], space.ground_z + space.post_height, space.ground_z, pts)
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
    lo, hi = arm.q_min, arm.q_max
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


class Posts:
    """Posts against the arm (``world.space.kind=posts``): the §8 tests' worlds."""

    name = "posts"

    def obstacle_count(self, space: SpaceParams) -> int:
        """The posts."""
        return len(space.posts)

    def check(self, space: SpaceParams, arm: SpatialArm) -> None:
        """Posts named, each beside a link with a body, none cutting into the arm in the
        unperturbed start pose (a perturbed one is checked per trial), and the goal within
        the arm's reach."""
        if not space.posts:
            raise ConfigError("world.space.posts", [], "a world of kind 'posts' needs posts")
        check_posts(space, arm)
        make_post_layout(dataclasses.replace(space, start_jitter_deg=0.0, post_jitter=0.0),
                         arm, 0)
        goal = arm.fk(arm.params.q0) + np.asarray(space.goal_offset, dtype=float)
        if np.linalg.norm(goal - arm.shoulder) > arm.reach:
            raise ConfigError("world.space.goal_offset", list(space.goal_offset),
                              f"puts the goal {goal.round(3).tolist()} outside the "
                              f"arm's reach of {arm.reach:.3f} m")

    def layout(self, space: SpaceParams, arm: SpatialArm, seed: int) -> SpaceLayout:
        return make_post_layout(space, arm, seed)

    def build(self, cid: int, world: WorldParams, layout: SpaceLayout) -> Bodies:
        """The posts in client ``cid``: static rods with a soft cover."""
        space = world.space
        hp = float(space.post_height)
        rod = p.createCollisionShape(p.GEOM_CYLINDER, radius=float(space.post_radius),
                                     height=hp, physicsClientId=cid)
        posts = tuple(static_body(cid, rod, [float(x), float(y), float(space.ground_z) + hp / 2],
                                  world.friction) for x, y in layout.posts)
        for b in posts:  # the foam cover
            p.changeDynamics(b, -1, contactStiffness=float(space.post_stiffness),
                             contactDamping=float(space.post_damping), physicsClientId=cid)
        return Bodies(posts=posts)


#: The posts world kind.
POSTS = Posts()
