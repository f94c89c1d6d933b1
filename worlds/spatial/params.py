"""The description of a spatial serial arm, as the ``arm`` config group's schema for 3-D arms
(``conf/arm/darci.yaml``).

One description feeds the simulator and the controllers' model:
:func:`worlds.spatial.urdf.arm_urdf` writes it as URDF, which PyBullet loads for the simulation
and Pinocchio for the model (:class:`worlds.spatial.arm.SpatialArm`), so the two cannot drift.

Conventions: joint ``i`` rotates link ``i`` about ``joint_axes[i]`` of its own frame; the
frame of link ``i`` sits at joint ``i``, placed at ``joint_offsets[i]`` in the frame of link
``i − 1`` (of the base for ``i = 0``) with the same orientation at q = 0. Link ``i``'s body
is a capsule of ``radius`` from its frame's origin to the next joint (to ``tip_offset``
for the last link); links of zero length (the joints of a spherical shoulder or wrist)
carry mass but no surface. Angles are in degrees here, radians in code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from clutterbench.errors import ConfigError
from clutterbench.params import check_fields, param
from worlds.spatial.parts import check_parts

__all__ = ["SpatialArmParams", "SpaceParams", "AXES"]

#: The joint axes a description may name, and their unit vectors.
AXES: dict[str, tuple[float, float, float]] = {
    "x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0),
    "-x": (-1.0, 0.0, 0.0), "-y": (0.0, -1.0, 0.0), "-z": (0.0, 0.0, -1.0),
}


def _numbers(key: str, value: object, shape: tuple[int, ...],
             what: str = "one entry per joint") -> np.ndarray:
    """``value`` as a finite float array of ``shape``, or ConfigError naming ``key`` and
    ``what`` its entries are."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(key, value, "needs numbers") from None
    if arr.shape != shape:
        raise ConfigError(key, np.asarray(value).tolist(),
                          f"needs shape {list(shape)} ({what})"
                          if len(shape) else "needs one number")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(key, arr.tolist(), "needs finite numbers (no nan or inf)")
    return arr


@dataclass
class SpatialArmParams:
    """A spatial serial arm of revolute joints (the ``arm`` group's 3-D schema).

    The defaults are none: a spatial arm is always one of ``conf/arm/*.yaml``, which says
    where its numbers come from.
    """

    name: str = "spatial"  # label of the arm (stored with every trial's world)
    # The world kind (worlds/registry.py), as conf/arm/*.yaml names it; not in trial keys.
    kind: str = "spatial"
    joint_axes: list[str] = field(default_factory=list)  # per joint: x, y, z, -x, -y, -z
    joint_offsets: list[list[float]] = field(default_factory=list)  # (m, 3) [m]
    tip_offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # [m]
    masses: list[float] = field(default_factory=list)  # (m,) [kg]
    com: list[list[float]] = field(default_factory=list)  # (m, 3) CoM in link frame [m]
    inertia: list[list[float]] = field(default_factory=list)  # (m, 3) principal [kg·m²]
    radius: float = 0.04  # capsule radius of every link with length [m]
    q_min_deg: list[float] = field(default_factory=list)
    q_max_deg: list[float] = field(default_factory=list)
    q0_deg: list[float] = field(default_factory=list)  # start pose [deg]
    Kp: list[float] = field(default_factory=list)  # Eq. 1 [N·m/rad]
    Kd: list[float] = field(default_factory=list)  # Eq. 1 [N·m·s/rad]
    base_xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # joint 0 [m]
    gravity: float = 9.81  # [m/s²], along −z; 0 for a weightless arm
    # The impedance controller's gravity compensation Ĝ(q) (Eq. 1) models every link's mass
    # times this: 1 is exact, another value is the gravity-model error that the dynamic
    # MPC's integral term (Eq. 37, Algorithm 1) is there to correct.
    gravity_model_scale: float = 1.0
    # The joint-torque limit the controllers plan with (Eq. 36) [N·m], one per joint; the
    # controllers' configs read it (``${world.arm.tau_max}``), so it enters their keys, not
    # the world's (worlds/spatial/kind.py). None: the arm states none.
    tau_max: list[float] | None = None
    # The arm's named parts, each a link index or a list of consecutive ones (e.g.
    # forearm: 4): what a post names to stand beside a part of any arm
    # (worlds/spatial/parts.py). Resolved into link numbers before a trial's identity, so
    # not in it (worlds/spatial/kind.py).
    parts: dict[str, Any] = field(default_factory=dict)

    @property
    def m(self) -> int:
        return len(self.joint_axes)

    def check(self, prefix: str = "world.arm") -> None:
        """Raise ConfigError naming the first bad key (``<prefix>.<field>``)."""
        m = self.m
        if m < 1:
            raise ConfigError(f"{prefix}.joint_axes", list(self.joint_axes),
                              "needs one axis per joint")
        bad = [a for a in self.joint_axes if a not in AXES]
        if bad:
            raise ConfigError(f"{prefix}.joint_axes", list(self.joint_axes),
                              f"{bad[0]!r} is not one of {', '.join(AXES)}")
        _numbers(f"{prefix}.joint_offsets", self.joint_offsets, (m, 3),
                 "one [x, y, z] per joint [m]")
        _numbers(f"{prefix}.tip_offset", self.tip_offset, (3,),
                 "[x, y, z] in the last link's frame [m]")
        _numbers(f"{prefix}.base_xyz", self.base_xyz, (3,), "[x, y, z] of joint 0 [m]")
        _numbers(f"{prefix}.com", self.com, (m, 3), "one [x, y, z] per joint [m]")
        masses = _numbers(f"{prefix}.masses", self.masses, (m,))
        if np.any(masses <= 0):
            raise ConfigError(f"{prefix}.masses", masses.tolist(), "must all be positive")
        inertia = _numbers(f"{prefix}.inertia", self.inertia, (m, 3),
                           "three principal moments per joint [kg·m²]")
        if np.any(inertia <= 0):
            raise ConfigError(f"{prefix}.inertia", inertia.tolist(), "must all be positive")
        # Principal moments of a real body obey the triangle inequality.
        for i, (a, b, c) in enumerate(inertia):
            if a > b + c + 1e-12 or b > a + c + 1e-12 or c > a + b + 1e-12:
                raise ConfigError(f"{prefix}.inertia", inertia.tolist(),
                                  f"link {i}'s moments {[a, b, c]} violate the triangle "
                                  "inequality: no rigid body has them")
        lo = _numbers(f"{prefix}.q_min_deg", self.q_min_deg, (m,))
        hi = _numbers(f"{prefix}.q_max_deg", self.q_max_deg, (m,))
        if np.any(lo >= hi):
            raise ConfigError(f"{prefix}.q_max_deg", hi.tolist(),
                              f"must exceed {prefix}.q_min_deg={lo.tolist()} joint by joint")
        q0 = _numbers(f"{prefix}.q0_deg", self.q0_deg, (m,))
        if np.any(q0 < lo) or np.any(q0 > hi):
            raise ConfigError(f"{prefix}.q0_deg", q0.tolist(), "outside the joint limits")
        for key in ("Kp", "Kd"):
            g = _numbers(f"{prefix}.{key}", getattr(self, key), (m,))
            if np.any(g <= 0):
                raise ConfigError(f"{prefix}.{key}", g.tolist(), "must all be positive")
        for key in ("radius",):
            v = getattr(self, key)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ConfigError(f"{prefix}.{key}", v, "must be a positive number")
        for key in ("gravity", "gravity_model_scale"):
            v = getattr(self, key)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ConfigError(f"{prefix}.{key}", v, "must be a number ≥ 0")
        check_parts(self.parts, np.linalg.norm(self.segments(), axis=1), prefix)

    @property
    def q0(self) -> np.ndarray:
        return np.deg2rad(np.asarray(self.q0_deg, dtype=float))

    # The description as :class:`worlds.spatial.arm.SpatialArm` reads it (the same four
    # methods as a URDF arm's, worlds/spatial/urdf_arm.py).
    def urdf_text(self, collision: bool = True) -> str:
        """The URDF that the simulator (``collision``) and the model load."""
        from worlds.spatial.urdf import arm_urdf  # it imports this module

        return arm_urdf(self, collision=collision)

    def segments(self) -> np.ndarray:
        """Each link's body axis in its frame, (m, 3) [m] (zero: no body)."""
        from worlds.spatial.urdf import link_segments

        return link_segments(self)

    def radii(self) -> np.ndarray:
        """Each link's capsule radius, (m,) [m]: ``radius`` for every link."""
        return np.full(self.m, float(self.radius))

    def limits_deg(self) -> tuple[np.ndarray, np.ndarray]:
        """The joint limits [deg], (m,) each."""
        return (np.asarray(self.q_min_deg, dtype=float),
                np.asarray(self.q_max_deg, dtype=float))

    def shoulder(self) -> np.ndarray:
        """Joint 0's origin in the world, (3,) [m]: it does not move."""
        return (np.asarray(self.base_xyz, dtype=float)
                + np.asarray(self.joint_offsets[0], dtype=float))

    def pinned(self) -> dict[str, str]:
        """What the trials' identity holds beyond the fields: nothing (the YAML is the
        whole description)."""
        return {}


@dataclass
class SpaceParams:
    """The 3-D world of a spatial arm (``world.space.*``; unused by planar arms, and left out
    of their trials' identity): a ground plane, fixed vertical trunks and compliant leaves
    (the paper's foliage, §7.1: "plastic leaf-like vegetation and solid wooden trunks"), and
    where goals are drawn (§7.3: uniform over a forward semicircle in x–y, z uniform above
    the ground). Lengths in metres, in the world frame (z up, the arm's base at
    ``world.arm.base_xyz``)."""

    # Which world: "foliage" (seeded trunks and leaves, §7.1) or "posts" (fixed posts placed
    # against the arm's start pose, the §8 tests). ``name`` labels the arrangement: the
    # report groups trials by it (conf/space/*.yaml).
    name: str = "foliage"
    kind: str = "foliage"  # one of worlds.spatial.spaces.SPACES, which checks it
    ground_z: float = param(0.0)  # height of the ground plane [m]
    region_x: list[float] = field(default_factory=lambda: [0.15, 0.75])  # clutter [m]
    region_y: list[float] = field(default_factory=lambda: [-0.75, 0.3])  # [m]
    n_trunks: int = param(6, lo=0, kind=int)
    trunk_radius: float = param(0.02, lo=0.0, lo_open=True)  # [m]
    trunk_height: float = param(0.6, lo=0.0, lo_open=True)  # above the ground [m]
    n_leaves: int = param(50, lo=0, kind=int)
    # A leaf: a thin box (full sizes [m]) on a stem of stem_length rising from an anchor on
    # the ground, free to tip about two horizontal axes against torsional springs.
    leaf_size: list[float] = field(default_factory=lambda: [0.10, 0.05, 0.004])
    leaf_mass: float = param(0.02, lo=0.0, lo_open=True)  # [kg]
    stem_length: list[float] = field(default_factory=lambda: [0.1, 0.35])  # range [m]
    # Torsional stiffness and damping of each stem axis [N·m/rad], [N·m·s/rad]: at a
    # 0.2 m stem, 0.3 N·m/rad is 7.5 N/m at the leaf, a few newtons to push it aside.
    leaf_stiffness: float = param(0.3, lo=0.0, lo_open=True)
    leaf_damping: float = param(0.01, lo=0.0)
    spacing: float = param(0.06, lo=0.0, lo_open=True)  # min. trunk/anchor centre distance [m]
    # Goals: radius from the base's vertical axis, angle about +x, height above the ground.
    goal_r: list[float] = field(default_factory=lambda: [0.35, 0.65])  # [m]
    goal_theta_deg: list[float] = field(default_factory=lambda: [-90.0, 30.0])
    goal_z: list[float] = field(default_factory=lambda: [0.05, 0.30])  # [m]
    goal_clearance: float = param(0.06, lo=0.0)  # obstacles' surfaces this far from the goal [m]
    start_clearance: float = param(0.04, lo=0.0)  # and from the arm in its start pose [m]
    max_placement_draws: int = 20000
    # kind="posts": each post [link, along, side, gap, ahead] stands beside link ``link``'s
    # body axis at fraction ``along`` of its length, in the (perturbed) start pose: on the
    # link's left (side +1: +ẑ × the link's horizontal direction) or right (−1), its surface
    # ``gap`` from the arm's (0: touching; < 0: pressed in), moved ``ahead`` along the
    # link's horizontal direction [m]. ``link`` may name one of the arm's parts instead
    # (world.arm.parts: forearm, hand, ...), ``along`` then a fraction of the part's length
    # (worlds/spatial/parts.py). A link within 30° of vertical takes its horizontal
    # direction from the nearest link before it that has one (worlds/spatial/posts.py).
    # Vertical foam-covered rods standing on the ground.
    posts: list[Any] = field(default_factory=list)  # of [int | str, float, int, float, float]
    post_radius: float = param(0.03, lo=0.0, lo_open=True)  # rod and foam cover [m]
    # Under DARCI's shoulder, over its hand [m]; a post beside a point of the arm higher than
    # this less two of its link's radii rises to two radii above it (worlds/spatial/posts.py).
    post_height: float = param(0.35, lo=0.0, lo_open=True)
    # The foam cover's contact stiffness and damping [N/m], [N·s/m] (in series with the
    # arm's world.contact_stiffness, as PyBullet combines two soft bodies).
    post_stiffness: float = param(3000.0, lo=0.0, lo_open=True)
    post_damping: float = param(30.0, lo=0.0)
    post_jitter: float = param(0.01, lo=0.0)  # each post's uniform ± shift along the link [m]
    start_jitter_deg: float = param(0.0, lo=0.0)  # each start-pose joint's ± perturbation [deg]
    # kind="posts": the goal, from the hand's position in the unperturbed start pose [m].
    goal_offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


    def check(self, prefix: str = "world.space") -> None:
        """Raise ConfigError naming the first bad key."""
        check_fields(self, prefix, coerce=False)  # the declared ranges; values as given
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError(f"{prefix}.name", self.name, "needs a non-empty label")
        _numbers(f"{prefix}.goal_offset", self.goal_offset, (3,),
                 "[dx, dy, dz] from the hand in the start pose [m]")
        self._check_posts(prefix)
        for key in ("region_x", "region_y", "stem_length", "goal_r", "goal_theta_deg",
                    "goal_z"):
            v = _numbers(f"{prefix}.{key}", getattr(self, key), (2,), "a range [low, high]")
            if not v[0] < v[1]:
                raise ConfigError(f"{prefix}.{key}", v.tolist(),
                                  "needs two increasing numbers [low, high]")
        size = _numbers(f"{prefix}.leaf_size", self.leaf_size, (3,),
                        "a leaf's full sizes [length, width, thickness] [m]")
        if np.any(size <= 0):
            raise ConfigError(f"{prefix}.leaf_size", size.tolist(), "must all be positive")
        if (not isinstance(self.max_placement_draws, int)
                or self.max_placement_draws < max(1, self.n_trunks + self.n_leaves)):
            raise ConfigError(f"{prefix}.max_placement_draws", self.max_placement_draws,
                              "must be a whole number ≥ world.space.n_trunks + n_leaves")
        if self.kind == "foliage":
            self._check_packing(prefix)

    def _check_posts(self, prefix: str) -> None:
        """Each post is [link or part, along, side, gap, ahead]: a link's number or a part's
        name (which the arm's check resolves), then finite numbers, side ±1."""
        shown = [list(x) if isinstance(x, list | tuple) else x for x in self.posts]
        for i, post in enumerate(self.posts):
            if not isinstance(post, list | tuple) or len(post) != 5:
                raise ConfigError(f"{prefix}.posts", shown, f"post {i} is not [link or part, "
                                  "along, side, gap, ahead] (five entries)")
            first = post[0]
            named = isinstance(first, str) and bool(first)
            numbered = (isinstance(first, int | float) and not isinstance(first, bool)
                        and math.isfinite(first))
            if not (named or numbered):
                raise ConfigError(f"{prefix}.posts", shown, f"post {i}'s first entry {first!r} "
                                  "is neither a link's number nor a part's name")
            rest = post[1:]
            if not all(isinstance(v, int | float) and not isinstance(v, bool)
                       and math.isfinite(v) for v in rest):
                raise ConfigError(f"{prefix}.posts", shown, f"post {i}'s along, side, gap and "
                                  f"ahead {list(rest)} need finite numbers")
            if abs(rest[1]) != 1:
                raise ConfigError(f"{prefix}.posts", shown,
                                  "each post's third entry (side) must be +1 or -1")

    def packing_capacity(self) -> int:
        """An upper bound on how many trunks and leaf anchors fit in the region: their
        centres lie in region_x × region_y, at least ``spacing`` s apart, so discs of
        radius s/2 about them are disjoint and lie inside the region grown by s/2 on each
        side. Their total area, n·π(s/2)², cannot exceed that rectangle's, (w + s)(h + s):
        a necessary condition for placement (the other clearances only lower the true
        count)."""
        (x0, x1), (y0, y1), s = self.region_x, self.region_y, self.spacing
        return math.floor((x1 - x0 + s) * (y1 - y0 + s) / (math.pi * (s / 2) ** 2))

    def _check_packing(self, prefix: str) -> None:
        """Refuse more trunks and leaves than :meth:`packing_capacity`, naming the larger
        count's key: no budget of draws could place them."""
        capacity = self.packing_capacity()
        n = self.n_trunks + self.n_leaves
        if n <= capacity:
            return
        key = "n_trunks" if self.n_trunks >= self.n_leaves else "n_leaves"
        raise ConfigError(
            f"{prefix}.{key}", getattr(self, key),
            f"{self.n_trunks} trunks + {self.n_leaves} leaves cannot be placed: at most "
            f"{capacity} centres {self.spacing} m apart (world.space.spacing) fit in "
            f"x∈{list(self.region_x)}, y∈{list(self.region_y)}; lower {prefix}.{key} or "
            "widen the region")
