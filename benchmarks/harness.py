"""The benchmarks' trials, built as a campaign builds them.

A benchmark's trial is a campaign trial: :func:`bench_spec` makes its spec as a cell plans
it (:func:`campaign.cell.trial_spec`: layout seed and goal from the campaign seed and the
trial index, every controller parameter filled), and :func:`run_bench_trial` builds it with
:func:`campaign.worker.build_trial` and runs it in its world kind with
:func:`campaign.worker.run_built_trial`, so no benchmark picks a planar or a spatial trial
by hand, and a benchmarked trial is the trial a campaign stores. (The flags they share are
``benchmarks/flags.py``'s.)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from importlib import resources
from typing import Any

from omegaconf import OmegaConf

from campaign.cell import trial_spec
from campaign.config import CampaignConf
from campaign.worker import TrialSpec, build_trial, run_built_trial
from controllers.base import Controller
from controllers.registry import make_params
from worlds.params import TaskParams, WorldParams
from worlds.record import TrialRecord
from worlds.trial import TickProbe

__all__ = ["PAPER_WORLD", "PAPER_TASK", "paper_rules", "bench_spec", "run_bench_trial"]


def paper_rules() -> tuple[dict[str, Any], dict[str, Any]]:
    """The world and task keys that ``+preset=paper`` sets, read from the preset itself
    (conf/preset/paper.yaml); the keys it sweeps (objects, threshold) are the caller's."""
    preset = OmegaConf.load(str(resources.files("conf") / "preset" / "paper.yaml"))
    world = OmegaConf.to_container(preset.world)
    task = OmegaConf.to_container(preset.task)
    assert isinstance(world, dict) and isinstance(task, dict)
    return {str(k): v for k, v in world.items()}, {str(k): v for k, v in task.items()}


#: The paper preset's world and task rules, one copy: the preset's.
PAPER_WORLD, PAPER_TASK = paper_rules()


def bench_spec(world: WorldParams, task: TaskParams, controller: str, index: int, *,
               seed: int = 0, params: dict[str, Any] | None = None, kind: str | None = None,
               log: bool = False, layout_seed: int | None = None) -> TrialSpec:
    """Trial ``index`` of the cell (``world``, ``task``, controller ``controller`` of
    ``kind``, default the same, with ``params`` over its defaults) of a campaign of seed
    ``seed``, as the campaign plans it; ``log`` keeps the per-tick log, ``layout_seed``
    replaces the campaign's layout seed (a benchmark that has always timed raw seeds)."""
    kind = kind or controller
    full = dataclasses.asdict(make_params(kind, params or {}))
    spec = trial_spec(CampaignConf(name="bench", seed=seed), world, task, controller, kind,
                      full, index, trajectories=log)
    return spec if layout_seed is None else dataclasses.replace(spec, layout_seed=layout_seed)


def run_bench_trial(spec: TrialSpec, *, wrap: Callable[[Controller], Controller] | None = None,
                    probe: TickProbe | None = None) -> TrialRecord:
    """Build the spec's trial as a campaign worker does and run it in this process; ``wrap``
    replaces the controller built (e.g. :class:`controllers.perturbed.Perturbed`),
    ``probe`` is called at every tick."""
    arm, layout, controller = build_trial(spec)
    if wrap is not None:
        controller = wrap(controller)
    return run_built_trial(spec, arm, layout, controller, probe=probe)
