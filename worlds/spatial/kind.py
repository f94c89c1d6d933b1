"""The spatial world kind (paper §7–§8): a serial arm of revolute joints
(:class:`worlds.spatial.params.SpatialArmParams`) in a 3-D world, as the registry holds it
(:data:`worlds.registry.WORLD_KINDS`).

Its world is ``world.*`` without the planar clutter and goals (:data:`worlds.params.PLANAR_ONLY`):
the 3-D world is ``world.space``, of one of the kinds :data:`worlds.spatial.spaces.SPACES`
holds (foliage, posts), which counts, checks, lays out and builds its obstacles. It runs a
campaign's, a trial's and the tuner's commands (``clutter-tune``, e.g. with
``+preset=tune_foliage``); the planar-only ones are refused by the registry
(:func:`worlds.registry.require`). Its trials are pictured, plotted, animated headless
(:mod:`worlds.spatial.animation`) and watched live.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from clutterbench.errors import ConfigError
from worlds.params import PLANAR_ONLY, TaskParams, WorldParams
from worlds.record import TrialRecord
from worlds.spatial.arm import SpatialArm
from worlds.spatial.layout import SpaceLayout
from worlds.spatial.params import SpatialArmParams
from worlds.spatial.parts import names_a_part, resolve_posts
from worlds.spatial.spaces import space_kind
from worlds.spatial.trial import build_spatial_trial
from worlds.spatial.urdf_arm import UrdfArmParams
from worlds.trial import BuiltTrial

__all__ = ["SPATIAL", "URDF", "SpatialKind"]


class SpatialKind:
    """A spatial arm in a 3-D world: its schema, checks, layouts, trials and picture.

    Two kinds share it, one per way of describing the arm: ``spatial`` (the description
    written in the YAML, :class:`~worlds.spatial.params.SpatialArmParams`) and ``urdf`` (a
    URDF file's, :class:`~worlds.spatial.urdf_arm.UrdfArmParams`)."""

    #: The world fields its trials do not depend on (left out of their identity).
    omits: tuple[str, ...] = PLANAR_ONLY
    #: The commands it runs besides a campaign's and a trial's.
    runs: tuple[str, ...] = ("clutter-tune", "clutter-trial trial.out")
    noun: str = "bodies"

    def __init__(self, name: str = "spatial", schema: type = SpatialArmParams) -> None:
        self.name = name
        self.schema = schema

    def identity(self, world: WorldParams, doc: dict[str, Any]) -> dict[str, Any]:
        """The world's fields (``doc``) as its trials' identity holds them.

        The arm: its fields and the file's hash for a URDF arm (a changed file is a new
        trial); ``tau_max`` is the controllers' (their configs read it, and their parameters
        carry it into the key), and ``parts`` only name links for the posts, which hold the
        link numbers instead: posts naming a part are resolved here
        (:func:`worlds.spatial.parts.resolve_posts`), so that naming DARCI's forearm and
        naming its link 4 are one trial, and a stored world names links only."""
        arm = world.arm
        doc["arm"].pop("tau_max", None)
        doc["arm"].pop("parts", None)
        if not doc["arm"].get("link_radii"):  # unused: the trials stored before it keep their keys
            doc["arm"].pop("link_radii", None)
        doc["arm"] = doc["arm"] | arm.pinned()
        posts = world.space.posts
        if any(names_a_part(post) for post in posts):
            lengths = np.linalg.norm(arm.segments(), axis=1)
            doc["space"]["posts"] = resolve_posts(posts, arm.parts, lengths, arm.name)
        return doc

    def validate(self, world: WorldParams) -> SpatialArm:
        """Check every value of a spatial arm's world; its arm model (Pinocchio's)."""
        world.check_common()
        world.arm.check()
        space = space_kind(world.space)
        world.space.check()
        if world.goal_mode != "uniform":
            raise ConfigError("world.goal_mode", world.goal_mode,
                              "a spatial arm's goals are drawn in world.space (uniform only)")
        arm = SpatialArm(world.arm)
        space.check(world.space, arm)
        return arm

    def obstacle_count(self, world: WorldParams) -> int:
        return space_kind(world.space).obstacle_count(world.space)

    def label(self, world: WorldParams) -> str:
        return str(world.space.name)

    def cell_label(self, world: WorldParams) -> str:
        return (f"{self.obstacle_count(world)} obj{' movable' if world.movable else ''}"
                " 3-D")

    def place(self, world: WorldParams) -> str:
        return f"{world.space.name} ({self.obstacle_count(world)} bodies)"

    def layout(self, world: WorldParams, arm: SpatialArm, seed: int, goal_index: int
               ) -> SpaceLayout:
        """The 3-D layout of ``seed`` (one goal per layout: ``goal_index`` is 0)."""
        return space_kind(world.space).layout(world.space, arm, seed)

    def build(self, world: WorldParams, arm: SpatialArm, layout: SpaceLayout) -> BuiltTrial:
        return build_spatial_trial(world, arm, layout)

    def picture(self, path: Path, built: BuiltTrial, rec: TrialRecord, *, world: WorldParams,
                task: TaskParams, arm: SpatialArm, layout: SpaceLayout, title: str,
                layout_seed: int) -> None:
        """Top and side projections of what the simulator holds at the trial's end."""
        from worlds.spatial.picture import save_spatial_picture  # matplotlib, when drawn

        save_spatial_picture(path, built.scene, arm, layout, rec, task.success_radius,
                             task.f_threshold, title=title)

    def animation(self, world: WorldParams, arm: SpatialArm, every: int) -> Any:
        """The probe that keeps the simulator's state every ``every`` ticks
        (:class:`worlds.spatial.animation.SpatialRecorder`: ``.frames``, ``.every``)."""
        from worlds.spatial.animation import SpatialRecorder  # matplotlib, when animated

        return SpatialRecorder(every)

    def save_animation(self, path: Path, recorder: Any, *, layout: SpaceLayout,
                       rec: TrialRecord, task: TaskParams, title: str, rate: float | None,
                       fps: float) -> None:
        """Two cameras of PyBullet's CPU renderer, the goal, the skin's forces and the
        force strip (:func:`worlds.spatial.animation.save_spatial_animation`)."""
        from worlds.spatial.animation import save_spatial_animation

        save_spatial_animation(path, recorder, goal=np.asarray(layout.goal, float),
                               success_radius=task.success_radius,
                               f_threshold=task.f_threshold, outcome=rec.outcome,
                               duration=rec.duration, title=title,
                               # None (auto) is refused for this kind (its ``runs``).
                               rate=1.0 if rate is None else rate, fps=fps)


#: The spatial world kinds: the arm written in its YAML, and the arm of a URDF file.
SPATIAL = SpatialKind()
URDF = SpatialKind("urdf", UrdfArmParams)
