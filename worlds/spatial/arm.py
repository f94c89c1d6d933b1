"""Kinematics and rigid-body dynamics of a spatial serial arm, computed by Pinocchio.

The model is built from the same URDF text the simulator loads
(:func:`worlds.spatial.urdf.arm_urdf`), so the controllers' model and the simulated arm are one
description. Quantities (paper, list of symbols and Eqs. 1-3; m joints, d = 3 Cartesian
dimensions):

- ``M(q)`` ∈ ℝ^{m×m}: joint-space mass matrix (Eq. 2), Pinocchio's CRBA;
- ``C(q, q̇)`` ∈ ℝ^{m×m}: Coriolis/centrifugal matrix in Christoffel form, so that
  ``Ṁ − 2C`` is skew-symmetric (Eq. 2), Pinocchio's ``computeCoriolisMatrix``;
- ``G(q)`` ∈ ℝ^m: gravity torques (Eq. 2), and ``Ĝ(q)`` the impedance controller's estimate
  of them (Eq. 1): ``gravity_model_scale`` · G(q) (gravity torques are linear in the masses);
- ``J_ee(q)`` ∈ ℝ^{3×m}: the hand's Jacobian; ``J_c(q)`` ∈ ℝ^{3×m}: the Jacobian of a point
  fixed on link j (columns beyond j are zero; Eq. 3).

Free of PyBullet, as the planar :class:`worlds.planar.arm.PlanarArm` is, so that controllers can
use it through :class:`controllers.base.ArmModel`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from worlds.spatial.params import SpatialArmParams
from worlds.spatial.urdf_arm import UrdfArmParams

__all__ = ["SpatialArm"]


def _skew(r: np.ndarray) -> np.ndarray:
    """Cross-product matrices of vectors, (n, 3) → (n, 3, 3): skew(r) @ w = r × w."""
    out = np.zeros((len(r), 3, 3))
    out[:, 0, 1], out[:, 0, 2], out[:, 1, 2] = -r[:, 2], r[:, 1], -r[:, 0]
    out[:, 1, 0], out[:, 2, 0], out[:, 2, 1] = r[:, 2], -r[:, 1], r[:, 0]
    return out


class SpatialArm:
    """A spatial arm of m revolute joints and its joint impedance gains (Eq. 1).

    Args:
        params: the description (checked); its URDF builds the Pinocchio model.
    """

    d = 3  # Cartesian dimensions of positions, Jacobian rows and contact normals

    def __init__(self, params: SpatialArmParams | UrdfArmParams) -> None:
        self.params = params
        self.urdf = params.urdf_text()
        self.model = pin.buildModelFromXML(params.urdf_text(collision=False))
        self.model.gravity = pin.Motion(np.array([0.0, 0.0, -params.gravity, 0, 0, 0]))
        self.data = self.model.createData()
        if self.model.nq != params.m:
            raise AssertionError(f"Pinocchio read {self.model.nq} joints, not {params.m}")
        lo, hi = params.limits_deg()
        self._q_min = np.deg2rad(lo)
        self._q_max = np.deg2rad(hi)
        self._Kp = np.asarray(params.Kp, dtype=float)
        self._Kd = np.asarray(params.Kd, dtype=float)
        #: Each link's capsule radius, (m,) [m]; ``radius`` is the largest (clearances).
        self.radii = params.radii()
        self.radius = float(self.radii.max())
        self.segments = params.segments()  # (m, 3) body axis of each link, link frame
        #: The hand's tip on the last link, in its frame (m): the end of its body axis.
        self.tip = self.segments[-1].copy()
        #: Joint 0's origin in the world, (3,) [m]: where reach is measured from.
        self.shoulder = params.shoulder()
        self.gravity_model_scale = float(params.gravity_model_scale)
        self._lower = np.tril_indices(params.m, -1)

    # ------------------------------------------------------------------ the protocol
    @property
    def m(self) -> int:
        return self.params.m

    @property
    def q_min(self) -> np.ndarray:
        return self._q_min

    @property
    def q_max(self) -> np.ndarray:
        return self._q_max

    @property
    def Kp(self) -> np.ndarray:
        return self._Kp

    @property
    def Kd(self) -> np.ndarray:
        return self._Kd

    @property
    def reach(self) -> float:
        """Sum of the joint-to-joint and wrist-to-tip distances [m]: no point of the hand
        is farther than this from joint 0."""
        return float(np.linalg.norm(self.segments, axis=1).sum())

    def within_limits(self, q: np.ndarray) -> bool:
        return bool(np.all(q >= self._q_min - 1e-12) and np.all(q <= self._q_max + 1e-12))

    def link_frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each link frame's origin and orientation in the world: (m, 3) [m], (m, 3, 3)."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        H = np.array([M.homogeneous for M in self.data.oMi[1:]])  # one conversion a joint
        return H[:, :3, 3], H[:, :3, :3]

    def fk(self, q: np.ndarray) -> np.ndarray:
        """The hand's tip (``tip_offset`` on the last link) in the world, (3,) [m]."""
        pos, rot = self.link_frames(q)
        return pos[-1] + rot[-1] @ self.tip

    def point_jacobians(self, q: np.ndarray, links: np.ndarray, points: np.ndarray
                        ) -> np.ndarray:
        """Jacobians of world points fixed on links, shape (n, 3, m).

        Args:
            q: joint angles, (m,) [rad].
            links: the link carrying each point, (n,) int.
            points: the points in world coordinates, (n, 3) [m].
        """
        q = np.asarray(q, dtype=float)
        links = np.asarray(links, dtype=int)
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        pin.computeJointJacobians(self.model, self.data, q)
        J = np.zeros((len(links), 3, self.m))
        for u in np.unique(links):
            jid = int(u) + 1
            # (eigenpy returns a one-joint arm's 6×1 matrix as a flat array: reshape)
            J6 = np.asarray(pin.getJointJacobian(self.model, self.data, jid,
                                                 pin.LOCAL_WORLD_ALIGNED)).reshape(6, self.m)
            here = np.flatnonzero(links == u)
            r = points[here] - self.data.oMi[jid].translation
            # v_p = v_o + ω × r = v_o − r × ω
            J[here] = J6[:3][None] - _skew(r) @ J6[3:][None]
        return J

    def jacobian_ee(self, q: np.ndarray) -> np.ndarray:
        """The hand tip's Jacobian, (3, m)."""
        return self.point_jacobians(q, np.array([self.m - 1]), self.fk(q)[None])[0]

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), (m, m) [kg·m²], symmetric (CRBA fills the upper triangle)."""
        M = np.array(pin.crba(self.model, self.data, np.asarray(q, dtype=float))
                     ).reshape(self.m, self.m)
        M[self._lower] = M.T[self._lower]  # mirror the upper triangle (np.triu is slower)
        return M

    def coriolis(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """C(q, q̇), (m, m), Christoffel form."""
        return np.array(pin.computeCoriolisMatrix(self.model, self.data,
                                                  np.asarray(q, dtype=float),
                                                  np.asarray(qdot, dtype=float))
                        ).reshape(self.m, self.m)

    def mass_and_coriolis(self, q: np.ndarray, qdot: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
        return self.mass_matrix(q), self.coriolis(q, qdot)

    def gravity_torques(self, q: np.ndarray) -> np.ndarray:
        """G(q), (m,) [N·m]: the torques gravity's pull needs the joints to hold."""
        return np.array(pin.computeGeneralizedGravity(self.model, self.data,
                                                      np.asarray(q, dtype=float)))

    def gravity_compensation(self, q: np.ndarray) -> np.ndarray:
        """Ĝ(q) of Eq. 1, (m,) [N·m]: ``gravity_model_scale`` · G(q)."""
        return self.gravity_model_scale * self.gravity_torques(q)

    def inverse_dynamics(self, q: np.ndarray, qdot: np.ndarray, qddot: np.ndarray
                         ) -> np.ndarray:
        """τ = M q̈ + C q̇ + G (RNEA), (m,) [N·m]."""
        return np.array(pin.rnea(self.model, self.data, np.asarray(q, dtype=float),
                                 np.asarray(qdot, dtype=float),
                                 np.asarray(qddot, dtype=float)))
