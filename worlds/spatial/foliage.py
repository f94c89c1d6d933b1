"""Foliage (§7.1, §7.3), a 3-D world kind: seeded trunks and spring-held leaves.

Trunks are vertical cylinders standing on the ground; each leaf is a thin box on a stem
rising from an anchor on the ground, free to tip about two horizontal axes against
torsional springs (the scene applies them, :meth:`worlds.spatial.scene.SpatialScene.step`).
Placement is rejection sampling with a fixed budget: trunk and anchor centres at least
``spacing`` apart in x–y, every obstacle clear of the goal and of the arm in its start pose.
Goals are uniform over a forward sector (``world.space.goal_r``, ``goal_theta_deg``,
``goal_z``). :data:`FOLIAGE` is the kind as :data:`worlds.spatial.spaces.SPACES` holds it.
"""

from __future__ import annotations

import math

import numpy as np

from clutterbench.errors import ConfigError, PlacementError, SceneError
from worlds.bullet import p, static_body
from worlds.params import WorldParams
from worlds.spatial.arm import SpatialArm
from worlds.spatial.layout import Bodies, SpaceLayout, arm_segments, column_gap, segment_points
from worlds.spatial.params import SpaceParams

__all__ = ["FOLIAGE", "Foliage", "make_foliage_layout", "sample_space_goal", "LEAVES_PER_BODY"]


def sample_space_goal(rng: np.random.Generator, space: SpaceParams, base: np.ndarray
                      ) -> np.ndarray:
    """A goal uniform in the x–y annular sector (radius goal_r from the base's vertical axis,
    angle goal_theta_deg about +x) and uniform in goal_z above the ground, (3,) [m]."""
    (r0, r1), (t0, t1), (z0, z1) = space.goal_r, space.goal_theta_deg, space.goal_z
    # Uniform over the area (the paper sampled x and y uniformly over the semicircle).
    r = np.sqrt(rng.uniform(r0 * r0, r1 * r1))
    th = np.deg2rad(rng.uniform(t0, t1))
    z = space.ground_z + rng.uniform(z0, z1)
    return np.array([base[0] + r * np.cos(th), base[1] + r * np.sin(th), z])


def _cuts_into(c: np.ndarray, stem: float, placed: np.ndarray, stems: np.ndarray,
               space: SpaceParams, leaf_reach: float) -> bool:
    """Whether a leaf at x–y ``c`` on a stem of ``stem`` would start inside a trunk or
    another leaf (their footprints overlap and their heights differ by less than a leaf's
    thickness and 1 cm). Bodies that start interpenetrating are pushed apart by the
    simulator at the first step (and, within one leaf body, never collide at all)."""
    d = np.hypot(*(placed - c).T) if len(placed) else np.zeros(0)
    nt = min(space.n_trunks, len(placed))
    if np.any(d[:nt] < leaf_reach + space.trunk_radius + 0.005):
        return True
    near = d[nt:] < 2 * leaf_reach
    close = np.abs(stems[:len(placed) - nt] - stem) < space.leaf_size[2] + 0.01
    return bool(np.any(near & close))


def make_foliage_layout(space: SpaceParams, arm: SpatialArm, seed: int) -> SpaceLayout:
    """The foliage of one trial from one seed: the goal, then trunks and leaves.

    Raises:
        PlacementError: the budget of draws ran out (too dense for the spacing).
    """
    rng = np.random.default_rng(seed)
    base = arm.shoulder.copy()
    goal = sample_space_goal(rng, space, base)
    arm_pts = segment_points(*arm_segments(arm, arm.params.q0))  # the start pose, once
    leaf_reach = 0.5 * float(np.hypot(space.leaf_size[0], space.leaf_size[1]))
    n = space.n_trunks + space.n_leaves
    placed = np.zeros((n, 2))
    count = draws = 0
    (x0, x1), (y0, y1) = space.region_x, space.region_y
    s0, s1 = space.stem_length
    stems = rng.uniform(s0, s1, space.n_leaves)
    while count < n:
        if draws >= space.max_placement_draws:
            raise PlacementError("world.space.max_placement_draws", space.max_placement_draws,
                                 draws, f"placed {count} of {n} trunks and leaves")
        draws += 1
        c = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
        if count and np.min(np.sum((placed[:count] - c) ** 2, axis=1)) < space.spacing**2:
            continue
        trunk = count < space.n_trunks
        top = space.ground_z + (space.trunk_height if trunk
                                else stems[count - space.n_trunks] + leaf_reach)
        size = space.trunk_radius if trunk else leaf_reach
        # Clear of the goal (horizontally, within the obstacle's height) and of the arm.
        if goal[2] <= top + size and np.hypot(*(c - goal[:2])) < size + space.goal_clearance:
            continue
        gap = column_gap(c, top, space.ground_z, arm_pts)
        if gap < size + arm.radius + space.start_clearance:
            continue
        if not trunk and _cuts_into(c, stems[count - space.n_trunks], placed[:count],
                                    stems, space, leaf_reach):
            continue
        placed[count] = c
        count += 1
    return SpaceLayout(trunks=placed[:space.n_trunks], anchors=placed[space.n_trunks:],
                       stems=stems, yaw=rng.uniform(0, np.pi, space.n_leaves), goal=goal)


#: Leaves per multibody. PyBullet truncates a multibody of more than 128 links without a
#: word (80 leaves, 160 links, came back short and failed later), so the leaves are split
#: into bodies of at most this many (two links each);
#: :meth:`worlds.spatial.scene.SpatialScene.check_built` counts what the simulator holds.
LEAVES_PER_BODY = 50


def _build_leaves(cid: int, layout: SpaceLayout, space: SpaceParams, friction: float
                  ) -> tuple[int, ...]:
    """The multibodies holding the leaves, :data:`LEAVES_PER_BODY` each (leaf i in body
    i // LEAVES_PER_BODY): per leaf a massless-ish gimbal link (about x) and the leaf link
    (about y) carrying the box at the stem's top."""
    n = len(layout.anchors)
    return tuple(_build_leaf_body(cid, layout, space, friction,
                                  range(i0, min(n, i0 + LEAVES_PER_BODY)))
                 for i0 in range(0, n, LEAVES_PER_BODY))


def _build_leaf_body(cid: int, layout: SpaceLayout, space: SpaceParams, friction: float,
                     leaves: range) -> int:
    """One multibody holding the leaves ``leaves`` (their link 2j, 2j + 1: the j-th)."""
    n = len(leaves)
    half = [float(x) / 2 for x in space.leaf_size]
    masses, shapes, positions, orientations, parents, axes, inertial = [], [], [], [], [], [], []
    for j, i in enumerate(leaves):
        box = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=half,
            collisionFramePosition=[0.0, 0.0, float(layout.stems[i])],
            collisionFrameOrientation=p.getQuaternionFromEuler([0.0, 0.0, float(layout.yaw[i])]),
            physicsClientId=cid)
        ax, ay = (float(v) for v in layout.anchors[i])
        masses += [1e-3, float(space.leaf_mass)]
        shapes += [-1, box]
        positions += [[ax, ay, float(space.ground_z)], [0.0, 0.0, 0.0]]
        orientations += [[0.0, 0.0, 0.0, 1.0]] * 2
        parents += [0, 2 * j + 1]  # the gimbal on the base, the leaf on its gimbal
        axes += [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        inertial += [[0.0, 0.0, 0.0], [0.0, 0.0, float(layout.stems[i])]]
    body = p.createMultiBody(
        baseMass=0.0, baseCollisionShapeIndex=-1, basePosition=[0.0, 0.0, 0.0],
        linkMasses=masses, linkCollisionShapeIndices=shapes,
        linkVisualShapeIndices=[-1] * (2 * n), linkPositions=positions,
        linkOrientations=orientations, linkInertialFramePositions=inertial,
        linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * (2 * n),
        linkParentIndices=parents, linkJointTypes=[p.JOINT_REVOLUTE] * (2 * n),
        linkJointAxis=axes, physicsClientId=cid)
    lx, ly, lz = space.leaf_size
    if p.getNumJoints(body, physicsClientId=cid) != 2 * n:
        raise SceneError(f"the simulator holds {p.getNumJoints(body, physicsClientId=cid)} "
                         f"joints of a leaf body, its {n} leaves have {2 * n}")
    for j, i in enumerate(leaves):
        s2 = float(layout.stems[i]) ** 2
        m = float(space.leaf_mass)
        # A box at the stem's top: its own inertia plus m·s² about the tipping axes.
        p.changeDynamics(body, 2 * j, localInertiaDiagonal=[1e-6, 1e-6, 1e-6],
                         physicsClientId=cid)
        p.changeDynamics(body, 2 * j + 1, lateralFriction=friction, jointDamping=0.0,
                         linearDamping=0.0, angularDamping=0.0,
                         localInertiaDiagonal=[m * (ly * ly + lz * lz) / 12 + m * s2,
                                               m * (lx * lx + lz * lz) / 12 + m * s2,
                                               m * (lx * lx + ly * ly) / 12],
                         physicsClientId=cid)
    joints = list(range(2 * n))
    p.setJointMotorControlArray(body, joints, p.VELOCITY_CONTROL, forces=[0.0] * len(joints),
                                physicsClientId=cid)
    return body


class Foliage:
    """Trunks and leaves (``world.space.kind=foliage``): the §7 campaign's world."""

    name = "foliage"

    def obstacle_count(self, space: SpaceParams) -> int:
        """Trunks and leaves."""
        return int(space.n_trunks + space.n_leaves)

    def check(self, space: SpaceParams, arm: SpatialArm) -> None:
        """Every goal the sector can draw is within the arm's reach of its shoulder."""
        base = arm.shoulder.copy()
        r1 = space.goal_r[1]
        z0, z1 = space.goal_z
        lowest = space.ground_z + z0
        far = math.hypot(r1, max(abs(base[2] - lowest), abs(base[2] - space.ground_z - z1)))
        if far > arm.reach:
            raise ConfigError("world.space.goal_r", list(space.goal_r),
                              f"goals up to {far:.3f} m from the shoulder are outside the "
                              f"arm's reach of {arm.reach:.3f} m")

    def layout(self, space: SpaceParams, arm: SpatialArm, seed: int) -> SpaceLayout:
        return make_foliage_layout(space, arm, seed)

    def build(self, cid: int, world: WorldParams, layout: SpaceLayout) -> Bodies:
        """The trunks (static cylinders) and the leaf multibodies in client ``cid``."""
        space = world.space
        h = float(space.trunk_height)
        cyl = p.createCollisionShape(p.GEOM_CYLINDER, radius=float(space.trunk_radius),
                                     height=h, physicsClientId=cid)
        trunks = tuple(static_body(cid, cyl, [float(x), float(y), float(space.ground_z) + h / 2],
                                   world.friction) for x, y in layout.trunks)
        return Bodies(trunks=trunks, leaves=_build_leaves(cid, layout, space, world.friction))


#: The foliage world kind.
FOLIAGE = Foliage()
