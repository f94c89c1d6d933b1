"""Animations of a spatial trial (GIF or MP4), rendered headless by PyBullet itself.

A :class:`SpatialRecorder` is the trial loop's probe (:data:`worlds.trial.TickProbe`): at
the ticks it keeps, it asks the simulator for the joint positions of every body with
joints (the arm, the leaves on their stems) and the pose of every body whose base can
move, and keeps the skin's taxels in contact that tick; at every tick it keeps the largest
taxel force, for the force strip. It only reads the simulator, so a trial recorded this way
is the trial run without it, bit for bit.

:func:`save_spatial_animation` then puts the client back into each kept state (the trial
is over; the end state is put back afterwards) and renders two cameras with PyBullet's
CPU renderer, ``ER_TINY_RENDERER``: no GPU, no display, the simulator's own shapes where
the simulator holds them. Over the two images it draws what the simulator does not hold:
the goal and its success sphere, the taxels in contact coloured by their reading and the
force on the arm at each as an arrow; beneath, the largest taxel force against time with
f_thr and a cursor, and above, the time and the trial's outcome in every frame.

Why PyBullet's renderer and not matplotlib's 3-D axes: it draws the solid shapes (capsules,
leaves, trunks and posts) with depth, and costs about 10 ms per 320×240 image on an idle
core; matplotlib's mplot3d sorts polygons without a depth buffer (leaves drawn through the
arm) and is slower with a few hundred shapes.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import matplotlib

matplotlib.use("Agg")  # files only; never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from controllers.base import Command, Observation  # noqa: E402
from worlds.bullet import p  # noqa: E402
from worlds.spatial.scene import SpatialScene  # noqa: E402
from worlds.video import VIDEO_SUFFIXES, write_video  # noqa: E402

__all__ = ["Camera", "SimState", "Frame3D", "SpatialRecorder", "save_spatial_animation",
           "scene_cameras", "paint_scene", "ground_images", "FRAME_SIZE", "GOAL_RGB"]

#: Each camera's image, (width, height) [px].
FRAME_SIZE = (320, 240)
#: The goal's colour in the frames (tests look for it).
GOAL_RGB = (0.85, 0.0, 0.85)
_FORCE_SCALE = 0.01  # arrow length per newton [m/N], as in the planar animation
_FOV = 45.0  # vertical field of view [deg]
_COLOURS = {"arm": (0.25, 0.45, 0.9), "leaf": (0.3, 0.7, 0.25),
            "trunk": (0.5, 0.38, 0.28), "post": (0.65, 0.65, 0.6), "ground": (0.92, 0.9, 0.84)}


@dataclass(frozen=True)
class SimState:
    """What the simulator holds of the bodies that move: each body's joint positions
    {body: (n_j,) [rad]} and each movable base's pose {body: (position (3,) [m],
    quaternion (4,))}."""

    joints: dict[int, np.ndarray]
    bases: dict[int, tuple[np.ndarray, np.ndarray]]

    @staticmethod
    def read(cid: int, bodies: list[int], movable: list[int]) -> SimState:
        joints = {}
        for b in bodies:
            n = p.getNumJoints(b, physicsClientId=cid)
            states = p.getJointStates(b, list(range(n)), physicsClientId=cid)
            joints[b] = np.array([s[0] for s in states])
        bases = {}
        for b in movable:
            pos, orn = p.getBasePositionAndOrientation(b, physicsClientId=cid)
            bases[b] = (np.asarray(pos), np.asarray(orn))
        return SimState(joints, bases)

    def put(self, cid: int) -> None:
        """Put the client's bodies into this state (positions only: nothing is stepped)."""
        for b, q in self.joints.items():
            for j, qj in enumerate(q):
                p.resetJointState(b, j, float(qj), 0.0, physicsClientId=cid)
        for b, (pos, orn) in self.bases.items():
            p.resetBasePositionAndOrientation(b, pos.tolist(), orn.tolist(), physicsClientId=cid)


@dataclass
class Frame3D:
    """One kept tick: its time [s], the simulator's state, and the taxels in contact:
    positions (c, 3) [m], outward normals (c, 3) and readings (c,) [N]."""

    t: float
    state: SimState
    points: np.ndarray
    normals: np.ndarray
    forces: np.ndarray


def _moving_bodies(cid: int) -> tuple[list[int], list[int]]:
    """The bodies with joints, and the bodies whose base has mass (can slide)."""
    ids = [p.getBodyUniqueId(i, physicsClientId=cid)
           for i in range(p.getNumBodies(physicsClientId=cid))]
    jointed = [b for b in ids if p.getNumJoints(b, physicsClientId=cid) > 0]
    movable = [b for b in ids if p.getDynamicsInfo(b, -1, physicsClientId=cid)[0] > 0]
    return jointed, movable


@dataclass
class SpatialRecorder:
    """The trial loop's probe that keeps a frame every ``every`` ticks and every tick's
    largest taxel force; ``scene`` is the trial's (set at its first tick)."""

    every: int = 1
    frames: list[Frame3D] = field(default_factory=list)
    t: list[float] = field(default_factory=list)
    peak: list[float] = field(default_factory=list)
    scene: SpatialScene | None = None
    _bodies: tuple[list[int], list[int]] | None = None

    def __call__(self, k: int, obs: Observation, cmd: Command, scene: SpatialScene) -> None:
        c = obs.contacts
        self.t.append(obs.t)
        self.peak.append(float(c.force.max()) if len(c) else 0.0)
        if k % self.every:
            return
        if self._bodies is None:
            self.scene = scene
            self._bodies = _moving_bodies(scene.cid)
        self.frames.append(Frame3D(obs.t, SimState.read(scene.cid, *self._bodies),
                                   np.asarray(c.point, float).reshape(-1, 3),
                                   np.asarray(c.normal, float).reshape(-1, 3),
                                   np.asarray(c.force, float)))


@dataclass(frozen=True)
class Camera:
    """A pinhole camera as PyBullet takes it: view and projection matrices (4, 4), as
    row-major arrays (PyBullet's lists are column-major), and the image size [px]."""

    name: str
    view: np.ndarray
    proj: np.ndarray
    size: tuple[int, int] = FRAME_SIZE

    @staticmethod
    def looking_at(name: str, target: np.ndarray, distance: float, yaw: float,
                   pitch: float, size: tuple[int, int] = FRAME_SIZE) -> Camera:
        view = p.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=[float(v) for v in target], distance=float(distance),
            yaw=yaw, pitch=pitch, roll=0.0, upAxisIndex=2)
        proj = p.computeProjectionMatrixFOV(fov=_FOV, aspect=size[0] / size[1],
                                            nearVal=0.02, farVal=10.0)
        return Camera(name, np.array(view).reshape(4, 4).T, np.array(proj).reshape(4, 4).T,
                      size)

    def render(self, cid: int, under: np.ndarray | None = None) -> np.ndarray:
        """The simulator's image of the client now, (height, width, 3) uint8; where it
        shows nothing (depth at the far plane), ``under`` (the same shape) shows."""
        w, h = self.size
        _, _, rgba, depth, _ = p.getCameraImage(
            w, h, self.view.T.ravel().tolist(), self.proj.T.ravel().tolist(),
            renderer=p.ER_TINY_RENDERER, flags=p.ER_NO_SEGMENTATION_MASK,
            physicsClientId=cid)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, :, :3]
        if under is None:
            return rgb
        empty = np.asarray(depth, dtype=float).reshape(h, w) >= 1.0
        return np.where(empty[:, :, None], under, rgb)

    def project(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (n, 2) (x right, y down) and distances along the view axis
        (n,) [m] of world points (n, 3)."""
        pts = np.asarray(pts, float).reshape(-1, 3)
        eye = (self.view @ np.c_[pts, np.ones(len(pts))].T).T
        clip = (self.proj @ eye.T).T
        ndc = clip[:, :2] / clip[:, 3:4]
        w, h = self.size
        return np.c_[(ndc[:, 0] + 1) * w / 2, (1 - ndc[:, 1]) * h / 2], -eye[:, 2]

    def pixels_per_metre(self, depth: np.ndarray) -> np.ndarray:
        """How many pixels one metre across the view spans at ``depth`` (n,) [m]."""
        return self.size[1] / (2 * math.tan(math.radians(_FOV) / 2) * depth)


def scene_cameras(points: np.ndarray, size: tuple[int, int] = FRAME_SIZE) -> list[Camera]:
    """Two cameras of images ``size`` (width, height) [px] that hold ``points`` (n, 3) [m]
    (the arm's links and the goal): one from behind the arm's left shoulder, one looking
    down."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    target = (lo + hi) / 2
    extent = float(np.linalg.norm(hi - lo)) + 0.2
    distance = 0.6 * extent / math.tan(math.radians(_FOV) / 2)
    return [Camera.looking_at("oblique", target, distance, yaw=-60.0, pitch=-30.0, size=size),
            Camera.looking_at("top", target, distance, yaw=0.0, pitch=-89.0, size=size)]


def paint_scene(scene: SpatialScene, ground: bool = True, others: bool = True) -> None:
    """Colour the bodies' visual shapes by what they are (arm, leaves, trunks, posts,
    ground); a part left out (``ground``, ``others`` false) is made transparent, which the
    renderer skips. Colours are drawn, never simulated: the physics does not read them."""
    cid = scene.cid

    def paint(body: int, name: str, shown: bool) -> None:
        rgba = list(_COLOURS[name][:3]) + [1.0 if shown else 0.0]
        # The ground's checker texture off (-1): its plain colour, under the rest.
        extra = {"textureUniqueId": -1} if name == "ground" else {}
        for link in range(-1, p.getNumJoints(body, physicsClientId=cid)):
            p.changeVisualShape(body, link, rgbaColor=rgba, physicsClientId=cid, **extra)

    paint(scene.arm_id, "arm", others)
    for b in scene.leaf_ids:
        paint(b, "leaf", others)
    for b in scene.trunk_ids:
        paint(b, "trunk", others)
    for b in scene.post_ids:
        paint(b, "post", others)
    if scene.ground_id >= 0:
        paint(scene.ground_id, "ground", ground)


def ground_images(scene: SpatialScene, cams: list[Camera]) -> list[np.ndarray]:
    """Each camera's image of the ground alone, (height, width, 3) uint8: it does not move,
    and the renderer spends most of a frame on its plane (24 of 36 ms per 320×240 image,
    measured), so it is rendered once and shown where a frame shows nothing."""
    from PIL import Image, ImageDraw

    paint_scene(scene, ground=True, others=False)
    images = [cam.render(scene.cid) for cam in cams]
    paint_scene(scene, ground=False, others=True)
    z = p.getBasePositionAndOrientation(scene.ground_id, physicsClientId=scene.cid)[0][2]
    ticks = np.arange(-1.5, 1.51, 0.1)  # a 10 cm grid on the ground, for depth and scale
    out = []
    for cam, image in zip(cams, images, strict=True):
        pic = Image.fromarray(image)
        draw = ImageDraw.Draw(pic)
        for v in ticks:
            for a, b in (((v, -1.5, z), (v, 1.5, z)), ((-1.5, v, z), (1.5, v, z))):
                line = np.linspace(a, b, 31)  # short pieces: lines behind the eye drop out
                px, depth = cam.project(line)
                for i in range(30):
                    if depth[i] > 0.05 and depth[i + 1] > 0.05:
                        draw.line([tuple(px[i]), tuple(px[i + 1])], fill=(200, 196, 186))
        out.append(np.asarray(pic))
    return out


def _arm_points(scene: SpatialScene) -> np.ndarray:
    """The arm's link origins where the simulator holds them now, (m, 3) [m]."""
    states = p.getLinkStates(scene.arm_id, scene.joints, physicsClientId=scene.cid)
    base, _ = p.getBasePositionAndOrientation(scene.arm_id, physicsClientId=scene.cid)
    return np.array([base, *[s[4] for s in states]], dtype=float)


def save_spatial_animation(path: str | Path, rec: SpatialRecorder, *, goal: np.ndarray,
                           success_radius: float, f_threshold: float, outcome: str,
                           duration: float, title: str = "", rate: float = 1.0,
                           fps: float = 25) -> Path:
    """Write the recorded frames as a video (see the module's docstring for what is drawn).

    Args:
        path: ``.gif`` or ``.mp4``.
        goal: the goal (3,) [m]; success_radius [m]; f_threshold [N].
        outcome, duration [s]: the trial's ending, written in every frame.
        rate: simulated seconds per second of video (the frames were kept at this pace).
        fps: frames per second of the video.
    """
    out = Path(path)
    if out.suffix not in VIDEO_SUFFIXES:
        raise ValueError(f"{out}: write one of {VIDEO_SUFFIXES}")
    if rec.scene is None or not rec.frames:
        raise ValueError("the recorder kept no frames: it was not the trial's probe")
    scene, frames = rec.scene, rec.frames
    cid = scene.cid
    goal = np.asarray(goal, float)
    end = SimState.read(cid, *_moving_bodies(cid))
    frames[0].state.put(cid)
    cams = scene_cameras(np.vstack([_arm_points(scene), goal[None]]))
    grounds = ground_images(scene, cams)
    w, h = FRAME_SIZE
    head, strip_h = 58, 132
    width, height = 2 * w, head + h + strip_h
    dpi = 100
    fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    peaks = np.asarray(rec.peak)
    top = max(1.5 * f_threshold, 1.1 * float(peaks.max()) if peaks.size else 0.0, 1.0)
    norm = Normalize(0.0, top)
    cmap = plt.get_cmap("autumn_r")
    artists: list[Any] = []
    views = []
    for n, cam in enumerate(cams):
        ax = fig.add_axes((n * w / width, strip_h / height, w / width, h / height))
        ax.set_axis_off()
        ax.set_xlim(0, w)
        ax.set_ylim(h, 0)
        g, depth = cam.project(goal)
        radius = float(success_radius * cam.pixels_per_metre(depth)[0])
        ring = Circle(tuple(g[0]), radius, fill=False, color=GOAL_RGB, lw=1.5, zorder=3)
        ax.add_patch(ring)
        (mark,) = ax.plot(g[0, 0], g[0, 1], "+", color=GOAL_RGB, ms=9, mew=2, zorder=3)
        arrows = LineCollection([], colors="k", lw=1.2, zorder=4)
        ax.add_collection(arrows)
        taxels = ax.scatter(np.zeros(0), np.zeros(0), s=14, c=np.zeros(0), cmap=cmap,
                            norm=norm, edgecolors="k", linewidths=0.3, zorder=5)
        views.append((cam, arrows, taxels))
        artists += [ring, mark, arrows, taxels]
    fig.text(0.01, 1 - 4 / height, title, va="top", fontsize=8)
    clock = fig.text(0.01, 1 - 20 / height, "", va="top", fontsize=8, weight="bold")
    fig.text(0.01, 1 - 34 / height,
             f"{cams[0].name} view left, {cams[1].name} view right (10 cm grid); goal + and "
             f"its {success_radius * 100:g} cm sphere magenta\ntaxels in contact coloured by "
             f"reading; arrows: force on the arm ({_FORCE_SCALE * 100:g} cm per N)",
             va="top", fontsize=6.5, color="0.3", linespacing=1.1)
    strip = fig.add_axes((0.09, 0.3 * strip_h / height, 0.76, 0.6 * strip_h / height))
    t = np.asarray(rec.t)
    strip.plot(t, peaks, color="tab:red", lw=1)
    strip.axhline(f_threshold, color="k", ls="--", lw=0.8, label=f"f_thr {f_threshold:g} N")
    strip.set_xlim(0, max(duration, t[-1] if t.size else 0.0, 1e-3))
    strip.set_ylim(0, top)
    strip.set_xlabel("time [s]", fontsize=7, labelpad=1)
    strip.set_ylabel("largest taxel\nforce [N]", fontsize=7)
    strip.tick_params(labelsize=7)
    strip.legend(loc="upper left", fontsize=7)
    bar = fig.add_axes((0.88, 0.3 * strip_h / height, 0.015, 0.6 * strip_h / height))
    fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), cax=bar)
    bar.tick_params(labelsize=6)
    bar.set_ylabel("taxel [N]", fontsize=7)
    cursor = strip.axvline(0.0, color="0.4", lw=0.8)
    artists += [clock, cursor]
    for a in artists:  # drawn per frame over a background drawn once (blitting)
        a.set_animated(True)
    canvas = cast(FigureCanvasAgg, fig.canvas)  # the Agg backend, chosen above
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    pixels = np.asarray(canvas.buffer_rgba())  # the canvas's own buffer, (height, width, 4)
    ending = f"{outcome} after {duration:.2f} s"

    def images() -> Iterator[np.ndarray]:
        for f in frames:
            f.state.put(cid)
            canvas.restore_region(background)
            for n, ((cam, arrows, taxels), ground) in enumerate(zip(views, grounds,
                                                                    strict=True)):
                # The image straight into the canvas's pixels (its axes are the image's
                # size, at rows head..head + h), under the overlays drawn next.
                pixels[head:head + h, n * w:(n + 1) * w, :3] = cam.render(cid, ground)
                px, _ = cam.project(f.points)
                tail, _ = cam.project(f.points + f.normals * f.forces[:, None] * _FORCE_SCALE)
                arrows.set_segments(list(np.stack([tail, px], axis=1)))
                taxels.set_offsets(px)
                taxels.set_array(f.forces)
            clock.set_text(f"t = {f.t:5.2f} s (×{rate:g})   |   trial: {ending}")
            cursor.set_xdata([f.t, f.t])
            for a in artists:
                fig.draw_artist(a)
            yield pixels[:, :, :3].copy()

    try:
        write_video(out, images(), canvas.get_width_height(), fps)
    finally:
        plt.close(fig)
        end.put(cid)  # the client as the trial left it (a picture drawn after reads it)
    return out
