"""Animations of a planar trial (GIF or MP4): what the simulator held, tick by tick.

A :class:`FrameRecorder` is the trial loop's probe (:data:`worlds.trial.TickProbe`): at the
ticks it keeps it asks PyBullet where the arm's links are and where the obstacles are
(movable ones slide), and keeps the skin's contacts of that tick; at every tick it keeps
the largest taxel force, for the force strip beneath the scene. It only reads the
simulator, so a trial recorded this way is the trial run without it, bit for bit (checked
by the replay tests). :func:`save_animation` draws the frames with matplotlib and writes
them (the scene's background once, the moving parts per frame) through Pillow (``.gif``)
or the ffmpeg binary of imageio-ffmpeg (``.mp4``) (:func:`worlds.video.write_video`).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

import matplotlib

matplotlib.use("Agg")  # files only; never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.artist import Artist  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.collections import EllipseCollection, LineCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402
from matplotlib.text import Text  # noqa: E402

from controllers.base import Command, Observation  # noqa: E402
from worlds.bullet import p  # noqa: E402
from worlds.planar.scene import Scene  # noqa: E402
from worlds.video import VIDEO_SUFFIXES, write_video  # noqa: E402

__all__ = ["Frame", "FrameRecorder", "save_animation", "simulator_obstacles",
           "simulator_arm", "still_speedup", "ended_text", "VIDEO_SUFFIXES"]

_FORCE_SCALE = 0.01  # arrow length per newton [m/N], as in the trial picture

#: ``trial.rate=auto``: a frame is drawn when, since the last drawn frame, an arm point or
#: an obstacle has moved more than ``STILL_MOVE`` [m], the contact count has changed, or
#: the largest contact force has changed more than ``STILL_FORCE`` [N]; else it is skipped,
#: but never more than ``STILL_MOST`` − 1 in a row (a still stretch plays at ×``STILL_MOST``).
STILL_MOVE = 1e-3
STILL_FORCE = 0.5
STILL_MOST = 20


def simulator_arm(scene: Scene, lengths: np.ndarray) -> np.ndarray:
    """The arm's joint positions and its tip as the simulator holds them now, (m+1, 2) [m]:
    each link's frame origin (its joint), and the last one's end ``lengths[-1]`` along it."""
    states = p.getLinkStates(scene.arm_id, scene.joints, computeForwardKinematics=1,
                             physicsClientId=scene.cid)
    pts = [s[4][:2] for s in states]
    rot = np.array(p.getMatrixFromQuaternion(states[-1][5])).reshape(3, 3)
    tip = np.array(states[-1][4]) + rot @ np.array([float(lengths[-1]), 0.0, 0.0])
    return np.array([*pts, tip[:2]], dtype=float)


def simulator_obstacles(scene: Scene) -> np.ndarray:
    """Centres of every obstacle shape the simulator holds now, (n, 2) [m]: the shapes of
    the fixed compounds, or the sliding obstacles' positions."""
    moving = scene.obstacle_positions()
    if len(moving):
        return moving
    out = []
    for body in scene.obstacle_ids:
        base, _ = p.getBasePositionAndOrientation(body, physicsClientId=scene.cid)
        for shape in p.getCollisionShapeData(body, -1, physicsClientId=scene.cid):
            out.append((base[0] + shape[5][0], base[1] + shape[5][1]))
    return np.array(out, dtype=float).reshape(-1, 2)


@dataclass
class Frame:
    """One drawn tick: its time [s], the arm's points (m+1, 2) [m], the obstacle centres
    (n, 2) [m], and the taxels in contact: positions (c, 2) [m], outward normals (c, 2) and
    forces (c,) [N]."""

    t: float
    arm: np.ndarray
    obstacles: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    forces: np.ndarray


@dataclass
class FrameRecorder:
    """The trial loop's probe that keeps a frame every ``every`` ticks and every tick's
    largest taxel force.

    Args:
        lengths: the arm's link lengths, (m,) [m] (for its tip).
        every: ticks between frames (1: every tick).
    """

    lengths: np.ndarray
    every: int = 1
    frames: list[Frame] = field(default_factory=list)
    t: list[float] = field(default_factory=list)
    peak: list[float] = field(default_factory=list)
    _obstacles: np.ndarray | None = None

    def __call__(self, k: int, obs: Observation, cmd: Command, scene: Scene) -> None:
        c = obs.contacts
        self.t.append(obs.t)
        self.peak.append(float(c.force.max()) if len(c) else 0.0)
        if k % self.every:
            return
        if self._obstacles is None or not scene_is_fixed(scene):
            self._obstacles = simulator_obstacles(scene)
        self.frames.append(Frame(obs.t, simulator_arm(scene, self.lengths), self._obstacles,
                                 np.asarray(c.point)[:, :2], np.asarray(c.normal)[:, :2],
                                 np.asarray(c.force, dtype=float)))


def scene_is_fixed(scene: Scene) -> bool:
    """Whether the obstacles cannot move (static compounds)."""
    return not len(scene.obstacle_positions())


def _changed(a: Frame, b: Frame) -> bool:
    """Whether ``b`` differs from ``a`` beyond the still tolerances (see ``STILL_MOVE``)."""
    if len(a.forces) != len(b.forces) or a.obstacles.shape != b.obstacles.shape:
        return True
    peak = abs((a.forces.max() if len(a.forces) else 0.0)
               - (b.forces.max() if len(b.forces) else 0.0))
    moved = max(float(np.abs(a.arm - b.arm).max()),
                float(np.abs(a.obstacles - b.obstacles).max()) if a.obstacles.size else 0.0)
    return moved > STILL_MOVE or peak > STILL_FORCE


def still_speedup(frames: list[Frame]) -> list[tuple[int, int]]:
    """``trial.rate=auto``'s frames: (index into ``frames``, speed-up) of each one drawn.

    The first and the last frame are always drawn; a frame is drawn when it differs from
    the last drawn one beyond ``STILL_MOVE``/``STILL_FORCE``, or when ``STILL_MOST`` frames
    have passed since it. Its speed-up is the number of recorded frames it stands for
    (1 while something moves, up to ``STILL_MOST`` in a still stretch), so that a video
    second shows that many times the recorded pace of simulated time.
    """
    if not frames:
        return []
    kept = [(0, 1)]
    for i in range(1, len(frames)):
        last = kept[-1][0]
        if (i - last >= STILL_MOST or i == len(frames) - 1
                or _changed(frames[last], frames[i])):
            kept.append((i, i - last))
    return kept


def ended_text(outcome: str, duration: float) -> str:
    """How the trial ended, e.g. ``success at 12.30 s``, ``timeout after 100.00 s``."""
    return f"{outcome} {'at' if outcome == 'success' else 'after'} {duration:.2f} s"


def _arrows(f: Frame) -> np.ndarray:
    """Line segments (c, 2, 2) of the contact forces: from outside the arm to the taxel,
    along −n̂ (the force on the arm), ``_FORCE_SCALE`` m per N."""
    tail = f.points + f.normals * f.forces[:, None] * _FORCE_SCALE
    return np.stack([tail, f.points], axis=1)


def save_animation(path: str | Path, rec: FrameRecorder, *, goal: np.ndarray,
                   success_radius: float, obstacle_radius: float,
                   f_threshold: float, outcome: str, duration: float, title: str = "",
                   rate: float | None = 1.0, fps: float = 25) -> Path:
    """Write the recorded frames as a video: the scene (obstacles, goal and its success
    radius, the arm, contact forces as arrows) with a legend for each, how the trial ended
    (in every frame: the video is written after the trial), the largest taxel force
    against time beneath it (with the threshold and a cursor), and the time, above the
    force strip, clear of the scene.

    Args:
        path: ``.gif`` or ``.mp4``.
        rate: simulated seconds per second of video (the frames were kept at this pace);
            None: ``trial.rate=auto``, the frames kept at ×1 and still stretches sped up
            (:func:`still_speedup`), each frame's label saying its speed-up.
        fps: frames per second of the video.
    """
    out = Path(path)
    if out.suffix not in VIDEO_SUFFIXES:
        raise ValueError(f"{out}: write one of {VIDEO_SUFFIXES}")
    fig, draw = _figure(rec, goal=goal, success_radius=success_radius,
                        obstacle_radius=obstacle_radius, f_threshold=f_threshold,
                        outcome=outcome, duration=duration, title=title, rate=rate)
    canvas = cast(FigureCanvasAgg, fig.canvas)  # the Agg backend, chosen above
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    width, height = canvas.get_width_height()

    def images() -> Iterator[np.ndarray]:
        for i in range(draw.n):
            canvas.restore_region(background)
            for a in draw(i):
                fig.draw_artist(a)
            yield np.asarray(canvas.buffer_rgba())[:, :, :3].copy()

    try:
        write_video(out, images(), (width, height), fps)
    finally:
        plt.close(fig)
    return out


@dataclass
class _Draw:
    """Sets the animated artists to the ``i``-th drawn frame and returns them."""

    frames: list[Frame]
    kept: list[tuple[int, int]]
    rate: float | None
    obstacles: EllipseCollection
    links: Line2D
    joints: Line2D
    forces: LineCollection
    clock: Text
    cursor: Line2D

    @property
    def n(self) -> int:
        return len(self.kept)

    def __call__(self, i: int) -> list[Artist]:
        j, speedup = self.kept[i]
        f = self.frames[j]
        self.obstacles.set_offsets(f.obstacles)
        self.links.set_data(f.arm[:, 0], f.arm[:, 1])
        self.joints.set_data(f.arm[:, 0], f.arm[:, 1])
        self.forces.set_segments(list(_arrows(f)))
        pace = f"×{self.rate:g}" if self.rate is not None else (
            f"auto: ×{speedup}" + (", still" if speedup > 1 else ""))
        self.clock.set_text(f"t = {f.t:6.2f} s ({pace})")
        self.cursor.set_xdata([f.t, f.t])
        return [self.obstacles, self.links, self.joints, self.forces, self.clock,
                self.cursor]


def _figure(rec: FrameRecorder, *, goal: np.ndarray, success_radius: float,
            obstacle_radius: float, f_threshold: float, outcome: str, duration: float,
            title: str, rate: float | None) -> tuple[Figure, _Draw]:
    """The animation's figure, its static parts drawn, and the per-frame drawer (apart
    from :func:`save_animation` so that tests can look at the artists before any video)."""
    frames = rec.frames
    # Constrained layout makes room for the legend outside the axes, beneath them.
    fig, (ax, strip) = plt.subplots(2, 1, figsize=(6, 8.0), height_ratios=[4.6, 1.2],
                                    layout="constrained")
    ax.set_aspect("equal")
    ax.set_xlim(-0.3, 0.9)
    ax.set_ylim(-0.65, 0.65)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    # The trial has ended when the video is written: its ending is in every frame.
    ended = f"trial: {ended_text(outcome, duration)}"
    ax.set_title(f"{title}\n{ended}" if title else ended, fontsize=9)
    ax.add_patch(Circle((float(goal[0]), float(goal[1])), success_radius, color="c",
                        alpha=0.4, lw=0, label=f"goal ({success_radius * 100:g} cm)"))
    # Discs of the obstacles' radius in data units, whose centres can move (sliding ones).
    d = 2 * obstacle_radius
    obstacles = EllipseCollection(d, d, 0.0, units="xy", offsets=frames[0].obstacles,
                                  offset_transform=ax.transData, facecolors="tab:red",
                                  alpha=0.8, lw=0)
    ax.add_collection(obstacles)
    (links,) = ax.plot([], [], "-", color="tab:blue", lw=6, alpha=0.35,
                       solid_capstyle="round")
    (joints,) = ax.plot([], [], "o-", color="tab:blue", lw=1.5, ms=3, label="arm")
    forces = LineCollection([], colors="tab:red", lw=1.5)
    ax.add_collection(forces)
    t, peak = np.asarray(rec.t), np.asarray(rec.peak)
    strip.plot(t, peak, color="tab:red", lw=1)
    strip.axhline(f_threshold, color="k", ls="--", lw=0.8, label=f"f_thr {f_threshold:g} N")
    strip.set_xlim(0, max(duration, t[-1] if t.size else 0.0, 1e-3))
    strip.set_ylim(0, max(1.0, 1.1 * float(peak.max()) if peak.size else 1.0,
                          1.2 * f_threshold))
    strip.set_xlabel("time [s]")
    strip.set_ylabel("largest taxel\nforce [N]", fontsize=8)
    # One legend for both axes, beneath them: inside the scene it would cover obstacles.
    # The collections draw no legend entry of their own: proxies of the same look.
    handles, labels = ax.get_legend_handles_labels()
    handles += [Line2D([], [], ls="", marker="o", ms=7, color="tab:red", alpha=0.8),
                Line2D([], [], color="tab:red", lw=1.5)]
    labels += [f"obstacle ({obstacle_radius * 100:g} cm)",
               f"taxel force ({_FORCE_SCALE * 100:g} cm per N)"]
    more, extra = strip.get_legend_handles_labels()
    fig.legend(handles + more, labels + extra, loc="outside lower center", ncol=3,
               fontsize=7, frameon=False)
    cursor = strip.axvline(0.0, color="0.4", lw=0.8)
    # The time, as the force strip's title: outside the scene, over no obstacle. Its
    # widest text is set for the layout, then replaced frame by frame.
    clock = strip.set_title("t = 000.00 s (auto: ×20, still)", loc="left", fontsize=9)
    kept = still_speedup(frames) if rate is None else [(i, 1) for i in range(len(frames))]
    draw = _Draw(frames, kept, rate, obstacles, links, joints, forces, clock, cursor)
    for a in draw(0):  # drawn per frame over a background drawn once (blitting)
        a.set_animated(True)
    return fig, draw
