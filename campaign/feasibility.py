"""The geometric feasibility reference (worlds/feasibility.py) for a campaign's own layouts.

Layouts are made exactly as the trials make them (``campaign.identity.layout_seed`` and
``worlds.clutter.make_layout``): in grid goal mode layout ``l`` carries trials
``l·g .. l·g + g − 1`` (goal ``i % g``, see campaign/cell.py) and all its goals are
answered by one shared search; in uniform mode trial ``l`` is layout ``l``.
Not stored in the dataset (yet): this returns plain records.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from campaign.identity import layout_seed
from worlds.clutter import grid_goals, make_layout
from worlds.feasibility import FeasibilityResult, layout_feasibility
from worlds.params import WorldParams

__all__ = ["TrialFeasibility", "feasibility_for_campaign"]


@dataclass(frozen=True)
class TrialFeasibility:
    """The feasibility of one trial's problem (layout and goal)."""

    trial_index: int
    layout_index: int
    layout_seed: int
    goal_index: int
    result: FeasibilityResult


def feasibility_for_campaign(
    world: WorldParams,
    success_radius: float,
    campaign_seed: int,
    n_layouts: int,
    first_layout: int = 0,
    *,
    resolution_deg: float = 1.5,
    with_path: bool = False,
) -> list[TrialFeasibility]:
    """Feasibility of every trial on layouts ``first_layout .. first_layout + n_layouts − 1``
    of a campaign (seed ``campaign_seed``, density ``world.n_objects``).

    Returns:
        one record per trial, in trial order (``world.goals_per_layout`` per layout).
    """
    arm = world.validate()
    per_layout = world.goals_per_layout
    goals = grid_goals(world) if world.goal_mode == "grid" else None
    out = []
    for layout_index in range(first_layout, first_layout + n_layouts):
        seed = layout_seed(campaign_seed, world.n_objects, layout_index)
        layout = make_layout(world, arm, seed, 0)
        # Grid mode: the obstacles do not depend on the goal index, so one search answers
        # every goal of the layout.
        results = layout_feasibility(arm, world.arm.q0, layout, success_radius,
                                     goals=goals, resolution_deg=resolution_deg,
                                     with_path=with_path)
        for goal_index, res in enumerate(results):
            out.append(TrialFeasibility(
                trial_index=layout_index * per_layout + goal_index, layout_index=layout_index,
                layout_seed=seed, goal_index=goal_index, result=res,
            ))
    return out


def feasible_share(records: list[TrialFeasibility]) -> float:
    """Share of the records whose problem is feasible."""
    return float(np.mean([r.result.feasible for r in records])) if records else float("nan")
