"""The PyBullet scene: the arm, the clutter, compliant contact and joint impedance control.

One ``p.DIRECT`` client per process, connected lazily by :func:`worlds.bullet.client` in whichever
process runs trials (the only global state of the project). Each trial resets that
client's world and builds it again from the parameters, which takes about a millisecond.

Joint impedance control (Eq. 1), τ = K_p (q_eq − q) − K_d q̇, is applied as a joint torque
before every physics step. (Bullet's own ``PD_CONTROL`` computes the same torque, but setting
its targets costs about 130 µs a call, more than ten physics steps.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clutterbench.errors import SceneError
from worlds.bullet import client, p
from worlds.params import WorldParams
from worlds.planar.arm import PlanarArm
from worlds.planar.clutter import Layout

__all__ = ["Scene", "compound_groups", "obstacle_shape_count", "MAX_COMPOUND_SHAPES"]

_OBSTACLE_HEIGHT = 0.2  # [m]; the arm moves in z = 0, so any height well above 2 r works


@dataclass
class Scene:
    """A built world in the process's client.

    Attributes:
        cid: PyBullet client id.
        arm_id: body id of the arm; its link j is joint j's child.
        obstacle_ids: body ids of the static compounds of ≤ 16 capsules (fixed clutter) or
            one per movable obstacle.
        joints: joint indices of the arm, (m,).
    """

    cid: int
    arm_id: int
    obstacle_ids: list[int]
    joints: list[int]
    Kp: list[float]
    Kd: list[float]

    @staticmethod
    def build(
        params: WorldParams, arm: PlanarArm, layout: Layout, cid: int | None = None
    ) -> Scene:
        """Reset the client's world and build arm and clutter in it.

        Raises:
            SceneError: when the simulator holds fewer obstacle shapes than the layout has.
        """
        cid = client() if cid is None else cid
        p.resetSimulation(physicsClientId=cid)
        p.setGravity(0, 0, 0, physicsClientId=cid)  # horizontal plane: gravity does no work
        p.setTimeStep(params.physics_dt, physicsClientId=cid)
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=cid)
        arm_id = _build_arm(cid, arm, params)
        if layout.movable:
            obstacle_ids = [
                _build_movable(cid, c, layout.radius, params) for c in layout.centers
            ]
        else:
            obstacle_ids = _build_fixed(cid, layout.centers, layout.radius)
        built = obstacle_shape_count(cid, obstacle_ids)
        if built != len(layout.centers):
            raise SceneError(
                f"the simulator holds {built} obstacle shapes, the layout has "
                f"{len(layout.centers)}: PyBullet dropped obstacles"
            )
        return Scene(
            cid=cid,
            arm_id=arm_id,
            obstacle_ids=obstacle_ids,
            joints=list(range(arm.m)),
            Kp=list(map(float, params.arm.Kp)),
            Kd=list(map(float, params.arm.Kd)),
        )

    def reset_arm(self, q: np.ndarray) -> None:
        """Put the arm at rest at ``q`` [rad]."""
        for j, qj in zip(self.joints, q, strict=True):
            p.resetJointState(self.arm_id, j, float(qj), 0.0, physicsClientId=self.cid)

    def step(self, q_eq: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Advance ``n`` physics steps under joint impedance control holding q_eq (Eq. 1).

        The torque τ = K_p (q_eq − q) − K_d q̇ is recomputed from the joint state before
        every physics step (1 kHz with the default step), as the paper's testbed did.

        Returns:
            q (m,) [rad] and q̇ (m,) [rad/s] after the last step.
        """
        arm, cid, joints = self.arm_id, self.cid, self.joints
        gains = tuple(zip([float(x) for x in q_eq], self.Kp, self.Kd, strict=True))
        # This loop runs 1000 times a simulated second: plain Python floats (for three
        # joints several times faster than numpy), the calls bound to locals, and no
        # strict zip inside (PyBullet returns one state per joint asked for).
        get, put, step, torque = (p.getJointStates, p.setJointMotorControlArray,
                                  p.stepSimulation, p.TORQUE_CONTROL)
        s = get(arm, joints, physicsClientId=cid)
        for _ in range(n):
            put(arm, joints, torque, physicsClientId=cid, forces=[
                kp * (e - sj[0]) - kd * sj[1] for (e, kp, kd), sj in zip(gains, s, strict=False)])
            step(physicsClientId=cid)
            s = get(arm, joints, physicsClientId=cid)
        return _q_qdot(s)

    def look_ahead(self, q_eq_plan: np.ndarray, n: int) -> np.ndarray:
        """Play a plan of equilibrium angles open loop, then restore the present state.

        Args:
            q_eq_plan: q_eq for each of H control ticks, shape (H, m) [rad]; tick k holds
                ``q_eq_plan[k]`` for ``n`` physics steps.

        Returns:
            the joint angles after each tick, shape (H, m) [rad].
        """
        saved = p.saveState(physicsClientId=self.cid)
        try:
            return np.array([self.step(q_eq, n)[0] for q_eq in q_eq_plan]).reshape(
                len(q_eq_plan), len(self.joints))
        finally:
            p.restoreState(saved, physicsClientId=self.cid)
            p.removeState(saved, physicsClientId=self.cid)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles q (m,) [rad] and rates q̇ (m,) [rad/s]."""
        return _q_qdot(p.getJointStates(self.arm_id, self.joints, physicsClientId=self.cid))

    def contact_forces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Contact points of the last step between arm and clutter.

        Returns:
            link (n,) of the arm link touched, point on the arm (n, 2) [m], and the force the
            object exerts on the arm (n, 2) [N]: normal force plus both friction components.
        """
        pts = p.getContactPoints(bodyA=self.arm_id, physicsClientId=self.cid)
        if not pts:
            return np.zeros(0, dtype=int), np.zeros((0, 2)), np.zeros((0, 2))
        # contactNormalOnB (c[7]) points from the object to the arm; the friction directions
        # (c[11], c[13]) likewise give the force on body A (checked against the static
        # balance in the tests). Sums in Python floats: the same IEEE operations as numpy's
        # column arithmetic, without its per-call overhead on a few rows.
        a = np.array([
            (c[5][0], c[5][1],
             c[9] * c[7][0] + c[10] * c[11][0] + c[12] * c[13][0],
             c[9] * c[7][1] + c[10] * c[11][1] + c[12] * c[13][1])
            for c in pts
        ])
        link = np.array([c[3] for c in pts])
        point, force = a[:, 0:2], a[:, 2:4]
        return link, point, force

    def obstacle_positions(self) -> np.ndarray:
        """Centres of the movable obstacles now, shape (n, 2) [m] (empty when fixed)."""
        out = []
        for body in self.obstacle_ids:
            if p.getNumJoints(body, physicsClientId=self.cid) == 2:
                ls = p.getLinkState(body, 1, physicsClientId=self.cid)
                out.append(ls[0][:2])
        return np.array(out).reshape(-1, 2)


def _q_qdot(states: list) -> tuple[np.ndarray, np.ndarray]:
    """q and q̇ (m,) from PyBullet's getJointStates tuples."""
    return np.array([x[0] for x in states]), np.array([x[1] for x in states])


def _build_arm(cid: int, arm: PlanarArm, params: WorldParams) -> int:
    """A fixed-base multibody: link j is a capsule from joint j to joint j+1 along local +x."""
    along_x = p.getQuaternionFromEuler([0.0, np.pi / 2, 0.0])  # capsules lie along local z
    shapes = [
        p.createCollisionShape(
            p.GEOM_CAPSULE,
            radius=arm.radius,
            height=float(length),
            collisionFramePosition=[float(length) / 2, 0.0, 0.0],
            collisionFrameOrientation=along_x,
            physicsClientId=cid,
        )
        for length in arm.link_lengths
    ]
    m = arm.m
    body = p.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=-1,
        basePosition=[0.0, 0.0, 0.0],
        baseOrientation=p.getQuaternionFromEuler([0.0, 0.0, arm.base_angle]),
        linkMasses=[float(x) for x in arm.masses],
        linkCollisionShapeIndices=shapes,
        linkVisualShapeIndices=[-1] * m,
        linkPositions=[[0.0, 0.0, 0.0]] + [[float(L), 0.0, 0.0] for L in arm.link_lengths[:-1]],
        linkOrientations=[[0.0, 0.0, 0.0, 1.0]] * m,
        linkInertialFramePositions=[[float(c), 0.0, 0.0] for c in arm.com],
        linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * m,
        linkParentIndices=list(range(m)),
        linkJointTypes=[p.JOINT_REVOLUTE] * m,
        linkJointAxis=[[0.0, 0.0, 1.0]] * m,
        physicsClientId=cid,
    )
    for j in range(m):
        izz = float(arm.inertia_zz[j])
        p.changeDynamics(
            body, j,
            linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
            # Only I_zz acts in the plane; the other two are kept physical and non-zero.
            localInertiaDiagonal=[izz / 10, izz, izz],
            lateralFriction=params.friction, spinningFriction=0.0, rollingFriction=0.0,
            restitution=0.0,
            contactStiffness=params.contact_stiffness, contactDamping=params.contact_damping,
            physicsClientId=cid,
        )
    # Bullet's default velocity motors would act as joint friction: switch them off.
    p.setJointMotorControlArray(
        body, list(range(m)), p.VELOCITY_CONTROL, forces=[0.0] * m, physicsClientId=cid
    )
    return body


#: PyBullet keeps only this many child shapes of a compound and drops the rest silently.
MAX_COMPOUND_SHAPES = 16


def compound_groups(centers: np.ndarray, size: int = MAX_COMPOUND_SHAPES) -> list[np.ndarray]:
    """Obstacle indices split into groups of at most ``size``, neighbours together.

    Groups are strips of consecutive x (stable sort), so each compound's bounding box
    covers a slice of the region rather than all of it.

    Args:
        centers: obstacle centres, shape (n, 2) [m].

    Returns:
        index arrays, each of shape (≤ size,), covering 0..n-1 once.
    """
    order = np.argsort(centers[:, 0], kind="stable")
    return [order[i:i + size] for i in range(0, len(order), size)]


def _build_fixed(cid: int, centers: np.ndarray, radius: float) -> list[int]:
    """Fixed obstacles as static compound bodies of at most 16 capsules each.

    One compound for all obstacles would be cheapest, but a compound past 16 shapes loses
    the rest without a word (every "80-object" trial before testbed revision 2 ran among
    16 obstacles). Compounds of 16 cost about as much per step as one; one body per
    obstacle costs about twice as much (``benchmarks/bench_testbed.py``).
    """
    bodies = []
    for group in compound_groups(np.asarray(centers, dtype=float).reshape(-1, 2)):
        n = len(group)
        shape = p.createCollisionShapeArray(
            shapeTypes=[p.GEOM_CAPSULE] * n,
            radii=[radius] * n,
            lengths=[_OBSTACLE_HEIGHT] * n,
            collisionFramePositions=[[float(centers[i][0]), float(centers[i][1]), 0.0]
                                     for i in group],
            physicsClientId=cid,
        )
        body = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape,
                                 physicsClientId=cid)
        # Friction combines as a product in Bullet: 1.0 here leaves the arm's coefficient.
        p.changeDynamics(body, -1, lateralFriction=1.0, restitution=0.0, physicsClientId=cid)
        bodies.append(body)
    return bodies


def obstacle_shape_count(cid: int, bodies: list[int]) -> int:
    """Collision shapes the simulator holds for ``bodies`` (base and every link).

    Asked of PyBullet itself, so it counts what exists, not what was requested.
    """
    total = 0
    for body in bodies:
        for link in range(-1, p.getNumJoints(body, physicsClientId=cid)):
            total += len(p.getCollisionShapeData(body, link, physicsClientId=cid))
    return total


def _build_movable(cid: int, center: np.ndarray, radius: float, params: WorldParams) -> int:
    """A planar sliding obstacle: two prismatic joints (x, y) on a fixed base.

    Sliding friction is a velocity motor with target 0 and force limit ``movable_friction``
    on each axis (Coulomb-like, bounded per axis rather than by the norm).
    """
    shape = p.createCollisionShape(
        p.GEOM_CAPSULE, radius=radius, height=_OBSTACLE_HEIGHT, physicsClientId=cid
    )
    body = p.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=-1,
        basePosition=[float(center[0]), float(center[1]), 0.0],
        linkMasses=[1e-3, float(params.movable_mass)],
        linkCollisionShapeIndices=[-1, shape],
        linkVisualShapeIndices=[-1, -1],
        linkPositions=[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
        linkOrientations=[[0.0, 0.0, 0.0, 1.0]] * 2,
        linkInertialFramePositions=[[0.0, 0.0, 0.0]] * 2,
        linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * 2,
        linkParentIndices=[0, 1],
        linkJointTypes=[p.JOINT_PRISMATIC, p.JOINT_PRISMATIC],
        linkJointAxis=[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        physicsClientId=cid,
    )
    for j in (0, 1):
        p.changeDynamics(body, j, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                         lateralFriction=1.0, restitution=0.0, physicsClientId=cid)
    p.setJointMotorControlArray(
        body, [0, 1], p.VELOCITY_CONTROL, targetVelocities=[0.0, 0.0],
        forces=[params.movable_friction] * 2, physicsClientId=cid,
    )
    return body
