"""The 3-D animation (worlds/spatial/animation.py): its frames are the simulator's states,
its cameras project where PyBullet's renderer draws, recording leaves the trial as it was,
and the video it writes decodes to as many frames as it kept, with the goal drawn."""

from __future__ import annotations

import math
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest
from hydra import compose, initialize_config_module
from PIL import Image

from campaign import trial_app
from campaign.worker import build_trial
from worlds.bullet import p
from worlds.spatial.animation import (
    FRAME_SIZE,
    GOAL_RGB,
    SimState,
    SpatialRecorder,
    ground_images,
    paint_scene,
    save_spatial_animation,
    scene_cameras,
)
from worlds.trial import run_built

# Foliage trial 5 of the DARCI cell presses leaves from about 2 s on (its taxels read up to
# ~5 N); 4 s of it keep the tests short.
FOLIAGE = ("arm=darci", "+preset=foliage", "controller=dynamic_mpc_darci", "task.timeout=4")


def _cfg(*overrides: str):
    with initialize_config_module(config_module="conf", version_base="1.3"):
        return compose("trial", overrides=list(overrides))


def _run(every: int | None, index: int = 5):
    spec = trial_app._spec_from_config(_cfg(*FOLIAGE), index)
    arm, layout, controller = build_trial(spec)
    built = spec.world.kind.build(spec.world, arm, layout)
    probe = None if every is None else SpatialRecorder(every)
    rec = run_built(built, spec.world, spec.task, controller, log=True, probe=probe)
    return spec, layout, built, rec, probe


@pytest.fixture(scope="module")
def recorded():
    """Foliage trial 5, 4 s of it, a frame every 3 ticks."""
    return _run(3)


def _goal_pixels(im: np.ndarray) -> int:
    """How many pixels of an RGB image (h, w, 3) are the goal's magenta: red and blue, no
    green (nothing else drawn is: the arm is blue, taxels yellow to red, leaves green).
    Loose enough for MP4's chroma and a GIF's 64-colour palette, which moves it to
    (228, 14, 139)."""
    im = im.astype(int)
    assert GOAL_RGB[1] == 0 and min(GOAL_RGB[0], GOAL_RGB[2]) > 0.5
    return int(((im[..., 0] > 150) & (im[..., 1] < 70) & (im[..., 2] > 100)).sum())


def _decode(path: Path) -> list[np.ndarray]:
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    return [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in reader]


def test_recording_leaves_the_trial_as_it_was(recorded):
    """The recorder only reads the simulator: the same trial run without it records the
    same forces, ticks and hand path, bit for bit."""
    _, _, _, with_frames, _ = recorded
    _, _, _, without, _ = _run(None)
    assert with_frames.outcome == without.outcome and with_frames.duration == without.duration
    np.testing.assert_array_equal(with_frames.forces.force, without.forces.force)
    np.testing.assert_array_equal(with_frames.forces.tick, without.forces.tick)
    np.testing.assert_array_equal(with_frames.log.x_ee, without.log.x_ee)


def test_the_frames_are_the_simulators_states(recorded):
    """One frame per ``every`` probed ticks; each frame's arm angles are the logged q of
    its tick (the simulator's joint states, read by the recorder), and the leaves' stems
    moved while the arm pushed through them."""
    _, _, built, rec, frames = recorded
    ticks = len(rec.log.t)
    assert len(frames.t) == ticks
    assert len(frames.frames) == math.ceil(ticks / frames.every)
    arm_id = built.scene.arm_id
    for i, f in enumerate(frames.frames):
        np.testing.assert_allclose(f.state.joints[arm_id], rec.log.q[i * frames.every],
                                   atol=1e-12)
    leaves = built.scene.leaf_ids
    first, last = frames.frames[0].state, frames.frames[-1].state
    assert max(np.abs(last.joints[b] - first.joints[b]).max() for b in leaves) > 1e-3
    assert max(len(f.forces) for f in frames.frames) > 0  # it pressed taxels


def test_a_camera_projects_where_the_renderer_draws(recorded):
    """Project the middle of the arm's second link and of a trunk, then look at the pixel
    the renderer drew there: the arm's and the trunk's colours (a wrong matrix order or
    axis would land elsewhere)."""
    _, layout, built, _, frames = recorded
    scene = built.scene
    cid = scene.cid
    frames.frames[0].state.put(cid)
    paint_scene(scene)
    states = p.getLinkStates(scene.arm_id, scene.joints, physicsClientId=cid)
    shape = p.getCollisionShapeData(scene.arm_id, 1, physicsClientId=cid)[0]
    R = np.array(p.getMatrixFromQuaternion(states[1][5])).reshape(3, 3)
    link_mid = np.array(states[1][0]) + R @ np.array(shape[5])  # the capsule's centre
    trunk, _ = p.getBasePositionAndOrientation(scene.trunk_ids[0], physicsClientId=cid)
    cams = scene_cameras(np.vstack([link_mid, layout.goal]))
    hits = 0
    for cam in cams:
        image = cam.render(cid).astype(int)
        for point, rgb in ((link_mid, (0.25, 0.45, 0.9)),
                           (np.array(trunk) + [0, 0, 0.1], (0.5, 0.38, 0.28))):
            (u, v), depth = cam.project(point)[0][0], cam.project(point)[1][0]
            if not (0 <= u < FRAME_SIZE[0] and 0 <= v < FRAME_SIZE[1]) or depth <= 0:
                continue
            # The renderer shades by light direction: the hue's order of channels holds.
            px = image[int(v), int(u)]
            want = np.argsort(rgb)
            hits += int((np.argsort(px) == want).all() and px[want[-1]] > 60)
    assert hits >= 3  # the arm in both views, and the trunk in at least one


def test_the_ground_is_drawn_once_and_the_client_is_left_as_the_trial_left_it(
        recorded, tmp_path):
    """The video decodes to one image per kept frame, 2 cameras wide; the goal's colour is
    in every frame; and after writing, the simulator's bodies are where the trial ended."""
    spec, layout, built, rec, frames = recorded
    cid = built.scene.cid
    from worlds.spatial.animation import _moving_bodies

    bodies = _moving_bodies(cid)
    before = SimState.read(cid, *bodies)
    out = save_spatial_animation(tmp_path / "t.mp4", frames, goal=layout.goal,
                                 success_radius=spec.task.success_radius,
                                 f_threshold=spec.task.f_threshold, outcome=rec.outcome,
                                 duration=rec.duration, title="test", rate=3 * 0.04 * 25)
    after = SimState.read(cid, *bodies)
    for b in before.joints:
        np.testing.assert_array_equal(after.joints[b], before.joints[b])
    images = _decode(out)
    assert len(images) == len(frames.frames)
    assert images[0].shape[1] == 2 * FRAME_SIZE[0]
    for im in images[:: max(1, len(images) // 5)]:
        assert _goal_pixels(im) > 20
    # The ground's own image is the plain ground with its grid: no arm in it.
    grounds = ground_images(built.scene, scene_cameras(np.vstack([np.zeros(3), layout.goal])))
    arm_blue = (np.abs(grounds[0].astype(int) - [64, 115, 230]).max(axis=2) < 40).sum()
    assert arm_blue == 0


@pytest.mark.slow
def test_clutter_trial_animates_a_3d_trial_to_gif_with_its_per_key_picture(tmp_path,
                                                                           monkeypatch,
                                                                           capsys):
    """The command: trial.out=t.gif on a 3-D trial (refused before), the frame count it
    prints is the GIF's, and the picture's default name is the trial's key."""
    monkeypatch.chdir(tmp_path)
    cfg = _cfg(*FOLIAGE, "task.timeout=2", "trial.index=5", "trial.out=t.gif",
               "trial.rate=2")
    assert trial_app.run(cfg) == 0
    out = capsys.readouterr().out
    frames = int(out.split("animation: ")[1].split("(")[1].split(" frames")[0])
    # 2 s at ×2 and 25 fps on a 25 Hz control loop: a frame every 2 ticks.
    assert frames == math.ceil(50 / 2)
    with Image.open(tmp_path / "t.gif") as gif:
        assert gif.n_frames == frames
    key = trial_app._spec_from_config(cfg, 5).key
    assert (tmp_path / f"trial-{key[:8]}.png").is_file()


def _picture(monkeypatch, tmp_path, spec, layout, built, rec):
    """Draw the trial's picture; its figure, kept before it is closed."""
    import worlds.spatial.picture as picture

    kept = {}
    original = picture.save_figure

    def keep(fig, path, dpi, **kw):
        kept["fig"] = fig
        return original(fig, path, dpi, **kw)

    monkeypatch.setattr(picture, "save_figure", keep)
    picture.save_spatial_picture(tmp_path / "p.png", built.scene, built.scene.arm, layout,
                                 rec, spec.task.success_radius, spec.task.f_threshold,
                                 title="test")
    assert (tmp_path / "p.png").is_file()
    return kept["fig"]


def test_the_picture_numbers_the_links_as_the_forces_and_holds_every_shape(
        recorded, monkeypatch, tmp_path):
    """Every link that read a force is numbered in both projections (the forces plot's
    "link 4"); each projection's limits hold every shape the simulator has (no trunk cut
    at the right edge); the caption names trunks and leaves, not posts."""
    from worlds.spatial.picture import simulator_shapes

    spec, layout, built, rec, _ = recorded
    fig = _picture(monkeypatch, tmp_path, spec, layout, built, rec)
    top, side = fig.axes[0], fig.axes[1]
    touched = {str(int(k)) for k in np.unique(rec.forces.link)}
    assert touched
    for ax in (top, side):
        assert touched <= {t.get_text() for t in ax.texts}
    for body, _, _kind, c, _, dims in simulator_shapes(built.scene.cid):
        if body in built.scene.trunk_ids:
            r = dims[1]
            assert top.get_xlim()[0] <= c[0] - r and c[0] + r <= top.get_xlim()[1]
            assert side.get_xlim()[0] <= c[0] - r and c[0] + r <= side.get_xlim()[1]
            assert side.get_ylim()[1] >= c[2] + dims[0] / 2
    caption = fig._suptitle.get_text()
    assert "8 trunks brown" in caption and "70 leaves green" in caption
    assert "post" not in caption


def test_the_post_picture_says_post_not_trunks_and_leaves(monkeypatch, tmp_path):
    spec = trial_app._spec_from_config(_cfg("arm=darci", "+preset=post",
                                            "controller=dynamic_mpc_darci",
                                            "task.f_threshold=5"), 0)
    arm, layout, controller = build_trial(spec)
    built = spec.world.kind.build(spec.world, arm, layout)
    rec = run_built(built, spec.world, spec.task, controller, log=True)
    caption = _picture(monkeypatch, tmp_path, spec, layout, built, rec)._suptitle.get_text()
    assert "1 post grey" in caption
    assert "trunk" not in caption and "leaves" not in caption


@pytest.mark.parametrize(("arm", "preset"), [("iiwa", "post"), ("panda", "foliage")])
def test_a_urdf_arm_animates(arm, preset, tmp_path):
    """A URDF arm's trial (its capsules of per-link radii), among the §8 post or in the
    foliage: a GIF of as many frames as were kept, the goal drawn in it."""
    spec = trial_app._spec_from_config(_cfg(f"arm={arm}", f"+preset={preset}",
                                            "controller=dynamic_mpc_darci",
                                            "task.f_threshold=5", "task.timeout=1"), 0)
    arm_model, layout, controller = build_trial(spec)
    built = spec.world.kind.build(spec.world, arm_model, layout)
    frames = SpatialRecorder(5)
    rec = run_built(built, spec.world, spec.task, controller, log=True, probe=frames)
    assert len(frames.frames) == math.ceil(len(frames.t) / 5)
    out = save_spatial_animation(tmp_path / "t.gif", frames, goal=layout.goal,
                                 success_radius=spec.task.success_radius,
                                 f_threshold=spec.task.f_threshold, outcome=rec.outcome,
                                 duration=rec.duration)
    with Image.open(out) as gif:
        assert gif.n_frames == len(frames.frames)
        gif.seek(0)
        first = np.asarray(gif.convert("RGB"))
    assert _goal_pixels(first) > 20
