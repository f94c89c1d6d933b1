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
augmented matrix, exp([[A, B], [0, 0]] Δt_d) = [[A_d, B_d], [0, I]] (Van Loan's trick),
evaluated with a Padé approximation as the paper did (:func:`controllers.smallmat.expm`,
scipy's algorithm). Every input enters through one joint torque, ``B w = [M⁻¹; 0] τ`` with
τ = K_p q_eq + τ_c0 + K_Σ q[0], so the exponential is taken of the (3m)² matrix
[[A, [M⁻¹; 0]], [0, 0]] and B_d follows by one product.

The per-tick arithmetic on these 3×3 blocks is a ``numba`` kernel: numpy's and scipy's
~1 µs overhead per call, not the flops, was what it cost (~0.1 ms per step). Its inputs and
outputs are named records (:class:`FrozenState` in, :class:`DiscreteModel` out).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np

from controllers.base import ArmModel, Contacts
from controllers.smallmat import expm

__all__ = ["DiscreteModel", "FrozenState", "LinearModel", "contact_rows", "continuous_model",
           "discrete_model", "discretise", "jacobians_with_ee", "linearise"]


class FrozenState(NamedTuple):
    """The arm and its contacts at the current tick, frozen over the horizon (Eqs. 15-17).

    Attributes:
        M: mass matrix M(q[0]), (m, m) [kg·m²].
        C: Coriolis matrix C(q[0], q̇[0]), (m, m) [kg·m²/s].
        J_c: contact Jacobians J_ci at q[0], (n, d, m) [m/rad]; n may be 0; d = 2 (planar)
            or 3 (spatial).
        normals: unit normals n̂ᵢ out of the arm, (n, d).
        forces: measured normal force magnitudes f_i ≥ 0, (n,) [N].
    """

    M: np.ndarray
    C: np.ndarray
    J_c: np.ndarray
    normals: np.ndarray
    forces: np.ndarray


class ContactModel(NamedTuple):
    """The continuous model of Eqs. 10-14 (:func:`continuous_model`).

    Attributes:
        A: state matrix, (2m, 2m).
        B_tau: torque input [M⁻¹; 0], (2m, m); Eq. 14's B is B_tau [K_p, I, K_Σ].
        tau_c0: measured contact torque Σ J_ciᵀ(−f_i n̂ᵢ), (m,) [N·m].
        K_sum: contact stiffness in joint space K_Σ = Σ J_ciᵀ K_ci J_ci, (m, m) [N·m/rad].
        Jn: n̂ᵢᵀ J_ci of every contact, (n, m) [m/rad].
    """

    A: np.ndarray
    B_tau: np.ndarray
    tau_c0: np.ndarray
    K_sum: np.ndarray
    Jn: np.ndarray


class DiscreteModel(NamedTuple):
    """The continuous model and its zero-order hold over Δt_d (:func:`discrete_model`).

    Attributes:
        A, B_tau, tau_c0, K_sum, Jn: as :class:`ContactModel`.
        A_d: state transition e^{AΔt_d}, (2m, 2m) (Eq. 18).
        B_tau_d: response to a torque held over the step, (∫₀^{Δt_d} e^{Aλ} dλ) B_tau,
            (2m, m) (Eq. 19).
    """

    A: np.ndarray
    B_tau: np.ndarray
    tau_c0: np.ndarray
    K_sum: np.ndarray
    Jn: np.ndarray
    A_d: np.ndarray
    B_tau_d: np.ndarray


def contact_rows(J_c: np.ndarray, normals: np.ndarray, k_c: float) -> np.ndarray:
    """Force sensitivities k_c n̂ᵢᵀ J_ci of every contact, shape (n, m) [N/rad].

    Row i maps a joint change Δq [rad] to the predicted change of contact i's normal force
    [N] (Eqs. 6, 9). ``J_c`` has shape (n, d, m), ``normals`` (n, d).
    """
    return k_c * np.einsum("na,nam->nm", normals, J_c)


@numba.njit(cache=True)
def _contact_model(state: FrozenState, K_p: np.ndarray, K_d: np.ndarray,
                   k_c: float) -> ContactModel:
    """A (2m, 2m), B_τ = [M⁻¹; 0] (2m, m), τ_c0 (m,), K_Σ (m, m) and n̂ᵢᵀJ_ci (n, m)."""
    M, C, J_c, normals, forces = state.M, state.C, state.J_c, state.normals, state.forces
    m, n, d = M.shape[0], forces.size, normals.shape[1]
    Jn = np.zeros((n, m))  # n̂ᵢᵀ J_ci [m/rad]
    for i in range(n):
        for j in range(m):
            # Summed from the first product, not from 0.0: for d = 2 the planar arithmetic
            # n_0 J_0 + n_1 J_1 of the stored trials, bit for bit.
            acc = normals[i, 0] * J_c[i, 0, j]
            for a in range(1, d):
                acc += normals[i, a] * J_c[i, a, j]
            Jn[i, j] = acc
    K_sum = np.zeros((m, m))  # Σ J_ciᵀ (k_c n̂ᵢ n̂ᵢᵀ) J_ci
    tau_c0 = np.zeros(m)      # Σ J_ciᵀ (−f_i n̂ᵢ)
    for i in range(n):
        for j in range(m):
            tau_c0[j] -= Jn[i, j] * forces[i]
            for k in range(m):
                K_sum[j, k] += k_c * Jn[i, j] * Jn[i, k]
    # One solve gives M⁻¹ times every block: [K_d + C | K_p + K_Σ | I].
    rhs = np.zeros((m, 3 * m))
    for j in range(m):
        for k in range(m):
            rhs[j, k] = K_d[j, k] + C[j, k]
            rhs[j, m + k] = K_p[j, k] + K_sum[j, k]
        rhs[j, 2 * m + j] = 1.0
    X = np.linalg.solve(M, rhs)
    A = np.zeros((2 * m, 2 * m))
    B_tau = np.zeros((2 * m, m))
    for j in range(m):
        for k in range(m):
            A[j, k] = -X[j, k]
            A[j, m + k] = -X[j, m + k]
            B_tau[j, k] = X[j, 2 * m + k]
        A[m + j, j] = 1.0
    return ContactModel(A, B_tau, tau_c0, K_sum, Jn)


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
        J_c: contact Jacobians at q[0], (n, d, m) [m/rad]; n may be 0.
        normals: unit normals n̂ᵢ out of the arm, (n, d).
        forces: measured normal force magnitudes f_i ≥ 0, (n,) [N].
        k_c: contact stiffness [N/m].

    Returns:
        A (2m, 2m), B (2m, 3m), τ_c0 (m,) [N·m] and K_Σ = Σ J_ciᵀ K_ci J_ci (m, m) [N·m/rad].
    """
    K_p = np.asarray(K_p, dtype=float)
    cm = _contact_model(frozen_state(M, C, J_c, normals, forces), K_p,
                        np.asarray(K_d, dtype=float), float(k_c))
    return cm.A, cm.B_tau @ _torque_map(K_p, cm.K_sum), cm.tau_c0, cm.K_sum


def frozen_state(M: np.ndarray, C: np.ndarray, J_c: np.ndarray, normals: np.ndarray,
                 forces: np.ndarray) -> FrozenState:
    """A :class:`FrozenState` of float arrays in the kernels' shapes (any n, also 0); d is
    read from ``J_c`` (n, d, m)."""
    m = np.shape(M)[0]
    J_c = np.asarray(J_c, dtype=float)
    d = J_c.shape[1] if J_c.ndim == 3 else 2
    return FrozenState(M=np.asarray(M, dtype=float), C=np.asarray(C, dtype=float),
                       J_c=J_c.reshape(-1, d, m),
                       normals=np.asarray(normals, dtype=float).reshape(-1, d),
                       forces=np.asarray(forces, dtype=float).reshape(-1))


def _torque_map(K_p: np.ndarray, K_sum: np.ndarray) -> np.ndarray:
    """[K_p, I, K_Σ] (m, 3m): the joint torque τ = K_p q_eq + τ_c0 + K_Σ q[0] of an input
    w = [q_eq; τ_c0; q[0]]."""
    return np.hstack([K_p, np.eye(K_p.shape[0]), K_sum])


@numba.njit(cache=True)
def discretise(A: np.ndarray, B: np.ndarray, dt_d: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold A_d = e^{AΔt_d}, B_d = (∫₀^{Δt_d} e^{Aλ} dλ) B (Eqs. 18-19).

    One expm of the augmented (n_x + n_w)² matrix; ``dt_d`` in [s].
    """
    nx, nw = B.shape
    aug = np.zeros((nx + nw, nx + nw))
    aug[:nx, :nx] = A * dt_d
    aug[:nx, nx:] = B * dt_d
    E = expm(aug)
    return np.ascontiguousarray(E[:nx, :nx]), np.ascontiguousarray(E[:nx, nx:])


@numba.njit(cache=True)
def discrete_model(state: FrozenState, K_p: np.ndarray, K_d: np.ndarray, k_c: float,
                   dt_d: float) -> DiscreteModel:
    """The whole model as one kernel (callable from other kernels): :func:`_contact_model`
    followed by :func:`discretise` of (A, B_τ).

    Args:
        state: the arm and its contacts at q[0].
        K_p, K_d: joint stiffness [N·m/rad] and damping [N·m·s/rad], (m, m).
        k_c: contact stiffness of the model springs [N/m].
        dt_d: discretisation step Δt_d [s].
    """
    cm = _contact_model(state, K_p, K_d, k_c)
    A_d, B_tau_d = discretise(cm.A, cm.B_tau, dt_d)
    return DiscreteModel(cm.A, cm.B_tau, cm.tau_c0, cm.K_sum, cm.Jn, A_d, B_tau_d)


@dataclass(frozen=True)
class LinearModel:
    """The discrete linear model of Eq. 20 at one control tick.

    Attributes:
        A_d: state transition, (2m, 2m); state x = [q̇ [rad/s]; q [rad]].
        B_tau_d: response to a joint torque τ held over the step,
            (∫₀^{Δt_d} e^{Aλ} dλ)[M⁻¹; 0], (2m, m); Eq. 19's B_d is B_tau_d [K_p, I, K_Σ].
        A: continuous A of Eq. 11, (2m, 2m).
        B_tau: continuous torque input [M⁻¹; 0], (2m, m); Eq. 14's B is B_tau [K_p, I, K_Σ].
        M: frozen mass matrix, (m, m) [kg·m²].
        K_p: joint stiffness, (m, m) [N·m/rad].
        K_sum: contact stiffness in joint space K_Σ = Σ J_ciᵀ K_ci J_ci, (m, m) [N·m/rad].
        J_ee: frozen end-effector Jacobian, (d, m) [m/rad].
        f_rows: contact force sensitivities k_c n̂ᵢᵀ J_ci, (n, m) [N/rad].
        forces: measured normal forces f_i, (n,) [N].
        tau_c0: measured contact torque Σ J_ciᵀ(-f_i n̂ᵢ), (m,) [N·m].
        x0: current state [q̇[0]; q[0]], (2m,).
        dt_d: discretisation step Δt_d [s].
    """

    A_d: np.ndarray
    B_tau_d: np.ndarray
    A: np.ndarray
    B_tau: np.ndarray
    M: np.ndarray
    K_p: np.ndarray
    K_sum: np.ndarray
    J_ee: np.ndarray
    f_rows: np.ndarray
    forces: np.ndarray
    tau_c0: np.ndarray
    x0: np.ndarray
    dt_d: float

    @classmethod
    def of(cls, model: DiscreteModel, state: FrozenState, K_p: np.ndarray, J_ee: np.ndarray,
           x0: np.ndarray, k_c: float, dt_d: float) -> LinearModel:
        """The linear model of a :func:`discrete_model` result; ``state`` and the rest are
        its inputs, J_ee (d, m), x0 = [q̇[0]; q[0]] (2m,)."""
        return cls(A_d=model.A_d, B_tau_d=model.B_tau_d, A=model.A, B_tau=model.B_tau,
                   M=state.M, K_p=K_p, K_sum=model.K_sum, J_ee=J_ee, f_rows=k_c * model.Jn,
                   forces=state.forces, tau_c0=model.tau_c0, x0=x0, dt_d=float(dt_d))

    @property
    def m(self) -> int:
        return int(self.M.shape[0])

    @property
    def B(self) -> np.ndarray:
        """Continuous input matrix of Eq. 14 for w = [q_eq; τ_c0; q[0]], (2m, 3m)."""
        return self.B_tau @ _torque_map(self.K_p, self.K_sum)

    @property
    def B_d(self) -> np.ndarray:
        """Discrete input matrix of Eq. 19 for w = [q_eq; τ_c0; q[0]], (2m, 3m)."""
        return self.B_tau_d @ _torque_map(self.K_p, self.K_sum)

    def drift(self) -> np.ndarray:
        """Constant part of the input response, B_d[:, m:] [τ_c0; q[0]], shape (2m,)."""
        return self.B_tau_d @ (self.tau_c0 + self.K_sum @ self.x0[self.m :])

    def simulate(self, q_eq: np.ndarray) -> np.ndarray:
        """Predicted states x[1..H] for held inputs q_eq[k] (Eq. 20).

        Args:
            q_eq: the equilibrium angles applied over each step, (H, m) [rad] (the paper's
                q_eq[k] + Δq_eq[k]).

        Returns:
            states [q̇[k+1]; q[k+1]], shape (H, 2m).
        """
        B_q = self.B_tau_d @ self.K_p
        e = self.drift()
        out = np.empty((len(q_eq), 2 * self.m))
        x = self.x0
        for k, u in enumerate(np.asarray(q_eq, dtype=float)):
            x = self.A_d @ x + B_q @ u + e
            out[k] = x
        return out

    def predicted_forces(self, q: np.ndarray) -> np.ndarray:
        """Normal forces f_i + k_c n̂ᵢᵀ J_ci (q − q[0]) for joint angles q (H, m): (H, n) [N]."""
        return self.forces + (np.asarray(q) - self.x0[self.m :]) @ self.f_rows.T


def jacobians_with_ee(arm: ArmModel, q: np.ndarray, contacts: Contacts,
                      x_ee: np.ndarray) -> np.ndarray:
    """Jacobians of the n contact points and, last, of the end effector x_ee = fk(q):
    (n + 1, d, m), d = ``x_ee.size``. The end effector is a point on the last link, so one
    call serves all."""
    n = len(contacts)
    x_ee = np.asarray(x_ee, dtype=float)
    links = np.empty(n + 1, dtype=np.int64)
    links[:n], links[n] = contacts.link, arm.m - 1
    points = np.empty((n + 1, x_ee.size))
    points[:n], points[n] = np.reshape(contacts.point, (n, x_ee.size)), x_ee
    return arm.point_jacobians(q, links, points)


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
        x_ee: end-effector position fk(q) when the caller knows it, (d,) [m]; J_ee then comes
            from the same ``point_jacobians`` call as the contact Jacobians.
    """
    q = np.asarray(q, dtype=float)
    qdot = np.asarray(qdot, dtype=float)
    M, C = arm.mass_and_coriolis(q, qdot)
    n = len(contacts)
    if x_ee is None:
        J_c = arm.point_jacobians(q, contacts.link, contacts.point)
        J_ee = arm.jacobian_ee(q)
    else:
        J_all = jacobians_with_ee(arm, q, contacts, x_ee)
        J_c, J_ee = J_all[:n], J_all[n]
    state = frozen_state(M, C, J_c, contacts.normal, contacts.force)
    K_p = np.asarray(K_p, dtype=float)
    model = discrete_model(state, K_p, np.asarray(K_d, dtype=float), float(k_c), float(dt_d))
    return LinearModel.of(model, state, K_p, J_ee, np.concatenate([qdot, q]), k_c, dt_d)
