"""Compliant contact and the skin against statics: K_p (q_eq − q) = −Σ J_cᵀ F at rest."""

from __future__ import annotations

import numpy as np
import pytest
from reference_arm import point_jacobian

from worlds.params import WorldParams
from worlds.planar.clutter import Layout
from worlds.planar.scene import Scene
from worlds.planar.taxels import TaxelSkin


def _press(arm, friction: float, side: float, link: int = 2, frac: float = 0.5):
    """Place one obstacle touching ``link`` and push into it through q_eq; return the rest
    state, the measured contacts and the obstacle centre."""
    world = WorldParams(n_objects=0, friction=friction)
    q0 = world.arm.q0
    P = arm.joint_positions(q0)
    u = (P[link + 1] - P[link]) / arm.link_lengths[link]
    v = np.array([-u[1], u[0]])
    spot = P[link] + frac * (P[link + 1] - P[link])
    r_obs = 0.01
    c = spot + side * v * (arm.radius + r_obs + 5e-4)
    sc = Scene.build(world, arm, Layout(c[None], r_obs, np.array([0.6, 0.0])))
    sc.reset_arm(q0)
    dq = np.linalg.lstsq(point_jacobian(arm, q0, link, spot), side * v * 0.03, rcond=None)[0]
    q_eq = q0 + dq
    q, qd = sc.step(q_eq, 3000)
    links, points, forces = sc.contact_forces()
    skin = TaxelSkin.build(arm)
    _, contacts = skin.measure(arm, q, links, points, forces)
    return world, q_eq, q, qd, (links, points, forces), contacts, c


@pytest.mark.parametrize("friction", [0.0, 0.4])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_static_push_balances_joint_torques(arm, friction, side):
    world, q_eq, q, qd, (links, points, forces), contacts, _ = _press(arm, friction, side)
    assert len(links) >= 1 and np.abs(qd).max() < 2e-3  # in contact and at rest
    tau_spring = np.array(world.arm.Kp) * (q_eq - q)
    J = arm.point_jacobians(q, links, points)
    tau_ext = np.einsum("nkm,nk->m", J, forces)
    # Full contact force (normal + friction): statics holds to within 1 %.
    np.testing.assert_allclose(tau_spring, -tau_ext, rtol=0, atol=0.01 * np.abs(tau_spring).max())


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_skin_reading_balances_frictionless_push(arm, side):
    """The skin senses only the normal part, so this holds where friction is absent."""
    world, q_eq, q, qd, _, contacts, _ = _press(arm, 0.0, side)
    tau_spring = np.array(world.arm.Kp) * (q_eq - q)
    # What the skin reports, J_cᵀ(−f n̂) from the taxels, balances it within a few percent.
    Jt = arm.point_jacobians(q, contacts.link, contacts.point)
    tau_skin = np.einsum("nkm,nk->m", Jt, -contacts.force[:, None] * contacts.normal)
    assert np.linalg.norm(tau_spring + tau_skin) < 0.05 * np.linalg.norm(tau_spring)


def test_contact_stiffness_matches_configuration(arm):
    """Force over penetration is the configured contact stiffness (48 000 N/m)."""
    world, q_eq, q, qd, (links, points, forces), contacts, c = _press(arm, 0.0, 1.0)
    P = arm.joint_positions(q)
    a, b = P[2], P[3]
    t = np.clip(np.dot(c - a, b - a) / np.dot(b - a, b - a), 0, 1)
    penetration = arm.radius + 0.01 - np.linalg.norm(c - (a + t * (b - a)))
    k = np.linalg.norm(forces.sum(axis=0)) / penetration
    assert penetration > 0
    assert k == pytest.approx(world.contact_stiffness, rel=0.1)
