"""A spatial arm from a URDF file (the ``arm`` group's schema of world kind ``urdf``):
``conf/arm/iiwa.yaml`` names a file and adds what a URDF does not say.

From the file (:mod:`worlds.spatial.urdf_source`): the kinematics (joint frames with their
rotations, arbitrary joint axes), every link's mass, centre of mass and full inertia tensor
(a hand and fingers held rigid and merged into the last link), the joint limits and the
effort limits. From the YAML: where the base stands, the start pose, the joint impedance
gains of Eq. 1 (a URDF has none), the skin's capsule radius, the torque limit the
controllers plan with, and which joints to hold fixed.

The simulator and the model load one text written from both (:meth:`UrdfArmParams.urdf_text`):
PyBullet collides on the same capsules the skin lies on (a capsule per link, from its joint
to the next), not on the file's meshes, whose surface no taxel covers.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pybullet_data
from scipy.spatial.transform import Rotation

from clutterbench.errors import ConfigError
from worlds.spatial.params import _numbers
from worlds.spatial.parts import check_parts
from worlds.spatial.urdf_source import Chain, chain_segments, chain_urdf, read_chain

__all__ = ["UrdfArmParams", "resolve_urdf"]


def resolve_urdf(name: str) -> Path:
    """The file a ``urdf`` entry names: an existing path as given, else a path inside
    ``pybullet_data`` (which ships the iiwa, the Panda and the xArm6)."""
    given = Path(name).expanduser()
    if given.is_file():
        return given.resolve()
    return Path(pybullet_data.getDataPath()) / name


@dataclass(eq=False)
class UrdfArmParams:
    """A spatial arm whose kinematics and inertias are a URDF file's.

    Attributes:
        name: label of the arm (stored with every trial's world).
        kind: the world kind (worlds/registry.py): ``urdf``; not in trial keys.
        urdf: the file: a path, or a path inside pybullet_data.
        urdf_sha256: the file's SHA-256, in every trial's identity (a changed file is a new
            trial); empty in a YAML (computed), set in a stored trial's world, where a file
            that no longer hashes to it is refused.
        fixed_joints: joints held at 0 and merged into the link that carries them (the
            Panda's fingers); every fixed joint of the file is held anyway.
        tip_link: the link whose origin is the hand's tip (default: the last arm link's).
        tip_offset: the tip beyond that link's origin, in the last arm link's frame [m].
        base_xyz: where the file's root link stands in the world [m].
        base_rpy_deg: its orientation (roll, pitch, yaw about fixed x, y, z) [deg].
        radius: the capsule radius of every link with length: skin and collision [m].
        link_radii: one capsule radius per arm link [m] in place of ``radius`` (a link
            without length has no capsule: its entry is unused); empty: ``radius`` for all.
        q0_deg: the start pose [deg], one per arm joint.
        q_min_deg, q_max_deg: joint limits [deg]; empty: the file's.
        Kp, Kd: the joint impedance gains of Eq. 1 [N·m/rad], [N·m·s/rad].
        tau_max: the joint-torque limit the controllers plan with (Eq. 36) [N·m]; the
            controllers' configs read it (``${world.arm.tau_max}``), so it is in their keys,
            not the world's (empty: none stated, as in a stored trial's world).
        gravity: [m/s²] along −z; gravity_model_scale: Ĝ's share of the true gravity
            torques (Eq. 1's gravity compensation; 1 is exact).
        parts: the arm's named parts (upper_arm, forearm, hand), each a link index or a
            list of consecutive ones, for the posts to name (:mod:`worlds.spatial.parts`);
            resolved into link numbers before a trial's identity, so not in it.
    """

    name: str = "urdf"
    kind: str = "urdf"
    urdf: str = ""
    urdf_sha256: str = ""
    fixed_joints: list[str] = field(default_factory=list)
    tip_link: str | None = None
    tip_offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    base_xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    base_rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    radius: float = 0.05
    link_radii: list[float] = field(default_factory=list)
    q0_deg: list[float] = field(default_factory=list)
    q_min_deg: list[float] = field(default_factory=list)
    q_max_deg: list[float] = field(default_factory=list)
    Kp: list[float] = field(default_factory=list)
    Kd: list[float] = field(default_factory=list)
    tau_max: list[float] = field(default_factory=list)
    gravity: float = 9.81
    gravity_model_scale: float = 1.0
    parts: dict[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ the file
    @property
    def path(self) -> Path:
        return resolve_urdf(self.urdf)

    def file_sha256(self) -> str:
        return hashlib.sha256(self.path.read_bytes()).hexdigest()

    def pinned(self) -> dict[str, str]:
        """What the trials' identity holds beyond the fields: the file's hash, when the
        YAML does not give it."""
        return {} if self.urdf_sha256 else {"urdf_sha256": self.file_sha256()}

    @cached_property
    def chain(self) -> Chain:
        """The file's serial chain (read once per description)."""
        chain = read_chain(self.path, tuple(self.fixed_joints), self.tip_link)
        chain.tip = chain.tip + np.asarray(self.tip_offset, dtype=float)
        return chain

    @property
    def m(self) -> int:
        return len(self.chain.names)

    # ------------------------------------------------------------------ checks
    def check(self, prefix: str = "world.arm") -> None:
        """Raise ConfigError naming the first bad key (``<prefix>.<field>``)."""
        if not self.urdf:
            raise ConfigError(f"{prefix}.urdf", self.urdf, "names no file: give a path, or "
                              "one inside pybullet_data (e.g. kuka_iiwa/model.urdf)")
        if not self.path.is_file():
            raise ConfigError(f"{prefix}.urdf", self.urdf, f"is no file (looked for "
                              f"{self.path})")
        if self.urdf_sha256 and self.urdf_sha256 != self.file_sha256():
            raise ConfigError(f"{prefix}.urdf_sha256", self.urdf_sha256,
                              f"is not the SHA-256 of {self.path} ({self.file_sha256()}): the "
                              "file changed since these trials ran")
        try:
            chain = self.chain
        except (ValueError, OSError) as err:
            raise ConfigError(f"{prefix}.urdf", self.urdf, str(err)) from None
        m = len(chain.names)
        for name, body in zip(chain.names, chain.bodies, strict=True):
            # PyBullet zeroes an inertia no rigid body has, without a word (seen on
            # pybullet_data's xArm6), while the model would keep it: refuse it here.
            moments = np.linalg.eigvalsh(body.inertia)
            tol = 1e-9 * max(float(moments.max()), 1e-12)
            if body.mass <= 0 or moments.min() <= 0 or moments[2] > moments[0] + moments[1] + tol:
                raise ConfigError(f"{prefix}.urdf", self.urdf,
                                  f"the link moved by {name} (with what rides on it) has mass "
                                  f"{body.mass:g} kg and principal moments "
                                  f"{np.round(moments, 6).tolist()} kg·m², which no rigid body "
                                  "has (each must be positive and at most the sum of the other "
                                  "two); the simulator would zero them while the model kept "
                                  "them: fix the file's <inertia>")
        for key, shape, what in (("tip_offset", (3,), "[x, y, z] in the last link's frame [m]"),
                                 ("base_xyz", (3,), "[x, y, z] of the root link [m]"),
                                 ("base_rpy_deg", (3,), "[roll, pitch, yaw] [deg]")):
            _numbers(f"{prefix}.{key}", getattr(self, key), shape, what)
        if np.linalg.norm(chain_segments(chain)[-1]) < 1e-9:
            raise ConfigError(f"{prefix}.tip_offset", list(self.tip_offset),
                              "puts the hand's tip on the last joint: the last link needs a "
                              "length (give tip_link or tip_offset)")
        lo, hi = self.limits_deg()
        if np.any(lo >= hi):
            raise ConfigError(f"{prefix}.q_max_deg", hi.tolist(),
                              f"must exceed {prefix}.q_min_deg={lo.tolist()} joint by joint")
        per_joint = f"one per joint of {', '.join(chain.names)}"
        q0 = _numbers(f"{prefix}.q0_deg", self.q0_deg, (m,), per_joint)
        if np.any(q0 < lo) or np.any(q0 > hi):
            raise ConfigError(f"{prefix}.q0_deg", q0.tolist(), "outside the joint limits")
        # tau_max may be absent: a stored trial's world leaves it out (the controllers'
        # parameters hold their copy), and an arm need not state one.
        for key in ("Kp", "Kd", "tau_max") if self.tau_max else ("Kp", "Kd"):
            g = _numbers(f"{prefix}.{key}", getattr(self, key), (m,), per_joint)
            if np.any(g <= 0):
                raise ConfigError(f"{prefix}.{key}", g.tolist(), "must all be positive")
        tau = np.asarray(self.tau_max, dtype=float)
        if tau.size and np.any(tau > chain.effort):
            raise ConfigError(f"{prefix}.tau_max", tau.tolist(), "exceeds the file's effort "
                              f"limits {chain.effort.tolist()}")
        if not (isinstance(self.radius, int | float) and math.isfinite(self.radius)
                and self.radius > 0):
            raise ConfigError(f"{prefix}.radius", self.radius, "must be a positive number")
        if self.link_radii:
            r = _numbers(f"{prefix}.link_radii", self.link_radii, (self.m,))
            if np.any(r <= 0):
                raise ConfigError(f"{prefix}.link_radii", list(self.link_radii),
                                  "must all be positive")
        for key in ("gravity", "gravity_model_scale"):
            v = getattr(self, key)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ConfigError(f"{prefix}.{key}", v, "must be a number ≥ 0")
        check_parts(self.parts, np.linalg.norm(chain_segments(chain), axis=1), prefix)

    def limits_deg(self) -> tuple[np.ndarray, np.ndarray]:
        """The joint limits [deg]: the YAML's where given, else the file's, (m,) each."""
        m = self.m
        lo = (_numbers("world.arm.q_min_deg", self.q_min_deg, (m,)) if self.q_min_deg
              else np.rad2deg(self.chain.lower))
        hi = (_numbers("world.arm.q_max_deg", self.q_max_deg, (m,)) if self.q_max_deg
              else np.rad2deg(self.chain.upper))
        return lo, hi

    @property
    def q0(self) -> np.ndarray:
        return np.deg2rad(np.asarray(self.q0_deg, dtype=float))

    # ------------------------------------------------------------------ the description
    def base_pose(self) -> np.ndarray:
        """The root link's pose in the world, 4×4."""
        T = np.eye(4)
        T[:3, :3] = Rotation.from_euler("xyz", np.deg2rad(self.base_rpy_deg)).as_matrix()
        T[:3, 3] = np.asarray(self.base_xyz, dtype=float)
        return T

    def urdf_text(self, collision: bool = True) -> str:
        """The URDF that the simulator (``collision``) and the model load."""
        lo, hi = self.limits_deg()
        limited = dataclasses.replace(self.chain, lower=np.deg2rad(lo), upper=np.deg2rad(hi))
        return chain_urdf(limited, self.name, self.radii(), self.base_pose(),
                          collision=collision)

    def radii(self) -> np.ndarray:
        """Each link's capsule radius, (m,) [m]: ``link_radii``, else ``radius``."""
        if self.link_radii:
            return np.asarray(self.link_radii, dtype=float)
        return np.full(self.m, float(self.radius))

    def segments(self) -> np.ndarray:
        """Each link's body axis in its frame, (m, 3) [m] (zero: no body)."""
        return chain_segments(self.chain)

    def shoulder(self) -> np.ndarray:
        """Joint 0's origin in the world, (3,) [m]: it does not move."""
        return (self.base_pose() @ self.chain.origins[0])[:3, 3]
