"""The trial loop: one reach from the start pose to a goal through one layout (paper §6).

At every control tick (``control_dt``, 100 Hz by default) the loop reads the joint state and
the tactile skin, records every taxel force above the noise threshold, checks the ending
rules (success within ``success_radius`` of the goal; failure when a taxel measures more
than ``max_force``, at ``timeout``, or, with the stuck rule on, when the end effector has
stopped moving), asks the controller for Δq_eq and advances the physics ``substeps`` steps
with q_eq held.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from controllers.base import Command, Controller, Observation
from worlds.arm import PlanarArm
from worlds.clutter import Layout
from worlds.params import TaskParams, WorldParams
from worlds.record import Outcome, StepLog, TrialRecord
from worlds.scene import Scene
from worlds.taxels import TaxelSkin

__all__ = ["run_trial", "StuckRule", "TickProbe"]

#: Called at every control tick after the controller's step and before its command is
#: applied, with the tick index, the observation, the command and the scene: the §5
#: experiment looks ahead from there (:meth:`worlds.scene.Scene.look_ahead`). It must leave
#: the scene's state as it found it.
TickProbe = Callable[[int, Observation, Command, Scene], None]


class StuckRule:
    """The original campaign's "end-effector not moving" rule (``task.stuck_*``).

    At every sample the mean of the last ``A`` end-effector positions is kept; the trial is
    stuck when the latest mean lies less than ``d`` from the mean ``W − 1`` samples earlier,
    with A = stuck_average / control_dt and W = stuck_window / control_dt. That is the
    original code's comparison of the newest and the W-th newest entry of its buffer of
    50-sample means (W = 1000, d = 1 mm; docs/campaign_rules.md); it first applies once W
    means exist, A + W − 1 samples into the trial. The trial loop takes one sample per
    command the controller issues (every tick for a controller that commands at every tick,
    so the window is then ``stuck_window`` seconds), as the original monitor did
    (QS:sandbox_advait_darpa_m3/src/mid_level_control/log_and_monitor_node.py:477-479, 556,
    570-575: a flag set by each command on /sim_arm/command/jep, polled at 100 Hz).
    """

    def __init__(self, task: TaskParams, control_dt: float, n_max: int, d: int = 2) -> None:
        self.on = task.stuck_window > 0
        self.A = max(1, int(round(task.stuck_average / control_dt)))
        self.W = max(2, int(round(task.stuck_window / control_dt)))
        self.d2 = task.stuck_distance**2
        # Running sum of positions: csum[k + 1] = Σ_{j ≤ k} x_j, shape (n_max + 2, d).
        self._csum = np.zeros((n_max + 2, d)) if self.on else np.zeros((0, d))

    def __call__(self, k: int, x_ee: np.ndarray) -> bool:
        """Record sample ``k``'s end-effector position (d,) [m]; True when stuck."""
        if not self.on:
            return False
        cs = self._csum
        cs[k + 1] = cs[k] + x_ee
        j = k - (self.W - 1)  # the sample whose mean is compared with sample k's
        if j < self.A - 1:
            return False
        A = self.A
        delta = (cs[k + 1] - cs[k + 1 - A]) - (cs[j + 1] - cs[j + 1 - A])
        return float(delta @ delta) < self.d2 * A * A


def run_trial(
    world: WorldParams,
    task: TaskParams,
    layout: Layout,
    controller: Controller,
    *,
    arm: PlanarArm | None = None,
    log: bool = False,
    q_start: np.ndarray | None = None,
    probe: TickProbe | None = None,
) -> TrialRecord:
    """Run one trial in this process's PyBullet client and return its record.

    Args:
        world, task: validated parameters (see :mod:`worlds.params`).
        layout: obstacles and goal (see :func:`worlds.clutter.make_layout`).
        controller: any :class:`controllers.base.Controller`; it is reset first.
        arm: the arm model, when the caller already built it from ``world.arm``.
        log: keep a per-tick :class:`StepLog` in the record.
        q_start: start pose (m,) [rad]; None: ``world.arm.q0``.
        probe: called at every tick before the command is applied (:data:`TickProbe`).
    """
    wall0 = time.perf_counter()
    arm = world.arm.build() if arm is None else arm
    skin = TaxelSkin.build(arm, world.taxel_spacing, world.noise_threshold)
    scene = Scene.build(world, arm, layout)
    q_eq = (world.arm.q0 if q_start is None else np.asarray(q_start, dtype=float)).copy()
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
    stuck = StuckRule(task, world.control_dt, n_max)
    n_samples = 0  # the stuck rule's samples: one per issued command
    k = 0
    max_force = 0.0
    while True:
        t = k * world.control_dt
        P, U = arm.link_frames(q)  # once a tick: the hand and the skin's frames
        x_ee = P[-1]
        path += float(np.hypot(*(x_ee - x_prev)))
        x_prev = x_ee
        reading, contacts = skin.measure_at(P, U, *scene.contact_forces())
        if len(contacts):
            samples.append(contacts.force.astype(np.float32))
            max_force = max(max_force, float(contacts.force.max()))
        if np.hypot(*(x_ee - goal)) < task.success_radius:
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
        # The original monitor sampled the hand once per command it received (so a 50 Hz
        # controller had a 20 s window of 1000 samples); held ticks are not samples.
        if cmd.issued:
            if stuck(n_samples, x_ee):
                outcome = Outcome.STUCK
                break
            n_samples += 1
        build_t[k], solve_t[k] = cmd.build_time, cmd.solve_time
        if probe is not None:
            probe(k, obs, cmd, scene)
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
            x_ee=np.array(logs["x_ee"]).reshape(-1, 2),
            dq_eq=np.array(logs["dq_eq"]).reshape(-1, arm.m), contacts=logs["c"],
        )
    return TrialRecord(
        outcome=outcome,
        duration=duration,
        time_to_complete=duration if outcome == Outcome.SUCCESS else float("nan"),
        path_length=path,
        final_distance=float(np.hypot(*(x_prev - goal))),
        force_samples=np.concatenate(samples) if samples else np.zeros(0, np.float32),
        max_force=max_force,
        n_steps=k,
        solver_failures=failures,
        step_times=step_t[:k].copy(),
        build_times=build_t[:k].copy(),
        solve_times=solve_t[:k].copy(),
        wall_time=time.perf_counter() - wall0,
        physics_steps=k * substeps,
        log=step_log,
    )
