"""Kinematics and rigid-body dynamics of a serial planar arm (pure numpy, no simulator).

The arm moves in the horizontal plane, so gravity does no work and ``G(q) = 0`` in Eq. 2.
Every joint is revolute about +z. Joint ``0`` sits at the world origin; at ``q = 0`` the
arm lies along ``-y`` and positive angles turn counter-clockwise seen from +z.

Notation (paper, list of symbols and Eqs. 2-3):

- ``m``: number of joints; ``q``, ``qdot`` ∈ ℝ^m joint angles [rad] and rates [rad/s].
- ``M(q)`` ∈ ℝ^{m×m}: joint-space mass matrix (Eq. 2).
- ``C(q, q̇)`` ∈ ℝ^{m×m}: Coriolis/centrifugal matrix in Christoffel form, so that
  ``Ṁ - 2C`` is skew-symmetric (Eq. 2).
- ``J_ee(q)`` ∈ ℝ^{2×m}: end-effector Jacobian; ``J_c(q)`` ∈ ℝ^{2×m}: Jacobian of a point
  fixed on link ``j`` (columns beyond ``j`` are zero, Eq. 3).

This module is deliberately free of PyBullet so that controllers can use the same model
(through :class:`controllers.base.ArmModel`) and tests can compare it with PyBullet's. The
arm also carries the gains K_p, K_d of its joint impedance controller (Eq. 1), so that a
controller's model of the arm and the simulated arm are one object. Slower second
implementations of these quantities, for the tests, are in ``tests/reference_arm.py``.

The quantities a controller asks for at every 100 Hz tick (M, C, point Jacobians) are
computed by small ``numba`` kernels: on arrays of three joints numpy spends ~1 µs of call
overhead per operation, which made the arm model alone cost ~60 µs per controller step; the
kernels take ~2 µs. Set ``NUMBA_DISABLE_JIT=1`` to run them as plain Python.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from clutterbench.errors import ConfigError

__all__ = ["PlanarArm"]


@numba.njit(cache=True)
def _mass_and_coriolis_kernel(lengths: np.ndarray, com: np.ndarray, masses: np.ndarray,
                              M_rot: np.ndarray, base_angle: float, q: np.ndarray,
                              qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """M(q) and C(q, q̇) of a planar arm, positions as complex numbers x + iy.

    With D_lj = c_l − p_j (CoM of link l relative to joint j ≤ l) the CoM Jacobian column is
    ẑ × D_lj = i D_lj, so M_jk = Σ_l m_l Re(conj(D_lj) D_lk) + (Σ I_l J_ωᵀJ_ω)_jk and
    C_jk = Σ_l m_l Re(conj(D_lj) Ḋ_lk), i.e. C = Σ_l m_l J_vlᵀ J̇_vl. For a serial arm whose
    angular Jacobians are constant (planar joints) this is exactly the Christoffel form: with
    ∂_k J_j = ∂_j J_k the symbols ½(∂_k M_ij + ∂_j M_ik − ∂_i M_jk) reduce to
    Σ_l m_l J_i · ∂_k J_j.
    """
    m = q.size
    p = np.zeros(m + 1, dtype=np.complex128)  # joint positions, end effector last
    v = np.zeros(m + 1, dtype=np.complex128)  # their velocities
    c = np.empty(m, dtype=np.complex128)      # link CoMs
    cdot = np.empty(m, dtype=np.complex128)   # their velocities
    theta, omega = base_angle, 0.0
    for l in range(m):
        theta += q[l]
        omega += qdot[l]
        e = np.exp(1j * theta)
        c[l] = p[l] + com[l] * e
        cdot[l] = v[l] + 1j * omega * com[l] * e
        p[l + 1] = p[l] + lengths[l] * e
        v[l + 1] = v[l] + 1j * omega * lengths[l] * e
    M = M_rot.copy()
    C = np.zeros((m, m))
    for l in range(m):
        for j in range(l + 1):
            d_j = np.conj(c[l] - p[j]) * masses[l]
            for k in range(l + 1):
                M[j, k] += (d_j * (c[l] - p[k])).real
                C[j, k] += (d_j * (cdot[l] - v[k])).real
    return M, C


@numba.njit(cache=True)
def _point_jacobians_kernel(lengths: np.ndarray, base_angle: float, q: np.ndarray,
                            links: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Jacobians (n, 2, m) of world points fixed on the given links: column j ≤ link is
    ẑ × (x − p_j), the rest zero."""
    m, n = q.size, links.size
    px, py = np.zeros(m), np.zeros(m)  # joint positions p_0..p_{m-1}
    theta = base_angle
    for j in range(m - 1):
        theta += q[j]
        px[j + 1] = px[j] + lengths[j] * np.cos(theta)
        py[j + 1] = py[j] + lengths[j] * np.sin(theta)
    J = np.zeros((n, 2, m))
    for i in range(n):
        for j in range(links[i] + 1):
            J[i, 0, j] = py[j] - points[i, 1]
            J[i, 1, j] = points[i, 0] - px[j]
    return J


@numba.njit(cache=True)
def _link_frames_kernel(lengths: np.ndarray, base_angle: float,
                        q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions (m+1, 2) and unit link directions (m, 2) (``PlanarArm.link_frames``).

    The operations of the numpy reference (tests/reference_arm.py ``link_frames``): link
    angles base + Σ q, directions (cos, sin), positions as a running sum of length ×
    direction; bit for bit the same (tests/test_arm.py).
    """
    m = q.size
    P = np.zeros((m + 1, 2))
    U = np.empty((m, 2))
    qsum = 0.0
    for j in range(m):
        qsum += q[j]
        theta = base_angle + qsum
        c, s = np.cos(theta), np.sin(theta)
        U[j, 0], U[j, 1] = c, s
        P[j + 1, 0] = P[j, 0] + lengths[j] * c
        P[j + 1, 1] = P[j, 1] + lengths[j] * s
    return P, U


def _perp(v: np.ndarray) -> np.ndarray:
    """Rotate planar vectors by +90°: ẑ × v. ``v`` has shape (..., 2)."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


@dataclass(frozen=True)
class PlanarArm:
    """A serial planar arm of ``m`` revolute joints.

    Attributes:
        link_lengths: joint-to-joint length of each link, shape (m,) [m].
        masses: link masses, shape (m,) [kg].
        com: distance of each link's centre of mass from its joint along the link, (m,) [m].
        inertia_zz: rotational inertia about z through each link's centre of mass, (m,) [kg·m²].
        q_min: lower joint limits, shape (m,) [rad].
        q_max: upper joint limits, shape (m,) [rad].
        radius: radius of the capsule around every link [m].
        base_angle: world angle of the arm at q = 0 [rad]; -π/2 means along -y.
        Kp: diagonal of the joint stiffness K_p of the impedance controller, (m,)
            [N·m/rad] (Eq. 1); None for an arm built without one (no controller that models
            the impedance accepts it then).
        Kd: diagonal of the joint damping K_d, (m,) [N·m·s/rad] (Eq. 1); None likewise.

    The paper's arm is :func:`worlds.params.paper_arm`.
    """

    d = 2  # Cartesian dimensions of positions, Jacobian rows and contact normals
    link_lengths: np.ndarray
    masses: np.ndarray
    com: np.ndarray
    inertia_zz: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    radius: float = 0.015
    base_angle: float = -np.pi / 2
    Kp: np.ndarray | None = None
    Kd: np.ndarray | None = None
    _M_rot: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("link_lengths", "masses", "com", "inertia_zz", "q_min", "q_max"):
            arrays[name] = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            object.__setattr__(self, name, arrays[name])
        m = arrays["link_lengths"].size
        if m == 0:
            raise ConfigError("arm.link_lengths", [], "an arm needs at least one link")
        for name, value in arrays.items():
            if value.size != m:
                raise ConfigError(
                    f"arm.{name}", value.tolist(), f"needs {m} entries, one per link"
                )
        for name in ("link_lengths", "masses", "inertia_zz"):
            if np.any(arrays[name] <= 0):
                raise ConfigError(f"arm.{name}", arrays[name].tolist(), "must be positive")
        if np.any(arrays["com"] < 0) or np.any(arrays["com"] > arrays["link_lengths"]):
            raise ConfigError(
                "arm.com", arrays["com"].tolist(), "each centre of mass must lie on its link"
            )
        if np.any(arrays["q_min"] >= arrays["q_max"]):
            raise ConfigError(
                "arm.q_min", arrays["q_min"].tolist(), "must be below arm.q_max joint by joint"
            )
        if not self.radius > 0:
            raise ConfigError("arm.radius", self.radius, "must be positive")
        for name in ("Kp", "Kd"):
            if getattr(self, name) is None:
                continue
            gain = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if gain.size != m:
                raise ConfigError(f"arm.{name}", gain.tolist(),
                                  f"needs {m} entries, one per joint")
            if not np.all(gain > 0):
                raise ConfigError(f"arm.{name}", gain.tolist(), "gains must be positive")
            object.__setattr__(self, name, gain)
        # The rotational part of M is constant: Σ_l I_l J_ωlᵀ J_ωl, with J_ωl[j] = 1 for the
        # joints j ≤ l that turn link l (link angles are cumulative sums).
        lower = np.tril(np.ones((m, m)))
        object.__setattr__(self, "_M_rot", lower.T @ (arrays["inertia_zz"][:, None] * lower))

    @property
    def m(self) -> int:
        """Number of joints."""
        return int(self.link_lengths.size)

    @property
    def reach(self) -> float:
        """Largest distance of the end effector from joint 0 [m]."""
        return float(self.link_lengths.sum())

    # ------------------------------------------------------------------ kinematics
    def link_angles(self, q: np.ndarray) -> np.ndarray:
        """World angle of each link, shape (m,) [rad]."""
        return self.base_angle + np.cumsum(q)

    def link_frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions (m+1, 2) [m] (end effector last) and unit link directions (m, 2)."""
        # Called once a tick by the trial loop and the skin: numpy spent ~25 µs on it.
        return _link_frames_kernel(self.link_lengths, self.base_angle,
                                   np.asarray(q, dtype=float))

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """Positions of joints 0..m-1 and of the end effector, shape (m+1, 2) [m]."""
        return self.link_frames(q)[0]

    def fk(self, q: np.ndarray) -> np.ndarray:
        """End-effector position x_ee, shape (2,) [m]."""
        return self.joint_positions(q)[-1]

    def point_jacobians(
        self, q: np.ndarray, links: np.ndarray, points: np.ndarray
    ) -> np.ndarray:
        """Jacobians J_c of n world points rigidly attached to the given links, (n, 2, m).

        .. math:: J_c[:, j] = \\hat z \\times (x - p_j) \\;(j \\le link), \\; 0 \\text{ otherwise}

        Args:
            q: joint angles, shape (m,) [rad].
            links: index 0..m-1 of the link each point is attached to, shape (n,).
            points: world positions of the points, shape (n, 2) [m].
        """
        return _point_jacobians_kernel(
            self.link_lengths, self.base_angle, np.asarray(q, dtype=float),
            np.asarray(links, dtype=np.int64).reshape(-1),
            np.asarray(points, dtype=float).reshape(-1, 2),
        )

    def jacobian_ee(self, q: np.ndarray) -> np.ndarray:
        """End-effector Jacobian J_ee, shape (2, m)."""
        p = self.joint_positions(q)
        return _perp(p[-1][None, :] - p[:-1]).T

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) = Σ_i m_i J_vi^T J_vi + I_i J_ωi^T J_ωi, shape (m, m) [kg·m²] (Eq. 2)."""
        return self.mass_and_coriolis(q, np.zeros(self.m))[0]

    def coriolis(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """C(q, q̇) in Christoffel form, shape (m, m) [kg·m²/s] (Eq. 2).

        .. math:: C_{ij} = \\sum_k \\tfrac12 (\\partial_k M_{ij} + \\partial_j M_{ik}
                  - \\partial_i M_{jk}) \\dot q_k

        computed as Σ_l m_l J_vlᵀ J̇_vl, which equals it for this arm (see the kernel).
        """
        return self.mass_and_coriolis(q, qdot)[1]

    def mass_and_coriolis(self, q: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """M(q) and C(q, q̇) together, from one pass over the link geometry."""
        return _mass_and_coriolis_kernel(
            self.link_lengths, self.com, self.masses, self._M_rot, self.base_angle,
            np.asarray(q, dtype=float), np.asarray(qdot, dtype=float),
        )

    def within_limits(self, q: np.ndarray) -> bool:
        """True when every joint angle lies inside [q_min, q_max]."""
        return bool(np.all(q >= self.q_min) and np.all(q <= self.q_max))

