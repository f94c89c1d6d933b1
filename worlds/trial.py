"""The trial loop: one reach from the start pose to a goal through one layout (paper §6).

At every control tick (``control_dt``, 100 Hz by default) the loop reads the joint state and
the tactile skin, records every taxel force above the noise threshold, checks the ending
rules (:mod:`worlds.rules`: success within ``success_radius`` of the goal; failure when a
taxel measures more than ``max_force``, at ``timeout``, or, with the stuck rule on, when
the end effector has stopped moving), asks the controller for Δq_eq and advances the
physics ``substeps`` steps with q_eq held. The loop (:func:`run_loop`) runs on any built
world (:class:`TrialWorld`), whatever its kind: each world kind builds its trial
(:meth:`worlds.registry.WorldKind.build`, a :class:`BuiltTrial`) and :func:`run_built` runs
it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from controllers.base import Command, Contacts, Controller, Observation
from worlds.params import TaskParams, WorldParams
from worlds.record import BodyForces, ForceSamples, Outcome, StepLog, TrialRecord, TruthSamples
from worlds.rules import TickView, ending_rules

__all__ = ["run_loop", "run_built", "BuiltTrial", "TickProbe", "TrialWorld", "Pacer"]

#: Called at every control tick after the controller's step and before its command is
#: applied, with the tick index, the observation, the command and the world kind's scene
#: (:attr:`BuiltTrial.scene`): the §5 experiment looks ahead from there
#: (:meth:`worlds.planar.scene.Scene.look_ahead`), an animation reads the simulator. It must
#: leave the scene's state as it found it.
TickProbe = Callable[[int, Observation, Command, Any], None]


class TrialWorld(Protocol):
    """What the trial loop needs of a built world: its senses, its physics and its metric
    (the planar one, :class:`worlds.planar.trial.PlanarWorld`; the spatial one,
    :class:`worlds.spatial.trial.SpatialWorld`)."""

    d: int  # Cartesian dimensions of positions
    measures_truth: bool  # whether :meth:`truth` measures (else the record says NaN)
    taxel_s: np.ndarray  # each taxel's distance along its link from the joint, (T,) [m]

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The arm's joint angles q (m,) [rad] and rates q̇ (m,) [rad/s]."""
        ...

    def sense(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, Contacts]:
        """The hand's position (d,) [m], every taxel's reading (T,) [N] and the taxels in
        contact, at joint angles q (the arm's present state)."""
        ...

    def truth(self) -> BodyForces:
        """The bodies pressing on the arm now, the magnitude of each one's resultant force
        on it and what the skin read of each (the skin's ground truth; empty without
        contact)."""
        ...

    def step(self, q_eq: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Advance n physics steps holding q_eq; the arm's q and q̇ after them."""
        ...

    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """Euclidean distance of two positions [m], as this world has always computed it."""
        ...


@dataclass
class BuiltTrial:
    """A trial's world built in the process's client, its arm at rest at the start pose:
    what :func:`run_built` runs (a world kind's :meth:`~worlds.registry.WorldKind.build`).

    Attributes:
        world: the built world as the loop sees it.
        scene: the kind's scene in the client (a probe's last argument; a picture reads
            its end state).
        q_start: the start pose, where q_eq starts, (m,) [rad].
        x_start: the hand's position there, (d,) [m].
        goal: the goal, (d,) [m].
    """

    world: TrialWorld
    scene: Any
    q_start: np.ndarray
    x_start: np.ndarray
    goal: np.ndarray


def run_built(built: BuiltTrial, world: WorldParams, task: TaskParams, controller: Controller,
              *, log: bool = False, probe: TickProbe | None = None,
              wall0: float | None = None) -> TrialRecord:
    """Run a built trial (:func:`run_loop` from its start pose); ``probe`` is called at
    every tick with the trial's scene (:data:`TickProbe`), ``wall0`` is when the trial's
    wall time starts (default: now)."""
    scene = built.scene
    tick_probe = None if probe is None else (
        lambda k, obs, cmd: probe(k, obs, cmd, scene))
    return run_loop(built.world, world, task, controller, built.q_start, built.x_start,
                    built.goal, m=len(built.q_start), log=log, probe=tick_probe, wall0=wall0)


@dataclass
class Pacer:
    """A probe that holds the trial to ``rate`` simulated seconds per wall second (for the
    live viewer): it sleeps at each tick until the wall clock has caught up."""

    rate: float = 1.0
    _start: float | None = None

    def __call__(self, k: int, obs: Observation, cmd: Command, scene: Any) -> None:
        now = time.perf_counter()
        if self._start is None:
            self._start = now - obs.t / self.rate
        wait = self._start + obs.t / self.rate - now
        if wait > 0:
            time.sleep(wait)



def run_loop(tw: TrialWorld, world: WorldParams, task: TaskParams, controller: Controller,
             q_eq: np.ndarray, x_start: np.ndarray, goal: np.ndarray, *, m: int,
             log: bool = False,
             probe: Callable[[int, Observation, Command], None] | None = None,
             wall0: float | None = None) -> TrialRecord:
    """The loop itself, on a built world whose arm rests at ``q_eq`` (its hand at
    ``x_start``); see the module's docstring for what a tick does."""
    wall0 = time.perf_counter() if wall0 is None else wall0
    q, qdot = tw.state()
    controller.reset()

    n_max = int(np.floor(task.timeout / world.control_dt + 1e-9))
    substeps = world.substeps
    samples: list[ForceSamples] = []
    truth_rows: list[tuple[int, str, float, int, float]] = []
    step_t, build_t, solve_t = (np.zeros(n_max) for _ in range(3))
    failures = 0
    statuses: dict[str, int] = {}
    path = 0.0
    x_prev = x_start
    logs: dict[str, list] = {k: [] for k in ("t", "q", "qdot", "q_eq", "x_ee", "dq_eq", "c",
                                             "distance", "solved")}
    rules = ending_rules(task, world.control_dt, n_max, tw.d)
    sensed = [r for r in rules if r.phase == "sensed"]
    commanded = [r for r in rules if r.phase == "commanded"]
    outcome = Outcome.TIMEOUT
    k = 0
    max_force = 0.0
    truth_max = 0.0 if tw.measures_truth else float("nan")
    while True:
        t = k * world.control_dt
        x_ee, reading, contacts = tw.sense(q)
        path += tw.distance(x_ee, x_prev)
        x_prev = x_ee
        if len(contacts):
            n, taxel = len(contacts), contacts.taxel
            assert taxel is not None, "a skin's contacts name their taxels"
            samples.append(ForceSamples(
                contacts.force.astype(np.float32), np.full(n, k, np.int32),
                contacts.link.astype(np.int16), taxel.astype(np.int32),
                tw.taxel_s[taxel].astype(np.float32)))
            max_force = max(max_force, float(contacts.force.max()))
        if tw.measures_truth:
            bf = tw.truth()
            if bf.force.size:
                truth_max = max(truth_max, float(bf.force.max()))
                for i, fb in enumerate(bf.force):
                    if fb > world.noise_threshold:
                        truth_rows.append((k, bf.bodies[i], fb, bf.taxels[i],
                                           bf.taxel_max[i]))
        tick = TickView(k, x_ee, tw.distance(x_ee, goal), reading)
        ended = next((r for r in sensed if r(tick)), None)
        if ended is not None:
            outcome = ended.outcome
            break
        obs = Observation(t=t, q=q, qdot=qdot, q_eq=q_eq.copy(), x_ee=x_ee, goal=goal,
                          contacts=contacts)
        c0 = time.perf_counter()
        cmd = controller.step(obs)
        step_t[k] = time.perf_counter() - c0
        tick.issued = cmd.issued
        ended = next((r for r in commanded if r(tick)), None)
        if ended is not None:
            outcome = ended.outcome
            break
        build_t[k], solve_t[k] = cmd.build_time, cmd.solve_time
        if probe is not None:
            probe(k, obs, cmd)
        if cmd.issued and cmd.status != "solved":
            statuses[cmd.status] = statuses.get(cmd.status, 0) + 1
        if not cmd.solved:
            failures += 1
        q_eq = q_eq + cmd.dq_eq  # a hold is all zeros; dynamic MPC's fallback is not
        if log:
            for key, v in zip(logs, (t, q, qdot, obs.q_eq, x_ee, cmd.dq_eq, contacts,
                                     tick.goal_distance, cmd.solved), strict=True):
                logs[key].append(v)
        q, qdot = tw.step(q_eq, substeps)
        k += 1

    duration = k * world.control_dt
    step_log = None
    if log:
        step_log = StepLog(
            t=np.array(logs["t"]), q=np.array(logs["q"]).reshape(-1, m),
            qdot=np.array(logs["qdot"]).reshape(-1, m),
            q_eq=np.array(logs["q_eq"]).reshape(-1, m),
            x_ee=np.array(logs["x_ee"]).reshape(-1, tw.d),
            dq_eq=np.array(logs["dq_eq"]).reshape(-1, m), contacts=logs["c"],
            distance=np.array(logs["distance"], float),
            solved=np.array(logs["solved"], bool),
        )
    return TrialRecord(
        outcome=outcome,
        duration=duration,
        time_to_complete=duration if outcome == Outcome.SUCCESS else float("nan"),
        path_length=path,
        final_distance=tw.distance(x_prev, goal),
        forces=ForceSamples.concat(samples),
        max_force=max_force,
        n_steps=k,
        solver_failures=failures,
        step_statuses=statuses,
        step_times=step_t[:k].copy(),
        build_times=build_t[:k].copy(),
        solve_times=solve_t[:k].copy(),
        wall_time=time.perf_counter() - wall0,
        physics_steps=k * substeps,
        log=step_log,
        max_force_truth=truth_max,
        truth=TruthSamples(np.array([r[0] for r in truth_rows], np.int32),
                           np.array([r[1] for r in truth_rows], dtype=object),
                           np.array([r[2] for r in truth_rows], np.float32),
                           np.array([r[3] for r in truth_rows], np.int16),
                           np.array([r[4] for r in truth_rows], np.float32)),
    )
