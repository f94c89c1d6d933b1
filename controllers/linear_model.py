"""Linear model of the arm in contact, frozen over the MPC horizon (paper §3.2, Eqs. 4-20).

Contacts are linear springs acting along the arm's surface normal, K_ci = k_c n̂ᵢ n̂ᵢᵀ
(Eq. 4). With M, C and the contact Jacobians J_ci frozen at the current state
(Eqs. 15-17) the impedance-controlled arm (Eqs. 1-3, G = 0 in the horizontal plane) obeys

.. math::

    M \\ddot q = -(K_d + C)\\dot q - (K_p + K_Σ) q + K_p q_{eq} + τ_{c0} + K_Σ q[0],
    \\qquad K_Σ = \\sum_i J_{ci}^T K_{ci} J_{ci}, \\quad τ_{c0} = \\sum_i J_{ci}^T(-f_i \\hat n_i)

i.e. ``ẋ = A x + B w`` with state ``x = [q̇; q]`` (2m) and input ``w = [q_eq; τ_c0; q[0]]``
(3m), Eqs. 10-14:

.. math::

    A = \\begin{bmatrix} -M^{-1}(K_d + C) & -M^{-1}(K_p + K_Σ) \\\\ I & 0 \\end{bmatrix},\\quad
    B = \\begin{bmatrix} M^{-1}K_p & M^{-1} & M^{-1}K_Σ \\\\ 0 & 0 & 0 \\end{bmatrix}

The sign convention: n̂ᵢ points out of the arm into the object and the measured force on the
arm is ``-f_i n̂ᵢ``, so pushing the arm along n̂ᵢ raises the normal force by
``k_c n̂ᵢᵀ J_ci Δq`` (Eq. 9 with the sign flipped to a magnitude).

Zero-order-hold discretisation over Δt_d (Eqs. 18-19) uses one matrix exponential of the
augmented matrix, exp([[A, B], [0, 0]] Δt_d) = [[A_d, B_d], [0, I]] (Van Loan's trick), which
scipy evaluates with a Padé approximation as the paper did.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from controllers.base import ArmModel, Contacts

__all__ = ["LinearModel", "contact_rows", "continuous_model", "discretise", "linearise"]


def contact_rows(J_c: np.ndarray, normals: np.ndarray, k_c: float) -> np.ndarray:
    """Force sensitivities k_c n̂ᵢᵀ J_ci of every contact, shape (n, m) [N/rad].

    Row i maps a joint change Δq [rad] to the predicted change of contact i's normal force
    [N] (Eqs. 6, 9). ``J_c`` has shape (n, 2, m), ``normals`` (n, 2).
    """
    return k_c * np.einsum("na,nam->nm", normals, J_c)


def continuous_model(
    M: np.ndarray,
    C: np.ndarray,
    K_p: np.ndarray,
    K_d: np.ndarray,
    J_c: np.ndarray,
    normals: np.ndarray,
    forces: np.ndarray,
    k_c: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Continuous-time A, B of Eqs. 11-14 and the contact terms.

    Args:
        M: mass matrix M(q[0]), (m, m) [kg·m²].
        C: Coriolis matrix C(q[0], q̇[0]), (m, m) [kg·m²/s].
        K_p: joint stiffness, (m, m) [N·m/rad].
        K_d: joint damping, (m, m) [N·m·s/rad].
        J_c: contact Jacobians at q[0], (n, 2, m) [m/rad]; n may be 0.
        normals: unit normals n̂ᵢ out of the arm, (n, 2).
        forces: measured normal force magnitudes f_i ≥ 0, (n,) [N].
        k_c: contact stiffness [N/m].

    Returns:
        A (2m, 2m), B (2m, 3m), τ_c0 (m,) [N·m] and K_Σ = Σ J_ciᵀ K_ci J_ci (m, m) [N·m/rad].
    """
    m = M.shape[0]
    Jn = np.einsum("na,nam->nm", normals, J_c)  # n̂ᵢᵀ J_ci, (n, m) [m/rad]
    K_sum = k_c * Jn.T @ Jn  # Σ J_ciᵀ (k_c n̂ᵢ n̂ᵢᵀ) J_ci
    tau_c0 = -Jn.T @ forces  # Σ J_ciᵀ (-f_i n̂ᵢ)
    # One solve gives M⁻¹ times every block: [K_d + C, K_p + K_Σ | K_p, I, K_Σ].
    rhs = np.empty((m, 5 * m))
    rhs[:, :m], rhs[:, m : 2 * m] = K_d + C, K_p + K_sum
    rhs[:, 2 * m : 3 * m], rhs[:, 3 * m : 4 * m], rhs[:, 4 * m :] = K_p, np.eye(m), K_sum
    MiR = np.linalg.solve(M, rhs)
    A = np.zeros((2 * m, 2 * m))
    A[:m] = -MiR[:, : 2 * m]
    A[m:, :m] = np.eye(m)
    B = np.zeros((2 * m, 3 * m))
    B[:m] = MiR[:, 2 * m :]
    return A, B, tau_c0, K_sum


def discretise(A: np.ndarray, B: np.ndarray, dt_d: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold A_d = e^{AΔt_d}, B_d = (∫₀^{Δt_d} e^{Aλ} dλ) B (Eqs. 18-19).

    One expm of the augmented (2m+3m)² matrix; ``dt_d`` in [s].
    """
    nx, nw = B.shape
    aug = np.zeros((nx + nw, nx + nw))
    aug[:nx, :nx] = A * dt_d
    aug[:nx, nx:] = B * dt_d
    E = expm(aug)
    return E[:nx, :nx], E[:nx, nx:]


@dataclass(frozen=True)
class LinearModel:
    """The discrete linear model of Eq. 20 at one control tick.

    Attributes:
        A_d: state transition, (2m, 2m); state x = [q̇ [rad/s]; q [rad]].
        B_d: input matrix, (2m, 3m); input w = [q_eq [rad]; τ_c0 [N·m]; q[0] [rad]].
        A: continuous A of Eq. 11, (2m, 2m).
        B: continuous B of Eq. 14, (2m, 3m).
        M: frozen mass matrix, (m, m) [kg·m²].
        J_ee: frozen end-effector Jacobian, (2, m) [m/rad].
        f_rows: contact force sensitivities k_c n̂ᵢᵀ J_ci, (n, m) [N/rad].
        forces: measured normal forces f_i, (n,) [N].
        tau_c0: measured contact torque Σ J_ciᵀ(-f_i n̂ᵢ), (m,) [N·m].
        x0: current state [q̇[0]; q[0]], (2m,).
        dt_d: discretisation step Δt_d [s].
    """

    A_d: np.ndarray
    B_d: np.ndarray
    A: np.ndarray
    B: np.ndarray
    M: np.ndarray
    J_ee: np.ndarray
    f_rows: np.ndarray
    forces: np.ndarray
    tau_c0: np.ndarray
    x0: np.ndarray
    dt_d: float

    @property
    def m(self) -> int:
        return int(self.M.shape[0])

    def drift(self) -> np.ndarray:
        """Constant part of the input response, B_d[:, m:] [τ_c0; q[0]], shape (2m,)."""
        m = self.m
        return self.B_d[:, m:] @ np.concatenate([self.tau_c0, self.x0[m:]])

    def simulate(self, q_eq: np.ndarray) -> np.ndarray:
        """Predicted states x[1..H] for held inputs q_eq[k] (Eq. 20).

        Args:
            q_eq: the equilibrium angles applied over each step, (H, m) [rad] (the paper's
                q_eq[k] + Δq_eq[k]).

        Returns:
            states [q̇[k+1]; q[k+1]], shape (H, 2m).
        """
        m = self.m
        B_q = self.B_d[:, :m]
        e = self.drift()
        out = np.empty((len(q_eq), 2 * m))
        x = self.x0
        for k, u in enumerate(np.asarray(q_eq, dtype=float)):
            x = self.A_d @ x + B_q @ u + e
            out[k] = x
        return out

    def predicted_forces(self, q: np.ndarray) -> np.ndarray:
        """Normal forces f_i + k_c n̂ᵢᵀ J_ci (q − q[0]) for joint angles q (H, m): (H, n) [N]."""
        return self.forces + (np.asarray(q) - self.x0[self.m :]) @ self.f_rows.T


def linearise(
    arm: ArmModel,
    q: np.ndarray,
    qdot: np.ndarray,
    contacts: Contacts,
    K_p: np.ndarray,
    K_d: np.ndarray,
    k_c: float,
    dt_d: float,
    x_ee: np.ndarray | None = None,
) -> LinearModel:
    """Build the discrete linear model at the state (q, q̇) with the given contacts.

    Args:
        arm: the arm model (M, C, Jacobians).
        q: joint angles q[0], (m,) [rad]; qdot: joint rates q̇[0], (m,) [rad/s].
        contacts: contacts above the noise threshold (n of them).
        K_p, K_d: joint stiffness [N·m/rad] and damping [N·m·s/rad], (m, m).
        k_c: contact stiffness of the model springs [N/m].
        dt_d: discretisation step Δt_d [s].
        x_ee: end-effector position fk(q) when the caller knows it, (2,) [m]; J_ee then comes
            from the same (vectorised) ``point_jacobians`` call as the contact Jacobians.
    """
    q = np.asarray(q, dtype=float)
    qdot = np.asarray(qdot, dtype=float)
    M, C = arm.mass_and_coriolis(q, qdot)
    n = len(contacts)
    if x_ee is None:
        J_c = arm.point_jacobians(q, contacts.link, contacts.point)
        J_ee = arm.jacobian_ee(q)
    else:
        # The end effector is a point on the last link: one call serves it and the contacts.
        links = np.append(np.asarray(contacts.link, dtype=int), arm.m - 1)
        points = np.vstack([np.reshape(contacts.point, (n, 2)), np.reshape(x_ee, (1, 2))])
        J_all = arm.point_jacobians(q, links, points)
        J_c, J_ee = J_all[:n], J_all[n]
    A, B, tau_c0, _ = continuous_model(M, C, K_p, K_d, J_c, contacts.normal, contacts.force, k_c)
    A_d, B_d = discretise(A, B, dt_d)
    return LinearModel(
        A_d=A_d,
        B_d=B_d,
        A=A,
        B=B,
        M=M,
        J_ee=J_ee,
        f_rows=contact_rows(J_c, contacts.normal, k_c),
        forces=np.asarray(contacts.force, dtype=float),
        tau_c0=tau_c0,
        x0=np.concatenate([qdot, q]),
        dt_d=float(dt_d),
    )
