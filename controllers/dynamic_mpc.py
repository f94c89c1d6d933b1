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
the model-accuracy study of paper §5.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from controllers.base import ArmModel, Command, Controller, Observation
from controllers.linear_model import LinearModel, linearise
from controllers.params import check_fields, gains, param
from controllers.qp import HingeQP, solve_hinge_qp

__all__ = ["DynamicMPC", "DynamicMPCParams", "Prediction"]

#: Smallest impact duration Δt_impact [s]: a + b·f_thr turns negative for large thresholds
#: when b < 0, which would make Eq. 35 infeasible for any motion.
IMPACT_DT_MIN = 0.01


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
        impact_dt_a: intercept a of Δt_impact = a + b·f_thr, Eq. 35 [s].
        impact_dt_b: slope b of Δt_impact, Eq. 35 [s/N].
        d_impact: moment arm d_impact, Eq. 22/35 [m].
        k_c: model contact stiffness k_c, Eq. 4 [N/m].
        H_u: last step with free control effort, Eqs. 26-34.
        H_y: steps after H_u with Δq_eq = 0.
        Kp: joint stiffness diagonal K_p, Eq. 1 [N·m/rad].
        Kd: joint damping diagonal K_d, Eq. 1 [N·m·s/rad].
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
    Kp: list[float] = param([30.0, 20.0, 15.0], lo=0.0, lo_open=True, kind=list)
    Kd: list[float] = param([15.0, 10.0, 8.0], lo=0.0, kind=list)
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
        self.K_p, self.K_d = gains(self.params, arm.m)
        p = self.params
        self.impact_dt = max(p.impact_dt_a + p.impact_dt_b * self.f_threshold, IMPACT_DT_MIN)
        #: Bound on every entry of 2 M q̇[k+1] (Eq. 35) [N·m·s].
        self.impulse_max = p.d_impact * self.f_threshold * self.impact_dt
        self.N = p.H_u + p.H_y + 1
        self.nu = p.H_u + 1
        N, nu = self.N, self.nu
        # Γ[k] block j is Φ[k−j] for j ≤ min(k, H_u): index arrays for one fancy gather.
        k, j = np.meshgrid(np.arange(N), np.arange(nu), indexing="ij")
        self._phi_idx = np.clip(k - j, 0, None)
        self._phi_mask = (j <= k)[:, :, None, None]
        m = arm.m
        self._col_step = np.arange(nu * m) // m  # horizon step of each entry of u
        self._mask_A = self._col_step[None, :] <= np.tile(np.repeat(np.arange(N), m), 2)[:, None]
        self._mask_H: dict[int, np.ndarray] = {}
        self._hinge: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        L = self.impulse_max
        self._lo = np.concatenate([np.tile(arm.q_min, N), np.full(N * m, -L)])
        self._hi = np.concatenate([np.tile(arm.q_max, N), np.full(N * m, L)])
        self._mu_I = 2.0 * p.mu * np.eye(nu * m)
        self._u_max = np.full(nu * m, p.dq_max)
        self.last_prediction: Prediction | None = None
        self.n_failures = 0

    def reset(self) -> None:
        self.last_prediction = None
        self.n_failures = 0

    # ------------------------------------------------------------------ condensing
    def _condense(self, lm: LinearModel, q_eq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Free response x_free[0..N] (N+1, 2m) and Γ (N, 2m, nu·m) with
        x[k+1] = x_free[k+1] + Γ[k] u: Eq. 30 unrolled with inputs
        q_eq[k+1] = q_eq[0] + Σ_{j≤k} Δq_eq[j]."""
        m, N = lm.m, self.N
        B_q = lm.B_d[:, :m]
        # Y_k = [x_free[k], Φ_{k−1}] obeys Y_{k+1} = A_d Y_k + [w, B_q], Y_0 = [x0, 0], where
        # Φ_i = Σ_{l≤i} A_d^l B_q is the response to a unit step of q_eq held from step 0.
        drive = np.empty((2 * m, 1 + m))
        drive[:, 0] = B_q @ q_eq + lm.drift()
        drive[:, 1:] = B_q
        Y = np.empty((N + 1, 2 * m, 1 + m))
        Y[0, :, 0], Y[0, :, 1:] = lm.x0, 0.0
        for k in range(N):
            Y[k + 1] = lm.A_d @ Y[k] + drive
        Gam = Y[1:, :, 1:][self._phi_idx] * self._phi_mask  # (N, nu, 2m, m)
        return Y[:, :, 0], Gam.transpose(0, 2, 1, 3).reshape(N, 2 * m, self.nu * m)

    # ------------------------------------------------------------------ step
    def build(self, obs: Observation) -> tuple[HingeQP, LinearModel, np.ndarray, np.ndarray]:
        """The QP of Eqs. 26-35 over u = [Δq_eq[0]; …; Δq_eq[H_u]] (nu·m,) [rad].

        Returns the problem, the linear model, the free response x_free (N+1, 2m) and
        Γ (N, 2m, nu·m) so that the predicted states are x[k+1] = x_free[k+1] + Γ[k] u.
        """
        p, arm = self.params, self.arm
        m, N, nu = arm.m, self.N, self.nu
        q0 = np.asarray(obs.q, dtype=float)
        lm = linearise(arm, q0, obs.qdot, obs.contacts, self.K_p, self.K_d, p.k_c, p.dt_d,
                       x_ee=obs.x_ee)
        n, nU = lm.forces.size, nu * m
        x_free, Gam = self._condense(lm, np.asarray(obs.q_eq, dtype=float))
        qd_f, q_f = x_free[:, :m], x_free[:, m:]
        G_v, G_q = Gam[:, :m], Gam[:, m:]  # (N, m, nU)
        F = lm.f_rows  # (n, m) [N/rad]

        # Eqs. 26 + 29: α‖e_x − T u‖² + μ‖u‖² with T = J_ee Γ_q[N−1], as ½uᵀPu + cᵀu.
        T = lm.J_ee @ G_q[-1]
        e_x = self.waypoint(obs.x_ee, obs.goal, p.waypoint) - lm.J_ee @ (q_f[-1] - q0)
        P = 2.0 * p.alpha * (T.T @ T) + self._mu_I
        c = -2.0 * p.alpha * (T.T @ e_x)

        # Eqs. 32-33 and 35 for k = 0..N−1: rows on q[k+1] and 2 M q̇[k+1].
        A = np.concatenate([G_q.reshape(N * m, nU), (2.0 * lm.M @ G_v).reshape(N * m, nU)])
        free = np.concatenate([q_f[1:].ravel(), (2.0 * qd_f[1:] @ lm.M.T).ravel()])
        lo, hi = self._lo - free, self._hi - free

        # Eq. 27: β max(f_i[k+1] − f_thr, 0); Eq. 28: ζ max(±(f_i[k+1] − f_i[k]) − Δf_rate, 0)
        # (with Δf_rate ≥ 0 the two signs never both bite, so |·| splits exactly), k = 0..H_u.
        fG = F @ G_q[:nu]  # force change f_i[k+1] − f_i per unit u, (nu, n, nU)
        dfG = fG.copy()
        dfG[1:] -= fG[:-1]  # f_i[k+1] − f_i[k]
        f_rel = (q_f[1 : nu + 1] - q0) @ F.T  # free response of f_i[k+1] − f_i, (nu, n)
        df_free = f_rel.copy()
        df_free[1:] -= f_rel[:-1]
        dfG = dfG.reshape(nu * n, nU)
        H = np.concatenate([fG.reshape(nu * n, nU), dfG, -dfG])
        df_free = df_free.ravel()
        b = np.concatenate([(f_rel + lm.forces).ravel(), df_free, -df_free])
        b -= self._hinge_const(n)[0]
        w = self._hinge_const(n)[1]

        # Every term of Eqs. 26-29 is ≥ 0 and μ‖u‖² is one of them, so when u = 0 is feasible
        # the minimiser has μ‖u*‖² ≤ J(u*) ≤ J(0): a radius that tightens the presolve.
        radius = np.inf
        if lo.max() <= 0.0 <= hi.min():
            J0 = p.alpha * (e_x @ e_x) + w @ np.maximum(b, 0.0)
            # (floored: a box of nearly zero width would only slow the interior point down)
            radius = max(np.sqrt(J0 / p.mu) * (1.0 + 1e-9), 1e-6)
        qp = HingeQP(P=P, c=c, A=A, lo=lo, hi=hi, H=H, b=b, w=w, u_max=self._u_max,
                     radius=radius, mask_A=self._mask_A, mask_H=self._causal(n))
        return qp, lm, x_free, Gam

    def _causal(self, n: int) -> np.ndarray:
        """Structural non-zeros of the hinge rows for n contacts: Δq_eq[j] reaches the
        states from step j on (cached per n)."""
        if n not in self._mask_H:
            step = np.tile(np.repeat(np.arange(self.nu), n), 3)
            self._mask_H[n] = self._col_step[None, :] <= step[:, None]
        return self._mask_H[n]

    def _hinge_const(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Per-hinge constants for n contacts (cached): the offsets [f_thr; Δf_rate; Δf_rate]
        [N] subtracted in b, and the weights [β; ζ; ζ]."""
        if n not in self._hinge:
            k = self.nu * n
            p = self.params
            self._hinge[n] = (np.repeat([self.f_threshold, p.df_rate, p.df_rate], k),
                              np.repeat([p.beta, p.zeta, p.zeta], k))
        return self._hinge[n]

    def step(self, obs: Observation) -> Command:
        t0 = time.perf_counter()
        m, N, nu = self.arm.m, self.N, self.nu
        qp, lm, x_free, Gam = self.build(obs)
        sol = solve_hinge_qp(qp)
        build_time = time.perf_counter() - t0 - sol.solve_time
        if not sol.solved:
            self.n_failures += 1
            self.last_prediction = None
            return Command(dq_eq=np.zeros(m), build_time=build_time,
                           solve_time=sol.solve_time, solved=False, status=sol.status)
        x = x_free[1:] + Gam @ sol.u
        dq = np.zeros((N, m))
        dq[:nu] = sol.u.reshape(nu, m)
        self.last_prediction = Prediction(
            q=x[:, m:], qdot=x[:, :m], dq_eq=dq,
            q_eq=np.asarray(obs.q_eq, dtype=float) + np.cumsum(dq, axis=0),
            forces=lm.predicted_forces(x[:, m:]), model=lm,
        )
        return Command(dq_eq=dq[0].copy(), build_time=build_time, solve_time=sol.solve_time)
