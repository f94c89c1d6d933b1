"""A baseline that ignores contact: a damped-least-squares Jacobian step toward a waypoint.

It shows what ignoring the skin costs: in contact the equilibrium angles keep moving toward
the goal while the arm is blocked, so the contact force grows until the trial fails.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from clutterbench.params import check_fields, param
from controllers.base import ArmModel, Command, Controller, Observation
from controllers.params import PREFIX

__all__ = ["NaiveParams", "NaiveController"]


@dataclass
class NaiveParams:
    """Parameters of :class:`NaiveController`; the ``controller`` group's ``naive_schema``
    (:func:`campaign.config.register_controller_schemas`), so ``conf/controller/naive.yaml``
    holds only what differs from these defaults.

    Attributes:
        speed: end-effector speed asked for [m/s]; the waypoint is ``speed·dt`` ahead.
        damping: damping λ of the least-squares step [m].
        dq_max: bound on each component of Δq_eq per control tick [rad].
    """

    speed: float = param(0.05, lo=0.0, lo_open=True)
    damping: float = param(0.05, lo=0.0, lo_open=True)
    dq_max: float = param(0.1, lo=0.0, lo_open=True)

    def __post_init__(self) -> None:
        check_fields(self, PREFIX)


class NaiveController(Controller):
    """Δq_eq = J_eeᵀ (J_ee J_eeᵀ + λ² I)⁻¹ Δx_des, clipped to ±dq_max and the joint limits."""

    name = "naive"

    def __init__(self, arm: ArmModel, f_threshold: float, dt: float,
                 params: NaiveParams | None = None) -> None:
        super().__init__(arm, f_threshold, dt)
        self.params = params or NaiveParams()

    def step(self, obs: Observation) -> Command:
        t0 = time.perf_counter()
        pr = self.params
        dx = self.waypoint(obs.x_ee, obs.goal, pr.speed * self.dt)
        J = self.arm.jacobian_ee(obs.q)
        # J is (d, m): d = 2 for a planar arm, 3 for a spatial one.
        dq = J.T @ np.linalg.solve(J @ J.T + pr.damping**2 * np.eye(J.shape[0]), dx)
        dq = np.clip(dq, -pr.dq_max, pr.dq_max)
        dq = np.clip(obs.q_eq + dq, self.arm.q_min, self.arm.q_max) - obs.q_eq
        return Command(dq_eq=dq, build_time=time.perf_counter() - t0)
