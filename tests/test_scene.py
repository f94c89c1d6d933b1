"""The simulated arm against an independent integration of the same dynamics (Eqs. 1-2)."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from reference_arm import kinetic_energy
from scipy.integrate import solve_ivp

from worlds.params import WorldParams
from worlds.planar.clutter import Layout
from worlds.planar.scene import Scene

EMPTY = Layout(np.zeros((0, 2)), 0.01, np.array([0.6, 0.0]))


@pytest.fixture
def world_free():
    return WorldParams(n_objects=0)


def _integrate(arm, Kp, Kd, q0, qd0, q_eq, T):
    """M q̈ + C q̇ = K_p (q_eq − q) − K_d q̇ with the arm model, by an adaptive RK solver."""
    m = arm.m

    def f(_t, x):
        q, qd = x[:m], x[m:]
        tau = Kp * (q_eq - q) - Kd * qd - arm.coriolis(q, qd) @ qd
        return np.concatenate([qd, np.linalg.solve(arm.mass_matrix(q), tau)])

    sol = solve_ivp(f, (0, T), np.concatenate([q0, qd0]), rtol=1e-10, atol=1e-12)
    return sol.y[:m, -1], sol.y[m:, -1]


def test_impedance_motion_matches_independent_integration(arm, world_free):
    sc = Scene.build(world_free, arm, EMPTY)
    q0 = world_free.arm.q0
    q_eq = q0 + np.array([0.4, -0.3, -0.5])
    sc.reset_arm(q0)
    q, qd = sc.step(q_eq, 300)  # 0.3 s of a large, fast swing
    Kp, Kd = np.array(world_free.arm.Kp), np.array(world_free.arm.Kd)
    q_ref, qd_ref = _integrate(arm, Kp, Kd, q0, np.zeros(3), q_eq, 0.3)
    # Bullet integrates semi-implicitly at 1 ms: first-order accurate, so ~1e-3 rad here.
    np.testing.assert_allclose(q, q_ref, atol=3e-3)
    np.testing.assert_allclose(qd, qd_ref, atol=3e-2)
    assert np.linalg.norm(q - q0) > 0.1  # it really moved


def test_free_arm_settles_at_equilibrium(arm, world_free):
    sc = Scene.build(world_free, arm, EMPTY)
    q0 = world_free.arm.q0
    q_eq = q0 + np.array([0.3, 0.2, -0.4])
    sc.reset_arm(q0)
    q, qd = sc.step(q_eq, 8000)  # slowest impedance mode decays as exp(-t K_p/K_d)
    np.testing.assert_allclose(q, q_eq, atol=1e-5)
    np.testing.assert_allclose(qd, 0.0, atol=1e-4)


def test_uncontrolled_arm_conserves_energy(arm, world_free):
    """No torque, no damping, no gravity: kinetic energy must stay put."""
    sc = Scene.build(world_free, arm, EMPTY)
    q0 = np.array([0.2, 0.5, 0.8])
    qd0 = np.array([1.0, -0.5, 2.0])
    for j in range(3):
        p.resetJointState(sc.arm_id, j, q0[j], qd0[j], physicsClientId=sc.cid)
    E0 = kinetic_energy(arm, q0, qd0)
    for _ in range(1000):
        p.setJointMotorControlArray(sc.arm_id, [0, 1, 2], p.TORQUE_CONTROL, forces=[0.0] * 3,
                                    physicsClientId=sc.cid)
        p.stepSimulation(physicsClientId=sc.cid)
    q, qd = sc.state()
    assert abs(kinetic_energy(arm, q, qd) - E0) / E0 < 0.02
