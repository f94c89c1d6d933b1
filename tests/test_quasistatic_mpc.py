"""Quasistatic MPC against references; both MPCs in closed loop on the nonlinear arm."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_contacts
from reference_arm import point_jacobian
from scipy.optimize import minimize

from controllers.base import Observation
from controllers.qp import piqp_form
from controllers.quasistatic_mpc import QuasistaticMPC
from controllers.registry import make_controller
from worlds.planar.params import paper_arm

ARM = paper_arm()
GOAL = np.array([0.6, 0.0])


def random_observation(rng: np.random.Generator, n: int, f_max: float = 12.0) -> Observation:
    """q inside the limits, at rest, n taxels on the arm surface with forces 0.5-f_max N."""
    q = rng.uniform(ARM.q_min + 0.15, ARM.q_max - 0.15)
    contacts = random_contacts(rng, ARM, q, n, f_max)
    return Observation(t=0.0, q=q, qdot=rng.normal(0, 0.02, 3), q_eq=q + rng.normal(0, 0.01, 3),
                       x_ee=ARM.fk(q), goal=GOAL + rng.normal(0, 0.05, 2), contacts=contacts)


@pytest.mark.parametrize("n", [0, 1, 4])
def test_predicted_motion_is_the_static_equilibrium(n: int) -> None:
    """Δq = P2 K_j Δφ solves K_j(Δφ − Δq) = Σ J_ciᵀ K_ci J_ci Δq, assembled contact by
    contact from single-point Jacobians, and its force and hand maps follow."""
    rng = np.random.default_rng(n)
    obs = random_observation(rng, n)
    ctl = QuasistaticMPC(ARM, 5.0, 0.01)
    qm = ctl.model(obs)
    K_j, k_c, c = np.diag([30.0, 20.0, 15.0]), 1000.0, obs.contacts
    J = [point_jacobian(ARM, obs.q, int(i), x) for i, x in zip(c.link, c.point, strict=True)]
    K_sum = sum((k_c * J_i.T @ np.outer(n_i, n_i) @ J_i for J_i, n_i in
                 zip(J, c.normal, strict=True)), np.zeros((3, 3)))
    dphi = rng.normal(0, 0.01, 3)
    dq = np.linalg.solve(K_j + K_sum, K_j @ dphi)
    np.testing.assert_allclose(qm.dq @ dphi, dq, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(qm.dx @ dphi, ARM.jacobian_ee(obs.q) @ dq, atol=1e-14)
    df = [k_c * n_i @ J_i @ dq for J_i, n_i in zip(J, c.normal, strict=True)]
    np.testing.assert_allclose(qm.df @ dphi, np.reshape(df, n), atol=1e-10)


def reference(ctl: QuasistaticMPC, obs: Observation) -> np.ndarray:
    """SLSQP on the original cost and constraints in Δφ (3 variables), scaled by 1e3."""
    qm, p, f = ctl.model(obs), ctl.params, obs.contacts.force
    f_thr, rate = ctl.f_threshold, p.force_rate * ctl.dt
    dx_g = ctl.waypoint(obs.x_ee, obs.goal, p.hand_speed * ctl.dt)
    above = f > f_thr

    def cost(z):
        dphi = z * 1e-3
        df = qm.df @ dphi
        return 1e6 * (np.sum((dx_g - qm.dx @ dphi) ** 2) + p.w * np.sum((qm.K_j @ dphi) ** 2)
                      + np.sum((df[above] + p.delta) ** 2 - p.delta**2))

    hi = np.where(above, -0.01, np.minimum(f_thr - f, rate))
    lo = np.where(above, -10.0, np.maximum(-f_thr - f, -rate))

    def ineq(z):
        dphi = z * 1e-3
        df, q = qm.df @ dphi, obs.q + qm.dq @ dphi
        return np.concatenate([hi - df, df - lo, q - ARM.q_min, ARM.q_max - q])

    res = minimize(cost, np.zeros(3), method="SLSQP", constraints=[{"type": "ineq",
                   "fun": ineq}], options={"ftol": 1e-14, "maxiter": 500})
    return res.x * 1e-3


@pytest.mark.parametrize("n", [0, 1, 3, 9, 40])
def test_step_kernel_is_the_numpy_build_bit_for_bit(n: int) -> None:
    """``form`` (the kernel ``step`` uses) gives piqp's form of ``build``'s QP with every bit
    (signed zeros included), with and without the paper loop's extra box rows; the trials'
    records depend on it (benchmarks/check_same_records.py)."""
    rng = np.random.default_rng(50 + n)
    for trial in range(40):
        obs = random_observation(rng, n, f_max=rng.uniform(3.0, 30.0))
        ctl = QuasistaticMPC(ARM, rng.uniform(2.0, 25.0), 0.01)
        qp, s, _ = ctl.build(obs)
        if trial % 2:
            lo, hi = 10.0 * (ARM.q_min - obs.q_eq), 10.0 * (ARM.q_max - obs.q_eq)
            qp = qp._replace(A=np.concatenate((qp.A, np.eye(3) * s)),
                             lo=np.concatenate((qp.lo, lo)), hi=np.concatenate((qp.hi, hi)))
            form, s_form = ctl.form(obs, lo, hi)
        else:
            form, s_form = ctl.form(obs)
        assert s_form == s
        for name, want, got in zip(form._fields, piqp_form(qp, False), form, strict=True):
            assert got.shape == want.shape and got.tobytes() == want.tobytes(), (trial, name)


@pytest.mark.parametrize("seed", range(10))
def test_matches_independent_solve_and_constraints(seed: int) -> None:
    rng = np.random.default_rng(seed)
    obs = random_observation(rng, n=seed % 5, f_max=8.0)
    ctl = QuasistaticMPC(ARM, 5.0, 0.01)
    cmd = ctl.step(obs)
    assert cmd.solved, cmd.status
    # Pushing forces above threshold down makes P ill-conditioned (cond ≈ 1e5), so compare
    # the cost tightly and Δφ loosely: piqp stops at its default tolerances, which on such a
    # problem leave ~1e-7 of the cost (seed 9: 1.5e-7 with piqp 0.7 and numpy 2.4); it is
    # never worse than SLSQP beyond 1e-6.
    ref = reference(ctl, obs)
    qp, s, _ = ctl.build(obs)
    assert qp.cost(cmd.dq_eq / s) <= qp.cost(ref / s) + 1e-6 * abs(qp.cost(ref / s))
    np.testing.assert_allclose(cmd.dq_eq, ref, rtol=1e-3, atol=1e-6)
    qm, f = ctl.model(obs), obs.contacts.force
    df, q = qm.df @ cmd.dq_eq, obs.q + qm.dq @ cmd.dq_eq
    above = f > 5.0
    tol = 1e-7
    assert np.all(df[~above] <= np.minimum(5.0 - f[~above], 0.1) + tol)
    assert np.all(df[~above] >= -0.1 - tol)
    assert np.all(df[above] <= -0.01 + tol) and np.all(df[above] >= -10.0 - tol)
    assert np.all(q >= ARM.q_min - tol) and np.all(q <= ARM.q_max + tol)


def test_free_space_step_is_the_regularised_least_squares_solution() -> None:
    """No contacts, no active limits: Δφ = (DᵀD + w K_jᵀK_j)⁻¹ Dᵀ Δx_g with D = J_ee (P2 = K_j⁻¹),
    Δx_g 0.5 mm (0.05 m/s · 10 ms) at the goal, and the hand moves toward it."""
    q = np.deg2rad([-50.0, 70.0, 145.0])
    obs = Observation(t=0.0, q=q, qdot=np.zeros(3), q_eq=q, x_ee=ARM.fk(q), goal=GOAL)
    cmd = QuasistaticMPC(ARM, 5.0, 0.01).step(obs)
    D, K_j = ARM.jacobian_ee(q), np.diag([30.0, 20.0, 15.0])
    step = 5e-4 * (GOAL - obs.x_ee) / np.linalg.norm(GOAL - obs.x_ee)
    expected = np.linalg.solve(D.T @ D + 1e-5 * K_j.T @ K_j, D.T @ step)
    np.testing.assert_allclose(cmd.dq_eq, expected, rtol=1e-6, atol=1e-12)
    assert (D @ cmd.dq_eq) @ step > 0.9 * step @ step


# ---------------------------------------------------------------- closed loop (both MPCs)
# (What every controller must do is in test_controller_contract.py.)


def closed_loop(name: str, f_thr: float, seconds: float) -> tuple[float, int, float]:
    """Run a controller at 100 Hz on the nonlinear arm (Eq. 2, impedance control Eq. 1,
    semi-implicit Euler at 500 Hz) in free space from the paper's start toward (0.6, 0).

    Returns the hand's progress toward the goal [m], the solver failures and the largest
    |2 M q̇| met, relative to dynamic MPC's impulse bound (Eq. 35)."""
    K_p, K_d = np.diag([30.0, 20.0, 15.0]), np.diag([15.0, 10.0, 8.0])
    ctl = make_controller(name, {}, ARM, f_thr, 0.01)
    bound = make_controller("dynamic_mpc", {}, ARM, f_thr, 0.01).impulse_max
    q, qd = np.deg2rad([-50.0, 70.0, 145.0]), np.zeros(3)
    q_eq, x0, fails, impulse = q.copy(), ARM.fk(q), 0, 0.0
    for tick in range(int(seconds * 100)):
        cmd = ctl.step(Observation(t=tick * 0.01, q=q, qdot=qd, q_eq=q_eq, x_ee=ARM.fk(q),
                                   goal=GOAL))
        fails += not cmd.solved
        q_eq = q_eq + cmd.dq_eq
        for _ in range(5):
            M = ARM.mass_matrix(q)
            tau = K_p @ (q_eq - q) - K_d @ qd - ARM.coriolis(q, qd) @ qd
            qd = qd + np.linalg.solve(M, tau) * 2e-3
            q = q + qd * 2e-3
            impulse = max(impulse, np.abs(2.0 * M @ qd).max() / bound)
    toward = (GOAL - x0) / np.linalg.norm(GOAL - x0)
    return float((ARM.fk(q) - x0) @ toward), fails, impulse


@pytest.mark.parametrize(("name", "f_thr", "progress"), [
    ("dynamic_mpc", 5.0, 0.12), ("dynamic_mpc", 25.0, 0.13), ("quasistatic_mpc", 5.0, 0.06)])
def test_closed_loop_free_space_progress(name: str, f_thr: float, progress: float) -> None:
    """2 s of reaching (docs/design.md §7: an earlier prototype's goal took ≈11.9 s for
    dynamic MPC at 5 N, ≈13.1 s for quasistatic MPC): steady progress, no failures, and
    dynamic MPC keeps the real arm's |2 M q̇| at its bound (Eq. 35) within 1 %."""
    moved, fails, impulse = closed_loop(name, f_thr, 2.0)
    assert moved > progress and fails == 0
    if name == "dynamic_mpc":
        assert impulse <= 1.01
