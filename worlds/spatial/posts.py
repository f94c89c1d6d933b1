"""Posts (§8), a 3-D world kind: the paper's force–torque posts, placed against the arm.

Each post stands against a point of the arm in its start pose (``world.space.posts``), so
that "in contact mid-forearm on the right" is a line of config (conf/space/post_*.yaml,
multicontact_*.yaml) that names the arm's part (``forearm``: :mod:`worlds.spatial.parts`)
and so fits every arm that declares it; a seed perturbs the start pose and each post's
place along the arm. Arms other than DARCI hang their hands straight down and hold their
elbows high: a post beside a steep link takes its left and right from the link before it
(:func:`heading_links`), and one beside a high point rises above it (:func:`post_heights`).
The posts are vertical foam-covered rods on the ground: static cylinders whose cover is a
soft contact (``world.space.post_stiffness``, ``post_damping``). The goal is a fixed offset
from the hand in the unperturbed start pose. :data:`POSTS` is the kind as
:data:`worlds.spatial.spaces.SPACES` holds it.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from clutterbench.errors import ConfigError
from worlds.bullet import p, static_body
from worlds.params import WorldParams
from worlds.spatial.arm import SpatialArm
from worlds.spatial.layout import Bodies, SpaceLayout, arm_segments, column_gap, segment_points
from worlds.spatial.params import SpaceParams
from worlds.spatial.parts import NO_BODY, resolve_posts

__all__ = ["POSTS", "Posts", "make_post_layout", "check_posts", "arm_posts", "heading_links",
           "post_heights", "POST_DRAWS", "STEEP"]


def arm_posts(space: SpaceParams, arm: SpatialArm) -> list[list[Any]]:
    """``space.posts`` with the parts they name turned into the arm's links
    (:func:`worlds.spatial.parts.resolve_posts`); ConfigError naming ``world.space.posts``
    for a part the arm does not declare."""
    return resolve_posts(space.posts, arm.params.parts, np.linalg.norm(arm.segments, axis=1),
                         arm.params.name)


def check_posts(space: SpaceParams, arm: SpatialArm, prefix: str = "world.space") -> None:
    """Each post names a link of ``arm`` with a body (or a part the arm declares) and a
    fraction in [0, 1]; raises ConfigError naming ``<prefix>.posts``."""
    lengths = np.linalg.norm(arm.segments, axis=1)
    shown = [list(x) for x in space.posts]
    for post in resolve_posts(space.posts, arm.params.parts, lengths, arm.params.name, prefix):
        link, along = int(post[0]), float(post[1])
        if post[0] != link or not 0 <= link < arm.m or lengths[link] < NO_BODY:
            bodies = [i for i in range(arm.m) if lengths[i] >= NO_BODY]
            parts = ", ".join(sorted(arm.params.parts)) or "none declared"
            raise ConfigError(f"{prefix}.posts", shown,
                              f"link {post[0]} is not one of the arm's links with a body "
                              f"{bodies} (or name one of its parts, world.arm.parts: {parts})")
        if not 0.0 <= along <= 1.0:
            raise ConfigError(f"{prefix}.posts", shown,
                              f"'along' {along} is not a fraction of the link in [0, 1]")


#: Perturbations drawn for one post arrangement before giving up (a seed whose draws all
#: put a post into the arm).
POST_DRAWS = 100

#: A link whose horizontal extent is under this share of its length (within 30° of
#: vertical, as the iiwa's and the Panda's hands hang) has no horizontal direction to give
#: a post its left and right: its projection is short, and the start pose's perturbation
#: would swing it about.
STEEP = 0.5


def heading_links(posts: list[list[Any]], arm: SpatialArm, q: np.ndarray) -> list[int]:
    """For each (resolved) post, the link whose horizontal direction in pose ``q`` (the
    unperturbed start pose: one choice for every trial of an arrangement) gives the post its
    left, right and ahead: its own link, or, when that stands within 30° of vertical
    (:data:`STEEP`), the nearest link before it that does not.

    Raises:
        ConfigError: ``world.space.posts``: that link and every link before it stand
            within 30° of vertical.
    """
    pos, rot = arm.link_frames(q)
    out = []
    for i, post in enumerate(posts):
        li = int(post[0])
        for j in range(li, -1, -1):
            axis = rot[j] @ arm.segments[j]
            length = float(np.linalg.norm(axis))
            if length >= NO_BODY and float(np.hypot(*axis[:2])) >= STEEP * length:
                out.append(j)
                break
        else:
            raise ConfigError("world.space.posts", [list(x) for x in posts],
                              f"post {i} stands beside link {li}, which stands within 30° of "
                              "vertical in the start pose (world.arm.q0_deg), as every link "
                              "before it does: no horizontal direction gives its left and right")
    return out


def post_heights(posts: list[list[Any]], space: SpaceParams, arm: SpatialArm, q: np.ndarray
                 ) -> np.ndarray:
    """Each post's height above the ground, (n_p,) [m]: ``post_height``, or, where the point
    of the arm it stands beside lies higher in pose ``q`` (the unperturbed start pose: one
    height for every trial of an arrangement) than that less two of its link's radii, two
    radii above that point, so that the post stands beside it and not under it (the iiwa's and
    the Panda's elbows stand high; DARCI's points all lie under its posts' tops)."""
    pos, rot = arm.link_frames(q)
    heights = []
    for link, along, *_ in posts:
        li = int(link)
        z = float(pos[li][2] + along * (rot[li] @ arm.segments[li])[2])
        heights.append(max(float(space.post_height),
                           z - float(space.ground_z) + 2.0 * float(arm.radii[li])))
    return np.array(heights, dtype=float)


def _place_posts(posts: list[list[Any]], space: SpaceParams, arm: SpatialArm, q: np.ndarray,
                 shifts: np.ndarray, heading: list[int]) -> np.ndarray:
    """The posts' x–y centres against the arm in pose ``q``, each moved ``shifts[i]`` [m]
    along the horizontal direction of link ``heading[i]``, (n_p, 2) [m]."""
    pos, rot = arm.link_frames(q)
    centres = np.zeros((len(posts), 2))
    for i, (link, along, side, gap, ahead) in enumerate(posts):
        li = int(link)
        axis = rot[li] @ arm.segments[li]
        point = pos[li] + along * axis
        lead = axis if heading[i] == li else rot[heading[i]] @ arm.segments[heading[i]]
        u = lead[:2] / max(float(np.hypot(*lead[:2])), 1e-9)  # the link's heading in x–y
        left = np.array([-u[1], u[0]])  # ẑ × u
        # The link's own capsule radius (a URDF arm's link_radii; DARCI's are all one).
        centres[i] = (point[:2] + (ahead + shifts[i]) * u
                      + side * (float(arm.radii[li]) + space.post_radius + gap) * left)
    return centres


def _post_cut(posts: list[list[Any]], space: SpaceParams, arm: SpatialArm, q: np.ndarray,
              centres: np.ndarray, heights: np.ndarray) -> tuple[int, float] | None:
    """The first post that cuts into the arm in pose ``q`` and by how much [m], or None. A
    post may touch the link it stands beside (gap ≥ 0), or press in by −gap, but no more,
    and nowhere else: a misplaced post would start the trial pressed into the arm."""
    bodies = np.flatnonzero(np.linalg.norm(arm.segments, axis=1) > NO_BODY)
    pts = segment_points(*arm_segments(arm, q)).reshape(len(bodies), -1, 3)  # per link
    for i, post in enumerate(posts):
        top = space.ground_z + float(heights[i])
        # Link by link, each at its own capsule radius: with one radius for every link
        # (DARCI's) this refuses exactly the draws that one test over all points did.
        for k, link in enumerate(bodies):
            allowed = (float(arm.radii[link]) + space.post_radius + min(float(post[3]), 0.0)
                       - 0.005)
            gap = column_gap(centres[i], top, space.ground_z, pts[k])
            if gap < allowed:
                return i, allowed + 0.005 - gap
    return None


def make_post_layout(space: SpaceParams, arm: SpatialArm, seed: int) -> SpaceLayout:
    """The §8 arrangement of one trial: the start pose perturbed (uniform ±
    ``start_jitter_deg`` per joint, inside the limits), each post placed against it as
    ``space.posts`` says (the parts they name resolved, :func:`arm_posts`; heights
    :func:`post_heights`, directions :func:`heading_links`, both from the unperturbed pose)
    and shifted uniformly ± ``post_jitter`` along its link, drawn again while a post would
    cut into the arm (:data:`POST_DRAWS` at most); the goal is ``goal_offset`` from the
    hand in the unperturbed pose (the same for every trial).

    Raises:
        ConfigError: ``world.space.posts`` when no draw keeps every post out of the arm, or
            a part the arm does not declare.
    """
    posts = arm_posts(space, arm)
    rng = np.random.default_rng(seed)
    params = arm.params
    q0 = params.q0
    heading = heading_links(posts, arm, q0)
    heights = post_heights(posts, space, arm, q0)
    jitter = np.deg2rad(space.start_jitter_deg)
    lo, hi = arm.q_min, arm.q_max
    for _ in range(POST_DRAWS):
        q_start = np.clip(q0 + rng.uniform(-jitter, jitter, arm.m), lo, hi)
        shifts = rng.uniform(-space.post_jitter, space.post_jitter, len(posts))
        centres = _place_posts(posts, space, arm, q_start, shifts, heading)
        cut = _post_cut(posts, space, arm, q_start, centres, heights)
        if cut is None:
            break
    else:
        assert cut is not None
        i, depth = cut
        # Lowering post_height helps only a post standing at it: one the height rule raised
        # above a high point of the arm stays that high whatever post_height says.
        raised = heights[i] > float(space.post_height)
        fix = ("move it (the height rule raised it above the arm's point beside it, so "
               "world.space.post_height does not lower it) or perturb less" if raised else
               "lower world.space.post_height, move it or perturb less")
        raise ConfigError("world.space.posts", [list(x) for x in space.posts],
                          f"post {i} at {centres[i].round(3).tolist()} cuts into the arm in "
                          f"its start pose by {depth:.3f} m (in all {POST_DRAWS} draws of "
                          f"layout seed {seed}); {fix}")
    goal = arm.fk(q0) + np.asarray(space.goal_offset, dtype=float)
    none = np.zeros((0, 2))
    return SpaceLayout(trunks=none, anchors=none, stems=np.zeros(0), yaw=np.zeros(0),
                       goal=goal, posts=centres, q_start=q_start, post_heights=heights)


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
        """The posts in client ``cid``: static rods with a soft cover, one collision shape
        per height (DARCI's posts, all of one height, share one, as they always have)."""
        space = world.space
        rods: dict[float, int] = {}
        posts = []
        for (x, y), height in zip(layout.posts, layout.post_heights, strict=True):
            hp = float(height)
            if hp not in rods:
                rods[hp] = p.createCollisionShape(p.GEOM_CYLINDER,
                                                  radius=float(space.post_radius), height=hp,
                                                  physicsClientId=cid)
            posts.append(static_body(cid, rods[hp],
                                     [float(x), float(y), float(space.ground_z) + hp / 2],
                                     world.friction))
        for b in posts:  # the foam cover
            p.changeDynamics(b, -1, contactStiffness=float(space.post_stiffness),
                             contactDamping=float(space.post_damping), physicsClientId=cid)
        return Bodies(posts=tuple(posts))


#: The posts world kind.
POSTS = Posts()
