"""The trial loop: ending rules, records, determinism (baseline controller)."""

from __future__ import annotations

import numpy as np
import pytest
from reference_arm import point_jacobian

from controllers.naive import NaiveController
from worlds.params import TaskParams, WorldParams
from worlds.planar.clutter import Layout, make_layout
from worlds.planar.scene import Scene
from worlds.planar.trial import run_trial
from worlds.record import Outcome


def _run(world, task, layout, **kw):
    arm = world.validate()
    return run_trial(world, task, layout, NaiveController(arm, task.f_threshold,
                                                          world.control_dt), arm=arm, **kw)


def test_free_space_reach_succeeds_within_two_centimetres():
    world, task = WorldParams(n_objects=0), TaskParams()
    goal = np.array([0.6, 0.0])
    rec = _run(world, task, Layout(np.zeros((0, 2)), 0.01, goal), log=True)
    assert rec.outcome == Outcome.SUCCESS
    assert rec.final_distance < task.success_radius
    assert rec.time_to_complete == rec.duration == pytest.approx(rec.n_steps * 0.01)
    assert rec.force_samples.size == 0 and rec.max_force == 0.0
    # Path length at least the straight-line distance, and consistent with the log.
    x0 = world.validate().fk(world.arm.q0)
    assert rec.path_length >= np.linalg.norm(goal - x0) - task.success_radius
    steps = np.linalg.norm(np.diff(rec.log.x_ee, axis=0), axis=1).sum()
    assert rec.path_length == pytest.approx(steps, rel=0.05)
    assert rec.physics_steps == 10 * rec.n_steps
    assert rec.step_times.shape == (rec.n_steps,)


def test_timeout_ends_the_trial_at_the_configured_time():
    world, task = WorldParams(n_objects=0), TaskParams(timeout=0.5)
    rec = _run(world, task, Layout(np.zeros((0, 2)), 0.01, np.array([0.6, 0.0])))
    assert rec.outcome == Outcome.TIMEOUT
    assert rec.duration == pytest.approx(0.5)
    assert np.isnan(rec.time_to_complete)


def test_ignoring_contact_hits_the_force_limit_and_samples_are_recorded():
    world, task = WorldParams(n_objects=20), TaskParams(max_force=30.0)
    arm = world.validate()
    # Seed 1 is a layout where the straight-line reach runs into an obstacle.
    rec = _run(world, task, make_layout(world, arm, 1))
    assert rec.outcome == Outcome.FORCE_LIMIT
    assert 30.0 < rec.max_force < 45.0  # just past the limit at 100 Hz sampling
    assert rec.force_samples.dtype == np.float32
    assert rec.force_samples.min() > world.noise_threshold
    assert rec.max_force == pytest.approx(float(rec.force_samples.max()))


def test_same_seed_gives_identical_record():
    world, task = WorldParams(n_objects=80), TaskParams()
    arm = world.validate()
    a = _run(world, task, make_layout(world, arm, 2), log=True)
    b = _run(world, task, make_layout(world, arm, 2), log=True)
    assert a.outcome == b.outcome and a.duration == b.duration
    np.testing.assert_array_equal(a.force_samples, b.force_samples)
    np.testing.assert_array_equal(a.log.q, b.log.q)
    assert a.path_length == b.path_length and a.max_force == b.max_force


def test_movable_obstacles_get_pushed_aside():
    world = WorldParams(n_objects=0, movable=True)
    arm = world.validate()
    x0 = arm.fk(world.arm.q0)
    goal = np.array([0.6, 0.0])
    # One movable obstacle right on the straight path to the goal.
    mid = x0 + 0.5 * (goal - x0)
    rec = _run(world, TaskParams(), Layout(mid[None], 0.01, goal, movable=True))
    assert rec.max_force > world.noise_threshold  # it was touched
    assert rec.outcome != Outcome.ERROR


def test_movable_obstacle_slides_when_pushed(arm):
    """Pushed harder than its 2 N sliding friction, a movable obstacle moves away."""
    world = WorldParams(n_objects=0, movable=True)
    q0 = world.arm.q0
    P = arm.joint_positions(q0)
    u = (P[3] - P[2]) / arm.link_lengths[2]
    v = np.array([-u[1], u[0]])
    spot = P[2] + 0.5 * (P[3] - P[2])
    c = spot + v * (arm.radius + 0.01 + 5e-4)
    scene = Scene.build(world, arm, Layout(c[None], 0.01, np.array([0.6, 0.0]), movable=True))
    scene.reset_arm(q0)
    before = scene.obstacle_positions()
    np.testing.assert_allclose(before, c[None], atol=1e-9)
    dq = np.linalg.lstsq(point_jacobian(arm, q0, 2, spot), v * 0.05, rcond=None)[0]
    scene.step(q0 + dq, 2000)  # 2 s of pushing sideways into it
    moved = np.linalg.norm(scene.obstacle_positions() - before)
    assert moved > 0.01, moved


def test_a_probe_that_looks_ahead_leaves_the_trial_unchanged():
    """The §5 probe plays plans open loop mid-trial: the scene must be restored exactly, so
    the trial with the probe is the trial without it, tick for tick."""
    world, task = WorldParams(n_objects=20), TaskParams(timeout=1.5)
    arm = world.validate()
    layout = make_layout(world, arm, 1)
    q_start = np.deg2rad([-40.0, 60.0, 120.0])
    looked: list[np.ndarray] = []

    def probe(k, obs, cmd, scene):
        if k % 10 == 0:
            plan = np.repeat((obs.q_eq + cmd.dq_eq)[None], 4, axis=0)
            looked.append(scene.look_ahead(plan, world.substeps))

    plain = _run(world, task, layout, log=True, q_start=q_start)
    probed = _run(world, task, layout, log=True, q_start=q_start, probe=probe)
    assert len(looked) == -(-plain.n_steps // 10) and looked[0].shape == (4, 3)
    np.testing.assert_allclose(plain.log.q[0], q_start, atol=1e-6)  # started there
    assert not np.allclose(plain.log.q[0], world.arm.q0)
    np.testing.assert_array_equal(probed.log.q, plain.log.q)
    np.testing.assert_array_equal(probed.force_samples, plain.force_samples)
    assert probed.outcome == plain.outcome
    # The look-ahead moved the arm (it is not a no-op that trivially restores nothing).
    assert np.abs(looked[1][-1] - looked[1][0]).max() > 1e-4
