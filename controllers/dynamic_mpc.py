"""Dynamic MPC (Killpack et al. 2016, §3.4, Eqs. 26-35), solved with piqp.

Over a horizon of N = H_u + H_y + 1 steps of Δt_d the controller chooses Δq_eq[0..H_u]
(Δq_eq[k] = 0 for k > H_u) to

.. math::

    \\min\\; α‖Δx_{des} - J_{ee}(q[N] - q[0])‖² + β \\sum_{k=0}^{H_u}\\sum_i
    \\max(f_i[k+1] - f_{thr}, 0) + ζ \\sum_{k=0}^{H_u}\\sum_i \\max(|f_i[k+1] - f_i[k]|
    - Δf_{rate}, 0) + μ \\sum_{k=0}^{H_u} ‖Δq_{eq}[k]‖²

with f_i[k] = f_i + k_c n̂ᵢᵀJ_ci(q[k] − q[0]) and subject to the linear model of Eq. 30
(:mod:`controllers.linear_model`), q_min ≤ q[k+1] ≤ q_max, |Δq_eq[k]| ≤ Δq_max and
|2 M q̇[k+1]| ≤ d_impact f_thr Δt_impact for k = 0..N−1.

The QP is *condensed*: the states are affine in u = [Δq_eq[0]; …; Δq_eq[H_u]],
``x[k+1] = x_free[k+1] + Γ[k] u``, so its variables are u (rad) and the hinge slacks only
(newtons, ≥ 0, linear cost β or ζ), built by :func:`controllers.qp.solve_hinge_qp`. The
|·| of Eq. 28 splits exactly into two one-sided hinges since Δf_rate ≥ 0. The presolve there
drops every hinge and limit row that cannot bind inside the Δq_max box (most of them: far
from the joint limits, and force rates that cannot reach Δf_rate in one step), which is what
makes the solve fast. :attr:`DynamicMPC.last_prediction` keeps the predicted trajectory for
the model-accuracy study of paper §5 (assembled only when asked for).

The QP is assembled in one place, the ``numba`` kernel :func:`_assemble` (the linear model
of :func:`controllers.linear_model.discrete_model`, then the condensing and the cost and
constraint rows of :func:`_condensed_qp`): written with numpy on these 3 × 15 blocks it cost
~0.2 ms per step, nearly all of it call overhead. Its inputs are two named records, the
observation (:class:`Tick`) and the controller's fixed data (:class:`Horizon`), passed from
Python as plain tuples of their fields (see :mod:`controllers.qp`); its outputs are the
model and the :class:`Condensed` QP. :meth:`DynamicMPC.step` runs it and the presolve in one
kernel call (:func:`_step_form`) straight to piqp's data; :meth:`DynamicMPC.build` runs it
alone and returns the QP with what it was built from, for the prediction and the tests.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np

from controllers.base import ArmModel, Command, Controller, Observation, waypoint_step
from controllers.linear_model import (
    DiscreteModel,
    FrozenState,
    LinearModel,
    discrete_model,
    jacobians_with_ee,
)
from controllers.params import check_fields, gains, param
from controllers.qp import HingeQP, PiqpForm, piqp_form, solve_piqp_form
from controllers.smallmat import matmul

__all__ = ["Build", "DynamicMPC", "DynamicMPCParams", "Horizon", "Prediction", "Tick",
           "impact_dt"]

#: Smallest impact duration Δt_impact [s]: a + b·f_thr turns negative for large thresholds
#: when b < 0, which would make Eq. 35 infeasible for any motion.
IMPACT_DT_MIN = 0.01


def impact_dt(a: float, b: float, f_threshold: float) -> float:
    """Δt_impact = max(a + b·f_thr, :data:`IMPACT_DT_MIN`) [s], the impact duration of
    Eq. 35 for intercept a [s], slope b [s/N] and threshold f_thr [N]."""
    return max(a + b * f_threshold, IMPACT_DT_MIN)


class Horizon(NamedTuple):
    """What the kernels read of a :class:`DynamicMPC`, fixed at its construction.

    Attributes:
        K_p, K_d: the arm's joint stiffness [N·m/rad] and damping [N·m·s/rad], (m, m).
        k_c: model contact stiffness [N/m]. dt_d: model step Δt_d [s].
        q_min, q_max: joint limits, (m,) [rad].
        impulse_max: bound d_impact f_thr Δt_impact on every entry of 2 M q̇[k+1] [N·m·s].
        N: horizon H_u + H_y + 1 [steps]. nu: steps with free Δq_eq, H_u + 1.
        alpha, mu, beta, zeta: weights α [1/m²], μ [1/rad²], β, ζ [1/N] of Eqs. 26-29.
        f_thr: force threshold [N]. df_rate: allowed force change per step Δf_rate [N].
        waypoint: waypoint step size for Δx_des [m].
        u_max: Δq_max for every entry of u, (nu·m,) [rad].
    """

    K_p: np.ndarray
    K_d: np.ndarray
    k_c: float
    dt_d: float
    q_min: np.ndarray
    q_max: np.ndarray
    impulse_max: float
    N: int
    nu: int
    alpha: float
    mu: float
    beta: float
    zeta: float
    f_thr: float
    df_rate: float
    waypoint: float
    u_max: np.ndarray


class Tick(NamedTuple):
    """One observation as the kernels read it (float arrays, C order).

    Attributes:
        M: mass matrix M(q), (m, m) [kg·m²]. C: Coriolis matrix C(q, q̇), (m, m) [kg·m²/s].
        J_all: Jacobians of the n contact points and, last, of the end effector,
            (n + 1, 2, m) [m/rad].
        normals: contact normals n̂ᵢ, (n, 2). forces: measured forces f_i, (n,) [N].
        q, qdot, q_eq: joint angles [rad], rates [rad/s] and equilibrium angles [rad], (m,).
        x_ee, goal: end-effector and goal positions, (2,) [m].
    """

    M: np.ndarray
    C: np.ndarray
    J_all: np.ndarray
    normals: np.ndarray
    forces: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    q_eq: np.ndarray
    x_ee: np.ndarray
    goal: np.ndarray


class Condensed(NamedTuple):
    """The condensed QP: ``qp`` over u = [Δq_eq[0]; …; Δq_eq[H_u]] (nu·m,) [rad], and the
    predicted states x[k+1] = x_free[k+1] + Γ[k] u.

    Attributes:
        x_free: free response x_free[0..N], (N+1, 2m). Gam: Γ[0..N−1], (N, 2m, nu·m).
        qp: the hinge QP of Eqs. 26-35 (no structural masks).
    """

    x_free: np.ndarray
    Gam: np.ndarray
    qp: HingeQP


class Build(NamedTuple):
    """What :meth:`DynamicMPC.build` returns: the QP (with its structural masks), the linear
    model it came from, x_free (N+1, 2m) and Γ (N, 2m, nu·m) (see :class:`Condensed`)."""

    qp: HingeQP
    model: LinearModel
    x_free: np.ndarray
    Gam: np.ndarray


@numba.njit(cache=True)
def _condensed_qp(model: DiscreteModel, tick: Tick, hz: Horizon) -> Condensed:
    """Unroll Eq. 30 over the horizon and assemble the hinge QP of Eqs. 26-35.

    The input torque of step k is K_p q_eq[k+1] + τ_c0 + K_Σ q[0] with
    q_eq[k+1] = q_eq[0] + Σ_{j ≤ min(k, H_u)} Δq_eq[j], so x[k+1] = x_free[k+1] + Γ[k] u with
    block j of Γ[k] equal to Φ[k−j] = Σ_{l ≤ k−j} A_d^l B_q, B_q = B_tau_d K_p.

    The QP's constraint rows A (2Nm, nu·m) hold the q[k+1] limits first, then 2 M q̇[k+1];
    its hinge rows H (3·nu·n, nu·m) are [f_i[k+1] − f_thr; f_i[k+1] − f_i[k] − Δf_rate;
    −(f_i[k+1] − f_i[k]) − Δf_rate], k-major within each block; its radius r ≥ ‖u*‖₂ is inf
    when none is known.
    """
    A_d, B_tau_d, K_p, K_sum = model.A_d, model.B_tau_d, hz.K_p, model.K_sum
    N, nu, M, f0, f_thr, df_rate = hz.N, hz.nu, tick.M, tick.forces, hz.f_thr, hz.df_rate
    q_min, q_max, impulse_max = hz.q_min, hz.q_max, hz.impulse_max
    nx, m = B_tau_d.shape
    n, nU = f0.size, nu * m
    J_ee = np.ascontiguousarray(tick.J_all[n])
    F = hz.k_c * model.Jn  # k_c n̂ᵢᵀ J_ci: f_i[k] − f_i per unit q[k] − q[0], (n, m)
    x0 = np.concatenate((tick.qdot, tick.q))
    q0 = x0[m:]
    dx_des = waypoint_step(tick.x_ee, tick.goal, hz.waypoint)
    B_q = matmul(B_tau_d, K_p)
    # constant input of the free response
    drive = B_tau_d @ (model.tau_c0 + K_sum @ q0) + B_q @ tick.q_eq
    x_free = np.empty((N + 1, nx))
    x_free[0] = x0
    Phi = np.zeros((N, nx, m))
    for k in range(N):
        x_free[k + 1] = A_d @ x_free[k] + drive
        Phi[k] = B_q if k == 0 else matmul(A_d, Phi[k - 1]) + B_q
    Gam = np.zeros((N, nx, nU))
    for k in range(N):
        for j in range(min(k, nu - 1) + 1):
            Gam[k, :, j * m:(j + 1) * m] = Phi[k - j]

    # Eqs. 26 + 29: α‖e_x − T u‖² + μ‖u‖² with T = J_ee Γ_q[N−1], as ½uᵀPu + cᵀu.
    T = matmul(J_ee, Gam[N - 1, m:, :])
    e_x = dx_des - J_ee @ (x_free[N, m:] - q0)
    P = 2.0 * hz.alpha * matmul(T.T, T)
    c = -2.0 * hz.alpha * (T.T @ e_x)
    for i in range(nU):
        P[i, i] += 2.0 * hz.mu

    # Eqs. 32-33 and 35 for k = 0..N−1: rows on q[k+1] and 2 M q̇[k+1].
    A = np.empty((2 * N * m, nU))
    lo = np.empty(2 * N * m)
    hi = np.empty(2 * N * m)
    M2 = 2.0 * M
    for k in range(N):
        A[k * m:(k + 1) * m] = Gam[k, m:, :]
        A[(N + k) * m:(N + k + 1) * m] = matmul(M2, Gam[k, :m, :])
        impulse = M2 @ x_free[k + 1, :m]
        for i in range(m):
            lo[k * m + i] = q_min[i] - x_free[k + 1, m + i]
            hi[k * m + i] = q_max[i] - x_free[k + 1, m + i]
            lo[(N + k) * m + i] = -impulse_max - impulse[i]
            hi[(N + k) * m + i] = impulse_max - impulse[i]

    # Eq. 27: β max(f_i[k+1] − f_thr, 0); Eq. 28: ζ max(±(f_i[k+1] − f_i[k]) − Δf_rate, 0)
    # (with Δf_rate ≥ 0 the two signs never both bite, so |·| splits exactly), k = 0..H_u.
    nh = nu * n
    H = np.empty((3 * nh, nU))
    b = np.empty(3 * nh)
    w = np.empty(3 * nh)
    for k in range(nu):
        fG = matmul(F, Gam[k, m:, :])  # f_i[k+1] − f_i per unit u, (n, nU)
        f_rel = F @ (x_free[k + 1, m:] - q0)         # free response of f_i[k+1] − f_i
        for i in range(n):
            r = k * n + i
            H[r] = fG[i]
            b[r] = f_rel[i] + f0[i] - f_thr
            w[r] = hz.beta
            if k == 0:
                H[nh + r] = fG[i]
                b[nh + r] = f_rel[i]
            else:
                H[nh + r] = fG[i] - H[r - n]
                b[nh + r] = f_rel[i] - (b[r - n] - f0[i] + f_thr)
            H[2 * nh + r] = -H[nh + r]
            b[2 * nh + r] = -b[nh + r] - df_rate
            b[nh + r] -= df_rate
            w[nh + r] = hz.zeta
            w[2 * nh + r] = hz.zeta

    # Every term of Eqs. 26-29 is ≥ 0 and μ‖u‖² is one of them, so when u = 0 is feasible
    # the minimiser has μ‖u*‖² ≤ J(u*) ≤ J(0): a radius that tightens the presolve
    # (floored: a box of nearly zero width would only slow the interior point down).
    radius = np.inf
    if np.all(lo <= 0.0) and np.all(hi >= 0.0):
        J0 = hz.alpha * (e_x @ e_x)
        for r in range(3 * nh):
            if b[r] > 0.0:
                J0 += w[r] * b[r]
        radius = max(np.sqrt(J0 / hz.mu) * (1.0 + 1e-9), 1e-6)
    return Condensed(x_free, Gam, HingeQP(P, c, A, lo, hi, H, b, w, hz.u_max, radius))


@numba.njit(cache=True)
def _frozen(tick: Tick) -> FrozenState:
    """The linear model's view of a tick: M, C and the contacts (not the end effector)."""
    n = tick.forces.size
    return FrozenState(tick.M, tick.C, np.ascontiguousarray(tick.J_all[:n]), tick.normals,
                       tick.forces)


@numba.njit(cache=True)
def _assemble(tick: tuple, hz: tuple) -> tuple[DiscreteModel, Condensed]:
    """The one assembly of the QP: the linear model (:func:`discrete_model`) at the tick, then
    :func:`_condensed_qp`. ``tick`` and ``hz`` are the plain tuples of a :class:`Tick` and a
    :class:`Horizon` (see :mod:`controllers.qp` for why)."""
    t, h = Tick(*tick), Horizon(*hz)
    model = discrete_model(_frozen(t), h.K_p, h.K_d, h.k_c, h.dt_d)
    return model, _condensed_qp(model, t, h)


@numba.njit(cache=True)
def _step_form(tick: tuple, hz: tuple) -> PiqpForm:
    """One control tick from the arm model to piqp's data: :func:`_assemble`, then
    :func:`controllers.qp.piqp_form` with the presolve, in one kernel call."""
    return piqp_form(_assemble(tick, hz)[1].qp, True)


@dataclass
class DynamicMPCParams:
    """Parameters of :class:`DynamicMPC` (paper §3.4 and SPEC §3).

    Defaults are the original simulation values except Δq_max = 0.1 rad (SPEC §7).
    Out-of-range values raise :class:`~clutterbench.errors.ConfigError` at construction.

    Attributes:
        alpha: weight α of the end-effector term, Eq. 26 [1/m²].
        beta: weight β of the force-above-threshold hinge, Eq. 27 [1/N].
        zeta: weight ζ of the force-rate hinge, Eq. 28 [1/N].
        mu: weight μ of the control effort, Eq. 29 [1/rad²].
        waypoint: waypoint step size for Δx_des, Eq. 26 [m].
        dq_max: bound Δq_max,eq on each |Δq_eq[k]| entry, Eq. 34 [rad].
        df_rate: allowed force change per step Δf_rate, Eq. 28 [N].
        impact_dt_a: intercept a of Δt_impact = a + b·f_thr, Eq. 35 [s] (:func:`impact_dt`).
        impact_dt_b: slope b of Δt_impact, Eq. 35 [s/N].
        d_impact: moment arm d_impact, Eq. 22/35 [m].
        k_c: model contact stiffness k_c, Eq. 4 [N/m].
        H_u: last step with free control effort, Eqs. 26-34.
        H_y: steps after H_u with Δq_eq = 0.
        Kp: joint stiffness diagonal K_p the model assumes, Eq. 1 [N·m/rad]; None (the
            default) takes the arm's own, and a given one must equal it
            (:func:`controllers.params.model_gain`).
        Kd: joint damping diagonal K_d, Eq. 1 [N·m·s/rad]; likewise.
        dt_d: model discretisation step Δt_d, Eqs. 18-19 [s].
    """

    alpha: float = param(239.0, lo=0.0)
    beta: float = param(255.0, lo=0.0)
    zeta: float = param(0.743, lo=0.0)
    mu: float = param(15.0, lo=0.0, lo_open=True)  # μ > 0 keeps the QP strictly convex
    waypoint: float = param(0.015, lo=0.0, lo_open=True)
    dq_max: float = param(0.1, lo=0.0, lo_open=True)
    df_rate: float = param(35.0, lo=0.0)
    impact_dt_a: float = param(0.825)
    impact_dt_b: float = param(-0.025)
    d_impact: float = param(0.02, lo=0.0, lo_open=True)
    k_c: float = param(48000.0, lo=0.0)
    H_u: int = param(4, lo=0, kind=int)
    H_y: int = param(1, lo=0, kind=int)
    Kp: list[float] | None = param(None, lo=0.0, lo_open=True, kind=list)
    Kd: list[float] | None = param(None, lo=0.0, kind=list)
    dt_d: float = param(0.01, lo=0.0, lo_open=True)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class Prediction:
    """The linear model's prediction for the last solved step (paper §5, Figs. 8-11).

    Attributes:
        q: predicted joint angles q[1..N], (N, m) [rad].
        qdot: predicted joint rates q̇[1..N], (N, m) [rad/s].
        dq_eq: the full control sequence Δq_eq[0..N−1] (zeros after H_u), (N, m) [rad].
        q_eq: equilibrium angles applied during each step, q_eq[k+1], (N, m) [rad].
        forces: predicted normal forces f_i[1..N] of the model contacts, (N, n) [N].
        model: the linear model the prediction came from.
    """

    q: np.ndarray
    qdot: np.ndarray
    dq_eq: np.ndarray
    q_eq: np.ndarray
    forces: np.ndarray
    model: LinearModel


class DynamicMPC(Controller):
    """Dynamic MPC of Eqs. 26-35; see the module docstring for the optimisation problem.

    Args:
        arm: arm model giving M, C and the Jacobians.
        f_threshold: the task's contact force threshold f_thr [N].
        dt: control period [s] (the model step is ``params.dt_d``).
        params: controller parameters; the defaults are the paper's original values.

    After each solved step :attr:`last_prediction` holds the predicted trajectory.
    """

    name = "dynamic_mpc"

    def __init__(
        self,
        arm: ArmModel,
        f_threshold: float,
        dt: float,
        params: DynamicMPCParams | None = None,
    ) -> None:
        super().__init__(arm, f_threshold, dt)
        self.params = params or DynamicMPCParams()
        self.K_p, self.K_d = gains(self.params, arm)
        p = self.params
        self.impact_dt = impact_dt(p.impact_dt_a, p.impact_dt_b, self.f_threshold)
        #: Bound on every entry of 2 M q̇[k+1] (Eq. 35) [N·m·s].
        self.impulse_max = p.d_impact * self.f_threshold * self.impact_dt
        self.N = p.H_u + p.H_y + 1
        self.nu = p.H_u + 1
        N, nu, m = self.N, self.nu, arm.m
        self._col_step = np.arange(nu * m) // m  # horizon step of each entry of u
        self._mask_A = self._col_step[None, :] <= np.tile(np.repeat(np.arange(N), m), 2)[:, None]
        self._mask_H: dict[int, np.ndarray] = {}
        #: The kernels' fixed inputs; ``_hz`` is its plain tuple (see :mod:`controllers.qp`).
        self.horizon = Horizon(
            K_p=self.K_p, K_d=self.K_d, k_c=float(p.k_c), dt_d=float(p.dt_d),
            q_min=np.ascontiguousarray(arm.q_min, dtype=float),
            q_max=np.ascontiguousarray(arm.q_max, dtype=float),
            impulse_max=float(self.impulse_max), N=N, nu=nu, alpha=float(p.alpha),
            mu=float(p.mu), beta=float(p.beta), zeta=float(p.zeta), f_thr=self.f_threshold,
            df_rate=float(p.df_rate), waypoint=float(p.waypoint),
            u_max=np.full(nu * m, p.dq_max))
        self._hz = tuple(self.horizon)
        self._last: tuple | None = None
        self._prediction: Prediction | None = None
        self.n_failures = 0

    def reset(self) -> None:
        self._last = self._prediction = None
        self.n_failures = 0

    @property
    def last_prediction(self) -> Prediction | None:
        """The predicted trajectory of the last step, None when it failed or none was made.

        Built on first access from the same kernel (:meth:`build`): the trial loop never
        asks for it, the §5 study does at every tick it samples.
        """
        if self._prediction is None and self._last is not None:
            obs, u = self._last
            b = self.build(obs)
            m, N, nu = self.arm.m, self.N, self.nu
            x = b.x_free[1:] + b.Gam @ u
            dq = np.zeros((N, m))
            dq[:nu] = u.reshape(nu, m)
            self._prediction = Prediction(
                q=x[:, m:], qdot=x[:, :m], dq_eq=dq,
                q_eq=np.asarray(obs.q_eq, dtype=float) + np.cumsum(dq, axis=0),
                forces=b.model.predicted_forces(x[:, m:]), model=b.model,
            )
        return self._prediction

    # ------------------------------------------------------------------ step
    def tick(self, obs: Observation) -> Tick:
        """The kernels' view of an observation: the arm model's M, C and Jacobians at q."""
        arm, vec = self.arm, np.ascontiguousarray
        q, qdot = vec(obs.q, dtype=float), vec(obs.qdot, dtype=float)
        M, C = arm.mass_and_coriolis(q, qdot)
        contacts, x_ee = obs.contacts, vec(obs.x_ee, dtype=float)
        n = len(contacts)
        return Tick(M=M, C=C, J_all=jacobians_with_ee(arm, q, contacts, x_ee),
                    normals=vec(contacts.normal, dtype=float).reshape(n, 2),
                    forces=vec(contacts.force, dtype=float), q=q, qdot=qdot,
                    q_eq=vec(obs.q_eq, dtype=float), x_ee=x_ee, goal=vec(obs.goal, dtype=float))

    def build(self, obs: Observation) -> Build:
        """The QP of Eqs. 26-35 over u = [Δq_eq[0]; …; Δq_eq[H_u]] (nu·m,) [rad], as
        :meth:`step` assembles it, with its structural masks, the linear model, the free
        response x_free (N+1, 2m) and Γ (N, 2m, nu·m): the predicted states are
        x[k+1] = x_free[k+1] + Γ[k] u."""
        t = self.tick(obs)
        model, cq = _assemble(tuple(t), self._hz)
        n = t.forces.size
        J_c = t.J_all[:n]
        lm = LinearModel.of(model, FrozenState(t.M, t.C, J_c, t.normals, t.forces), self.K_p,
                            t.J_all[n], np.concatenate((t.qdot, t.q)), self.horizon.k_c,
                            self.horizon.dt_d)
        qp = cq.qp._replace(mask_A=self._mask_A, mask_H=self._causal(n))
        return Build(qp=qp, model=lm, x_free=cq.x_free, Gam=cq.Gam)

    def _causal(self, n: int) -> np.ndarray:
        """Structural non-zeros of the hinge rows for n contacts: Δq_eq[j] reaches the
        states from step j on (cached per n)."""
        if n not in self._mask_H:
            step = np.tile(np.repeat(np.arange(self.nu), n), 3)
            self._mask_H[n] = self._col_step[None, :] <= step[:, None]
        return self._mask_H[n]

    def step(self, obs: Observation) -> Command:
        t0 = time.perf_counter()
        m = self.arm.m
        t = self.tick(obs)
        form = _step_form(tuple(t), self._hz)
        sol = solve_piqp_form(form, self.nu * m, self._mask_A, self._causal(t.forces.size))
        build_time = time.perf_counter() - t0 - sol.solve_time
        self._prediction = None
        if not sol.solved:
            self.n_failures += 1
            self._last = None
            return Command(dq_eq=np.zeros(m), build_time=build_time,
                           solve_time=sol.solve_time, solved=False, status=sol.status)
        self._last = (obs, sol.u)
        return Command(dq_eq=sol.u[:m].copy(), build_time=build_time,
                       solve_time=sol.solve_time)
