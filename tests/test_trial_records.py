"""What a trial records about where and when: each force sample's tick, link, taxel and
place checked against the skin's geometry at that tick; the per-tick log against the arm's
kinematics; the animation's frames against the simulator's own state."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.naive import NaiveController
from worlds.params import TaskParams, WorldParams
from worlds.planar.animation import FrameRecorder, simulator_arm, simulator_obstacles
from worlds.planar.clutter import make_layout
from worlds.planar.scene import Scene
from worlds.planar.taxels import TaxelSkin
from worlds.planar.trial import run_trial


@pytest.fixture(scope="module")
def contact_trial():
    """A reach into clutter (layout seed 1 runs the straight line into an obstacle), with
    its per-tick log and a frame at every tick."""
    world, task = WorldParams(n_objects=20), TaskParams(max_force=30.0)
    arm = world.validate()
    layout = make_layout(world, arm, 1)
    frames = FrameRecorder(np.asarray(arm.link_lengths, float), every=1)
    rec = run_trial(world, task, layout, NaiveController(arm, task.f_threshold,
                                                         world.control_dt),
                    arm=arm, log=True, probe=frames)
    return world, arm, layout, rec, frames


def test_each_force_sample_is_the_taxel_the_skin_read_at_its_tick(contact_trial):
    world, arm, _, rec, _ = contact_trial
    f = rec.forces
    skin = TaxelSkin.build(arm, world.taxel_spacing, world.noise_threshold)
    assert len(f) > 20 and np.all(np.diff(f.tick) >= 0)  # time order
    # The skin's own tables give each taxel's link and place.
    np.testing.assert_array_equal(f.link, skin.link[f.taxel])
    np.testing.assert_array_equal(f.s, skin.s[f.taxel].astype(np.float32))
    # Geometry: at each sample's tick the taxel, placed from that tick's joint angles by
    # the skin's frames, is where the contact was measured.
    for k in np.unique(f.tick)[:: max(1, np.unique(f.tick).size // 20)]:
        if k >= len(rec.log.t):  # the last tick ends the trial before the log keeps it
            continue
        c = rec.log.contacts[k]
        pos, _ = skin.frames(arm, rec.log.q[k])
        np.testing.assert_allclose(pos[f.taxel[f.tick == k]], c.point, atol=1e-12)
        np.testing.assert_array_equal(f.force[f.tick == k], c.force.astype(np.float32))


def test_the_log_agrees_with_the_arm_s_kinematics(contact_trial):
    world, arm, layout, rec, _ = contact_trial
    lg = rec.log
    np.testing.assert_array_equal(lg.t, np.arange(len(lg.t)) * world.control_dt)
    x = np.array([arm.fk(q) for q in lg.q])
    np.testing.assert_allclose(lg.x_ee, x, atol=1e-12)
    np.testing.assert_allclose(lg.distance, np.linalg.norm(x - layout.goal, axis=1),
                               atol=1e-12)
    assert lg.solved.dtype == bool and lg.solved.all()


def test_the_frames_are_what_the_simulator_held(contact_trial):
    """The animation draws PyBullet's link frames and obstacle shapes; they must agree with
    the arm model's kinematics at the logged angles and with the layout it was built from
    (a dropped obstacle would be missing here)."""
    _, arm, layout, rec, frames = contact_trial
    assert len(frames.frames) == len(rec.log.t)
    for k in range(0, len(frames.frames), 50):
        # PyBullet's link frames agree with the model to ~1e-7 m (its transforms pass
        # through single precision); a drawing needs far less.
        np.testing.assert_allclose(frames.frames[k].arm, arm.joint_positions(rec.log.q[k]),
                                   atol=1e-6)
    sim = frames.frames[0].obstacles
    assert sim.shape == layout.centers.shape
    np.testing.assert_allclose(sim[np.lexsort(sim.T)],
                               layout.centers[np.lexsort(layout.centers.T)], atol=1e-12)
    # The force strip: each probed tick's largest sample (the last tick ends the trial
    # before the probe sees it).
    f = rec.forces
    logged = f.tick < len(rec.log.t)
    assert max(frames.peak) == pytest.approx(float(f.force[logged].max()))


def test_sliding_obstacles_are_read_where_they_are_now():
    world = WorldParams(n_objects=5, movable=True)
    arm = world.validate()
    layout = make_layout(world, arm, 3)
    scene = Scene.build(world, arm, layout)
    np.testing.assert_allclose(simulator_obstacles(scene), layout.centers, atol=1e-12)
    scene.reset_arm(world.arm.q0)
    np.testing.assert_allclose(simulator_arm(scene, arm.link_lengths),
                               arm.joint_positions(world.arm.q0), atol=1e-6)
