"""The planar arm's description, as the ``arm`` config group's schema for planar arms
(``conf/arm/planar3.yaml``): :class:`ArmParams`, whose defaults are the paper's arm, and
its model (:meth:`ArmParams.build`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from clutterbench.errors import ConfigError
from worlds.checks import finite_list, positive
from worlds.planar.arm import PlanarArm

__all__ = ["ArmParams", "paper_arm"]


@dataclass
class ArmParams:
    """The arm: a serial planar chain (docs/design.md §1). Angles in degrees here, radians in code.

    The defaults are the paper's arm and the one place its numbers are written
    (:func:`paper_arm`). ``Kp`` and ``Kd`` are the gains of the joint impedance controller
    (Eq. 1) that the simulated arm runs with; the controllers model the same gains: their
    configs (conf/controller/*.yaml) take ``controller.params.Kp``/``Kd`` from
    ``world.arm.Kp``/``Kd``, and a controller refuses gains that differ from its arm's.
    """

    link_lengths: list[float] = field(default_factory=lambda: [0.196, 0.334, 0.288])  # [m]
    masses: list[float] = field(default_factory=lambda: [2.835, 2.3, 1.32])  # [kg]
    com: list[float] = field(default_factory=lambda: [0.098, 0.167, 0.144])  # [m] from joint
    inertia_zz: list[float] = field(default_factory=lambda: [0.011214, 0.024175, 0.010525])
    q_min_deg: list[float] = field(default_factory=lambda: [-150.0, -63.0, 0.0])
    q_max_deg: list[float] = field(default_factory=lambda: [150.0, 162.0, 159.0])
    radius: float = 0.015  # capsule radius of every link [m]
    q0_deg: list[float] = field(default_factory=lambda: [-50.0, 70.0, 145.0])  # start [deg]
    Kp: list[float] = field(default_factory=lambda: [30.0, 20.0, 15.0])  # Eq. 1 [N·m/rad]
    Kd: list[float] = field(default_factory=lambda: [15.0, 10.0, 8.0])  # Eq. 1 [N·m·s/rad]
    # The world kind (worlds/registry.py), as conf/arm/*.yaml names it; not in trial keys.
    kind: str = "planar"

    def build(self) -> PlanarArm:
        """The arm model, gains included; raises ConfigError for inconsistent values."""
        for name in ("link_lengths", "masses", "com", "inertia_zz", "q_min_deg", "q_max_deg",
                     "q0_deg", "Kp", "Kd"):
            finite_list(f"world.arm.{name}", getattr(self, name))
        positive("world.arm.radius", self.radius)
        m = len(self.link_lengths)
        if len(self.q0_deg) != m:
            raise ConfigError("world.arm.q0_deg", list(self.q0_deg), f"needs {m} entries")
        try:
            arm = PlanarArm(
                link_lengths=np.array(self.link_lengths),
                masses=np.array(self.masses),
                com=np.array(self.com),
                inertia_zz=np.array(self.inertia_zz),
                q_min=np.deg2rad(self.q_min_deg),
                q_max=np.deg2rad(self.q_max_deg),
                radius=self.radius,
                Kp=np.array(self.Kp, dtype=float),
                Kd=np.array(self.Kd, dtype=float),
            )
        except ConfigError as e:  # prefix the key with where it lives in the config tree
            raise ConfigError(f"world.{e.key}", e.value, e.reason) from None
        if not arm.within_limits(self.q0):
            raise ConfigError("world.arm.q0_deg", list(self.q0_deg), "outside the joint limits")
        return arm

    @property
    def q0(self) -> np.ndarray:
        return np.deg2rad(np.asarray(self.q0_deg, dtype=float))


def paper_arm() -> PlanarArm:
    """The 3-link arm of the paper's testbed (docs/design.md §1; Jain et al. 2013) with its joint
    impedance gains: the model of :class:`ArmParams`'s defaults."""
    return ArmParams().build()
