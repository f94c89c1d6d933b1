"""The arm model against PyBullet's own kinematics and dynamics, and against calculus."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from conftest import random_q
from reference_arm import (
    christoffel_coriolis,
    com_positions,
    link_frames,
    mass_matrix_derivatives,
    point_jacobian,
)

from clutterbench.errors import ConfigError
from worlds.params import WorldParams
from worlds.planar.arm import PlanarArm
from worlds.planar.clutter import Layout
from worlds.planar.scene import Scene


@pytest.fixture
def scene(arm):
    world = WorldParams(n_objects=0)
    return Scene.build(world, arm, Layout(np.zeros((0, 2)), 0.01, np.array([0.6, 0.0])))


def test_start_pose_matches_spec(arm):
    # docs/design.md §1: at q0 = (-50°, 70°, 145°) the end effector sits near (0.039, -0.163) m.
    np.testing.assert_allclose(arm.fk(np.deg2rad([-50, 70, 145])), [0.039, -0.163], atol=2e-3)
    # q = 0 lies along -y.
    np.testing.assert_allclose(arm.fk(np.zeros(3)), [0.0, -arm.reach], atol=1e-12)


def test_kinematics_and_mass_matrix_match_pybullet(arm, scene):
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = random_q(rng, arm)
        scene.reset_arm(q)
        com = com_positions(arm, q)
        P = arm.joint_positions(q)
        for j in range(arm.m):
            ls = p.getLinkState(scene.arm_id, j, computeForwardKinematics=1,
                                physicsClientId=scene.cid)
            np.testing.assert_allclose(ls[0][:2], com[j], atol=1e-6)  # centre of mass
            np.testing.assert_allclose(ls[4][:2], P[j], atol=1e-6)  # joint frame
        M_pb = np.array(p.calculateMassMatrix(scene.arm_id, list(q), physicsClientId=scene.cid))
        np.testing.assert_allclose(arm.mass_matrix(q), M_pb, rtol=1e-9, atol=1e-12)


def _base_to_world(arm, jac_rows) -> np.ndarray:
    """PyBullet's Jacobians come in the base frame, which is turned by ``base_angle``."""
    c, s = np.cos(arm.base_angle), np.sin(arm.base_angle)
    return np.array([[c, -s], [s, c]]) @ np.array(jac_rows)[:2]


def test_jacobians_match_pybullet(arm, scene):
    rng = np.random.default_rng(1)
    zeros = [0.0] * arm.m
    for _ in range(20):
        q = random_q(rng, arm)
        scene.reset_arm(q)
        for j in range(arm.m):
            # A random point on link j, given to PyBullet in the link's (joint) frame.
            s = rng.uniform(0, arm.link_lengths[j])
            off = rng.uniform(-arm.radius, arm.radius)
            local = [s, off, 0.0]
            jl, _ = p.calculateJacobian(scene.arm_id, j, local, list(q), zeros, zeros,
                                        physicsClientId=scene.cid)
            th = arm.link_angles(q)[j]
            u = np.array([np.cos(th), np.sin(th)])
            point = arm.joint_positions(q)[j] + s * u + off * np.array([-u[1], u[0]])
            np.testing.assert_allclose(point_jacobian(arm, q, j, point),
                                       _base_to_world(arm, jl), atol=1e-9)
            np.testing.assert_allclose(
                arm.point_jacobians(q, np.array([j]), point[None])[0],
                point_jacobian(arm, q, j, point), atol=1e-15,
            )
        J_ee = arm.jacobian_ee(q)
        jl, _ = p.calculateJacobian(scene.arm_id, arm.m - 1,
                                    [arm.link_lengths[-1], 0, 0],
                                    list(q), zeros, zeros, physicsClientId=scene.cid)
        np.testing.assert_allclose(J_ee, _base_to_world(arm, jl), atol=1e-9)


def test_coriolis_matches_pybullet_inverse_dynamics(arm, scene):
    rng = np.random.default_rng(2)
    for _ in range(20):
        q, qd = random_q(rng, arm), rng.normal(0, 2, arm.m)
        tau = p.calculateInverseDynamics(scene.arm_id, list(q), list(qd), [0.0] * arm.m,
                                         physicsClientId=scene.cid)
        np.testing.assert_allclose(arm.coriolis(q, qd) @ qd, tau, rtol=1e-8, atol=1e-10)


def test_mass_matrix_derivative_and_skew_symmetry(arm):
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(10):
        q, qd = random_q(rng, arm), rng.normal(0, 2, arm.m)
        dM = mass_matrix_derivatives(arm, q)
        for k in range(arm.m):
            e = np.zeros(arm.m)
            e[k] = h
            fd = (arm.mass_matrix(q + e) - arm.mass_matrix(q - e)) / (2 * h)
            np.testing.assert_allclose(dM[k], fd, atol=1e-8)
        # C = Σ m J_vᵀ J̇_v (the fast kernel) is the Christoffel form, built from ∂M/∂q.
        np.testing.assert_allclose(arm.coriolis(q, qd), christoffel_coriolis(arm, q, qd),
                                   atol=1e-12)
        Mdot = np.einsum("kij,k->ij", dM, qd)
        S = Mdot - 2 * arm.coriolis(q, qd)
        np.testing.assert_allclose(S, -S.T, atol=1e-12)  # passivity property


def test_general_m_link_arm_matches_pybullet():
    """The model is written for m joints: check a 5-link arm as well."""
    arm5 = PlanarArm(
        link_lengths=np.array([0.2, 0.15, 0.25, 0.1, 0.12]),
        masses=np.array([1.0, 0.8, 1.2, 0.5, 0.3]),
        com=np.array([0.1, 0.05, 0.12, 0.05, 0.06]),
        inertia_zz=np.array([0.004, 0.002, 0.006, 0.001, 0.0005]),
        q_min=np.full(5, -2.5), q_max=np.full(5, 2.5), radius=0.01,
    )
    world = WorldParams(n_objects=0)
    sc = Scene.build(world, arm5, Layout(np.zeros((0, 2)), 0.01, np.array([0.5, 0.0])))
    rng = np.random.default_rng(4)
    for _ in range(5):
        q, qd = rng.uniform(-2, 2, 5), rng.normal(0, 1, 5)
        M_pb = np.array(p.calculateMassMatrix(sc.arm_id, list(q), physicsClientId=sc.cid))
        np.testing.assert_allclose(arm5.mass_matrix(q), M_pb, rtol=1e-9, atol=1e-12)
        tau = p.calculateInverseDynamics(sc.arm_id, list(q), list(qd), [0.0] * 5,
                                         physicsClientId=sc.cid)
        np.testing.assert_allclose(arm5.coriolis(q, qd) @ qd, tau, rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize(
    ("field", "value", "key"),
    [
        ("link_lengths", np.array([0.1, -0.2, 0.3]), "arm.link_lengths"),
        ("masses", np.array([1.0, 1.0]), "arm.masses"),
        ("com", np.array([0.2, 0.1, 0.1]), "arm.com"),
        ("radius", -0.01, "arm.radius"),
    ],
)
def test_bad_arm_parameters_name_the_key(arm, field, value, key):
    kwargs = {f: getattr(arm, f) for f in
              ("link_lengths", "masses", "com", "inertia_zz", "q_min", "q_max", "radius")}
    kwargs[field] = value
    with pytest.raises(ConfigError, match=key):
        PlanarArm(**kwargs)


def test_link_frames_kernel_gives_the_complex_reference_bit_for_bit(arm):
    """The numba frames (every tick, for the hand and the skin) against the numpy
    implementation they replaced, over random poses and a 4-link arm."""
    rng = np.random.default_rng(3)
    arms = [arm, PlanarArm(link_lengths=np.array([0.3, 0.2, 0.25, 0.1]),
                           masses=np.ones(4), com=np.full(4, 0.05),
                           inertia_zz=np.full(4, 0.01), q_min=np.full(4, -2.0),
                           q_max=np.full(4, 2.0), radius=0.02, base_angle=0.3)]
    for a in arms:
        for _ in range(2000):
            q = rng.uniform(-6.0, 6.0, a.m)
            P, U = a.link_frames(q)
            P_ref, U_ref = link_frames(a, q)
            assert np.array_equal(P, P_ref) and np.array_equal(U, U_ref)
        np.testing.assert_allclose(np.hypot(U[:, 0], U[:, 1]), 1.0, rtol=1e-15)
