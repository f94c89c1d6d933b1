"""A spatial arm in PyBullet: loaded from its URDF, hanging in gravity, held by joint
impedance control with gravity compensation (Eq. 1).

The torque at every physics step is τ = K_p (q_eq − q) − K_d q̇ + Ĝ(q), with Ĝ the model's
estimate (:meth:`worlds.spatial_arm.SpatialArm.gravity_compensation`; exact unless the
arm's ``gravity_model_scale`` says otherwise), as DARCI's low-level controller did (§4.2).
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np
import pybullet as p

from clutterbench.errors import SceneError
from worlds.scene import client
from worlds.spatial_arm import SpatialArm

__all__ = ["SpatialArmScene", "load_arm"]


def load_arm(cid: int, arm: SpatialArm, *, friction: float = 0.4,
             contact_stiffness: float | None = None,
             contact_damping: float | None = None) -> int:
    """Load ``arm``'s URDF as a fixed-base body with its own inertias, no joint damping or
    default motors, and check that the simulator holds one capsule per link with length.

    Raises:
        SceneError: the simulator holds another number of collision shapes.
    """
    fd, path = tempfile.mkstemp(suffix=".urdf", prefix="clutterbench-arm-")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(arm.urdf)
        body = p.loadURDF(path, useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE,
                          physicsClientId=cid)
    finally:
        os.unlink(path)
    m = arm.m
    if p.getNumJoints(body, physicsClientId=cid) != m:
        raise SceneError(f"the simulator holds {p.getNumJoints(body, physicsClientId=cid)} "
                         f"joints of the arm, its description {m}")
    with_body = int(np.count_nonzero(np.linalg.norm(arm.segments, axis=1) > 1e-9))
    shapes = sum(len(p.getCollisionShapeData(body, j, physicsClientId=cid)) for j in range(m))
    if shapes != with_body:
        raise SceneError(f"the simulator holds {shapes} collision shapes of the arm, its "
                         f"description {with_body} capsules")
    for j in range(m):
        extra = {}
        if contact_stiffness is not None:
            extra = {"contactStiffness": contact_stiffness,
                     "contactDamping": contact_damping or 0.0}
        p.changeDynamics(body, j, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                         lateralFriction=friction, spinningFriction=0.0, rollingFriction=0.0,
                         restitution=0.0, physicsClientId=cid, **extra)
    p.setJointMotorControlArray(body, list(range(m)), p.VELOCITY_CONTROL, forces=[0.0] * m,
                                physicsClientId=cid)
    return body


@dataclass
class SpatialArmScene:
    """The arm alone in the process's client (clutter comes with the 3-D worlds)."""

    cid: int
    arm_id: int
    arm: SpatialArm

    @staticmethod
    def build(arm: SpatialArm, physics_dt: float = 0.001, cid: int | None = None
              ) -> SpatialArmScene:
        cid = client() if cid is None else cid
        p.resetSimulation(physicsClientId=cid)
        p.setGravity(0, 0, -arm.params.gravity, physicsClientId=cid)
        p.setTimeStep(physics_dt, physicsClientId=cid)
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=cid)
        return SpatialArmScene(cid, load_arm(cid, arm), arm)

    @property
    def joints(self) -> list[int]:
        return list(range(self.arm.m))

    def reset_arm(self, q: np.ndarray) -> None:
        """Put the arm at rest at ``q`` [rad]."""
        for j, qj in enumerate(q):
            p.resetJointState(self.arm_id, j, float(qj), 0.0, physicsClientId=self.cid)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        s = p.getJointStates(self.arm_id, self.joints, physicsClientId=self.cid)
        return np.array([x[0] for x in s]), np.array([x[1] for x in s])

    def step(self, q_eq: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Advance ``n`` physics steps under joint impedance control with gravity
        compensation holding ``q_eq`` (Eq. 1); returns q (m,) [rad] and q̇ (m,) [rad/s]."""
        Kp, Kd, arm = self.arm.Kp, self.arm.Kd, self.arm
        q_eq = np.asarray(q_eq, dtype=float)
        q, qdot = self.state()
        for _ in range(n):
            tau = Kp * (q_eq - q) - Kd * qdot + arm.gravity_compensation(q)
            p.setJointMotorControlArray(self.arm_id, self.joints, p.TORQUE_CONTROL,
                                        forces=tau.tolist(), physicsClientId=self.cid)
            p.stepSimulation(physicsClientId=self.cid)
            q, qdot = self.state()
        return q, qdot
