"""What one trial produces: :class:`TrialRecord` (and, optionally, a per-step :class:`StepLog`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# The outcome values are the dataset's (its ``outcome`` column); re-exported here for the
# testbed, which sets all of them but ``ERROR``.
from clutterbench.dataset import Outcome

__all__ = ["Outcome", "TrialRecord", "StepLog", "ForceSamples", "TruthSamples", "BodyForces"]


@dataclass
class StepLog:
    """Per control tick log of the k ticks at which the controller stepped.

    Attributes:
        t: time of each tick, (k,) [s].
        q, qdot: the arm's joint angles and rates the controller saw, (k, m) [rad], [rad/s].
        q_eq: the equilibrium angles before the tick's command, (k, m) [rad].
        x_ee: the hand's position, (k, d) [m].
        dq_eq: the command, (k, m) [rad], applied (all zeros where a controller held q_eq).
        distance: the hand's distance to the goal, (k,) [m].
        solved: whether the controller's solver succeeded (else q_eq was held, or moved by
            a fallback), (k,) bool.
        contacts: the k ticks' :class:`controllers.base.Contacts`.
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    q_eq: np.ndarray
    x_ee: np.ndarray
    dq_eq: np.ndarray
    contacts: list = field(default_factory=list)
    distance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    solved: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))


@dataclass
class ForceSamples:
    """Every taxel force above the noise threshold, at the control rate, in time order
    (the ``forces`` table's rows of one trial), n samples.

    Attributes:
        force: the taxel's normal force, (n,) float32 [N].
        tick: the control tick it was read at, (n,) int32 (time = tick · control_dt).
        link: the arm link carrying the taxel, (n,) int16.
        taxel: the taxel's index in its skin, (n,) int32.
        s: the taxel's distance along its link from the link's joint, (n,) float32 [m].
    """

    force: np.ndarray
    tick: np.ndarray
    link: np.ndarray
    taxel: np.ndarray
    s: np.ndarray

    @staticmethod
    def empty() -> ForceSamples:
        return ForceSamples(np.zeros(0, np.float32), np.zeros(0, np.int32),
                            np.zeros(0, np.int16), np.zeros(0, np.int32),
                            np.zeros(0, np.float32))

    @staticmethod
    def concat(parts: list[ForceSamples]) -> ForceSamples:
        """The samples of several ticks, in order."""
        if not parts:
            return ForceSamples.empty()
        return ForceSamples(*(np.concatenate([getattr(p, f) for p in parts])
                              for f in ("force", "tick", "link", "taxel", "s")))

    def __len__(self) -> int:
        return int(self.force.size)


@dataclass
class BodyForces:
    """The bodies pressing on the arm at one tick (the ground truth), b of them.

    Attributes:
        bodies: their labels (``post0``, ``leaf12``, ``ground``...), b entries.
        force: the magnitude of each one's resultant force on the arm, (b,) [N].
        taxels: how many taxels its contacts pressed above the noise threshold, (b,) int.
        taxel_max: the largest of those taxels' readings, (b,) [N] (0 when none).
    """

    bodies: list[str]
    force: np.ndarray
    taxels: np.ndarray
    taxel_max: np.ndarray

    @staticmethod
    def empty() -> BodyForces:
        return BodyForces([], np.zeros(0), np.zeros(0, np.int32), np.zeros(0))


@dataclass
class TruthSamples:
    """The simulator's contact forces by body (ground truth), one sample per body in
    contact per control tick whose resultant exceeds the noise threshold.

    Attributes:
        tick: the control tick of each sample, (n,) int32.
        body: the body pressing on the arm, (n,) str: ``post0``, ``leaf12``, ``ground``...
        force: the magnitude of its resultant force on the arm, (n,) float32 [N].
        taxels: how many taxels that body pressed above the noise threshold, (n,) int16.
        taxel_max: the largest of their readings, (n,) float32 [N] (0 when none): with
            ``taxels`` it says whether the skin saw the force as several taxels each near
            the threshold (the paper's §8.2 explanation of posts reading up to 2 f_thr).
    """

    tick: np.ndarray
    body: np.ndarray
    force: np.ndarray
    taxels: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int16))
    taxel_max: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))

    @staticmethod
    def empty() -> TruthSamples:
        return TruthSamples(np.zeros(0, np.int32), np.zeros(0, dtype=object),
                            np.zeros(0, np.float32), np.zeros(0, np.int16),
                            np.zeros(0, np.float32))

    def __len__(self) -> int:
        return int(self.force.size)


@dataclass
class TrialRecord:
    """The outcome of one reaching trial.

    Attributes:
        outcome: one of :class:`Outcome`.
        duration: simulated time when the trial ended [s].
        time_to_complete: ``duration`` for a success, NaN otherwise [s].
        path_length: length of the end-effector path [m].
        final_distance: distance from end effector to goal at the end [m].
        forces: every taxel force above the noise threshold, sampled at the control rate
            (100 Hz), in time order, with its tick, link, taxel and place on the link
            (:class:`ForceSamples`); ``force_samples`` is its forces, (n_samples,) float32 [N].
        max_force: largest taxel force seen (0 if none) [N].
        n_steps: number of controller steps taken.
        solver_failures: controller steps where no QP was solved: q_eq held, or moved by
            the controller's fallback (dynamic MPC's: toward q).
        step_statuses: how many issued commands had each status other than ``"solved"``
            (:attr:`controllers.base.Command.status`, e.g. dynamic MPC's
            ``"held:impulse+box"``), {status: ticks}.
        step_times: wall time of every controller step (build + solve), shape (n_steps,) [s].
        build_times, solve_times: its two parts, shape (n_steps,) [s].
        wall_time: wall-clock time of the whole trial, set-up included [s].
        physics_steps: number of physics steps simulated.
        log: optional per-step log.
        max_force_truth: largest resultant force one body exerted on the arm, from the
            simulator's contacts (the skin's ground truth) [N]; NaN where not measured
            (the planar loop).
        truth: the ground truth's samples (:class:`TruthSamples`; empty where not
            measured).
    """

    outcome: str
    duration: float
    time_to_complete: float
    path_length: float
    final_distance: float
    forces: ForceSamples
    max_force: float
    n_steps: int
    solver_failures: int
    step_times: np.ndarray
    build_times: np.ndarray
    solve_times: np.ndarray
    wall_time: float
    physics_steps: int
    log: StepLog | None = None
    max_force_truth: float = float("nan")
    truth: TruthSamples = field(default_factory=TruthSamples.empty)
    step_statuses: dict[str, int] = field(default_factory=dict)

    @property
    def force_samples(self) -> np.ndarray:
        """Every recorded taxel force, (n_samples,) float32 [N], in time order."""
        return self.forces.force

    @property
    def success(self) -> bool:
        return self.outcome == Outcome.SUCCESS
