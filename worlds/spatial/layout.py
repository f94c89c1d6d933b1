"""What every 3-D world's layout is, and the geometry of the arm that placing one needs.

A layout (:class:`SpaceLayout`) is what a seed makes of a world kind's parameters
(:mod:`worlds.spatial.spaces`: foliage, posts); :class:`Bodies` is what the simulator then
holds of it (:meth:`worlds.spatial.scene.SpatialScene.build_world`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from worlds.spatial.arm import SpatialArm

__all__ = ["SpaceLayout", "Bodies", "arm_segments", "segment_points", "column_gap"]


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
        post_heights: each post's height above the ground, (n_p,) [m].
    """

    trunks: np.ndarray
    anchors: np.ndarray
    stems: np.ndarray
    yaw: np.ndarray
    goal: np.ndarray
    posts: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    q_start: np.ndarray | None = None
    post_heights: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass(frozen=True)
class Bodies:
    """A layout's obstacles as the simulator holds them: body ids of the trunks, of the leaf
    multibodies (leaf i in ``leaves[i // LEAVES_PER_BODY]``, :mod:`worlds.spatial.foliage`) and
    of the posts; a world kind builds those it has."""

    trunks: tuple[int, ...] = ()
    leaves: tuple[int, ...] = ()
    posts: tuple[int, ...] = ()


def arm_segments(arm: SpatialArm, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The arm's body axes at pose q in the world: segment starts and ends, (s, 3) [m]."""
    pos, rot = arm.link_frames(q)
    keep = np.linalg.norm(arm.segments, axis=1) > 1e-9
    ends = pos + np.einsum("lij,lj->li", rot, arm.segments)
    return pos[keep], ends[keep]


def segment_points(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """41 points along each segment a→b (a, b: (s, 3)), (41 s, 3) [m]: dense enough (under
    1 cm apart on the arm's links) for the clearance test."""
    ts = np.linspace(0.0, 1.0, 41)
    return (a[:, None, :] + ts[None, :, None] * (b - a)[:, None, :]).reshape(-1, 3)


def column_gap(c: np.ndarray, top: float, ground: float, pts: np.ndarray) -> float:
    """Distance from the vertical segment at x–y ``c`` (from ``ground`` to ``top``, sampled
    every 5 mm) to the nearest of the points ``pts`` (k, 3) [m]."""
    zs = np.linspace(ground, top, max(2, int((top - ground) / 0.005)))
    col = np.column_stack([np.full_like(zs, c[0]), np.full_like(zs, c[1]), zs])
    return float(np.min(np.linalg.norm(col[:, None, :] - pts[None, :, :], axis=-1)))
