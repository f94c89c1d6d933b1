"""What one trial produces: :class:`TrialRecord` (and, optionally, a per-step :class:`StepLog`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# The outcome values are the dataset's (its ``outcome`` column); re-exported here for the
# testbed, which sets all of them but ``ERROR``.
from clutterbench.dataset import Outcome

__all__ = ["Outcome", "TrialRecord", "StepLog", "TruthSamples", "BodyForces"]


@dataclass
class StepLog:
    """Per control tick log, k ticks. Arrays: t (k,), q, qdot, q_eq (k, m), x_ee (k, 2),
    dq_eq (k, m); contacts is a list of k :class:`controllers.base.Contacts`."""

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    q_eq: np.ndarray
    x_ee: np.ndarray
    dq_eq: np.ndarray
    contacts: list = field(default_factory=list)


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
        force_samples: every taxel force above the noise threshold, sampled at the control
            rate (100 Hz), in time order, shape (n_samples,) float32 [N].
        max_force: largest taxel force seen (0 if none) [N].
        n_steps: number of controller steps taken.
        solver_failures: controller steps where the solver failed and q_eq was held.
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
    force_samples: np.ndarray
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

    @property
    def success(self) -> bool:
        return self.outcome == Outcome.SUCCESS
