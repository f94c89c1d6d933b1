"""The linear contact model (Eqs. 10-20) against independent references."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_contacts
from reference_arm import point_jacobian
from scipy.integrate import solve_ivp

from controllers.base import Contacts
from controllers.linear_model import continuous_model, discretise, linearise
from worlds.planar.params import paper_arm

ARM = paper_arm()
K_P = np.diag([30.0, 20.0, 15.0])
K_D = np.diag([15.0, 10.0, 8.0])
K_C = 48000.0


def random_state(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, Contacts]:
    """q inside the limits, a moderate q̇ and n taxels on the arm surface."""
    q = rng.uniform(ARM.q_min + 0.1, ARM.q_max - 0.1)
    qdot = rng.normal(0.0, 0.3, ARM.m)
    return q, qdot, random_contacts(rng, ARM, q, n, 30.0)


@pytest.mark.parametrize("n", [0, 1, 3, 5])
def test_zoh_matches_fine_integration(n: int) -> None:
    """x(Δt_d) from A_d x + B_d w equals an RK45 integration of ẋ = A x + B w (w held)."""
    rng = np.random.default_rng(n)
    q, qdot, c = random_state(rng, n)
    lm = linearise(ARM, q, qdot, c, K_P, K_D, K_C, 0.01)
    w = np.concatenate([q + rng.normal(0, 0.1, 3), lm.tau_c0, q])
    x0 = lm.x0 + rng.normal(0, 0.05, 6)
    sol = solve_ivp(lambda t, x: lm.A @ x + lm.B @ w, (0.0, 0.01), x0, method="DOP853",
                    rtol=1e-12, atol=1e-14)
    expected = sol.y[:, -1]
    got = lm.A_d @ x0 + lm.B_d @ w
    np.testing.assert_allclose(got, expected, rtol=1e-8, atol=1e-11)


def test_simulate_matches_piecewise_integration() -> None:
    """Five steps of Eq. 20 with changing q_eq equal integrating step by step."""
    rng = np.random.default_rng(7)
    q, qdot, c = random_state(rng, 3)
    lm = linearise(ARM, q, qdot, c, K_P, K_D, K_C, 0.01)
    q_eq = q + np.cumsum(rng.normal(0, 0.05, (5, 3)), axis=0)
    x = lm.x0.copy()
    for k in range(5):
        w = np.concatenate([q_eq[k], lm.tau_c0, q])
        x = solve_ivp(lambda t, x, w=w: lm.A @ x + lm.B @ w, (0.0, 0.01), x,
                      method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
    np.testing.assert_allclose(lm.simulate(q_eq)[-1], x, rtol=1e-8, atol=1e-11)


def test_continuous_model_matches_equation_of_motion() -> None:
    """A x + B w equals M⁻¹(−(K_d+C)q̇ − K_p q + K_p q_eq + Σ J_iᵀ(−f_i n̂ᵢ − K_ci J_i(q − q0)))
    written contact by contact (Eqs. 1-8)."""
    rng = np.random.default_rng(3)
    q0, qdot0, c = random_state(rng, 4)
    M, C = ARM.mass_matrix(q0), ARM.coriolis(q0, qdot0)
    J = [point_jacobian(ARM, q0, int(link), pt) for link, pt in zip(c.link, c.point, strict=True)]
    A, B, tau_c0, _ = continuous_model(M, C, K_P, K_D, np.array(J), c.normal, c.force, K_C)
    qd, q, q_eq = rng.normal(size=3), q0 + rng.normal(0, 0.01, 3), rng.normal(size=3)
    tau = K_P @ (q_eq - q) - (K_D + C) @ qd
    for J_i, n_i, f_i in zip(J, c.normal, c.force, strict=True):
        K_ci = K_C * np.outer(n_i, n_i)
        tau += J_i.T @ (-f_i * n_i - K_ci @ J_i @ (q - q0))
    xdot = A @ np.concatenate([qd, q]) + B @ np.concatenate([q_eq, tau_c0, q0])
    np.testing.assert_allclose(xdot[:3], np.linalg.solve(M, tau), rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(xdot[3:], qd)


def test_settles_at_static_equilibrium() -> None:
    """With q_eq held the damped model settles where K_p(q_eq − q) + τ_c0 = K_Σ(q − q0)."""
    rng = np.random.default_rng(11)
    q0, _, c = random_state(rng, 2)
    lm = linearise(ARM, q0, np.zeros(3), c, K_P, K_D, K_C, 0.01)
    q_eq = q0 + rng.normal(0, 0.05, 3)
    J = ARM.point_jacobians(q0, c.link, c.point)
    K_sum = sum(K_C * J_i.T @ np.outer(n_i, n_i) @ J_i for J_i, n_i in zip(J, c.normal,
                                                                           strict=True))
    q_star = np.linalg.solve(K_P + K_sum, K_P @ q_eq + lm.tau_c0 + K_sum @ q0)
    x = lm.simulate(np.tile(q_eq, (3000, 1)))[-1]
    np.testing.assert_allclose(x[3:], q_star, atol=1e-9)


def test_pushing_along_the_normal_raises_the_force() -> None:
    """Δf = k_c n̂ᵀ Δx_c: moving the taxel 1 mm along n̂ raises its force by k_c·1 mm."""
    rng = np.random.default_rng(5)
    q, qdot, c = random_state(rng, 1)
    lm = linearise(ARM, q, qdot, c, K_P, K_D, K_C, 0.01)
    J = point_jacobian(ARM, q, int(c.link[0]), c.point[0])
    dq = np.linalg.pinv(J) @ (1e-3 * c.normal[0])
    np.testing.assert_allclose(lm.predicted_forces((q + dq)[None]), [c.force + K_C * 1e-3])


def test_end_effector_jacobian_shortcut() -> None:
    """Passing x_ee gives the same J_ee and contact rows as the separate arm calls."""
    rng = np.random.default_rng(2)
    q, qdot, c = random_state(rng, 3)
    a = linearise(ARM, q, qdot, c, K_P, K_D, K_C, 0.01)
    b = linearise(ARM, q, qdot, c, K_P, K_D, K_C, 0.01, x_ee=ARM.fk(q))
    np.testing.assert_allclose(b.J_ee, ARM.jacobian_ee(q), atol=1e-14)
    np.testing.assert_allclose(b.f_rows, a.f_rows, atol=1e-9)
    np.testing.assert_allclose(b.A_d, a.A_d)


def test_discretise_free_particle() -> None:
    """Known solution: ẍ = u gives A_d = [[1, 0], [Δt, 1]], B_d = [Δt, Δt²/2]."""
    A = np.array([[0.0, 0.0], [1.0, 0.0]])
    B = np.array([[1.0], [0.0]])
    A_d, B_d = discretise(A, B, 0.1)
    np.testing.assert_allclose(A_d, [[1.0, 0.0], [0.1, 1.0]], atol=1e-15)
    np.testing.assert_allclose(B_d, [[0.1], [0.005]], atol=1e-15)
