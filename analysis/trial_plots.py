"""One trial's plots against time, from its dataset tables: joint angles with their
equilibrium angles, the hand's distance to the goal, and every taxel's force with the
threshold.

The tables are the dataset's (``trajectories`` and ``forces``, one trial's rows): read from
a store, or made by ``clutter-trial`` from a replay in the same format, so one code draws
both.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402
from matplotlib.ticker import FuncFormatter, LogLocator  # noqa: E402

from clutterbench.figures import save_figure  # noqa: E402

__all__ = ["save_trial_plots", "PLOT_FILES"]

#: The files :func:`save_trial_plots` writes, in its folder.
PLOT_FILES = ("joints.png", "distance.png", "forces.png")

_DPI = 110


def _stack(column: pa.ChunkedArray) -> np.ndarray:
    """A list column of equal-length lists as a (k, m) array."""
    rows = column.to_pylist()
    return np.array(rows, dtype=float).reshape(len(rows), -1)


def save_trial_plots(folder: str | Path, trajectory: pa.Table, forces: pa.Table, *,
                     control_dt: float, f_threshold: float, success_radius: float,
                     title: str) -> list[Path]:
    """Write :data:`PLOT_FILES` into ``folder``; returns their paths.

    Args:
        trajectory: the trial's rows of the ``trajectories`` table (k ticks).
        forces: its rows of the ``forces`` table, with their ``tick``, ``link`` and
            ``taxel`` (a store of forces version 1 has none: the force plot then says so).
        control_dt: the control period [s] (a force sample's time is tick · control_dt).
        f_threshold, success_radius: the task's [N] and [m], drawn as lines.
        title: the trial's one-line description, above every plot.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    t = trajectory["t"].to_numpy()
    q, q_eq = _stack(trajectory["q"]), _stack(trajectory["q_eq"])
    paths = []

    m = q.shape[1]
    fig, axes = plt.subplots(m, 1, figsize=(7, 1.6 * m + 0.8), sharex=True, squeeze=False)
    for j, ax in enumerate(axes[:, 0]):
        ax.plot(t, np.degrees(q[:, j]), color="tab:blue", lw=1.2, label="q")
        ax.plot(t, np.degrees(q_eq[:, j]), color="tab:orange", lw=1, ls="--", label="q_eq")
        ax.set_ylabel(f"joint {j} [deg]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=7)
    axes[0, 0].set_title(f"{title}\njoint angles q and equilibrium angles q_eq "
                         f"({len(t)} ticks)", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    paths.append(save_figure(fig, out / PLOT_FILES[0], _DPI))

    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(t, trajectory["goal_distance"].to_numpy() * 100, color="tab:green", lw=1.2)
    ax.axhline(success_radius * 100, color="k", ls="--", lw=0.8,
               label=f"success radius {success_radius * 100:g} cm")
    ax.set_yscale("log")
    # Plain numbers (4, 0.5, 20), not matplotlib's log labels (4×10^0): centimetres are
    # read, not counted in decades. Minor ticks at 2 and 5 of each decade, labelled only
    # where the axis spans under two decades (more would crowd it).
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_locator(LogLocator(base=10.0, subs=(2.0, 5.0)))

    def minor(v: float, _: object) -> str:
        low, high = ax.get_ylim()
        return f"{v:g}" if high / max(low, 1e-12) < 100.0 else ""

    ax.yaxis.set_minor_formatter(FuncFormatter(minor))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("hand to goal [cm]")
    ax.legend(loc="best", fontsize=7)
    ax.grid(alpha=0.3, which="both")
    ax.set_title(f"{title}\ndistance to the goal", fontsize=8)
    paths.append(save_figure(fig, out / PLOT_FILES[1], _DPI))

    fig, ax = plt.subplots(figsize=(7, 3.4))
    has_place = forces.num_rows and forces["taxel"].null_count == 0
    if has_place:
        tick = forces["tick"].to_numpy()
        taxel = forces["taxel"].to_numpy()
        link = forces["link"].to_numpy()
        f = forces["force"].to_numpy()
        colours = plt.get_cmap("tab10")
        for tx in np.unique(taxel):
            sel = taxel == tx
            # One line per taxel, broken where it stopped reading a contact.
            ticks, vals = tick[sel], f[sel].astype(float)
            gaps = np.flatnonzero(np.diff(ticks) > 1) + 1
            for a, b in zip(np.r_[0, gaps], np.r_[gaps, ticks.size], strict=True):
                ax.plot(ticks[a:b] * control_dt, vals[a:b], lw=0.8, marker="." if b - a < 3
                        else None, ms=2, color=colours(int(link[sel][0]) % 10))
        for lk in np.unique(link):
            ax.plot([], [], color=colours(int(lk) % 10), label=f"link {lk}")
        ax.set_title(f"{title}\nevery taxel's force ({forces.num_rows} samples on "
                     f"{np.unique(taxel).size} taxels; one line per taxel, coloured by link)",
                     fontsize=8)
    else:
        ax.text(0.5, 0.5, "no contact" if not forces.num_rows else
                "these samples were stored without their tick and taxel (forces version 1)",
                ha="center", va="center", transform=ax.transAxes, fontsize=9)
        ax.set_title(f"{title}\ntaxel forces", fontsize=8)
    ax.axhline(f_threshold, color="k", ls="--", lw=0.8, label=f"f_thr {f_threshold:g} N")
    ax.set_xlim(0, max(float(t[-1]) if t.size else 0.0, control_dt))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")
    ax.legend(loc="upper right", fontsize=7)
    ax.grid(alpha=0.3)
    paths.append(save_figure(fig, out / PLOT_FILES[2], _DPI))
    return paths
