"""Pictures of a spatial trial: two projections (top, x–y; side, x–z) drawn from what the
simulator holds (every collision shape of every body, where the simulator has it), the
arm's start pose from its model, the goal and its success radius, and the path of the hand.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from clutterbench.figures import save_figure  # noqa: E402
from worlds.bullet import p  # noqa: E402
from worlds.record import TrialRecord  # noqa: E402
from worlds.spatial.arm import SpatialArm  # noqa: E402
from worlds.spatial.layout import arm_segments  # noqa: E402

__all__ = ["simulator_shapes", "save_spatial_picture"]


def _rot(quat: tuple[float, ...]) -> np.ndarray:
    return np.array(p.getMatrixFromQuaternion(quat)).reshape(3, 3)


def simulator_shapes(cid: int) -> list[tuple[int, int, np.ndarray, np.ndarray, tuple]]:
    """Every collision shape in the client: (body, kind, centre (3,), rotation (3, 3),
    dimensions as PyBullet gives them), placed by the simulator's own state."""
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
                out.append((body, s[2], centre, R @ _rot(s[6]), s[3]))
    return out


def _draw(ax: plt.Axes, shapes: list, axes: tuple[int, int], arm_id: int) -> None:
    i, j = axes
    for body, kind, c, R, dims in shapes:
        if kind in (p.GEOM_CAPSULE, p.GEOM_CYLINDER):
            length, radius = dims[0], dims[1]
            half = 0.5 * length * R[:, 2]
            a, b = c - half, c + half
            if body != arm_id and abs(R[2, 2]) > 0.99 and (i, j) == (0, 1):
                ax.add_patch(Circle((c[i], c[j]), radius, color="0.35"))  # a trunk, seen down
            else:
                ax.plot([a[i], b[i]], [a[j], b[j]], solid_capstyle="round",
                        color="tab:blue" if body == arm_id else "0.35",
                        lw=5 if body == arm_id else 3)
        elif kind == p.GEOM_BOX:
            half_size = np.asarray(dims) / 2
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                                for sz in (-1, 1)]) * half_size
            w = c + corners @ R.T
            ax.fill(*_hull(w[:, [i, j]]).T, color="tab:green", alpha=0.5, lw=0)


def _hull(pts: np.ndarray) -> np.ndarray:
    """Convex hull of 2-D points (monotone chain), in order."""
    pts = np.unique(pts.round(9), axis=0)
    if len(pts) < 3:
        return pts

    def half(points: np.ndarray) -> list[np.ndarray]:
        h: list[np.ndarray] = []
        for q in points:
            while len(h) >= 2 and np.cross(h[-1] - h[-2], q - h[-2]) <= 0:
                h.pop()
            h.append(q)
        return h

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def save_spatial_picture(path: str | Path, cid: int, arm_id: int, arm: SpatialArm,
                         goal: np.ndarray, rec: TrialRecord, success_radius: float,
                         title: str = "") -> Path:
    """Write the picture of a spatial trial just run in client ``cid`` (its end state);
    ``title`` names the trial (controller, seed, threshold) above its outcome."""
    path = Path(path)
    shapes = simulator_shapes(cid)
    fig, axs = plt.subplots(1, 2, figsize=(11, 5.2))
    a0, b0 = arm_segments(arm, arm.params.q0)
    for ax, (i, j), name in ((axs[0], (0, 1), "top (x–y)"), (axs[1], (0, 2), "side (x–z)")):
        _draw(ax, shapes, (i, j), arm_id)
        for a, b in zip(a0, b0, strict=True):
            ax.plot([a[i], b[i]], [a[j], b[j]], color="0.75", lw=3, zorder=0)
        ax.add_patch(Circle((goal[i], goal[j]), success_radius, fill=False, color="tab:red"))
        ax.plot(goal[i], goal[j], "x", color="tab:red")
        if rec.log is not None and len(rec.log.x_ee):
            ax.plot(rec.log.x_ee[:, i], rec.log.x_ee[:, j], color="tab:orange", lw=1)
        ax.set_aspect("equal")
        ax.set_title(name)
        ax.set_xlabel("xyz"[i] + " [m]")
        ax.set_ylabel("xyz"[j] + " [m]")
    axs[1].axhline(0.0, color="0.5", lw=0.8)
    fig.suptitle((f"{title}\n" if title else "")
                 + f"{rec.outcome} in {rec.duration:.2f} s, {rec.final_distance * 100:.1f} cm "
                 f"from the goal; skin max {rec.max_force:.1f} N, ground truth max "
                 f"{rec.max_force_truth:.1f} N\n(start pose grey, end blue, hand path orange, "
                 f"goal and its {success_radius * 100:g} cm radius red; trunks grey, leaves "
                 "green, as the simulator holds them)", fontsize=9)
    return save_figure(fig, path, 110)
