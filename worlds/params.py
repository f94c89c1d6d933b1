"""Parameters of the testbed, as plain dataclasses.

These are the structured-config schemas of the ``world`` and ``task`` config groups too
(``campaign`` registers them with Hydra), so they use only types OmegaConf understands:
``int``, ``float``, ``bool``, ``str`` and ``list[float]``. Every ``validate`` raises
:class:`clutterbench.errors.ConfigError` naming the offending key.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from clutterbench.errors import ConfigError
from clutterbench.params import check_fields, param
from worlds.planar.arm import PlanarArm
from worlds.spatial.params import SpaceParams, SpatialArmParams

__all__ = ["ArmParams", "WorldParams", "TaskParams", "paper_arm"]


def _is_number(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _finite_list(key: str, value: list[float]) -> None:
    """Every entry a finite number: NaN or infinity would pass every later comparison and
    make trials that run as ordinary (but meaningless) timeouts."""
    if isinstance(value, str) or not all(_is_number(v) for v in value):
        raise ConfigError(key, list(value) if not isinstance(value, str) else value,
                          "needs finite numbers (no nan or inf)")


def _pair(key: str, value: list[float]) -> tuple[float, float]:
    _finite_list(key, value)
    if len(value) != 2 or not value[0] < value[1]:
        raise ConfigError(key, list(value), "needs two increasing finite numbers [low, high]")
    return float(value[0]), float(value[1])


def _positive(key: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ConfigError(key, value, "must be a positive number")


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

    def build(self) -> PlanarArm:
        """The arm model, gains included; raises ConfigError for inconsistent values."""
        for name in ("link_lengths", "masses", "com", "inertia_zz", "q_min_deg", "q_max_deg",
                     "q0_deg", "Kp", "Kd"):
            _finite_list(f"world.arm.{name}", getattr(self, name))
        _positive("world.arm.radius", self.radius)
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


#: The world fields of the planar clutter and goals, which a spatial arm's world (its
#: ``space``) does not use.
PLANAR_ONLY = ("n_objects", "obstacle_radius", "region_x", "region_y", "spacing_radii",
               "movable", "movable_mass", "movable_friction", "goal_r", "goal_theta_deg",
               "goal_mode", "goal_grid", "goal_clearance", "max_placement_draws")


@dataclass
class WorldParams:
    """Clutter, goals, contact and simulation rates (docs/design.md §1)."""

    n_objects: int = param(20, lo=0, kind=int)  # obstacles (paper: 20 low, 80 high clutter)
    obstacle_radius: float = param(0.01, lo=0.0, lo_open=True)  # [m]
    region_x: list[float] = field(default_factory=lambda: [0.2, 0.8])  # obstacle centres [m]
    region_y: list[float] = field(default_factory=lambda: [-0.6, 0.6])  # [m]
    spacing_radii: float = param(2.0, lo=0.0, lo_open=True)  # min. spacing [obstacle radii]
    movable: bool = False  # planar sliding obstacles instead of fixed ones
    movable_mass: float = param(1.0, lo=0.0, lo_open=True)  # [kg]
    movable_friction: float = param(2.0, lo=0.0)  # a movable obstacle's sliding friction [N]
    goal_r: list[float] = field(default_factory=lambda: [0.5, 0.7])  # from joint 0 [m]
    goal_theta_deg: list[float] = field(default_factory=lambda: [-30.0, 30.0])  # about +x
    # "uniform": one goal per layout, uniform in goal_r x goal_theta_deg (docs/design.md §1).
    # "grid": the original campaign's goals, len(goal_grid) trials per layout (trial i
    # uses layout i // len(goal_grid) and goal i % len(goal_grid)).
    goal_mode: str = "uniform"
    # [r [m], theta [deg]] of each grid goal, from joint 0; the original campaign's eight
    # (hrl-haptic-manip, branch mpc_dynamic_three_link_tests; see docs/campaign_rules.md).
    goal_grid: list[list[float]] = field(default_factory=lambda: [
        [0.5, -30.0], [0.5, 0.0], [0.5, 30.0], [0.6, -15.0], [0.6, 15.0],
        [0.7, -30.0], [0.7, 0.0], [0.7, 30.0],
    ])
    # Keep obstacle surfaces clear of the goal (of every grid goal in grid mode) by the
    # arm's radius; the original campaign did not.
    goal_clearance: bool = True
    contact_stiffness: float = param(48000.0, lo=0.0, lo_open=True)  # arm-object stiffness [N/m]
    # [N·s/m] (docs/design.md §7 prototype value; ODE's was ~1)
    contact_damping: float = param(20.0, lo=0.0)
    friction: float = param(0.4, lo=0.0)  # arm-object friction coefficient
    taxel_spacing: float = param(0.01, lo=0.0, lo_open=True)  # [m] (100 taxels per metre)
    noise_threshold: float = param(0.5, lo=0.0)  # taxel reports contact above this force [N]
    physics_dt: float = param(0.001, lo=0.0, lo_open=True)  # physics step [s] (1 kHz)
    control_dt: float = param(0.01, lo=0.0, lo_open=True)  # controller period [s] (100 Hz)
    # give up placing clutter after this many draws (≥ n_objects, checked by validate)
    max_placement_draws: int = param(200000, lo=1, kind=int)
    # The arm: an ArmParams (planar) or a SpatialArmParams, as the ``arm`` config group
    # selects (conf/arm/*.yaml); None means the paper's planar arm. Typed Any because
    # OmegaConf has no unions of structured configs: each group option carries its schema.
    arm: Any = None
    # The 3-D world of a spatial arm (trunks, leaves, goals); unused by planar arms.
    space: SpaceParams = field(default_factory=SpaceParams)

    def __post_init__(self) -> None:
        if self.arm is None:
            self.arm = ArmParams()

    @classmethod
    def schema(cls) -> WorldParams:
        """The defaults as a config schema: ``arm`` left None for the ``arm`` group to fill
        with either kind of arm (OmegaConf merges an arm only into a node of its own type
        or an untyped one)."""
        world = cls()
        world.arm = None
        return world

    @property
    def obstacle_count(self) -> int:
        """The obstacles of a layout: ``n_objects`` in the plane, trunks and leaves (or
        posts) in 3-D (the trials' ``n_objects`` column, and part of their layout seeds)."""
        if self.spatial:
            from worlds.spatial.spaces import space_kind

            return space_kind(self.space).obstacle_count(self.space)
        return self.n_objects

    @property
    def name(self) -> str:
        """The world's label in the trials table: ``planar``, or the 3-D arrangement's
        ``space.name``."""
        return str(self.space.name) if self.spatial else "planar"

    @property
    def spatial(self) -> bool:
        """Whether the arm is a spatial one (a 3-D world)."""
        return isinstance(self.arm, SpatialArmParams)

    def validate(self) -> PlanarArm:
        """Check every value; returns the arm model built from ``arm`` (a planar one: a
        spatial arm is checked and built by :meth:`validate_spatial`)."""
        if self.spatial:
            raise ConfigError("arm", self.arm.name, "is a spatial arm: this command runs "
                              "planar arms only (arm=planar3)")
        return self._validate_planar()

    def arm_model(self) -> Any:
        """Check every value; the arm's model, planar (:class:`worlds.planar.arm.PlanarArm`) or
        spatial (:class:`worlds.spatial.arm.SpatialArm`)."""
        return self.validate_spatial() if self.spatial else self._validate_planar()

    def identity(self) -> dict[str, Any]:
        """The world as its trials' identity hashes it: the fields its trials depend on.
        A planar arm's world leaves out ``space``; a spatial arm's leaves out the planar
        clutter and goals (:data:`PLANAR_ONLY`), so that neither kind of trial changes key
        with a knob it does not use (and a sweep of one runs the other's trials once)."""
        doc = dataclasses.asdict(self)
        for key in (PLANAR_ONLY if self.spatial else ("space",)):
            del doc[key]
        return doc

    @classmethod
    def from_identity(cls, doc: dict[str, Any]) -> WorldParams:
        """The world a trial stored (its ``world_params`` JSON, parsed), as the dataclass:
        typed and checked by OmegaConf, the arm by its own schema (a spatial arm's
        description names ``joint_axes``)."""
        from omegaconf import OmegaConf

        doc = dict(doc)
        arm_doc = doc.pop("arm", {})
        arm_schema = SpatialArmParams if "joint_axes" in arm_doc else ArmParams
        arm = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(arm_schema), arm_doc))
        node = OmegaConf.merge(OmegaConf.structured(cls.schema()), doc)
        world = OmegaConf.to_object(node)
        assert isinstance(world, cls)
        world.arm = arm
        return world

    def _check_common(self) -> None:
        """Every declared range (:func:`clutterbench.params.check_fields`, values left as
        given: they are the trials' identity), then what ties the rates together."""
        check_fields(self, "world", coerce=False)
        ratio = self.control_dt / self.physics_dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError(
                "world.control_dt", self.control_dt,
                f"must be a whole multiple of world.physics_dt={self.physics_dt}",
            )

    def validate_spatial(self) -> Any:
        """Check a spatial arm's world; returns its model
        (:class:`worlds.spatial.arm.SpatialArm`)."""
        from worlds.spatial.arm import SpatialArm  # Pinocchio only where a spatial arm runs
        from worlds.spatial.spaces import space_kind

        if not self.spatial:
            raise ConfigError("arm", type(self.arm).__name__, "is not a spatial arm")
        self._check_common()
        self.arm.check()
        space = space_kind(self.space)
        self.space.check()
        if self.goal_mode != "uniform":
            raise ConfigError("world.goal_mode", self.goal_mode,
                              "a spatial arm's goals are drawn in world.space (uniform only)")
        arm = SpatialArm(self.arm)
        space.check(self.space, arm)
        return arm

    def _validate_planar(self) -> PlanarArm:
        self._check_common()
        if self.max_placement_draws < self.n_objects:
            raise ConfigError("world.max_placement_draws", self.max_placement_draws,
                              f"must be ≥ world.n_objects={self.n_objects}")
        x0, x1 = _pair("world.region_x", self.region_x)
        y0, y1 = _pair("world.region_y", self.region_y)
        r0, r1 = _pair("world.goal_r", self.goal_r)
        _pair("world.goal_theta_deg", self.goal_theta_deg)
        if self.goal_mode not in ("uniform", "grid"):
            raise ConfigError("world.goal_mode", self.goal_mode, "choose 'uniform' or 'grid'")
        if self.goal_mode == "grid":
            grid = [list(g) for g in self.goal_grid]
            if not grid or any(
                len(g) != 2 or not all(isinstance(v, int | float) and math.isfinite(v)
                                       for v in g) for g in grid
            ):
                raise ConfigError("world.goal_grid", grid,
                                  "needs one or more [r, theta_deg] pairs of finite numbers")
        arm = self.arm.build()
        if r0 <= 0:
            raise ConfigError("world.goal_r", list(self.goal_r), "radii must be positive")
        if r1 > arm.reach - 1e-6:
            raise ConfigError(
                "world.goal_r", list(self.goal_r),
                f"goals up to {r1} m are outside the arm's reach of {arm.reach:.3f} m",
            )
        if self.goal_mode == "grid":
            for g in self.goal_grid:
                if not 0 < g[0] < arm.reach - 1e-6:
                    raise ConfigError(
                        "world.goal_grid", [list(x) for x in self.goal_grid],
                        f"goal radius {g[0]} m is not inside the arm's reach of "
                        f"{arm.reach:.3f} m",
                    )
        # Densest packing of discs of diameter s in the region (hexagonal, ~0.9069) bounds
        # how many obstacle centres can be s apart; past that, placement cannot succeed.
        s = self.spacing_radii * self.obstacle_radius
        capacity = 0.9069 * (x1 - x0 + s) * (y1 - y0 + s) / (math.pi * (s / 2) ** 2)
        if self.n_objects > capacity:
            raise ConfigError(
                "world.n_objects", self.n_objects,
                f"at most about {int(capacity)} obstacles of spacing {s} m fit in "
                f"x∈{self.region_x}, y∈{self.region_y}",
            )
        return arm

    @property
    def goals_per_layout(self) -> int:
        """Trials that share one obstacle layout: len(goal_grid) in grid mode, else 1."""
        return len(self.goal_grid) if self.goal_mode == "grid" else 1

    @property
    def substeps(self) -> int:
        """Physics steps per control tick."""
        return int(round(self.control_dt / self.physics_dt))


@dataclass
class TaskParams:
    """What the controller must do, and when a trial ends (paper §6)."""

    f_threshold: float = param(5.0, lo=0.0, lo_open=True)  # allowed contact force [N]
    success_radius: float = param(0.02, lo=0.0, lo_open=True)  # success this close [m]
    max_force: float = param(100.0, lo=0.0, lo_open=True)  # failure above this force [N]
    timeout: float = param(100.0, lo=0.0, lo_open=True)  # failure after this long [s]
    # Stuck rule of the original campaign (off when stuck_window is 0): the trial fails as
    # "stuck" when the mean end-effector position over the last stuck_average seconds has
    # moved less than stuck_distance from the same mean stuck_window seconds earlier.
    stuck_window: float = param(0.0, lo=0.0)  # [s], 0: off; the original: 1000 samples at 100 Hz
    stuck_average: float = 0.5  # [s]; the original: 50 samples at 100 Hz
    stuck_distance: float = 0.001  # [m]

    def validate(self) -> None:
        """Every declared range (values left as given: they are the trials' identity), then
        the rules that tie values together."""
        check_fields(self, "task", coerce=False)
        if self.stuck_window > 0:
            _positive("task.stuck_average", self.stuck_average)
            _positive("task.stuck_distance", self.stuck_distance)
            if self.stuck_average > self.stuck_window:
                raise ConfigError(
                    "task.stuck_average", self.stuck_average,
                    f"must not exceed task.stuck_window={self.stuck_window}",
                )
        if self.max_force <= self.f_threshold:
            raise ConfigError(
                "task.max_force", self.max_force,
                f"must exceed task.f_threshold={self.f_threshold}",
            )
