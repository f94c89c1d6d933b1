"""The trial loop of a spatial arm: one reach through 3-D clutter (§7.3 in simulation).

The same loop as the planar one (:func:`worlds.trial.run_trial`): at every control tick it
reads the joint state and the 3-D skin, records every taxel force above the noise
threshold, checks the ending rules (success within ``success_radius``; failure above
``max_force``, at ``timeout``, or by the stuck rule), asks the controller for Δq_eq and
advances the physics ``substeps`` steps with q_eq held. Beside the skin it keeps the
simulator's own contact forces as ground truth: the largest resultant force any one body
(trunk, leaf, ground) exerts on the arm (:attr:`TrialRecord.max_force_truth`).
"""

from __future__ import annotations

import time

import numpy as np
import pybullet as p

from controllers.base import Controller, Observation
from worlds.foliage import SpaceLayout
from worlds.params import TaskParams, WorldParams
from worlds.record import Outcome, StepLog, TrialRecord
from worlds.skin3d import Skin3D
from worlds.spatial_arm import SpatialArm
from worlds.spatial_scene import SpatialScene
from worlds.trial import StuckRule

__all__ = ["run_spatial_trial", "truth_forces"]


def truth_forces(scene: SpatialScene) -> np.ndarray:
    """The resultant force each body in contact exerts on the arm now, (b,) [N]: what a
    force–torque sensor under that body would read (normal and friction parts)."""
    pts = p.getContactPoints(bodyA=scene.arm_id, physicsClientId=scene.cid)
    if not pts:
        return np.zeros(0)
    per: dict[tuple[int, int], np.ndarray] = {}
    for c in pts:
        f = c[9] * np.asarray(c[7]) + c[10] * np.asarray(c[11]) + c[12] * np.asarray(c[13])
        key = (c[2], c[4] if c[2] == scene.leaves_id else -1)  # a leaf is its own body
        per[key] = per.get(key, 0.0) + f
    return np.array([np.linalg.norm(v) for v in per.values()])


def run_spatial_trial(world: WorldParams, task: TaskParams, layout: SpaceLayout,
                      controller: Controller, *, arm: SpatialArm | None = None,
                      log: bool = False, scene: SpatialScene | None = None) -> TrialRecord:
    """Run one spatial trial in this process's PyBullet client and return its record.

    Args:
        world, task: validated parameters (``world.arm`` a spatial arm).
        layout: trunks, leaves and goal (:func:`worlds.foliage.make_space_layout`).
        controller: any :class:`controllers.base.Controller` for a 3-D arm; reset first.
        arm: the arm model, when the caller already built it.
        log: keep a per-tick :class:`StepLog` in the record.
        scene: the world already built from ``layout`` (the caller keeps it, e.g. to
            picture the end state); None builds it.
    """
    wall0 = time.perf_counter()
    arm = world.validate_spatial() if arm is None else arm
    skin = Skin3D.build(arm, world.taxel_spacing, world.noise_threshold)
    scene = SpatialScene.build_world(world, arm, layout) if scene is None else scene
    q_eq = arm.params.q0.copy()
    scene.reset_arm(q_eq)
    q, qdot = scene.state()
    controller.reset()

    n_max = int(np.floor(task.timeout / world.control_dt + 1e-9))
    substeps = world.substeps
    goal = np.asarray(layout.goal, dtype=float)
    samples: list[np.ndarray] = []
    step_t, build_t, solve_t = (np.zeros(n_max) for _ in range(3))
    failures = 0
    path = 0.0
    x_prev = arm.fk(q_eq)
    logs: dict[str, list] = {k: [] for k in ("t", "q", "qdot", "q_eq", "x_ee", "dq_eq", "c")}
    outcome = Outcome.TIMEOUT
    stuck = StuckRule(task, world.control_dt, n_max, d=3)
    n_samples = k = 0
    max_force = truth_max = 0.0
    while True:
        t = k * world.control_dt
        pos, rot = arm.link_frames(q)
        x_ee = pos[-1] + rot[-1] @ arm.tip
        path += float(np.linalg.norm(x_ee - x_prev))
        x_prev = x_ee
        reading, contacts = skin.measure_at(pos, rot, *scene.contact_forces())
        if len(contacts):
            samples.append(contacts.force.astype(np.float32))
            max_force = max(max_force, float(contacts.force.max()))
            truth = truth_forces(scene)
            if truth.size:
                truth_max = max(truth_max, float(truth.max()))
        if np.linalg.norm(x_ee - goal) < task.success_radius:
            outcome = Outcome.SUCCESS
            break
        if reading.size and reading.max() > task.max_force:
            outcome = Outcome.FORCE_LIMIT
            break
        if k >= n_max:
            break
        obs = Observation(t=t, q=q, qdot=qdot, q_eq=q_eq.copy(), x_ee=x_ee, goal=goal,
                          contacts=contacts)
        c0 = time.perf_counter()
        cmd = controller.step(obs)
        step_t[k] = time.perf_counter() - c0
        if cmd.issued:
            if stuck(n_samples, x_ee):
                outcome = Outcome.STUCK
                break
            n_samples += 1
        build_t[k], solve_t[k] = cmd.build_time, cmd.solve_time
        if not cmd.solved:
            failures += 1
        else:
            q_eq = q_eq + cmd.dq_eq
        if log:
            for key, v in zip(logs, (t, q, qdot, obs.q_eq, x_ee, cmd.dq_eq, contacts),
                              strict=True):
                logs[key].append(v)
        q, qdot = scene.step(q_eq, substeps)
        k += 1

    duration = k * world.control_dt
    step_log = None
    if log:
        step_log = StepLog(
            t=np.array(logs["t"]), q=np.array(logs["q"]).reshape(-1, arm.m),
            qdot=np.array(logs["qdot"]).reshape(-1, arm.m),
            q_eq=np.array(logs["q_eq"]).reshape(-1, arm.m),
            x_ee=np.array(logs["x_ee"]).reshape(-1, 3),
            dq_eq=np.array(logs["dq_eq"]).reshape(-1, arm.m), contacts=logs["c"],
        )
    return TrialRecord(
        outcome=outcome, duration=duration,
        time_to_complete=duration if outcome == Outcome.SUCCESS else float("nan"),
        path_length=path, final_distance=float(np.linalg.norm(x_prev - goal)),
        force_samples=np.concatenate(samples) if samples else np.zeros(0, np.float32),
        max_force=max_force, n_steps=k, solver_failures=failures,
        step_times=step_t[:k].copy(), build_times=build_t[:k].copy(),
        solve_times=solve_t[:k].copy(), wall_time=time.perf_counter() - wall0,
        physics_steps=k * substeps, log=step_log, max_force_truth=truth_max,
    )
