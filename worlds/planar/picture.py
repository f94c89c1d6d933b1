"""Pictures of a world and of a trial in the manner of the paper's Fig. 5 (matplotlib, PNG)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from clutterbench.figures import save_figure  # noqa: E402
from controllers.base import Contacts  # noqa: E402
from worlds.planar.arm import PlanarArm  # noqa: E402
from worlds.planar.clutter import Layout  # noqa: E402
from worlds.planar.taxels import TaxelSkin  # noqa: E402
from worlds.record import TrialRecord  # noqa: E402

__all__ = ["draw_world", "save_trial_picture", "trial_picture_figure"]

_FORCE_SCALE = 0.01  # arrow length per newton [m/N]


def _capsule(ax: plt.Axes, a: np.ndarray, b: np.ndarray, r: float, **kw) -> None:
    """A link drawn to scale: a rectangle of half-width r between two discs."""
    u = (b - a) / max(np.linalg.norm(b - a), 1e-12)
    n = np.array([-u[1], u[0]]) * r
    ax.add_patch(Polygon([a + n, b + n, b - n, a - n], lw=0, **kw))
    for c in (a, b):
        ax.add_patch(Circle((float(c[0]), float(c[1])), r, lw=0, **kw))


def draw_world(
    ax: plt.Axes,
    arm: PlanarArm,
    layout: Layout,
    q: np.ndarray,
    *,
    contacts: Contacts | None = None,
    skin: TaxelSkin | None = None,
    path: np.ndarray | None = None,
    obstacles: np.ndarray | None = None,
    alpha: float = 1.0,
    color: str = "tab:blue",
    label: str | None = None,
    scenery: bool = True,
    success_radius: float = 0.02,
    skin_label: str | None = None,
) -> None:
    """Draw obstacles (red), the goal (cyan: its success radius [m] as a disc), the arm at
    ``q`` with its taxels (orange dots, which outline the arm; ``skin_label`` their legend
    entry), the normal taxel forces as red arrows and the end-effector path (grey)."""
    if scenery:
        centers = layout.centers if obstacles is None else obstacles
        for c in centers:
            ax.add_patch(Circle((float(c[0]), float(c[1])), layout.radius, color="tab:red",
                                alpha=0.8, lw=0))
        ax.add_patch(Circle((float(layout.goal[0]), float(layout.goal[1])), success_radius,
                            color="c", alpha=0.5, lw=0,
                            label=f"goal, {success_radius * 100:g} cm success radius"))
        ax.plot(*layout.goal, "c+", ms=8)
    if path is not None and len(path):
        ax.plot(path[:, 0], path[:, 1], color="0.5", lw=1, label="end-effector path")
    P = arm.joint_positions(q)
    for a, b in zip(P[:-1], P[1:], strict=True):
        _capsule(ax, a, b, arm.radius, color=color, alpha=0.25 * alpha)
    ax.plot(P[:, 0], P[:, 1], "o-", color=color, lw=1.5, ms=3, alpha=alpha, label=label)
    if skin is not None:
        pos, _ = skin.frames(arm, q)
        ax.plot(pos[:, 0], pos[:, 1], ".", color="tab:orange", ms=1.5, alpha=alpha,
                label=skin_label)
    if contacts is not None and len(contacts):
        f = -contacts.force[:, None] * contacts.normal * _FORCE_SCALE
        ax.quiver(contacts.point[:, 0] - f[:, 0], contacts.point[:, 1] - f[:, 1],
                  f[:, 0], f[:, 1], angles="xy", scale_units="xy", scale=1,
                  color="tab:red", width=0.004)
    ax.set_aspect("equal")
    ax.set_xlim(-0.3, 0.9)
    ax.set_ylim(-0.65, 0.65)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def save_trial_picture(
    path: str | Path,
    arm: PlanarArm,
    layout: Layout,
    record: TrialRecord,
    *,
    q0: np.ndarray,
    skin: TaxelSkin | None = None,
    title: str = "",
    success_radius: float = 0.02,
) -> Path:
    """A PNG of one trial: start pose (faint), final pose, path, and the contact forces of
    the tick with the largest force. Needs a record made with ``log=True``.

    Args:
        title: the trial's description (controller, clutter, threshold, trial), the first
            line of the title; the second says how it ended.
        success_radius: the task's [m], drawn round the goal.
    """
    fig = trial_picture_figure(arm, layout, record, q0=q0, skin=skin, title=title,
                               success_radius=success_radius)
    return save_figure(fig, path, 120)


def trial_picture_figure(
    arm: PlanarArm,
    layout: Layout,
    record: TrialRecord,
    *,
    q0: np.ndarray,
    skin: TaxelSkin | None = None,
    title: str = "",
    success_radius: float = 0.02,
) -> Figure:
    """:func:`save_trial_picture`'s figure, not yet saved (tests read its artists)."""
    if record.log is None:
        raise ValueError("save_trial_picture needs a TrialRecord made with log=True")
    lg = record.log
    fig, ax = plt.subplots(figsize=(6.4, 7.8))  # the legend's three rows beneath
    draw_world(ax, arm, layout, q0, alpha=0.4, color="0.5", label="start",
               success_radius=success_radius)
    k_end = len(lg.t) - 1
    forces = [c.force.max() if len(c) else 0.0 for c in lg.contacts]
    k_peak = int(np.argmax(forces)) if forces and max(forces) > 0 else k_end
    if k_end != k_peak:
        draw_world(ax, arm, layout, lg.q[k_end], color="tab:green", label="end",
                   scenery=False)
    peak = f"largest force (t = {lg.t[k_peak]:.2f} s)" if k_end != k_peak else "end"
    draw_world(ax, arm, layout, lg.q[k_peak], contacts=lg.contacts[k_peak], skin=skin,
               path=lg.x_ee, scenery=False, label=peak,
               skin_label="taxels (orange outline)")
    # Every drawn kind of thing has an entry: the patches and the quiver draw none of their
    # own, so proxies of the same look stand for the obstacles and the force arrows.
    handles, labels = ax.get_legend_handles_labels()
    handles += [Line2D([], [], ls="", marker="o", ms=7, color="tab:red", alpha=0.8),
                Line2D([], [], color="tab:red", lw=1.5, marker=">", markevery=[-1], ms=5)]
    labels += [f"obstacle ({layout.radius * 100:g} cm radius)",
               f"taxel forces ({_FORCE_SCALE * 100:g} cm per N)"]
    # Below the axes, where it covers no obstacle.
    legend = ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.08),
                       ncol=3, fontsize=7, frameon=False)
    for h in legend.legend_handles:  # the taxels' 1.5 pt dots, made visible in the legend
        if isinstance(h, Line2D) and h.get_marker() == ".":
            h.set_markersize(6)
    ended = (f"{record.outcome} after {record.duration:.2f} s, {record.final_distance * 100:.1f}"
             f" cm from the goal; max force {record.max_force:.1f} N (red arrows: taxel "
             f"forces, {_FORCE_SCALE * 100:g} cm per N)")
    ax.set_title(f"{title}\n{ended}" if title else ended, fontsize=8, wrap=True)
    return fig
