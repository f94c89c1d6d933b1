"""Slower second implementations of the arm model's quantities, for the tests only.

:class:`worlds.planar.arm.PlanarArm` computes M, C and contact Jacobians with small ``numba``
kernels; the functions here compute the same quantities (or ones the kernels rest on)
another way, in plain numpy, so that the tests can check one against the other, and against
PyBullet and finite differences. Nothing in production imports this module.

Notation as in :mod:`worlds.planar.arm`: ``m`` joints, ``q``, ``qdot`` ∈ ℝ^m [rad], [rad/s].
"""

from __future__ import annotations

import numpy as np

from worlds.planar.arm import PlanarArm

__all__ = ["christoffel_coriolis", "com_jacobians", "com_positions", "kinetic_energy",
           "mass_matrix_derivatives", "point_jacobian"]


def _perp(v: np.ndarray) -> np.ndarray:
    """Rotate planar vectors by +90°: ẑ × v. ``v`` has shape (..., 2)."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def _lower(m: int) -> np.ndarray:
    """L[i, j] = 1 when joint j moves link i (j ≤ i), (m, m)."""
    return np.tril(np.ones((m, m)))


def com_positions(arm: PlanarArm, q: np.ndarray) -> np.ndarray:
    """Centre of mass of each link, shape (m, 2) [m], from sines and cosines."""
    p = arm.joint_positions(q)
    th = arm.link_angles(q)
    return p[:-1] + arm.com[:, None] * np.stack([np.cos(th), np.sin(th)], axis=1)


def point_jacobian(arm: PlanarArm, q: np.ndarray, link: int, point: np.ndarray) -> np.ndarray:
    """Jacobian J_c of one world point rigidly attached to ``link``, shape (2, m).

    .. math:: J_c[:, j] = \\hat z \\times (x - p_j) \\;(j \\le link), \\; 0 \\text{ otherwise}

    The numpy form of :meth:`PlanarArm.point_jacobians` for a single point.
    """
    p = arm.joint_positions(q)
    J = np.zeros((2, arm.m))
    J[:, : link + 1] = _perp(np.asarray(point, dtype=float)[None, :] - p[: link + 1]).T
    return J


def com_jacobians(arm: PlanarArm, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre-of-mass Jacobians J_vl (m, 2, m), joint positions (m+1, 2), CoMs (m, 2)."""
    p, U = arm.link_frames(q)
    c = p[:-1] + arm.com[:, None] * U
    d = c[:, None, :] - p[None, :-1, :]  # (link, joint, 2): c_l - p_j
    Jv = _perp(d).transpose(0, 2, 1) * _lower(arm.m)[:, None, :]
    return Jv, p, c


def mass_matrix_derivatives(arm: PlanarArm, q: np.ndarray) -> np.ndarray:
    """∂M/∂q_k for every k, shape (m, m, m) indexed [k, i, j].

    Uses ∂(c_l - p_j)/∂q_k = ẑ × (c_l - p_max(j,k)) for j, k ≤ l, so that
    ∂J_vl[:, j]/∂q_k = -(c_l - p_max(j,k)).
    """
    m = arm.m
    Jv, p, c = com_jacobians(arm, q)
    lower = _lower(m)
    jk = np.maximum.outer(np.arange(m), np.arange(m))
    mask_ljk = (lower[:, :, None] * lower[:, None, :])[..., None]
    # dJ[l, k, :, j] = -(c_l - p_max(j,k)) for j, k ≤ l.
    d = c[:, None, None, :] - p[jk][None, :, :, :]  # (l, j, k, 2)
    dJ = -(d * mask_ljk).transpose(0, 2, 3, 1)  # (l, k, 2, j)
    # ∂M_ij/∂q_k = Σ_l m_l (dJ_l[k]^T J_l + J_l^T dJ_l[k])_ij; the rotational part is constant.
    A = np.einsum("l,lkai,laj->kij", arm.masses, dJ, Jv)
    return A + A.transpose(0, 2, 1)


def christoffel_coriolis(arm: PlanarArm, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """C(q, q̇) straight from the Christoffel symbols of :func:`mass_matrix_derivatives`,
    shape (m, m) [kg·m²/s]:

    .. math:: C_{ij} = \\sum_k \\tfrac12 (\\partial_k M_{ij} + \\partial_j M_{ik}
              - \\partial_i M_{jk}) \\dot q_k
    """
    dM = mass_matrix_derivatives(arm, q)  # [k, i, j], symmetric in (i, j)
    qdot = np.asarray(qdot, dtype=float)
    # X[a, b] = Σ_k ∂_a M_bk q̇_k, so Σ_k ∂_j M_ik q̇_k = X[j, i] and Σ_k ∂_i M_jk q̇_k = X[i, j].
    X = dM @ qdot
    return 0.5 * (np.tensordot(qdot, dM, axes=1) + X.T - X)


def kinetic_energy(arm: PlanarArm, q: np.ndarray, qdot: np.ndarray) -> float:
    """½ q̇ᵀ M(q) q̇ [J]."""
    qdot = np.asarray(qdot, dtype=float)
    return float(0.5 * qdot @ arm.mass_matrix(q) @ qdot)


def link_frames(arm: PlanarArm, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions (m+1, 2) and unit link directions (m, 2) with complex numbers: the
    chain as one cumulative sum (the numpy implementation the kernel replaced)."""
    e = np.exp(1j * arm.link_angles(q))
    z = np.zeros(arm.m + 1, dtype=complex)
    np.cumsum(arm.link_lengths * e, out=z[1:])
    return z.view(np.float64).reshape(arm.m + 1, 2), e.view(np.float64).reshape(arm.m, 2)
