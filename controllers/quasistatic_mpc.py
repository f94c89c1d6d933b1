"""Quasistatic MPC (Jain et al. 2013), the paper's baseline (docs/design.md §2, facts from the
original code).

A single-step, quasistatic model: the arm is a set of joint springs K_j = K_p, contacts are
springs K_ci = k_c n̂ᵢn̂ᵢᵀ, and after a change Δφ = Δq_eq of the equilibrium angles the arm
settles where joint and contact torques balance,

.. math::

    K_j(Δφ − Δq) = \\sum_i J_{ci}^T K_{ci} J_{ci} Δq
    \\;\\Rightarrow\\; Δq = P_2 K_j Δφ,\\quad P_2 = (\\textstyle\\sum_i J_{ci}^T K_{ci} J_{ci}
    + K_j)^{-1}

with hand motion Δx = J_ee Δq and normal-force changes Δf_i = n̂ᵢᵀ K_ci J_ci Δq. The
controller solves

.. math::

    \\min_{Δφ}\\; ‖Δx_g − J_{ee} P_2 K_j Δφ‖² + w‖K_j Δφ‖²
    + \\sum_{i:\\, f_i > f_{thr}} \\big((Δf_i + δ)² − δ²\\big)

subject to δf_min,i ≤ Δf_i ≤ δf_max,i and q_min ≤ q + Δq ≤ q_max, where
δf_max = min(f_thr − f_i, ḟ_max Δt), δf_min = max(−f_thr − f_i, −ḟ_max Δt), and for a contact
already above f_thr, δf_max = −0.01 N and δf_min = −10 N. The hand step is
Δx_g = min(‖goal − x_ee‖, v_hand Δt) along the error.

Scaling: the natural cost is ~1e-7 (a 0.5 mm hand step squared) and Δφ ~ 1e-3 rad, far
below piqp's tolerances, so the QP is posed in z = Δφ/s with s = v_hand·Δt [rad] and the cost
divided by s² [m²]; neither changes the minimiser.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numba
import numpy as np

from clutterbench.params import check_fields, param
from controllers.base import ArmModel, Command, Controller, Observation, waypoint_step
from controllers.linear_model import contact_rows, jacobians_with_ee
from controllers.params import PREFIX, model_gain
from controllers.qp import HingeQP, PiqpForm, piqp_form
from controllers.solvers import SOLVERS, make_solver

__all__ = ["QuasistaticMPC", "QuasistaticMPCParams"]


@dataclass
class QuasistaticMPCParams:
    """Parameters of :class:`QuasistaticMPC` (Jain et al. 2013, docs/design.md §2).

    The one home of every default, unit and meaning: the ``controller`` group's
    ``quasistatic_mpc_schema`` is this dataclass
    (:func:`campaign.config.register_controller_schemas`), so
    ``conf/controller/quasistatic_mpc.yaml`` holds only what differs from these defaults.
    Defaults are the values of the original code (docs/design.md §2); the lab's source of
    each is in :class:`controllers.quasistatic_paper.QuasistaticMPCPaperParams`.

    Attributes:
        k_c: k_c, the model's contact stiffness K_c = k_c n̂n̂ᵀ [N/m].
        w: w, weight of the joint-torque term w‖K_j Δφ‖² [m²/(N·m)²].
        delta: δ, offset of the term Σ (Δf_i + δ)² − δ² pushing forces above f_thr down
            [N].
        force_rate: ḟ_max, force change bound |Δf_i| ≤ ḟ_max·Δt below threshold [N/s].
        hand_speed: v_hand, hand step Δx_g = min(‖goal − x_ee‖, v_hand·Δt) [m/s].
        df_above_max: δf_max for a contact already above f_thr [N] (negative: the force
            must drop).
        df_above_min: δf_min for a contact already above f_thr [N].
        Kp: K_j = K_p diagonal, the joint stiffness of the arm's impedance controller
            [N·m/rad]. None (the default) takes the arm's own, and a given one must equal
            it (:func:`controllers.params.model_gain`); the configs give the simulated
            arm's, ``${world.arm.Kp}``, so that the trial key records it.
        solver: the QP solver of each step, a name in :data:`controllers.solvers.SOLVERS`
            (controllers/solvers.py): ``"daqp"`` (default) or ``"piqp"`` (controller
            revision 1's).
        perturb: ε: each command Δq_eq multiplied by (1 + ε), the re-baseline's noise
            floor (:mod:`controllers.perturbed`, docs/benchmarks.md) [-]; None (default): off.
    """

    k_c: float = param(1000.0, lo=0.0)
    w: float = param(1e-5, lo=0.0)
    delta: float = param(0.2, lo=0.0)
    force_rate: float = param(10.0, lo=0.0, lo_open=True)
    hand_speed: float = param(0.05, lo=0.0, lo_open=True)
    df_above_max: float = param(-0.01, hi=0.0)
    df_above_min: float = param(-10.0, hi=0.0)
    Kp: list[float] | None = param(None, lo=0.0, lo_open=True, kind=list)
    solver: str = param("daqp", kind=str, choices=tuple(SOLVERS))
    perturb: float | None = param(None, lo=-1e-6, hi=1e-6)

    def __post_init__(self) -> None:
        check_fields(self, PREFIX)


@dataclass(frozen=True)
class QuasistaticModel:
    """The single-step model at one tick; every map takes Δφ [rad] (m,).

    Attributes:
        K_j: joint stiffness, (m, m) [N·m/rad].
        P2: (Σ J_ciᵀK_ciJ_ci + K_j)⁻¹, (m, m) [rad/(N·m)].
        dq: Δq = P2 K_j Δφ map, (m, m).
        dx: Δx = J_ee P2 K_j Δφ map, (d, m) [m/rad] (d = 2 planar, 3 spatial).
        df: Δf_i = n̂ᵢᵀK_ciJ_ci P2 K_j Δφ map, (n, m) [N/rad].
    """

    K_j: np.ndarray
    P2: np.ndarray
    dq: np.ndarray
    dx: np.ndarray
    df: np.ndarray


@numba.njit(cache=True)
def _step_form(J: np.ndarray, normals: np.ndarray, f: np.ndarray, q: np.ndarray,
               x_ee: np.ndarray, goal: np.ndarray, K_j: np.ndarray, q_min: np.ndarray,
               q_max: np.ndarray, consts: np.ndarray, box_lo: np.ndarray,
               box_hi: np.ndarray) -> PiqpForm:
    """:meth:`QuasistaticMPC.build` and piqp's form of its QP as one kernel (for ``step``).

    The operations of ``model`` and ``build`` in their order, matrix products and the
    inverse through the same BLAS/LAPACK routines (``np.dot``, ``solve(·, I)`` is numpy's
    ``inv``), so the form is bit for bit ``piqp_form(build(obs))``
    (tests/test_quasistatic_mpc.py); in numpy the build cost ~100 µs of call overhead.

    Args:
        J: Jacobians of the contacts then the hand, (n + 1, d, m).
        normals, f: contact normals (n, d) and forces (n,) [N].
        q, x_ee, goal: joint angles (m,) [rad], hand and goal (d,) [m].
        K_j, q_min, q_max: joint stiffness (m, m), joint limits (m,).
        consts: k_c, w, δ, ḟ_max Δt, f_thr, δf_max and δf_min above f_thr, s.
        box_lo, box_hi: bounds of extra rows s·I z (the paper loop's box on Δφ), (m,) each,
            or empty for none.
    """
    k_c, w, delta, rate, f_thr, df_above_max, df_above_min, s = consts
    n, m, d = f.size, q.size, J.shape[1]
    # model(): F = k_c n̂ᵢᵀJ_ci (the einsum's sum over a, from zero, in order), P2, the maps.
    F = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            acc = 0.0
            for a in range(d):
                acc += normals[i, a] * J[i, a, j]
            F[i, j] = k_c * acc
    K_sum = np.dot(F.T, F / k_c) if n else np.zeros((m, m))
    P2 = np.linalg.solve(K_sum + K_j, np.eye(m))
    dq = np.dot(P2, K_j)
    dx = np.dot(np.ascontiguousarray(J[n]), dq)
    df = np.dot(F, dq)
    # build()
    dx_g = waypoint_step(x_ee, goal, s)
    above = f > f_thr
    D = df[above]
    D_sum = np.zeros(m)
    if D.shape[0]:
        D_sum[:] = D[0]
        for i in range(1, D.shape[0]):
            D_sum += D[i]
    P = 2.0 * (np.dot(dx.T, dx) + np.dot(w * K_j.T, K_j) + np.dot(D.T, D))
    c = np.dot(-2.0 * dx.T, dx_g) + 2.0 * delta * D_sum
    df_max = np.where(above, df_above_max, np.minimum(f_thr - f, rate))
    df_min = np.where(above, df_above_min, np.maximum(-f_thr - f, -rate))
    n_box = box_lo.size
    A = np.empty((n + m + n_box, m))
    lo = np.empty(n + m + n_box)
    hi = np.empty(n + m + n_box)
    A[:n], A[n:n + m] = df * s, dq * s
    lo[:n], lo[n:n + m] = df_min, q_min - q
    hi[:n], hi[n:n + m] = df_max, q_max - q
    if n_box:
        A[n + m:] = np.eye(m) * s
        lo[n + m:], hi[n + m:] = box_lo, box_hi
    qp = HingeQP(P, c / s, A, lo, hi, np.zeros((0, m)), np.zeros(0), np.zeros(0),
                 np.full(m, np.inf), np.inf, None, None)
    return piqp_form(qp, False)


class QuasistaticMPC(Controller):
    """Quasistatic MPC; see the module docstring for the model and the problem.

    Args:
        arm: arm model (Jacobians, joint limits).
        f_threshold: the task's force threshold f_thr [N].
        dt: control period Δt [s].
        params: controller parameters; defaults are the original values.
    """

    name = "quasistatic_mpc"

    def __init__(self, arm: ArmModel, f_threshold: float, dt: float,
                 params: QuasistaticMPCParams | None = None) -> None:
        super().__init__(arm, f_threshold, dt)
        self.params = params or QuasistaticMPCParams()
        self.K_j = np.diag(model_gain(self.params, arm, "Kp"))
        self.n_failures = 0
        self.solver = make_solver(self.params.solver)
        m = arm.m
        # The QP's empty hinge part and unbounded box, the same every tick (nothing writes
        # into a HingeQP's arrays).
        self._no_hinge = (np.zeros((0, m)), np.zeros(0), np.zeros(0), np.full(m, np.inf))
        p = self.params
        # _step_form's scalars, computed as build() computes them.
        self._consts = np.array([
            p.k_c, p.w, p.delta, p.force_rate * self.dt, self.f_threshold, p.df_above_max,
            p.df_above_min, p.hand_speed * self.dt])
        self._no_box = np.zeros(0)

    def reset(self) -> None:
        self.n_failures = 0

    def model(self, obs: Observation) -> QuasistaticModel:
        """The quasistatic model at the observation's configuration."""
        c, n, m = obs.contacts, len(obs.contacts), self.arm.m
        J = jacobians_with_ee(self.arm, np.asarray(obs.q, dtype=float), c, obs.x_ee)
        F = contact_rows(J[:n], c.normal, self.params.k_c)  # k_c n̂ᵢᵀ J_ci, (n, m)
        K_sum = F.T @ (F / self.params.k_c) if n else np.zeros((m, m))
        P2 = np.linalg.inv(K_sum + self.K_j)
        dq = P2 @ self.K_j
        return QuasistaticModel(K_j=self.K_j, P2=P2, dq=dq, dx=J[n] @ dq, df=F @ dq)

    def build(self, obs: Observation) -> tuple[HingeQP, float, QuasistaticModel]:
        """The QP in z = Δφ/s; returns it, the scale s [rad] and the model."""
        p = self.params
        s = p.hand_speed * self.dt
        qm = self.model(obs)
        f = np.asarray(obs.contacts.force, dtype=float)
        dx_g = self.waypoint(obs.x_ee, obs.goal, s)
        above = f > self.f_threshold
        # Σ (Δf_i + δ)² − δ² over contacts above threshold = Δfᵀ Δf + 2δ Σ Δf_i.
        D = qm.df[above]
        P = 2.0 * (qm.dx.T @ qm.dx + p.w * qm.K_j.T @ qm.K_j + D.T @ D)
        c = -2.0 * qm.dx.T @ dx_g + 2.0 * p.delta * D.sum(axis=0)
        rate = p.force_rate * self.dt
        df_max = np.where(above, p.df_above_max, np.minimum(self.f_threshold - f, rate))
        df_min = np.where(above, p.df_above_min, np.maximum(-self.f_threshold - f, -rate))
        q = np.asarray(obs.q, dtype=float)
        # With Δφ = s z and the cost divided by s²: P_z = P, c_z = c / s, rows A_z = A s.
        H, b, w, u_max = self._no_hinge
        qp = HingeQP(
            P=P, c=c / s, A=np.concatenate((qm.df, qm.dq)) * s,
            lo=np.concatenate((df_min, self.arm.q_min - q)),
            hi=np.concatenate((df_max, self.arm.q_max - q)), H=H, b=b, w=w, u_max=u_max,
        )
        return qp, s, qm

    def form(self, obs: Observation, box_lo: np.ndarray | None = None,
             box_hi: np.ndarray | None = None) -> tuple[PiqpForm, float]:
        """piqp's form of :meth:`build`'s QP (no presolve) in one kernel, bit for bit, and the
        scale s [rad]; ``box_lo``, ``box_hi`` (m,) add rows box_lo ≤ s z ≤ box_hi."""
        c, n = obs.contacts, len(obs.contacts)
        q = np.asarray(obs.q, dtype=float)
        J = jacobians_with_ee(self.arm, q, c, obs.x_ee)
        no_box = self._no_box
        form = _step_form(
            J, np.asarray(c.normal, dtype=float).reshape(n, J.shape[1]),
            np.asarray(c.force, dtype=float), q, np.asarray(obs.x_ee, dtype=float),
            np.asarray(obs.goal, dtype=float), self.K_j, self.arm.q_min, self.arm.q_max,
            self._consts, no_box if box_lo is None else box_lo,
            no_box if box_hi is None else box_hi)
        return form, float(self._consts[-1])

    def step(self, obs: Observation) -> Command:
        t0 = time.perf_counter()
        form, s = self.form(obs)
        sol = self.solver.solve(form, self.arm.m)
        build_time = time.perf_counter() - t0 - sol.solve_time
        if not sol.solved:
            self.n_failures += 1
            return Command(dq_eq=np.zeros(self.arm.m), build_time=build_time,
                           solve_time=sol.solve_time, solved=False, status=sol.status)
        return Command(dq_eq=sol.u * s, build_time=build_time, solve_time=sol.solve_time)
