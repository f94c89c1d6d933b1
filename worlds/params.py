"""Parameters of the testbed, as plain dataclasses.

These are the structured-config schemas of the ``world`` and ``task`` config groups too
(``campaign`` registers them with Hydra), so they use only types OmegaConf understands:
``int``, ``float``, ``bool``, ``str`` and ``list[float]``. Every ``validate`` raises
:class:`clutterbench.errors.ConfigError` naming the offending key.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from clutterbench.errors import ConfigError
from clutterbench.params import check_fields, param
from worlds.checks import positive
from worlds.planar.params import ArmParams
from worlds.spatial.params import SpaceParams

if TYPE_CHECKING:
    from worlds.registry import WorldKind

__all__ = ["WorldParams", "TaskParams", "PLANAR_ONLY"]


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
    # The arm: the schema of its world kind (worlds/registry.py: an ArmParams, planar, or a
    # SpatialArmParams), as the ``arm`` config group selects (conf/arm/*.yaml, each naming
    # its ``kind``); None means the paper's planar arm. Typed Any because OmegaConf has no
    # unions of structured configs: each group option carries its schema.
    arm: Any = None
    # The 3-D world of a spatial arm (trunks, leaves, goals); unused by planar arms.
    space: SpaceParams = field(default_factory=SpaceParams)

    def __post_init__(self) -> None:
        if self.arm is None:
            self.arm = ArmParams()

    @classmethod
    def schema(cls) -> WorldParams:
        """The defaults as a config schema: ``arm`` left None for the ``arm`` group to fill
        with any kind of arm (OmegaConf merges an arm only into a node of its own type
        or an untyped one)."""
        world = cls()
        world.arm = None
        return world

    @property
    def obstacle_count(self) -> int:
        """The obstacles of a layout as the world's kind counts them: ``n_objects`` in the
        plane, trunks and leaves (or posts) in 3-D (the trials' ``n_objects`` column, and
        part of their layout seeds)."""
        return self.kind.obstacle_count(self)

    @property
    def name(self) -> str:
        """The world's label in the trials table, as its kind gives it: ``planar``, or the
        3-D arrangement's ``space.name``."""
        return self.kind.label(self)

    @property
    def kind(self) -> WorldKind:
        """The world's kind, the one its arm names (:func:`worlds.registry.world_kind`)."""
        from worlds.registry import world_kind

        return world_kind(self)

    def validate(self) -> Any:
        """Check every value; returns the arm's model as the world's kind builds it
        (:class:`worlds.planar.arm.PlanarArm`, :class:`worlds.spatial.arm.SpatialArm`)."""
        return self.kind.validate(self)

    def identity(self) -> dict[str, Any]:
        """The world as its trials' identity hashes it: the fields its trials depend on.
        Each kind leaves out the fields it does not use (a planar arm's world ``space``, a
        spatial arm's the planar clutter and goals, :data:`PLANAR_ONLY`), so that no trial
        changes key with a knob it does not use (and a sweep of one runs the other's trials
        once); the arm's ``kind`` is left out too (the arm's own fields say it, and trials
        stored before it was written keep their keys)."""
        kind = self.kind
        doc = dataclasses.asdict(self)
        del doc["arm"]["kind"]
        doc = kind.identity(self, doc)
        for key in kind.omits:
            del doc[key]
        return doc

    @classmethod
    def from_identity(cls, doc: dict[str, Any]) -> WorldParams:
        """The world a trial stored (its ``world_params`` JSON, parsed), as the dataclass:
        typed and checked by OmegaConf, the arm by the schema of its kind
        (:func:`worlds.registry.stored_kind`: the stored arm names no kind)."""
        from omegaconf import OmegaConf

        from worlds.registry import stored_kind

        doc = dict(doc)
        arm_doc = doc.pop("arm", {})
        schema = stored_kind(arm_doc).schema
        arm = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(schema), arm_doc))
        node = OmegaConf.merge(OmegaConf.structured(cls.schema()), doc)
        world = OmegaConf.to_object(node)
        assert isinstance(world, cls)
        world.arm = arm
        return world

    def check_common(self) -> None:
        """What every kind checks first: every declared range
        (:func:`clutterbench.params.check_fields`, values left as given: they are the
        trials' identity), then what ties the rates together."""
        check_fields(self, "world", coerce=False)
        ratio = self.control_dt / self.physics_dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError(
                "world.control_dt", self.control_dt,
                f"must be a whole multiple of world.physics_dt={self.physics_dt}",
            )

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
            positive("task.stuck_average", self.stuck_average)
            positive("task.stuck_distance", self.stuck_distance)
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
