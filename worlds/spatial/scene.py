"""A spatial arm in PyBullet: loaded from its URDF, hanging in gravity, held by joint
impedance control with gravity compensation (Eq. 1), among 3-D clutter.

The torque at every physics step is τ = K_p (q_eq − q) − K_d q̇ + Ĝ(q), with Ĝ the model's
estimate (:meth:`worlds.spatial.arm.SpatialArm.gravity_compensation`; exact unless the
arm's ``gravity_model_scale`` says otherwise), as DARCI's low-level controller did (§4.2).

The clutter (:class:`worlds.spatial.layout.SpaceLayout`): a ground plane, and the obstacles
the space's kind builds (:mod:`worlds.spatial.spaces`): trunks as static cylinders and the
leaves as multibodies whose every leaf hangs on two revolute joints (about x, then y) at its
anchor, held upright by torsional springs τ = −k θ − c θ̇ that the scene applies at every
physics step (:mod:`worlds.spatial.foliage`); or the §8 posts, static cylinders whose foam
cover is a soft contact (:mod:`worlds.spatial.posts`). After building, the scene asks the
simulator what it holds (shape counts, and a ray cast down onto every trunk, leaf and post)
and raises SceneError when anything is missing.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np

from clutterbench.errors import SceneError
from worlds.bullet import client, p, static_body
from worlds.params import WorldParams
from worlds.spatial.arm import SpatialArm
from worlds.spatial.foliage import LEAVES_PER_BODY
from worlds.spatial.layout import SpaceLayout
from worlds.spatial.params import SpaceParams
from worlds.spatial.spaces import space_kind

__all__ = ["SpatialArmScene", "SpatialScene", "load_arm"]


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


def _reset_client(cid: int | None, arm: SpatialArm, physics_dt: float) -> int:
    """Empty the process's client (or ``cid``) and set its gravity and time step."""
    cid = client() if cid is None else cid
    p.resetSimulation(physicsClientId=cid)
    p.setGravity(0, 0, -arm.params.gravity, physicsClientId=cid)
    p.setTimeStep(physics_dt, physicsClientId=cid)
    p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=cid)
    return cid


@dataclass
class SpatialArmScene:
    """The arm alone in the process's client (clutter comes with the 3-D worlds)."""

    cid: int
    arm_id: int
    arm: SpatialArm

    @staticmethod
    def build(arm: SpatialArm, physics_dt: float = 0.001, cid: int | None = None
              ) -> SpatialArmScene:
        cid = _reset_client(cid, arm, physics_dt)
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
            self._before_step()
            p.stepSimulation(physicsClientId=self.cid)
            q, qdot = self.state()
        return q, qdot

    def _before_step(self) -> None:
        """What the world applies before each physics step besides the arm's torques."""


@dataclass
class SpatialScene(SpatialArmScene):
    """A spatial arm among trunks and leaves over a ground plane.

    Attributes:
        ground_id, trunk_ids, leaf_ids, post_ids: the clutter's body ids; leaf i is in body
            leaf_ids[i // LEAVES_PER_BODY], whose joint 2j (j = i % LEAVES_PER_BODY) tips it
            about x, joint 2j + 1 about y.
        leaf_k, leaf_c: the stems' torsional stiffness [N·m/rad] and damping [N·m·s/rad].
    """

    ground_id: int = -1
    trunk_ids: tuple[int, ...] = ()
    leaf_ids: tuple[int, ...] = ()
    leaf_joints: tuple[list[int], ...] = ()  # each leaf body's joints
    leaf_k: float = 0.0
    leaf_c: float = 0.0
    post_ids: tuple[int, ...] = ()

    @staticmethod
    def build_world(world: WorldParams, arm: SpatialArm, layout: SpaceLayout,
                    cid: int | None = None) -> SpatialScene:
        """Reset the client's world and build the arm, the ground and the layout's obstacles
        in it (as the space's kind builds them, :mod:`worlds.spatial.spaces`).

        Raises:
            SceneError: the simulator does not hold every body and shape the layout has.
        """
        cid = _reset_client(cid, arm, world.physics_dt)
        space = world.space
        arm_id = load_arm(cid, arm, friction=world.friction,
                          contact_stiffness=world.contact_stiffness,
                          contact_damping=world.contact_damping)
        plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
        ground = static_body(cid, plane, [0.0, 0.0, float(space.ground_z)], world.friction)
        bodies = space_kind(space).build(cid, world, layout)
        joints = tuple(list(range(p.getNumJoints(b, physicsClientId=cid))) for b in bodies.leaves)
        scene = SpatialScene(cid, arm_id, arm, ground, bodies.trunks, bodies.leaves, joints,
                             float(space.leaf_stiffness), float(space.leaf_damping),
                             bodies.posts)
        scene.check_built(layout, space)
        return scene

    def check_built(self, layout: SpaceLayout, space: SpaceParams) -> None:
        """Ask the simulator: one cylinder per trunk, one box per leaf, and a ray cast down
        at each lands on that body."""
        cid = self.cid
        trunk_shapes = sum(len(p.getCollisionShapeData(b, -1, physicsClientId=cid))
                           for b in self.trunk_ids)
        n_leaves = len(layout.anchors)
        leaf_shapes = sum(len(p.getCollisionShapeData(b, j, physicsClientId=cid))
                          for b in self.leaf_ids
                          for j in range(p.getNumJoints(b, physicsClientId=cid)))
        post_shapes = sum(len(p.getCollisionShapeData(b, -1, physicsClientId=cid))
                          for b in self.post_ids)
        if (trunk_shapes != len(layout.trunks) or leaf_shapes != n_leaves
                or post_shapes != len(layout.posts)):
            raise SceneError(f"the simulator holds {trunk_shapes} trunk, {leaf_shapes} leaf "
                             f"and {post_shapes} post shapes, the layout has "
                             f"{len(layout.trunks)}, {n_leaves} and {len(layout.posts)}")
        # Each ray starts 1 cm above its own trunk's or post's top, or 1 mm above its own
        # leaf (leaves overlap in x–y, and another may lie a few millimetres above), so
        # nothing else lies between.
        starts: list[list[float]] = []
        want: list[tuple[int | None, int]] = []
        g = float(space.ground_z)
        for i, (x, y) in enumerate(layout.trunks):
            starts.append([float(x), float(y), g + float(space.trunk_height) + 0.01])
            want.append((self.trunk_ids[i], -1))
        for i, (x, y) in enumerate(layout.anchors):
            top = g + float(layout.stems[i]) + float(space.leaf_size[2]) / 2
            starts.append([float(x), float(y), top + 0.001])
            want.append(self._leaf_link(i))
        for i, (x, y) in enumerate(layout.posts):
            starts.append([float(x), float(y), g + float(layout.post_heights[i]) + 0.01])
            want.append((self.post_ids[i], -1))
        ends = [[x, y, g - 1.0] for x, y, _ in starts]
        if not starts:
            return
        # The arm may hang over an obstacle: cast past it by leaving the arm out of the world
        # for the check (collision filter), then restore it.
        for j in range(-1, self.arm.m):
            p.setCollisionFilterGroupMask(self.arm_id, j, 0, 0, physicsClientId=cid)
        hits = p.rayTestBatch(starts, ends, physicsClientId=cid)
        for j in range(-1, self.arm.m):
            p.setCollisionFilterGroupMask(self.arm_id, j, 1, -1, physicsClientId=cid)
        missing = [i for i, (h, w) in enumerate(zip(hits, want, strict=True))
                   if (h[0], h[1]) != w]
        if missing:
            raise SceneError(f"a ray cast down at {len(missing)} of the layout's trunks, "
                             "leaves and posts does not hit them: the simulator does not hold "
                             f"them where the layout put them (first: obstacle {missing[0]})")

    def _leaf_link(self, i: int) -> tuple[int, int]:
        """The (body, link) of leaf i's box."""
        body, j = divmod(i, LEAVES_PER_BODY)
        return self.leaf_ids[body], 2 * j + 1

    def _before_step(self) -> None:
        """The leaves' springs, τ = −k θ − c θ̇ on every stem axis."""
        k, c = self.leaf_k, self.leaf_c
        for body, joints in zip(self.leaf_ids, self.leaf_joints, strict=True):
            ls = p.getJointStates(body, joints, physicsClientId=self.cid)
            p.setJointMotorControlArray(body, joints, p.TORQUE_CONTROL,
                                        forces=[-k * s[0] - c * s[1] for s in ls],
                                        physicsClientId=self.cid)

    def contacts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[tuple[int, int]]]:
        """Contacts of the arm with anything: link (n,), point on the arm (n, 3) [m], force
        the other body exerts on the arm (n, 3) [N] (normal and both friction parts), and
        which body that is: (body, link) with -1 for a body of one piece, a leaf's link
        for a leaf (each leaf is a body of its own for the ground truth)."""
        pts = p.getContactPoints(bodyA=self.arm_id, physicsClientId=self.cid)
        if not pts:
            return np.zeros(0, dtype=int), np.zeros((0, 3)), np.zeros((0, 3)), []
        link = np.array([c[3] for c in pts])
        point = np.array([c[5] for c in pts])
        force = np.array([c[9] * np.asarray(c[7]) + c[10] * np.asarray(c[11])
                          + c[12] * np.asarray(c[13]) for c in pts])
        bodies = [(c[2], c[4] if c[2] in self.leaf_ids else -1) for c in pts]
        return link, point, force, bodies

    def body_label(self, body: tuple[int, int]) -> str:
        """What a contact's (body, link) is, as the ground-truth table names it: ``ground``,
        ``trunk<i>``, ``leaf<i>`` or ``post<i>`` (i: its index in the layout)."""
        bid, link = body
        if bid == self.ground_id:
            return "ground"
        if bid in self.leaf_ids:
            return f"leaf{self.leaf_ids.index(bid) * LEAVES_PER_BODY + link // 2}"
        if bid in self.post_ids:
            return f"post{self.post_ids.index(bid)}"
        if bid in self.trunk_ids:
            return f"trunk{self.trunk_ids.index(bid)}"
        return f"body{bid}"

    def contact_forces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`contacts` without the bodies: link, point and force of each contact."""
        return self.contacts()[:3]

    def leaf_angles(self) -> np.ndarray:
        """Each leaf's tip angles about x and y, (n_l, 2) [rad]."""
        angles = [np.zeros(0)]
        for body in self.leaf_ids:
            nj = p.getNumJoints(body, physicsClientId=self.cid)
            s = p.getJointStates(body, list(range(nj)), physicsClientId=self.cid)
            angles.append(np.array([x[0] for x in s]))
        return np.concatenate(angles).reshape(-1, 2)
