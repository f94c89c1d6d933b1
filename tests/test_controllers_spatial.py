"""The controllers on a spatial arm (d = 3, the 7-DoF arm of conf/arm/darci.yaml), and
dynamic MPC's §7.2 options (Eqs. 35-37, Algorithm 1), against independent references:
the frozen equation of motion integrated by scipy, the QPs posed from forward simulation
and solved by scipy, Algorithm 1 computed by hand, Eq. 36 from its definition."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from conftest import fail_every_solve
from scipy import sparse
from scipy.integrate import solve_ivp
from scipy.optimize import Bounds, LinearConstraint, minimize
from spatial_helpers import darci, random_observation, start_pose

from campaign.identity import identity_json
from clutterbench.errors import ConfigError
from controllers.base import Contacts, Controller, Observation
from controllers.dynamic_mpc import OPTIONS_7_2, DynamicMPC, DynamicMPCParams, gravity_integral
from controllers.linear_model import linearise
from controllers.qp import piqp_form
from controllers.quasistatic_mpc import QuasistaticMPC
from controllers.registry import CONTROLLERS, compile_kernels, make_controller, make_params
from worlds.params import TaskParams, WorldParams

ARM = darci()
M_J = ARM.m
NAMES = sorted(CONTROLLERS)
#: The §7.2 settings of the real-robot experiments: H_u = 2, H_y = 3, 25 Hz.
DARCI_72 = {"H_u": 2, "H_y": 3, "dt_d": 0.04}


@pytest.fixture(scope="module", autouse=True)
def _kernels() -> None:
    compile_kernels(ARM)  # the registry's synthetic observations, for d = 3


def observations(seed: int, count: int, f_hi: float = 12.0) -> list[Observation]:
    rng = np.random.default_rng(seed)
    return [random_observation(rng, ARM, n=i % 6, f_hi=f_hi) for i in range(count)]


def make(name: str, params: dict | None = None, dt: float = 0.01) -> Controller:
    return make_controller(name, params or {}, ARM, 5.0, dt)


# ------------------------------------------------------------------ the contract, d = 3
def test_the_arm_is_spatial() -> None:
    assert ARM.d == 3 and M_J == 7


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("contacts", [None, Contacts.empty(3)])
def test_goal_reached_at_rest_means_no_motion(name: str, contacts: Contacts | None) -> None:
    q = start_pose(ARM)
    x = ARM.fk(q)
    kw = {} if contacts is None else {"contacts": contacts}  # the default: planar empty
    obs = Observation(t=0.0, q=q, qdot=np.zeros(M_J), q_eq=q, x_ee=x, goal=x, **kw)
    cmd = make(name).step(obs)
    assert cmd.solved and cmd.dq_eq.shape == (M_J,) and np.all(np.abs(cmd.dq_eq) < 1e-6)


@pytest.mark.parametrize("name", NAMES)
def test_random_observations_give_bounded_finite_steps(name: str) -> None:
    ctl = make(name)
    dq_max = getattr(ctl.params, "dq_max", np.inf)
    solved = 0
    for obs in observations(42, 18):
        cmd = ctl.step(obs)
        assert cmd.dq_eq.shape == (M_J,) and np.all(np.isfinite(cmd.dq_eq))
        assert cmd.solved or np.all(cmd.dq_eq == 0.0)
        assert np.all(np.abs(cmd.dq_eq) <= dq_max + 1e-9)
        solved += cmd.solved
    assert solved >= 12  # most random observations are feasible


@pytest.mark.parametrize("name", NAMES)
def test_the_first_step_moves_the_hand_toward_the_goal(name: str) -> None:
    """Free space, at rest: the commanded change turns the hand toward the goal (d = 3)."""
    q = start_pose(ARM)
    x = ARM.fk(q)
    goal = x + np.array([0.05, -0.04, 0.06])
    cmd = make(name).step(Observation(t=0.0, q=q, qdot=np.zeros(M_J), q_eq=q, x_ee=x,
                                      goal=goal, contacts=Contacts.empty(3)))
    dx = ARM.jacobian_ee(q) @ cmd.dq_eq
    assert cmd.solved and dx @ (goal - x) > 0.5 * np.linalg.norm(dx) * np.linalg.norm(goal - x)


RESET_SETUPS = [(n, {}) for n in NAMES] + [
    ("dynamic_mpc", {"grav_k_i": 0.5, "grav_x_th": 0.2}),
    ("dynamic_mpc", {**DARCI_72, "tau_max": [20.0] * 7, "impulse_weight": 50.0})]


@pytest.mark.parametrize(("name", "params"), RESET_SETUPS)
def test_reset_forgets_the_previous_trial(name: str, params: dict) -> None:
    """d_grav's e_int included: a used controller after reset() answers as a new one."""
    used = make(name, params)
    for obs in observations(1, 8):
        used.step(obs)
    if "grav_k_i" in params:
        assert isinstance(used, DynamicMPC) and np.any(used.e_int != 0.0)
    used.reset()
    fresh = make(name, params)
    for obs in observations(2, 8):
        a, b = used.step(obs), fresh.step(obs)
        np.testing.assert_array_equal(a.dq_eq, b.dq_eq)
        assert (a.solved, a.status) == (b.solved, b.status)


@pytest.mark.parametrize("solver", ["daqp", "piqp"])
@pytest.mark.parametrize(("name", "params"), RESET_SETUPS)
def test_solver_failure_holds_q_eq_or_lets_go(name: str, params: dict, solver: str,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """d = 3: the quasistatic MPCs hold q_eq; dynamic MPC moves it straight toward q,
    within Δq_max, or all the way when Eq. 36 replaces the box."""
    calls, status = fail_every_solve(monkeypatch, solver)
    if name != "naive":
        params = {**params, "solver": solver}
    obs = random_observation(np.random.default_rng(0), ARM, 2)
    cmd = make(name, params).step(obs)
    if calls[0] == 0:
        assert name == "naive" and cmd.solved
        return
    assert not cmd.solved
    if name != "dynamic_mpc":
        assert cmd.status == status and np.all(cmd.dq_eq == 0.0)
        return
    assert cmd.status == f"fallback:{status}"
    gap = obs.q - obs.q_eq
    lam = 1.0 if "tau_max" in params else min(1.0, 0.1 / np.abs(gap).max())
    np.testing.assert_allclose(cmd.dq_eq, lam * gap, rtol=1e-12)


# ------------------------------------------------------------------ the linear model, d = 3
def frozen_rhs(obs: Observation, K_p: np.ndarray, K_d: np.ndarray, k_c: float):
    """ẋ of the frozen model (Eqs. 1-9) written contact by contact from the arm's M, C and
    single-point Jacobians, for x = [q̇; q] and a held q_eq."""
    q0 = obs.q
    M, C = ARM.mass_matrix(q0), ARM.coriolis(q0, obs.qdot)
    c = obs.contacts
    Js = [ARM.point_jacobians(q0, np.array([link]), p[None])[0]
          for link, p in zip(c.link, c.point, strict=True)]

    def rhs(x: np.ndarray, q_eq: np.ndarray) -> np.ndarray:
        qd, q = x[:M_J], x[M_J:]
        tau = -(K_d + C) @ qd + K_p @ (q_eq - q)
        for J, n_i, f in zip(Js, c.normal, c.force, strict=True):
            tau += J.T @ (-f * n_i - k_c * np.outer(n_i, n_i) @ J @ (q - q0))
        return np.concatenate([np.linalg.solve(M, tau), qd])

    return rhs


@pytest.mark.parametrize("n", [0, 2, 5])
def test_prediction_matches_the_integrated_model(n: int) -> None:
    """Eq. 20 over five steps with changing q_eq equals scipy's integration of the frozen
    equation of motion, step by step."""
    rng = np.random.default_rng(10 + n)
    obs = random_observation(rng, ARM, n, f_hi=20.0, qdot_scale=0.3)
    K_p, K_d, k_c, dt_d = np.diag(ARM.Kp), np.diag(ARM.Kd), 3000.0, 0.01
    lm = linearise(ARM, obs.q, obs.qdot, obs.contacts, K_p, K_d, k_c, dt_d, x_ee=obs.x_ee)
    q_eq = obs.q + np.cumsum(rng.normal(0.0, 0.02, (5, M_J)), axis=0)
    rhs = frozen_rhs(obs, K_p, K_d, k_c)
    x, want = np.concatenate([obs.qdot, obs.q]), []
    for k in range(5):
        x = solve_ivp(lambda t, x, u=q_eq[k]: rhs(x, u), (0.0, dt_d), x, method="DOP853",
                      rtol=1e-12, atol=1e-14).y[:, -1]
        want.append(x)
    np.testing.assert_allclose(lm.simulate(q_eq), np.array(want), rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(lm.J_ee, ARM.jacobian_ee(obs.q), atol=1e-14)
    # Forces: f_i + k_c n̂ᵢᵀ J_ci (q − q[0]), contact by contact.
    q = np.array(want)[:, M_J:]
    for i in range(n):
        J = ARM.point_jacobians(obs.q, obs.contacts.link[i:i + 1], obs.contacts.point[i:i + 1])[0]
        f = obs.contacts.force[i] + k_c * (q - obs.q) @ J.T @ obs.contacts.normal[i]
        np.testing.assert_allclose(lm.predicted_forces(q)[:, i], f, atol=1e-8)


# ------------------------------------------------------------------ dynamic MPC vs scipy
def states_map(ctl: DynamicMPC, obs: Observation):
    """The predicted states x[1..N] as an affine map of u, measured by forward simulation of
    Eq. 20 (:meth:`LinearModel.simulate`) for each unit Δq_eq: X0 (N, 2m), S (N, 2m, nU)."""
    nu, N, nU = ctl.nu, ctl.N, ctl.nu * M_J
    lm = ctl.build(obs).model

    def states(u: np.ndarray) -> np.ndarray:
        full = np.zeros((N, M_J))
        full[:nu] = u.reshape(nu, M_J)
        return lm.simulate(obs.q_eq + np.cumsum(full, axis=0))

    X0 = states(np.zeros(nU))
    return lm, X0, np.stack([states(e) - X0 for e in np.eye(nU)], axis=-1)


def torque_map(ctl: DynamicMPC, obs: Observation):
    """Eq. 36's torques τ[k] = K_p(q_eq[k] + Δq_eq[k] − q[k]) − K_d q̇[k], k = 0..N−1, from
    the definition on simulated states, as an affine map of u: τ0 (N·m,), S_τ (N·m, nU)."""
    nu, N, nU = ctl.nu, ctl.N, ctl.nu * M_J
    lm, X0, S = states_map(ctl, obs)

    def tau(u: np.ndarray) -> np.ndarray:
        full = np.zeros((N, M_J))
        full[:nu] = u.reshape(nu, M_J)
        q_eq = obs.q_eq + np.cumsum(full, axis=0)  # q_eq[k] + Δq_eq[k], k = 0..N−1
        x = np.vstack([np.concatenate([obs.qdot, obs.q]), X0[:-1] + S[:-1] @ u])
        return (q_eq - x[:, M_J:]) @ ctl.K_p.T - x[:, :M_J] @ ctl.K_d.T

    t0 = tau(np.zeros(nU))
    return t0.ravel(), np.stack([(tau(e) - t0).ravel() for e in np.eye(nU)], axis=-1)


def reference_solve(ctl: DynamicMPC, obs: Observation) -> np.ndarray:
    """The problem of Eqs. 26-37 as an explicit QP in z = [u; s; t; v] solved by scipy's
    trust-constr, from the forward-simulated state map (no condensing, no presolve): s ≥
    f − f_thr, t ≥ ±Δf − Δf_rate (Eqs. 27-28), v ≥ ±2Mq̇ − impulse_max when Eq. 35 is in the
    cost; Eq. 36's rows from :func:`torque_map`; the target Δx_des + d_grav (Eq. 37)."""
    p, nu, N, n = ctl.params, ctl.nu, ctl.N, len(obs.contacts)
    nU, nh = M_J * nu, nu * n
    soft = p.impulse_weight is not None
    nv = N * M_J if soft else 0
    lm, X0, S = states_map(ctl, obs)
    q0f = np.vstack([obs.q, X0[:, M_J:]])
    S_q = np.concatenate([np.zeros((1, M_J, nU)), S[:, M_J:]])
    F = lm.f_rows
    f0 = (lm.forces + (q0f[1:nu + 1] - obs.q) @ F.T).ravel()
    S_f = np.einsum("im,kmj->kij", F, S_q[1:nu + 1]).reshape(nh, nU)
    d0 = ((q0f[1:nu + 1] - q0f[:nu]) @ F.T).ravel()
    S_d = np.einsum("im,kmj->kij", F, S_q[1:nu + 1] - S_q[:nu]).reshape(nh, nU)
    T = lm.J_ee @ S_q[-1]
    target = ctl.waypoint(obs.x_ee, obs.goal, p.waypoint)
    if p.grav_k_i is not None:
        target = target + ctl.e_int
    dx = target - lm.J_ee @ (q0f[-1] - obs.q)
    nz = nU + 2 * nh + nv
    Hz = np.zeros((nz, nz))
    Hz[:nU, :nU] = 2 * p.alpha * T.T @ T + 2 * p.mu * np.eye(nU)
    g = np.concatenate([-2 * p.alpha * T.T @ dx, np.full(nh, p.beta), np.full(nh, p.zeta),
                        np.full(nv, p.impulse_weight or 0.0)])
    S_imp = np.einsum("ab,kbj->kaj", 2 * lm.M, S[:, :M_J]).reshape(-1, nU)
    imp0 = (2 * X0[:, :M_J] @ lm.M.T).ravel()

    def row(block: np.ndarray, s=None, t=None, v=None) -> np.ndarray:
        out = np.zeros((block.shape[0], nz))
        out[:, :nU] = block
        for off, size, val in ((nU, nh, s), (nU + nh, nh, t), (nU + 2 * nh, nv, v)):
            if val is not None:
                out[:, off:off + size] = val * np.eye(size)
        return out

    inf_h, inf_q = np.full(nh, np.inf), np.full(N * M_J, np.inf)
    blocks = [(row(S_q[1:].reshape(-1, nU)), (ARM.q_min - q0f[1:]).ravel(),
               (ARM.q_max - q0f[1:]).ravel()),
              (row(S_f, s=-1.0), -inf_h, ctl.f_threshold - f0),
              (row(S_d, t=-1.0), -inf_h, p.df_rate - d0),
              (row(S_d, t=1.0), -p.df_rate - d0, inf_h)]
    if soft:
        blocks += [(row(S_imp, v=-1.0), -inf_q, ctl.impulse_max - imp0),
                   (row(S_imp, v=1.0), -ctl.impulse_max - imp0, inf_q)]
    else:
        blocks.append((row(S_imp), -ctl.impulse_max - imp0, ctl.impulse_max - imp0))
    if p.tau_max is not None:
        t0, S_t = torque_map(ctl, obs)
        tau_max = np.tile(p.tau_max, N)
        blocks.append((row(S_t), -tau_max - t0, tau_max - t0))
    rows = LinearConstraint(sparse.csr_matrix(np.vstack([b[0] for b in blocks])),
                            np.concatenate([b[1] for b in blocks]),
                            np.concatenate([b[2] for b in blocks]))
    u_bound = np.inf if p.tau_max is not None else p.dq_max  # Eq. 36 replaces Eq. 34
    box = Bounds(np.concatenate([np.full(nU, -u_bound), np.zeros(nz - nU)]),
                 np.concatenate([np.full(nU, u_bound), np.full(nz - nU, np.inf)]))
    res = minimize(lambda z: 0.5 * z @ Hz @ z + g @ z, np.zeros(nz),
                   jac=lambda z: Hz @ z + g, hess=lambda z: sparse.csr_matrix(Hz),
                   method="trust-constr", constraints=[rows], bounds=box,
                   options={"gtol": 1e-12, "xtol": 1e-14, "barrier_tol": 1e-12,
                            "maxiter": 5000})
    return res.x[:nU]


def reference_cost(ctl: DynamicMPC, obs: Observation, u: np.ndarray) -> float:
    """Eqs. 26-29 (+ Eq. 35's penalty and Eq. 37's target) by forward simulation."""
    p, nu = ctl.params, ctl.nu
    lm, X0, S = states_map(ctl, obs)
    x = X0 + S @ u
    q = x[:, M_J:]
    q_all = np.vstack([obs.q, q])
    f = lm.predicted_forces(q)
    df = (q_all[1:] - q_all[:-1]) @ lm.f_rows.T
    target = ctl.waypoint(obs.x_ee, obs.goal, p.waypoint)
    if p.grav_k_i is not None:
        target = target + ctl.e_int
    cost = (p.alpha * np.sum((target - lm.J_ee @ (q[-1] - obs.q)) ** 2)
            + p.beta * np.maximum(f[:nu] - ctl.f_threshold, 0).sum()
            + p.zeta * np.maximum(np.abs(df[:nu]) - p.df_rate, 0).sum()
            + p.mu * np.sum(u**2))
    if p.impulse_weight is not None:
        imp = np.abs(2.0 * x[:, :M_J] @ lm.M.T) - ctl.impulse_max
        cost += p.impulse_weight * np.maximum(imp, 0.0).sum()
    return float(cost)


#: (seed, parameters, f_thr): the defaults; §7.2's horizons at 25 Hz; tight force rates;
#: each §7.2 option alone and together.
DYN_CASES = [
    (0, {}, 5.0), (1, {}, 25.0), (2, DARCI_72, 5.0),
    (3, {"df_rate": 0.5, "zeta": 20.0}, 5.0),
    (4, {**DARCI_72, "tau_max": [6.0, 6.0, 4.0, 4.0, 1.5, 1.0, 1.0]}, 5.0),
    (5, {**DARCI_72, "impulse_weight": 200.0, "impact_dt_a": 0.05, "impact_dt_b": 0.0}, 5.0),
    (6, {"grav_k_i": 0.5, "grav_x_th": 0.3}, 5.0),
    (7, {**DARCI_72, "tau_max": [8.0] * 7, "impulse_weight": 80.0, "grav_k_i": 0.3,
         "grav_x_th": 0.3}, 5.0),
]


@pytest.mark.parametrize(("seed", "params", "f_thr"), DYN_CASES)
def test_dynamic_mpc_matches_independent_solve(seed: int, params: dict, f_thr: float) -> None:
    rng = np.random.default_rng(100 + seed)
    dt = 0.04 if params.get("dt_d") == 0.04 else 0.01
    ctl = DynamicMPC(ARM, f_thr, dt, DynamicMPCParams(**params))
    obs = random_observation(rng, ARM, n=seed % 4, f_hi=8.0)
    if ctl.params.grav_k_i is not None:  # a non-zero d_grav: a few steps near the goal
        near = dataclasses.replace(obs, goal=obs.x_ee + np.array([0.03, -0.02, 0.04]))
        for _ in range(3):
            ctl.step(near)
        assert np.linalg.norm(ctl.e_int) > 0.0
        obs = near
    cmd = ctl.step(obs)
    assert cmd.solved, cmd.status
    pred = ctl.last_prediction
    assert pred is not None
    u = pred.dq_eq[:ctl.nu].ravel()
    ref = reference_solve(ctl, obs)
    c_piqp, c_ref = reference_cost(ctl, obs, u), reference_cost(ctl, obs, ref)
    assert c_piqp <= c_ref + 1e-8 * max(1.0, abs(c_ref))
    np.testing.assert_allclose(u, ref, atol=2e-6)
    # The constraints on the forward-simulated trajectory.
    tol = 1e-6
    q, qd = pred.q, pred.qdot
    assert np.all(q >= ARM.q_min - tol) and np.all(q <= ARM.q_max + tol)
    if ctl.params.tau_max is None:
        assert np.all(np.abs(u) <= ctl.params.dq_max + 1e-9)
    else:
        t0, S_t = torque_map(ctl, obs)
        assert np.all(np.abs(t0 + S_t @ u) <= np.tile(ctl.params.tau_max, ctl.N) + tol)
    if ctl.params.impulse_weight is None:
        assert np.all(np.abs(2.0 * qd @ pred.model.M.T) <= ctl.impulse_max + tol)


@pytest.mark.parametrize("n", [0, 3])
def test_eq_36_rows_are_the_impedance_torque(n: int) -> None:
    """The QP's torque rows reproduce K_p(q_eq[k] + Δq_eq[k] − q[k]) − K_d q̇[k] on the
    simulated states for random sequences, bounded by ±τ_max; and Eq. 34's box is gone."""
    rng = np.random.default_rng(200 + n)
    tau_max = rng.uniform(2.0, 10.0, M_J)
    ctl = DynamicMPC(ARM, 5.0, 0.04, DynamicMPCParams(**DARCI_72, tau_max=list(tau_max)))
    obs = random_observation(rng, ARM, n)
    qp = ctl.build(obs).qp
    N, m = ctl.N, M_J
    rows = slice(2 * N * m, 3 * N * m)  # after the q limits and the impulse rows
    assert qp.A.shape[0] == 3 * N * m and np.all(np.isinf(qp.u_max))
    t0, S_t = torque_map(ctl, obs)
    for _ in range(5):
        u = rng.normal(0.0, 0.05, ctl.nu * m)
        tau = t0 + S_t @ u
        np.testing.assert_allclose(qp.A[rows] @ u + np.tile(tau_max, N) - qp.hi[rows], tau,
                                   atol=1e-9)
        np.testing.assert_allclose(qp.A[rows] @ u - np.tile(tau_max, N) - qp.lo[rows], tau,
                                   atol=1e-9)
    # k = 0: the torque at the current state, K_p(q_eq + Δq_eq[0] − q) − K_d q̇, by hand.
    u = rng.normal(0.0, 0.05, ctl.nu * m)
    tau_0 = ARM.Kp * (obs.q_eq + u[:m] - obs.q) - ARM.Kd * obs.qdot
    np.testing.assert_allclose(qp.A[rows][:m] @ u + tau_max - qp.hi[rows][:m], tau_0,
                               atol=1e-12)


def test_impulse_penalty_replaces_the_constraint() -> None:
    """Eq. 35 in the cost: no impulse rows, 2·N·m hinges ±2Mq̇[k+1] − impulse_max with the
    weight, whose values at u are those of the simulated trajectory."""
    rng = np.random.default_rng(5)
    ctl = DynamicMPC(ARM, 5.0, 0.01, DynamicMPCParams(impulse_weight=33.0))
    obs = random_observation(rng, ARM, 2, qdot_scale=0.3)
    qp = ctl.build(obs).qp
    N, m, nh = ctl.N, M_J, 3 * ctl.nu * 2
    assert qp.A.shape[0] == N * m and qp.H.shape[0] == nh + 2 * N * m
    np.testing.assert_array_equal(qp.w[nh:], 33.0)
    lm, X0, S = states_map(ctl, obs)
    u = rng.normal(0.0, 0.05, ctl.nu * m)
    imp = (2.0 * (X0 + S @ u)[:, :m] @ lm.M.T).ravel()
    np.testing.assert_allclose((qp.H @ u + qp.b)[nh:],
                               np.concatenate([imp, -imp]) - ctl.impulse_max, atol=1e-9)


# ------------------------------------------------------------------ Algorithm 1 (d_grav)
K_I, X_TH = 0.1, 0.05


def test_algorithm_1_step_by_step() -> None:
    """Each branch of Algorithm 1 against numbers worked out by hand."""
    e = np.zeros(3)
    # ‖e_o‖ = 0.0374 < x_th: e_int = k_i e_o, all signs agree.
    e = gravity_integral(e, np.array([0.03, -0.02, 0.01]), K_I, X_TH)
    np.testing.assert_allclose(e, [0.003, -0.002, 0.001], atol=1e-15)
    # Accumulates to [0.005, −0.001, 0.001]; component 1 now opposes e_o's (+0.01): zeroed;
    # component 2 against e_o = 0 is not a sign difference: kept.
    e = gravity_integral(e, np.array([0.02, 0.01, 0.0]), K_I, X_TH)
    np.testing.assert_allclose(e, [0.005, 0.0, 0.001], atol=1e-15)
    # Saturation: [0.005 + 2·0.04, 0, 0.001] = [0.085, 0, 0.001], ‖·‖ = √(0.085² + 0.001²)
    # > x_th, scaled to length x_th.
    e = gravity_integral(e, np.array([0.04, 0.0, 0.0]), 2.0, X_TH)
    size = np.sqrt(0.085**2 + 0.001**2)
    np.testing.assert_allclose(e, np.array([0.085, 0.0, 0.001]) * X_TH / size, atol=1e-15)
    assert abs(np.linalg.norm(e) - X_TH) < 1e-15
    # Far from the goal (‖e_o‖ ≥ x_th): reset to zero.
    e = gravity_integral(e, np.array([0.05, 0.0, 0.0]), K_I, X_TH)
    np.testing.assert_array_equal(e, 0.0)


def test_controller_runs_algorithm_1_once_per_step_toward_the_goal() -> None:
    """The controller's e_int follows Algorithm 1 with x_des = the goal, enters the cost as
    the target Δx_des + d_grav, lengthens the step along a persistent error, and is
    forgotten on reset()."""
    q = start_pose(ARM)
    x = ARM.fk(q)
    e_o = np.array([0.01, -0.005, 0.008])
    obs = Observation(t=0.0, q=q, qdot=np.zeros(M_J), q_eq=q, x_ee=x, goal=x + e_o,
                      contacts=Contacts.empty(3))
    ctl = DynamicMPC(ARM, 5.0, 0.01, DynamicMPCParams(grav_k_i=K_I, grav_x_th=X_TH))
    plain = DynamicMPC(ARM, 5.0, 0.01)
    for k in range(1, 4):
        cmd = ctl.step(obs)
        np.testing.assert_allclose(ctl.e_int, k * K_I * e_o, atol=1e-15)
    # The cost's linear term is that of the shifted target: c = −2α Tᵀ(e_x + d_grav).
    c_with, c_without = ctl.build(obs).qp.c, plain.build(obs).qp.c
    Gam = ctl.build(obs).Gam
    T = ARM.jacobian_ee(q) @ Gam[-1, M_J:, :]
    np.testing.assert_allclose(c_with - c_without, -2.0 * ctl.params.alpha * T.T @ ctl.e_int,
                               atol=1e-9)
    ahead = ARM.jacobian_ee(q) @ cmd.dq_eq @ e_o
    assert ahead > ARM.jacobian_ee(q) @ plain.step(obs).dq_eq @ e_o
    ctl.reset()
    np.testing.assert_array_equal(ctl.e_int, np.zeros(3))


# ------------------------------------------------------------------ quasistatic MPC, d = 3
def quasistatic_reference(ctl: QuasistaticMPC, obs: Observation) -> np.ndarray:
    """SLSQP on the original cost and constraints in Δφ (m variables), from the model's maps
    built contact by contact here."""
    p, c, f_thr = ctl.params, obs.contacts, ctl.f_threshold
    f = c.force
    K_j = np.diag(ARM.Kp)
    Js = [ARM.point_jacobians(obs.q, np.array([link]), x[None])[0]
          for link, x in zip(c.link, c.point, strict=True)]
    K_sum = sum((p.k_c * J.T @ np.outer(n_i, n_i) @ J for J, n_i in zip(Js, c.normal,
                 strict=True)), np.zeros((M_J, M_J)))
    dq_map = np.linalg.solve(K_sum + K_j, K_j)
    dx_map = ARM.jacobian_ee(obs.q) @ dq_map
    df_map = np.array([p.k_c * n_i @ J @ dq_map for J, n_i in zip(Js, c.normal,
                                                                  strict=True)]).reshape(-1, M_J)
    dx_g = ctl.waypoint(obs.x_ee, obs.goal, p.hand_speed * ctl.dt)
    above, rate = f > f_thr, p.force_rate * ctl.dt

    def cost(z: np.ndarray) -> float:
        dphi = z * 1e-3
        df = df_map @ dphi
        return 1e6 * (np.sum((dx_g - dx_map @ dphi) ** 2) + p.w * np.sum((K_j @ dphi) ** 2)
                      + np.sum((df[above] + p.delta) ** 2 - p.delta**2))

    hi = np.where(above, -0.01, np.minimum(f_thr - f, rate))
    lo = np.where(above, -10.0, np.maximum(-f_thr - f, -rate))

    def ineq(z: np.ndarray) -> np.ndarray:
        dphi = z * 1e-3
        df, q = df_map @ dphi, obs.q + dq_map @ dphi
        return np.concatenate([hi - df, df - lo, q - ARM.q_min, ARM.q_max - q])

    res = minimize(cost, np.zeros(M_J), method="SLSQP",
                   constraints=[{"type": "ineq", "fun": ineq}],
                   options={"ftol": 1e-15, "maxiter": 1000})
    return res.x * 1e-3


@pytest.mark.parametrize("seed", range(5))
def test_quasistatic_matches_independent_solve(seed: int) -> None:
    rng = np.random.default_rng(300 + seed)
    obs = random_observation(rng, ARM, n=seed % 4, f_hi=7.0)
    ctl = QuasistaticMPC(ARM, 5.0, 0.01)
    cmd = ctl.step(obs)
    assert cmd.solved, cmd.status
    ref = quasistatic_reference(ctl, obs)
    qp, s, qm = ctl.build(obs)
    # On a redundant arm the cost pins Δφ only weakly in the hand's null space (w = 1e-5 on
    # ‖K_j Δφ‖²), so compare the cost tightly and the hand motion, not Δφ itself.
    c_piqp, c_ref = qp.cost(cmd.dq_eq / s), qp.cost(ref / s)
    assert abs(c_piqp - c_ref) <= 1e-6 * abs(c_ref) and c_piqp <= c_ref + 1e-9 * abs(c_ref)
    np.testing.assert_allclose(qm.dx @ cmd.dq_eq, qm.dx @ ref, rtol=2e-3, atol=1e-8)
    q = obs.q + qm.dq @ cmd.dq_eq
    assert np.all(q >= ARM.q_min - 1e-7) and np.all(q <= ARM.q_max + 1e-7)


@pytest.mark.parametrize("n", [0, 1, 4])
def test_quasistatic_step_kernel_is_the_numpy_build(n: int) -> None:
    """d = 3 too: the kernel ``step`` uses gives piqp's form of ``build``'s QP, to the last
    digits (bit for bit on the planar arm, tests/test_quasistatic_mpc.py; on 7 joints
    numpy's ``Dᵀ @ D`` takes BLAS's symmetric product, the kernel's np.dot the general one,
    which round differently)."""
    rng = np.random.default_rng(400 + n)
    for trial in range(6):
        obs = random_observation(rng, ARM, n, f_hi=rng.uniform(3.0, 30.0))
        ctl = QuasistaticMPC(ARM, rng.uniform(2.0, 25.0), 0.01)
        qp, s, _ = ctl.build(obs)
        form, s_form = ctl.form(obs)
        assert s_form == s
        for name, want, got in zip(form._fields, piqp_form(qp, False), form, strict=True):
            assert got.shape == want.shape, (trial, name)
            np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-300,
                                       err_msg=f"{trial} {name}")


# ------------------------------------------------------------------ the §7.2 parameters
def test_options_are_off_by_default_and_outside_the_trial_identity_while_off() -> None:
    """Off (None), the §7.2 options leave the identity hashed into trial keys as it was;
    set, they are in it."""
    params = dataclasses.asdict(DynamicMPCParams())
    assert all(params[k] is None for k in OPTIONS_7_2)
    ident = json.loads(identity_json(WorldParams(), TaskParams(), params)["controller_params"])
    assert not set(OPTIONS_7_2) & set(ident)
    on = dataclasses.asdict(make_params("dynamic_mpc", {"impulse_weight": 2.0}))
    ident = json.loads(identity_json(WorldParams(), TaskParams(), on)["controller_params"])
    assert ident["impulse_weight"] == 2.0 and "tau_max" not in ident
    assert make_params("dynamic_mpc", on) == DynamicMPCParams(impulse_weight=2.0)


@pytest.mark.parametrize(("params", "key"), [
    ({"grav_k_i": 0.1}, "controller.params.grav_x_th"),
    ({"grav_x_th": 0.0, "grav_k_i": 0.1}, "controller.params.grav_x_th"),
    ({"impulse_weight": -1.0}, "controller.params.impulse_weight"),
    ({"tau_max": [1.0, 2.0]}, "controller.params.tau_max"),
    ({"tau_max": [0.0] * 7}, "controller.params.tau_max"),
])
def test_bad_options_name_the_key(params: dict, key: str) -> None:
    with pytest.raises(ConfigError) as err:
        make(name="dynamic_mpc", params=params)
    assert err.value.key == key
