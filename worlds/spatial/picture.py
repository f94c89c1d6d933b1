"""Pictures of a spatial trial: two projections (top, x–y; side, x–z) drawn to scale from
what the simulator holds (every collision shape of every body, where the simulator has it:
the arm's capsules with their radii, numbered by link, trunks and posts, leaves as their
boxes' outlines), the arm's start pose and its pose at the tick of the largest taxel force
from its model, that tick's taxels and forces, the goal and its success radius and the path
of the hand; beside them PyBullet's own image of the end (:mod:`worlds.spatial.animation`'s
oblique camera), where the leaves show their faces.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only; never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from clutterbench.figures import save_figure  # noqa: E402
from worlds.bullet import p  # noqa: E402
from worlds.record import TrialRecord  # noqa: E402
from worlds.spatial.arm import SpatialArm  # noqa: E402
from worlds.spatial.layout import SpaceLayout, arm_segments  # noqa: E402
from worlds.spatial.scene import SpatialScene  # noqa: E402

__all__ = ["simulator_shapes", "save_spatial_picture"]

_SCALE = 0.01  # force arrow length per newton [m/N], as in the animation
_CIRCLE = np.linspace(0.0, 2 * math.pi, 48)
_OBSTACLE = (0.5, 0.38, 0.28)  # trunks: the animation's colour
_POST = (0.65, 0.65, 0.6)  # posts: the animation's colour


def _rot(quat: tuple[float, ...]) -> np.ndarray:
    return np.array(p.getMatrixFromQuaternion(quat)).reshape(3, 3)


def simulator_shapes(cid: int) -> list[tuple[int, int, int, np.ndarray, np.ndarray, tuple]]:
    """Every collision shape in the client: (body, link, kind, centre (3,), rotation
    (3, 3), dimensions as PyBullet gives them), placed by the simulator's own state."""
    out = []
    for i in range(p.getNumBodies(physicsClientId=cid)):
        body = p.getBodyUniqueId(i, physicsClientId=cid)
        for link in range(-1, p.getNumJoints(body, physicsClientId=cid)):
            shapes = p.getCollisionShapeData(body, link, physicsClientId=cid)
            if not shapes:
                continue
            if link == -1:
                pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
            else:  # the shapes' frames are given relative to the link's inertial frame
                pos, orn = p.getLinkState(body, link, computeForwardKinematics=True,
                                          physicsClientId=cid)[:2]
            R = _rot(orn)
            for s in shapes:
                centre = np.asarray(pos) + R @ np.asarray(s[5])
                out.append((body, link, s[2], centre, R @ _rot(s[6]), s[3]))
    return out


def _stadium(a: np.ndarray, b: np.ndarray, r: float, n: int = 12) -> np.ndarray:
    """Outline (k, 2) of the 2-D projection of a capsule of radius ``r`` [m] on the
    projected axis a→b (2,): the segment's points within r (a rectangle between two
    half-discs)."""
    d = b - a
    ang = math.atan2(d[1], d[0]) if np.linalg.norm(d) > 1e-12 else 0.0
    half = np.linspace(-math.pi / 2, math.pi / 2, n)
    end_b = b + r * np.c_[np.cos(ang + half), np.sin(ang + half)]
    end_a = a + r * np.c_[np.cos(ang + math.pi + half), np.sin(ang + math.pi + half)]
    return np.vstack([end_b, end_a])


def _hull(pts: np.ndarray) -> np.ndarray:
    """Convex hull of 2-D points (monotone chain), in order, (k, 2)."""
    pts = np.unique(pts.round(9), axis=0)
    if len(pts) < 3:
        return pts

    def turn(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    def half(points: np.ndarray) -> list[np.ndarray]:
        h: list[np.ndarray] = []
        for q in points:
            while len(h) >= 2 and turn(h[-2], h[-1], q) <= 0:
                h.pop()
            h.append(q)
        return h

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _box(c: np.ndarray, R: np.ndarray, size: np.ndarray, axes: tuple[int, int]
         ) -> np.ndarray:
    """Outline (k, 2) of a box's projection (centre (3,), rotation (3, 3), full size (3,))."""
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                        for sz in (-1, 1)]) * (np.asarray(size) / 2)
    return _hull((c + corners @ R.T)[:, list(axes)])


@dataclass
class _View:
    """One projection: its axes, the two world axes it shows, and the drawn extent."""

    ax: plt.Axes
    axes: tuple[int, int]
    pts: list[np.ndarray]

    def outline(self, xy: np.ndarray, **kw: Any) -> None:
        self.ax.add_patch(Polygon(xy, closed=True, **kw))
        self.pts.append(xy)

    def fit(self, margin: float = 0.04) -> None:
        """Limits that hold everything drawn (nothing cut at an edge)."""
        pts = np.vstack(self.pts)
        lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
        self.ax.set_xlim(lo[0], hi[0])
        self.ax.set_ylim(lo[1], hi[1])


def _draw_scene(v: _View, shapes: list, scene: SpatialScene) -> None:
    """The simulator's obstacles, and the arm where it holds it, numbered by link."""
    i, j = v.axes
    for body, link, kind, c, R, dims in shapes:
        arm = body == scene.arm_id
        colour = _POST if body in scene.post_ids else _OBSTACLE
        if kind in (p.GEOM_CAPSULE, p.GEOM_CYLINDER):
            length, radius = dims[0], dims[1]
            half = 0.5 * length * R[:, 2]
            a, b = (c - half)[[i, j]], (c + half)[[i, j]]
            if kind == p.GEOM_CYLINDER and not arm:  # flat ends: a rectangle, or a disc
                xy = _box(c, R, np.array([2 * radius, 2 * radius, length]), v.axes)
                if abs(R[2, 2]) > 0.99 and v.axes == (0, 1):
                    xy = c[[i, j]] + radius * np.c_[np.cos(_CIRCLE), np.sin(_CIRCLE)]
            else:
                xy = _stadium(a, b, radius)
            v.outline(xy, facecolor="tab:blue" if arm else colour, alpha=0.55 if arm
                      else 0.9, lw=0, zorder=3 if arm else 1)
            if arm:
                m = (a + b) / 2
                v.ax.text(m[0], m[1], str(link), fontsize=7, ha="center", va="center",
                          zorder=6, color="k",
                          bbox={"boxstyle": "round,pad=0.1", "fc": "w", "ec": "none",
                                "alpha": 0.7})
        elif kind == p.GEOM_BOX:
            v.outline(_box(c, R, np.asarray(dims), v.axes), facecolor="tab:green",
                      edgecolor="darkgreen", alpha=0.45, lw=0.4, zorder=1)


def _draw_pose(v: _View, arm: SpatialArm, q: np.ndarray, **kw: Any) -> None:
    """The arm model's capsules at ``q``, each of its link's radius."""
    a, b = arm_segments(arm, q)
    radii = np.asarray(arm.radii)[np.linalg.norm(arm.segments, axis=1) > 1e-9]
    i, j = v.axes
    for s, e, r in zip(a, b, radii, strict=True):
        v.outline(_stadium(s[[i, j]], e[[i, j]], float(r)), **kw)


def _largest_tick(rec: TrialRecord) -> int | None:
    """The logged tick whose largest taxel reading is the trial's largest; None: no
    contact was read."""
    if rec.log is None:
        return None
    peaks = [float(c.force.max()) if len(c) else 0.0 for c in rec.log.contacts]
    return int(np.argmax(peaks)) if peaks and max(peaks) > 0 else None


def _obstacle_words(layout: SpaceLayout) -> str:
    """What the picture's obstacles are, for its caption: only those the world has."""
    words = []
    if len(layout.trunks):
        words.append(f"{len(layout.trunks)} trunk{'s' * (len(layout.trunks) != 1)} brown")
    if len(layout.anchors):
        words.append(f"{len(layout.anchors)} leaves green")
    if len(layout.posts):
        words.append(f"{len(layout.posts)} post{'s' * (len(layout.posts) != 1)} grey")
    return ", ".join(words) or "no obstacles"


def save_spatial_picture(path: str | Path, scene: SpatialScene, arm: SpatialArm,
                         layout: SpaceLayout, rec: TrialRecord, success_radius: float,
                         f_threshold: float, title: str = "") -> Path:
    """Write the picture of a spatial trial just run in ``scene``'s client: top and side
    projections of what the simulator holds at the end (the arm's capsules numbered by link,
    as the forces plot numbers them), the start pose, the pose at the tick of the largest
    taxel force with the taxels read then (coloured by force, arrows: the force on the arm),
    the hand's path and the goal; and PyBullet's own image of the end, where the leaves
    show their faces. ``title`` names the trial (controller, seed, threshold)."""
    from worlds.spatial.animation import ground_images, paint_scene, scene_cameras

    path = Path(path)
    shapes = simulator_shapes(scene.cid)
    goal = np.asarray(layout.goal, float)
    q0 = arm.params.q0 if layout.q_start is None else layout.q_start
    k = _largest_tick(rec)
    fig = plt.figure(figsize=(15.5, 5.6))
    grid = fig.add_gridspec(1, 3, width_ratios=[1, 1.25, 1.05], wspace=0.25)
    norm = Normalize(0.0, max(1.5 * f_threshold, rec.max_force, 1.0))
    cmap = plt.get_cmap("autumn_r")
    for n, ((i, j), name) in enumerate((((0, 1), "top (x–y)"), ((0, 2), "side (x–z)"))):
        v = _View(fig.add_subplot(grid[0, n]), (i, j), [])
        _draw_scene(v, shapes, scene)
        _draw_pose(v, arm, q0, facecolor="0.6", alpha=0.3, lw=0, zorder=2)
        if k is not None and rec.log is not None:
            _draw_pose(v, arm, rec.log.q[k], fill=False, edgecolor="tab:orange", lw=1.2,
                       zorder=4)
            c = rec.log.contacts[k]
            pt, f = np.asarray(c.point), -np.asarray(c.normal) * c.force[:, None] * _SCALE
            v.ax.quiver(pt[:, i] - f[:, i], pt[:, j] - f[:, j], f[:, i], f[:, j],
                        angles="xy", scale_units="xy", scale=1, color="k", width=0.003,
                        zorder=5)
            v.ax.scatter(pt[:, i], pt[:, j], c=c.force, cmap=cmap, norm=norm, s=12,
                         edgecolors="k", linewidths=0.3, zorder=5)
        v.outline(goal[[i, j]] + success_radius * np.c_[np.cos(_CIRCLE), np.sin(_CIRCLE)],
                  fill=False, edgecolor="tab:red", lw=1.2, zorder=5)
        v.ax.plot(goal[i], goal[j], "x", color="tab:red", zorder=5)
        if rec.log is not None and len(rec.log.x_ee):
            v.ax.plot(rec.log.x_ee[:, i], rec.log.x_ee[:, j], color="tab:orange", lw=0.8,
                      zorder=4)
        if j == 2:
            v.ax.axhline(float(p.getBasePositionAndOrientation(
                scene.ground_id, physicsClientId=scene.cid)[0][2]) if scene.ground_id >= 0
                else 0.0, color="0.5", lw=0.8)
        v.ax.set_aspect("equal")
        v.fit()
        v.ax.set_title(name, fontsize=10)
        v.ax.set_xlabel("xyz"[i] + " [m]")
        v.ax.set_ylabel("xyz"[j] + " [m]")
    fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=fig.axes[1], shrink=0.6,
                 pad=0.02, label="taxel force [N]")
    # The simulator's image of the end, by the animation's oblique camera.
    cams = scene_cameras(np.vstack([arm_segments(arm, q0)[0], goal[None]]), (480, 360))
    ground = ground_images(scene, cams[:1])[0]
    image = cams[0].render(scene.cid, ground)
    paint_scene(scene)
    ax = fig.add_subplot(grid[0, 2])
    ax.imshow(image)
    g, depth = cams[0].project(goal)
    ax.add_patch(Circle(tuple(g[0]), float(success_radius * cams[0].pixels_per_metre(depth)[0]),
                        fill=False, color="tab:red", lw=1.2))
    ax.set_axis_off()
    ax.set_title("the end, as PyBullet renders it (oblique)", fontsize=10)
    peak = ("" if k is None or rec.log is None else
            f"; largest taxel force at t = {rec.log.t[k]:.2f} s: that tick's pose outlined "
            f"orange, its taxels coloured by force, arrows the force on the arm "
            f"({_SCALE * 100:g} cm per N)")
    fig.suptitle((f"{title}\n" if title else "")
                 + f"{rec.outcome} in {rec.duration:.2f} s, {rec.final_distance * 100:.1f} cm "
                 f"from the goal; skin max {rec.max_force:.1f} N, ground truth max "
                 f"{rec.max_force_truth:.1f} N\n"
                 + textwrap.fill(f"(start pose grey, end blue with link numbers as in "
                                 f"forces.png{peak}; hand path orange, goal and its "
                                 f"{success_radius * 100:g} cm radius red; "
                                 f"{_obstacle_words(layout)}, as the simulator holds them)",
                                 170), fontsize=9)
    # Laid out by its gridspec (tight_layout does not take the colorbar's axes).
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.1, top=0.8)
    return save_figure(fig, path, 110, layout=False)
