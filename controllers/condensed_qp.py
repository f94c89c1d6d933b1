"""The dynamic MPC's QP (Eqs. 26-35) condensed and assembled, as ``numba`` kernels.

The states over the horizon are affine in u = [Δq_eq[0]; …; Δq_eq[H_u]] (nu·m,) [rad],
``x[k+1] = x_free[k+1] + Γ[k] u`` (Eq. 30 unrolled), so the QP's variables are u and the
hinge slacks only (:mod:`controllers.qp`). The QP is assembled in one place,
:func:`assemble`: the linear model of :func:`controllers.linear_model.discrete_model` at the
tick, then the condensing and the cost, constraint and hinge rows of :func:`condensed_qp`.
Written with numpy on these 3 × 15 blocks it cost ~0.2 ms per step, nearly all of it call
overhead. :func:`step_form` runs it and the presolve in one kernel call, straight to piqp's
data (:meth:`controllers.dynamic_mpc.DynamicMPC.step`);
:meth:`~controllers.dynamic_mpc.DynamicMPC.build` calls :func:`assemble` alone.

The inputs are two named records, the observation (:class:`Tick`) and the controller's fixed
data (:class:`Horizon`), passed from Python as plain tuples of their fields (``tuple(tick)``:
numba types a NamedTuple argument in Python, ~4 µs per call; see :mod:`controllers.qp`); the
outputs are the model (:class:`~controllers.linear_model.DiscreteModel`) and the
:class:`Condensed` QP.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from controllers.base import waypoint_step
from controllers.linear_model import DiscreteModel, FrozenState, discrete_model
from controllers.qp import HingeQP, PiqpForm, piqp_form
from controllers.smallmat import matmul

__all__ = ["Condensed", "Horizon", "Tick", "assemble", "condensed_qp", "step_form"]


class Horizon(NamedTuple):
    """What the kernels read of a :class:`~controllers.dynamic_mpc.DynamicMPC`, fixed at its
    construction.

    Attributes:
        K_p, K_d: the arm's joint stiffness [N·m/rad] and damping [N·m·s/rad], (m, m).
        k_c: model contact stiffness [N/m]. dt_d: model step Δt_d [s].
        q_min, q_max: joint limits, (m,) [rad].
        impulse_max: bound d_impact f_thr Δt_impact on every entry of 2 M q̇[k+1] [N·m·s].
        N: horizon H_u + H_y + 1 [steps]. nu: steps with free Δq_eq, H_u + 1.
        alpha, mu, beta, zeta: weights α [1/m²], μ [1/rad²], β, ζ [1/N] of Eqs. 26-29.
        f_thr: force threshold [N]. df_rate: allowed force change per step Δf_rate [N].
        waypoint: waypoint step size for Δx_des [m].
        u_max: Δq_max for every entry of u, (nu·m,) [rad] (Eq. 34); inf when Eq. 36
            replaces it.
        tau_limit: Eq. 36's joint-torque rows τ_min ≤ K_p(q_eq[k+1] − q[k]) − K_d q̇[k] ≤
            τ_max, k = 0..N−1, with τ_max = −τ_min = ``tau_max`` (m,) [N·m], in A.
        impulse_soft: Eq. 35 as a hinge penalty ``impulse_weight`` [1/(N·m·s)] on
            |2 M q̇[k+1]| − impulse_max in place of its constraint rows.
        dgrav: add the tick's d_grav (Eq. 37, Algorithm 1) to the α term's target.
        f_margin: margin [N] below f_thr where Eq. 27's hinge starts (0: the paper's).
        f_scale: c [1/N] of the lab code's relative force rows: contact i's Eq. 27-28
            weights divided by c·|f_thr − f_margin − f_i| (0: off, the paper's).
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
    tau_limit: bool
    tau_max: np.ndarray
    impulse_soft: bool
    impulse_weight: float
    dgrav: bool
    f_margin: float
    f_scale: float


class Tick(NamedTuple):
    """One observation as the kernels read it (float arrays, C order).

    Attributes:
        M: mass matrix M(q), (m, m) [kg·m²]. C: Coriolis matrix C(q, q̇), (m, m) [kg·m²/s].
        J_all: Jacobians of the n contact points and, last, of the end effector,
            (n + 1, d, m) [m/rad]; d = 2 (planar) or 3 (spatial).
        normals: contact normals n̂ᵢ, (n, d). forces: measured forces f_i, (n,) [N].
        q, qdot, q_eq: joint angles [rad], rates [rad/s] and equilibrium angles [rad], (m,).
        x_ee, goal: end-effector and goal positions, (d,) [m].
        d_grav: the integral term of Eq. 37 (Algorithm 1), (d,) [m]; read only when
            :attr:`Horizon.dgrav`.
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
    d_grav: np.ndarray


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


@numba.njit(cache=True)
def condensed_qp(model: DiscreteModel, tick: Tick, hz: Horizon) -> Condensed:
    """Unroll Eq. 30 over the horizon and assemble the hinge QP of Eqs. 26-35.

    The input torque of step k is K_p q_eq[k+1] + τ_c0 + K_Σ q[0] with
    q_eq[k+1] = q_eq[0] + Σ_{j ≤ min(k, H_u)} Δq_eq[j], so x[k+1] = x_free[k+1] + Γ[k] u with
    block j of Γ[k] equal to Φ[k−j] = Σ_{l ≤ k−j} A_d^l B_q, B_q = B_tau_d K_p.

    The QP's constraint rows A (r, nu·m) hold the q[k+1] limits first (N·m), then
    2 M q̇[k+1] (N·m, unless Eq. 35 is soft), then Eq. 36's torques (N·m, when on); its
    hinge rows H (3·nu·n [+ 2·N·m], nu·m) are [f_i[k+1] − f_thr; f_i[k+1] − f_i[k] −
    Δf_rate; −(f_i[k+1] − f_i[k]) − Δf_rate], k-major within each block, then (Eq. 35 soft)
    ±2 M q̇[k+1] − impulse_max; its radius r ≥ ‖u*‖₂ is inf when none is known.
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
    # Eq. 37 (§7.2): the target Δx_des + d_grav, the integral pushing against the error the
    # model cannot see (gravity compensation's).
    T = matmul(J_ee, Gam[N - 1, m:, :])
    e_x = dx_des - J_ee @ (x_free[N, m:] - q0)
    if hz.dgrav:
        e_x = e_x + tick.d_grav
    P = 2.0 * hz.alpha * matmul(T.T, T)
    c = -2.0 * hz.alpha * (T.T @ e_x)
    for i in range(nU):
        P[i, i] += 2.0 * hz.mu

    # Eqs. 32-33 and 35 for k = 0..N−1: rows on q[k+1] and 2 M q̇[k+1]; Eq. 36 after them.
    n_imp = 0 if hz.impulse_soft else N * m
    n_tau = N * m if hz.tau_limit else 0
    n_A = N * m + n_imp + n_tau
    A = np.empty((n_A, nU))
    lo = np.empty(n_A)
    hi = np.empty(n_A)
    M2 = 2.0 * M
    for k in range(N):
        A[k * m:(k + 1) * m] = Gam[k, m:, :]
        for i in range(m):
            lo[k * m + i] = q_min[i] - x_free[k + 1, m + i]
            hi[k * m + i] = q_max[i] - x_free[k + 1, m + i]
        if not hz.impulse_soft:
            A[(N + k) * m:(N + k + 1) * m] = matmul(M2, Gam[k, :m, :])
            impulse = M2 @ x_free[k + 1, :m]
            for i in range(m):
                lo[(N + k) * m + i] = -impulse_max - impulse[i]
                hi[(N + k) * m + i] = impulse_max - impulse[i]
    if hz.tau_limit:
        _torque_rows(tick.q_eq, x_free, Gam, hz, A[N * m + n_imp:], lo[N * m + n_imp:],
                     hi[N * m + n_imp:])

    # Eq. 27: β max(f_i[k+1] − f_thr, 0); Eq. 28: ζ max(±(f_i[k+1] − f_i[k]) − Δf_rate, 0)
    # (with Δf_rate ≥ 0 the two signs never both bite, so |·| splits exactly), k = 0..H_u.
    nh = nu * n
    n_ih = 2 * N * m if hz.impulse_soft else 0
    H = np.empty((3 * nh + n_ih, nU))
    b = np.empty(3 * nh + n_ih)
    w = np.empty(3 * nh + n_ih)
    f_top = f_thr - hz.f_margin
    w_f = np.ones(n)
    if hz.f_scale > 0.0:
        # The lab's rows: n̂ᵀK J Δq ≤ f_top − f_i divided by c|f_top − f_i| (1 within 0.01
        # N); pos(s·x) = s·pos(x) for s > 0, so scaling a contact's rows scales its weights.
        for i in range(n):
            gap = abs(f_top - f0[i])
            if gap >= 0.01:
                w_f[i] = 1.0 / (hz.f_scale * gap)
    for k in range(nu):
        fG = matmul(F, Gam[k, m:, :])  # f_i[k+1] − f_i per unit u, (n, nU)
        f_rel = F @ (x_free[k + 1, m:] - q0)         # free response of f_i[k+1] − f_i
        for i in range(n):
            r = k * n + i
            H[r] = fG[i]
            b[r] = f_rel[i] + f0[i] - f_top
            w[r] = hz.beta * w_f[i]
            if k == 0:
                H[nh + r] = fG[i]
                b[nh + r] = f_rel[i]
            else:
                H[nh + r] = fG[i] - H[r - n]
                b[nh + r] = f_rel[i] - (b[r - n] - f0[i] + f_top)
            H[2 * nh + r] = -H[nh + r]
            b[2 * nh + r] = -b[nh + r] - df_rate
            b[nh + r] -= df_rate
            w[nh + r] = hz.zeta * w_f[i]
            w[2 * nh + r] = hz.zeta * w_f[i]
    if hz.impulse_soft:
        _impulse_hinges(M2, x_free, Gam, hz, H[3 * nh:], b[3 * nh:], w[3 * nh:])

    # Every term of Eqs. 26-29 is ≥ 0 and μ‖u‖² is one of them, so when u = 0 is feasible
    # the minimiser has μ‖u*‖² ≤ J(u*) ≤ J(0): a radius that tightens the presolve
    # (floored: a box of nearly zero width would only slow the interior point down).
    radius = np.inf
    if np.all(lo <= 0.0) and np.all(hi >= 0.0):
        J0 = hz.alpha * (e_x @ e_x)
        for r in range(b.size):
            if b[r] > 0.0:
                J0 += w[r] * b[r]
        radius = max(np.sqrt(J0 / hz.mu) * (1.0 + 1e-9), 1e-6)
    return Condensed(x_free, Gam, HingeQP(P, c, A, lo, hi, H, b, w, hz.u_max, radius))


@numba.njit(cache=True)
def _torque_rows(q_eq: np.ndarray, x_free: np.ndarray, Gam: np.ndarray, hz: Horizon,
                 A: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
    """Eq. 36 for k = 0..N−1 into A (N·m, nu·m), lo, hi (N·m,): the impedance torque of
    step k, τ[k] = K_p(q_eq[k+1] − q[k]) − K_d q̇[k] [N·m], within ±τ_max.

    q_eq[k+1] = q_eq[0] + Σ_{j ≤ min(k, H_u)} Δq_eq[j]; x[k] = x_free[k] + Γ[k−1] u for
    k ≥ 1 and x[0] = x_free[0] (no u)."""
    K_p, K_d, tau_max = hz.K_p, hz.K_d, hz.tau_max
    N, nu = hz.N, hz.nu
    m = K_p.shape[0]
    for k in range(N):
        rows = np.zeros((m, nu * m))
        for j in range(min(k, nu - 1) + 1):
            rows[:, j * m:(j + 1) * m] = K_p
        if k > 0:
            rows -= matmul(K_p, Gam[k - 1, m:, :]) + matmul(K_d, Gam[k - 1, :m, :])
        tau0 = K_p @ (q_eq - x_free[k, m:]) - K_d @ x_free[k, :m]
        A[k * m:(k + 1) * m] = rows
        for i in range(m):
            lo[k * m + i] = -tau_max[i] - tau0[i]
            hi[k * m + i] = tau_max[i] - tau0[i]


@numba.njit(cache=True)
def _impulse_hinges(M2: np.ndarray, x_free: np.ndarray, Gam: np.ndarray, hz: Horizon,
                    H: np.ndarray, b: np.ndarray, w: np.ndarray) -> None:
    """Eq. 35 in the cost (§7.2): hinges ±(2 M q̇[k+1])_i − impulse_max with weight
    ``impulse_weight``, k = 0..N−1, into H (2·N·m, nu·m), b, w: the + rows (k-major), then
    the − rows. With impulse_max > 0 the two signs never both bite, as for Eq. 28."""
    N, m = hz.N, M2.shape[0]
    for k in range(N):
        G = matmul(M2, Gam[k, :m, :])
        impulse = M2 @ x_free[k + 1, :m]
        for i in range(m):
            r = k * m + i
            H[r] = G[i]
            b[r] = impulse[i] - hz.impulse_max
            H[N * m + r] = -G[i]
            b[N * m + r] = -impulse[i] - hz.impulse_max
    w[:] = hz.impulse_weight


@numba.njit(cache=True)
def _frozen(tick: Tick) -> FrozenState:
    """The linear model's view of a tick: M, C and the contacts (not the end effector)."""
    n = tick.forces.size
    return FrozenState(tick.M, tick.C, np.ascontiguousarray(tick.J_all[:n]), tick.normals,
                       tick.forces)


@numba.njit(cache=True)
def assemble(tick: tuple, hz: tuple) -> tuple[DiscreteModel, Condensed]:
    """The one assembly of the QP: the linear model (:func:`discrete_model`) at the tick, then
    :func:`condensed_qp`. ``tick`` and ``hz`` are the plain tuples of a :class:`Tick` and a
    :class:`Horizon` (see :mod:`controllers.qp` for why)."""
    t, h = Tick(*tick), Horizon(*hz)
    model = discrete_model(_frozen(t), h.K_p, h.K_d, h.k_c, h.dt_d)
    return model, condensed_qp(model, t, h)


@numba.njit(cache=True)
def step_form(tick: tuple, hz: tuple) -> PiqpForm:
    """One control tick from the arm model to piqp's data: :func:`assemble`, then
    :func:`controllers.qp.piqp_form` with the presolve, in one kernel call."""
    return piqp_form(assemble(tick, hz)[1].qp, True)
