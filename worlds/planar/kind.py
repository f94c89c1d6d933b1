"""The planar world kind (paper §6): a serial planar arm (:class:`worlds.planar.params.ArmParams`)
among vertical capsules, as the registry holds it (:data:`worlds.registry.WORLD_KINDS`).

Its world is ``world.*`` without ``space``: the clutter's density and placement, the goals
(uniform in a sector, or the original campaign's grid), contact and rates. Every command runs
on it: the campaign and the trial app, and the planar-only ones (the feasibility reference's
joint-grid search, the §5 prediction experiment, the tuner).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from clutterbench.errors import ConfigError
from worlds.checks import pair
from worlds.params import TaskParams, WorldParams
from worlds.planar.arm import PlanarArm
from worlds.planar.clutter import Layout, make_layout
from worlds.planar.params import ArmParams
from worlds.planar.trial import build_planar_trial
from worlds.record import TrialRecord
from worlds.trial import BuiltTrial

__all__ = ["PLANAR", "PlanarKind"]


class PlanarKind:
    """The planar testbed: its schema, checks, layouts, trials, picture and animation."""

    name: str = "planar"
    schema: type = ArmParams
    #: The world fields its trials do not depend on (left out of their identity).
    omits: tuple[str, ...] = ("space",)
    #: The commands it runs besides a campaign's and a trial's (worlds.registry.require).
    runs: tuple[str, ...] = ("clutter-feasibility", "clutter-prediction", "clutter-tune",
                             "clutter-trial trial.out", "clutter-trial trial.rate=auto")
    noun: str = "objects"

    def identity(self, world: WorldParams, doc: dict[str, Any]) -> dict[str, Any]:
        """The world's fields as its trials' identity holds them: as they are."""
        return doc

    def validate(self, world: WorldParams) -> PlanarArm:
        """Check every value of a planar world; its arm model, gains included."""
        world.check_common()
        if world.max_placement_draws < world.n_objects:
            raise ConfigError("world.max_placement_draws", world.max_placement_draws,
                              f"must be ≥ world.n_objects={world.n_objects}")
        x0, x1 = pair("world.region_x", world.region_x)
        y0, y1 = pair("world.region_y", world.region_y)
        r0, r1 = pair("world.goal_r", world.goal_r)
        pair("world.goal_theta_deg", world.goal_theta_deg)
        if world.goal_mode not in ("uniform", "grid"):
            raise ConfigError("world.goal_mode", world.goal_mode, "choose 'uniform' or 'grid'")
        if world.goal_mode == "grid":
            grid = [list(g) for g in world.goal_grid]
            if not grid or any(
                len(g) != 2 or not all(isinstance(v, int | float) and math.isfinite(v)
                                       for v in g) for g in grid
            ):
                raise ConfigError("world.goal_grid", grid,
                                  "needs one or more [r, theta_deg] pairs of finite numbers")
        arm = world.arm.build()
        if r0 <= 0:
            raise ConfigError("world.goal_r", list(world.goal_r), "radii must be positive")
        if r1 > arm.reach - 1e-6:
            raise ConfigError(
                "world.goal_r", list(world.goal_r),
                f"goals up to {r1} m are outside the arm's reach of {arm.reach:.3f} m",
            )
        if world.goal_mode == "grid":
            for g in world.goal_grid:
                if not 0 < g[0] < arm.reach - 1e-6:
                    raise ConfigError(
                        "world.goal_grid", [list(x) for x in world.goal_grid],
                        f"goal radius {g[0]} m is not inside the arm's reach of "
                        f"{arm.reach:.3f} m",
                    )
        # Densest packing of discs of diameter s in the region (hexagonal, ~0.9069) bounds
        # how many obstacle centres can be s apart; past that, placement cannot succeed.
        s = world.spacing_radii * world.obstacle_radius
        capacity = 0.9069 * (x1 - x0 + s) * (y1 - y0 + s) / (math.pi * (s / 2) ** 2)
        if world.n_objects > capacity:
            raise ConfigError(
                "world.n_objects", world.n_objects,
                f"at most about {int(capacity)} obstacles of spacing {s} m fit in "
                f"x∈{world.region_x}, y∈{world.region_y}",
            )
        return arm

    def obstacle_count(self, world: WorldParams) -> int:
        return world.n_objects

    def label(self, world: WorldParams) -> str:
        return "planar"

    def cell_label(self, world: WorldParams) -> str:
        return f"{world.n_objects} obj{' movable' if world.movable else ''}"

    def place(self, world: WorldParams) -> str:
        return f"{world.n_objects} objects{' movable' if world.movable else ''}"

    def layout(self, world: WorldParams, arm: PlanarArm, seed: int, goal_index: int) -> Layout:
        return make_layout(world, arm, seed, goal_index)

    def build(self, world: WorldParams, arm: PlanarArm, layout: Layout) -> BuiltTrial:
        return build_planar_trial(world, arm, layout)

    def picture(self, path: Path, built: BuiltTrial, rec: TrialRecord, *, world: WorldParams,
                task: TaskParams, arm: PlanarArm, layout: Layout, title: str,
                layout_seed: int) -> None:
        """Start and final pose, path and the largest tick's contact forces (from the
        record: ``log=True``)."""
        from worlds.planar.picture import save_trial_picture  # matplotlib, when drawn
        from worlds.planar.taxels import TaxelSkin

        save_trial_picture(path, arm, layout, rec, q0=world.arm.q0,
                           skin=TaxelSkin.build(arm, world.taxel_spacing),
                           title=f"{title} (layout seed {layout_seed})",
                           success_radius=task.success_radius)

    def animation(self, world: WorldParams, arm: PlanarArm, every: int) -> Any:
        """The probe that records a frame every ``every`` ticks
        (:class:`worlds.planar.animation.FrameRecorder`: ``.frames``, ``.every``)."""
        from worlds.planar.animation import FrameRecorder  # matplotlib, when animated

        return FrameRecorder(np.asarray(arm.link_lengths, float), every)

    def save_animation(self, path: Path, recorder: Any, *, layout: Layout, rec: TrialRecord,
                       task: TaskParams, title: str, rate: float | None,
                       fps: float) -> None:
        from worlds.planar.animation import save_animation

        save_animation(path, recorder, goal=np.asarray(layout.goal),
                       success_radius=task.success_radius, obstacle_radius=layout.radius,
                       f_threshold=task.f_threshold, outcome=rec.outcome,
                       duration=rec.duration, title=title, rate=rate, fps=fps)


#: The planar world kind.
PLANAR = PlanarKind()
