"""The spatial arm's model (Pinocchio, from the arm's URDF) against the simulator that loads
the same URDF (PyBullet's mass matrix, Jacobians and inverse dynamics) and against
references of neither: finite differences of M and of the potential energy, the
Christoffel symbols, and a pendulum's closed form."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
import yaml

from clutterbench.errors import ConfigError, SceneError
from worlds.spatial.arm import SpatialArm
from worlds.spatial.params import SpatialArmParams
from worlds.spatial.scene import SpatialArmScene, load_arm

ROOT = Path(__file__).resolve().parents[1]


def darci_params() -> SpatialArmParams:
    doc = yaml.safe_load((ROOT / "conf" / "arm" / "darci.yaml").read_text())
    doc.pop("defaults")  # Hydra's: the schema it is composed under
    return SpatialArmParams(**doc)


@pytest.fixture(scope="module")
def darci() -> SpatialArm:
    return SpatialArm(darci_params())


@pytest.fixture(scope="module")
def bullet(darci):
    cid = p.connect(p.DIRECT)
    p.setGravity(0, 0, -darci.params.gravity, physicsClientId=cid)
    body = load_arm(cid, darci)
    yield cid, body
    p.disconnect(cid)


def _poses(arm: SpatialArm, n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.uniform(arm.q_min, arm.q_max) for _ in range(n)]


def test_darci_is_seven_joints_with_the_papers_gains(darci):
    assert darci.m == 7 and darci.d == 3
    np.testing.assert_array_equal(darci.Kp, [43, 43, 43, 43, 2.6, 3.4, 3.4])  # paper §4.2
    np.testing.assert_array_equal(darci.Kd, [2.6, 4.3, 0.64, 0.64, 0.064, 0.090, 0.090])
    assert darci.within_limits(darci_params().q0)


def test_mass_matrix_is_the_simulators(darci, bullet):
    cid, body = bullet
    for q in _poses(darci, 20):
        M_sim = np.array(p.calculateMassMatrix(body, q.tolist(), physicsClientId=cid))
        M = darci.mass_matrix(q)
        np.testing.assert_allclose(M, M_sim, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def test_inverse_dynamics_is_the_simulators(darci, bullet):
    cid, body = bullet
    rng = np.random.default_rng(1)
    for q in _poses(darci, 20, seed=2):
        qd, qdd = rng.normal(0, 1.5, 7), rng.normal(0, 3, 7)
        tau_sim = np.array(p.calculateInverseDynamics(body, q.tolist(), qd.tolist(),
                                                      qdd.tolist(), physicsClientId=cid))
        M, C = darci.mass_and_coriolis(q, qd)
        np.testing.assert_allclose(darci.inverse_dynamics(q, qd, qdd), tau_sim, atol=1e-9)
        # The model's parts add up to the simulator's whole: M q̈ + C q̇ + G.
        np.testing.assert_allclose(M @ qdd + C @ qd + darci.gravity_torques(q), tau_sim,
                                   atol=1e-9)


def test_point_jacobians_and_hand_are_the_simulators(darci, bullet):
    cid, body = bullet
    rng = np.random.default_rng(3)
    for q in _poses(darci, 10, seed=4):
        for j, qj in enumerate(q):
            p.resetJointState(body, j, float(qj), 0.0, physicsClientId=cid)
        links = np.arange(7)
        points = []
        pos, rot = darci.link_frames(q)
        for j in links:  # a point near each link's surface, given in its (URDF) link frame
            local = rng.normal(0, 0.05, 3)
            origin, orn = p.getLinkState(body, int(j), computeForwardKinematics=True,
                                         physicsClientId=cid)[4:6]
            # The frames agree (to the simulator's quaternion rounding, ~1e-8 m) ...
            R = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
            np.testing.assert_allclose(np.asarray(origin) + R @ local,
                                       pos[j] + rot[j] @ local, atol=1e-7)
            # ... and the point is placed by the model's, to compare the Jacobians exactly.
            points.append((local, pos[j] + rot[j] @ local))
        J = darci.point_jacobians(q, links, np.array([w for _, w in points]))
        for j, (local, _) in zip(links, points, strict=True):
            lin, _ = p.calculateJacobian(body, int(j), local.tolist(), q.tolist(),
                                         [0.0] * 7, [0.0] * 7, physicsClientId=cid)
            np.testing.assert_allclose(J[j], np.array(lin), atol=1e-9)
        state = p.getLinkState(body, 6, computeForwardKinematics=True, physicsClientId=cid)
        R6 = np.array(p.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        np.testing.assert_allclose(darci.fk(q), np.asarray(state[4]) + R6 @ darci.tip,
                                   atol=1e-7)


def _numeric_dM(arm: SpatialArm, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """∂M/∂q_k by central differences, shape (m, m, m) with k last."""
    out = np.empty((arm.m, arm.m, arm.m))
    for k in range(arm.m):
        e = np.zeros(arm.m)
        e[k] = h
        out[:, :, k] = (arm.mass_matrix(q + e) - arm.mass_matrix(q - e)) / (2 * h)
    return out


def test_coriolis_is_the_christoffel_form_of_the_mass_matrix(darci):
    """C_ij = Σ_k ½(∂_k M_ij + ∂_j M_ik − ∂_i M_jk) q̇_k from M alone, and Ṁ − 2C skew."""
    rng = np.random.default_rng(5)
    for q in _poses(darci, 5, seed=6):
        qd = rng.normal(0, 1, 7)
        dM = _numeric_dM(darci, q)
        gamma = 0.5 * (dM + dM.transpose(0, 2, 1) - dM.transpose(2, 1, 0))
        C_ref = gamma @ qd
        C = darci.coriolis(q, qd)
        np.testing.assert_allclose(C, C_ref, atol=1e-6)
        Mdot = dM @ qd
        S = Mdot - 2 * C
        np.testing.assert_allclose(S, -S.T, atol=1e-6)


def test_gravity_is_the_gradient_of_the_potential_energy(darci):
    """G = ∂V/∂q with V = Σ m_l g z_l of the link CoMs (positions from the link frames)."""
    par = darci.params
    com = np.asarray(par.com, dtype=float)

    def V(q: np.ndarray) -> float:
        pos, rot = darci.link_frames(q)
        z = pos[:, 2] + np.einsum("lij,lj->li", rot, com)[:, 2]
        return float(par.gravity * np.dot(par.masses, z))

    h = 1e-6
    for q in _poses(darci, 5, seed=7):
        grad = np.array([(V(q + h * e) - V(q - h * e)) / (2 * h) for e in np.eye(7)])
        np.testing.assert_allclose(darci.gravity_torques(q), grad, atol=1e-6)


def _pendulum(length: float = 0.5, mass: float = 2.0) -> SpatialArmParams:
    return SpatialArmParams(
        name="pendulum", joint_axes=["y"], joint_offsets=[[0.0, 0.0, 0.0]],
        tip_offset=[0.0, 0.0, -length], masses=[mass], com=[[0.0, 0.0, -length / 2]],
        inertia=[[0.04, 0.04, 0.001]], radius=0.02, q_min_deg=[-170.0], q_max_deg=[170.0],
        q0_deg=[0.0], Kp=[10.0], Kd=[1.0])


def test_pendulum_closed_form():
    par = _pendulum()
    arm = SpatialArm(par)
    for q in np.linspace(-2.5, 2.5, 11):
        qv = np.array([q])
        # About +y a rotation q takes the hanging CoM (0, 0, −c) to (−c sin q, 0, −c cos q).
        c, m, g = 0.25, 2.0, 9.81
        np.testing.assert_allclose(arm.mass_matrix(qv), [[0.04 + m * c * c]], atol=1e-12)
        np.testing.assert_allclose(arm.gravity_torques(qv), [m * g * c * np.sin(q)],
                                   atol=1e-12)
        np.testing.assert_allclose(arm.fk(qv), [-0.5 * np.sin(q), 0.0, -0.5 * np.cos(q)],
                                   atol=1e-12)
        np.testing.assert_allclose(arm.jacobian_ee(qv)[:, 0],
                                   [-0.5 * np.cos(q), 0.0, 0.5 * np.sin(q)], atol=1e-12)


def test_impedance_with_exact_compensation_holds_the_pose(darci):
    scene = SpatialArmScene.build(darci)
    q0 = darci_params().q0
    scene.reset_arm(q0)
    q, qd = scene.step(q0, 2000)  # 2 s
    assert np.abs(q - q0).max() < 1e-6 and np.abs(qd).max() < 1e-5


def test_gravity_model_error_sags_to_the_static_balance():
    """With Ĝ = s·G the arm settles where K_p (q_eq − q) = (1 − s) G(q): solved here with
    scipy from the model, reached there by simulating."""
    from scipy.optimize import fsolve

    par = dataclasses.replace(darci_params(), gravity_model_scale=0.8)
    arm = SpatialArm(par)
    scene = SpatialArmScene.build(arm)
    q_eq = par.q0
    scene.reset_arm(q_eq)
    q, qd = scene.step(q_eq, 20000)  # 20 s: the wrist's light damping settles slowly
    balance = fsolve(lambda x: arm.Kp * (q_eq - x) - 0.2 * arm.gravity_torques(x), q_eq,
                     xtol=1e-12)
    assert np.abs(q - q_eq).max() > 0.01  # it does sag
    np.testing.assert_allclose(q, balance, atol=1e-4)


def test_a_bad_description_is_refused_naming_the_key():
    with pytest.raises(ConfigError, match="world.arm.joint_axes") as err:
        SpatialArm(dataclasses.replace(darci_params(), joint_axes=["y"] * 6 + ["w"]))
    assert "'w'" in str(err.value)
    with pytest.raises(ConfigError, match="world.arm.inertia"):
        SpatialArm(dataclasses.replace(darci_params(), inertia=[[1.0, 0.1, 0.1]] * 7))
    with pytest.raises(ConfigError, match="world.arm.com"):
        SpatialArm(dataclasses.replace(darci_params(), com=[[0.0, 0.0]] * 7))
    with pytest.raises(ConfigError, match="world.arm.q0_deg"):
        SpatialArm(dataclasses.replace(darci_params(), q0_deg=[0.0, 0, 0, -5, 0, 0, 0]))


def test_scene_counts_the_arms_shapes(darci):
    cid = p.connect(p.DIRECT)
    try:
        body = load_arm(cid, darci)
        shapes = [len(p.getCollisionShapeData(body, j, physicsClientId=cid))
                  for j in range(7)]
        # Capsules on the bracket, shoulder offset, upper arm, forearm and hand only.
        assert shapes == [1, 1, 1, 0, 1, 0, 1]
        assert p.getCollisionShapeData(body, 4, physicsClientId=cid)[0][2] == p.GEOM_CAPSULE
    finally:
        p.disconnect(cid)
    assert SceneError  # the error it raises on a mismatch (exercised in load_arm)
