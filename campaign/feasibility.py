"""The geometric feasibility reference (worlds/planar/feasibility.py) for a campaign's layouts.

``clutter-feasibility store.path=results/paper`` answers every trial of a store: for each
distinct layout among its trials (world parameters, layout seed, success radius) one
joint-grid search answers every goal its trials use, and one row per trial goes into the
dataset's ``feasibility/`` table (docs/dataset.md). Trials already answered are skipped,
so rerunning after a campaign grew answers only the new ones; ``clutter-report`` then shows
the feasible share beside every success rate.

:func:`feasibility_for_campaign` answers layouts of a campaign that need not have run
(benchmarks/bench_feasibility.py): layouts are made exactly as the trials make them
(``campaign.identity.layout_seed`` and ``worlds.planar.clutter.make_layout``): in grid goal mode
layout ``l`` carries trials ``l·g .. l·g + g − 1`` (goal ``i % g``, see campaign/cell.py).
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import hydra
import numpy as np
from hydra.core.config_store import ConfigStore
from hydra.utils import to_absolute_path
from joblib import Parallel, delayed
from omegaconf import MISSING, DictConfig, OmegaConf
from tqdm.auto import tqdm

from campaign.identity import layout_seed
from campaign.markers import owner_tag, watch_parent
from campaign.store import ResultStore
from clutterbench import dataset
from clutterbench.dataset import FeasibilityRow
from clutterbench.entry import BUSY, exit_on_error, refuse_old_flags, run_hydra_app
from clutterbench.errors import ConfigError, DatasetError
from clutterbench.keys import check_known_keys
from worlds.params import WorldParams
from worlds.planar.clutter import grid_goals, make_layout
from worlds.planar.feasibility import (
    METHOD,
    FeasibilityResult,
    check_feasibility_goals,
    layout_feasibility,
)
from worlds.registry import require

__all__ = ["TrialFeasibility", "feasibility_for_campaign", "feasible_share",
           "LayoutProblem", "solve_layout", "answer_store", "Answered", "main"]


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

    Raises:
        ConfigError: a world kind the joint-grid search does not run on (the registry's
            refusal), or a bad value.
    """
    arm = require(world, PROG).validate(world)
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


@dataclass(frozen=True)
class LayoutProblem:
    """One layout and the trials that use it: their keys and goal indices."""

    world_json: str
    layout_seed: int
    success_radius: float
    keys: tuple[str, ...]
    goal_indices: tuple[int, ...]


def _world(world_json: str) -> WorldParams:
    """The world parameters a trial stored, as the dataclass (nested arm included)."""
    return WorldParams.from_identity(json.loads(world_json))


def solve_layout(problem: LayoutProblem, resolution_deg: float) -> list[FeasibilityRow]:
    """The rows of one layout's trials."""
    world = _world(problem.world_json)
    arm = require(world, PROG).validate(world)
    layout = make_layout(world, arm, problem.layout_seed, 0)
    goals = (grid_goals(world)[list(problem.goal_indices)] if world.goal_mode == "grid"
             else np.repeat(layout.goal[None], len(problem.keys), axis=0))
    # Movable obstacles can be pushed aside: like the original lab's planner, ignore them.
    centers = np.zeros((0, 2)) if world.movable else layout.centers
    results = check_feasibility_goals(arm, world.arm.q0, centers, world.obstacle_radius, goals,
                                      problem.success_radius, resolution_deg=resolution_deg,
                                      with_path=False)
    return [FeasibilityRow(trial_key=k, feasible=r.feasible, method=r.method,
                           resolution_deg=r.resolution_deg, seconds=r.seconds)
            for k, r in zip(problem.keys, results, strict=True)]


def _problems(root: Path) -> tuple[list[LayoutProblem], int]:
    """The layouts whose trials have no answer yet, and how many trials already have one."""
    trials = dataset.read_trials(root, ["trial_key", "world_params", "task_params",
                                        "layout_seed", "goal_index", "outcome"]).to_pandas()
    done: set[str] = set()
    answered = dataset.read_parts(root, dataset.FEASIBILITY, ["trial_key"])
    if answered is not None:
        done.update(answered.column(0).to_pylist())
    todo = trials[~trials["trial_key"].isin(done)].drop_duplicates("trial_key")
    todo = todo.assign(success_radius=[float(json.loads(t)["success_radius"])
                                       for t in todo["task_params"]])
    problems = [
        LayoutProblem(w, int(seed), float(r), tuple(g["trial_key"]),
                      tuple(int(i) for i in g["goal_index"]))
        for (w, seed, r), g in todo.groupby(["world_params", "layout_seed", "success_radius"],
                                            sort=True)
    ]
    return problems, len(trials) - len(todo)


class Answered(NamedTuple):
    """What :func:`answer_store` did."""

    trials: int  # trials answered
    layouts: int  # layouts searched
    busy: int  # layouts left to another live run that claimed them


#: Layouts answered per part of the feasibility table: a kill loses at most this many.
BATCH_LAYOUTS = 8


def layout_claim(problem: LayoutProblem) -> str:
    """The claim name of one layout's search (``.claims/feasibility-<hash>``), so that
    concurrent runs on one store never search the same layout twice."""
    doc = json.dumps([problem.world_json, problem.layout_seed, problem.success_radius])
    return "feasibility-" + hashlib.sha256(doc.encode()).hexdigest()[:32]


def _solve_watched(problem: LayoutProblem, resolution_deg: float, parent: str
                   ) -> list[FeasibilityRow]:
    """:func:`solve_layout` in a worker that exits soon after its parent is gone."""
    watch_parent(parent)
    return solve_layout(problem, resolution_deg)


def answer_store(path: str | Path, resolution_deg: float = 1.5, n_jobs: int = 2,
                 progress: bool = True, batch_layouts: int = BATCH_LAYOUTS
                 ) -> Answered:
    """Answer every unanswered trial of a store; returns the trials answered, the layouts
    searched and the layouts left to a concurrent run.

    Answers are written every ``batch_layouts`` layouts (one part each), so a killed run
    keeps the finished batches and a rerun searches only the rest. Each layout is claimed
    in the store first (:meth:`campaign.store.ResultStore.claim`): layouts answered or
    being answered by a concurrent run are skipped (``busy`` says how many).

    Raises:
        DatasetError: the store has no trials.
        ConfigError: a bad resolution, or an arm the search does not handle.
    """
    if not (np.isfinite(resolution_deg) and 0 < resolution_deg <= 10):
        raise ConfigError("feasibility.resolution_deg", resolution_deg,
                          "must be in (0, 10] degrees")
    root = Path(path)
    if not dataset.list_parts(root, dataset.TRIALS):
        raise DatasetError(f"{root}: no trials to answer; store.path= must name a campaign's "
                           "store (it holds trials/)")
    problems, _ = _problems(root)
    if not problems:
        return Answered(0, 0, 0)
    first = _world(problems[0].world_json)
    require(first, PROG).validate(first)  # an unsupported kind fails before any work
    store = ResultStore(root)
    store.check_writable()
    names = {layout_claim(pr): pr for pr in problems}
    mine, busy = store.claim(names)
    # Read again: a run that answered a layout between our read and our claim has written
    # it before releasing its claim.
    fresh = {layout_claim(pr) for pr in _problems(root)[0]} if mine else set()
    store.release(mine - fresh)
    todo = [pr for name, pr in names.items() if name in mine and name in fresh]
    claimed = {layout_claim(pr) for pr in todo}
    writer = dataset.PartWriter(root)
    bar = tqdm(total=len(todo), desc="feasibility", unit="layout",
               disable=not progress or not todo)
    rows: list[FeasibilityRow] = []
    done: list[str] = []
    n_rows = 0

    def flush() -> None:
        nonlocal n_rows
        if rows:
            writer.write(dataset.FEASIBILITY, rows)
            n_rows += len(rows)
            rows.clear()
        store.release(done)
        done.clear()

    try:
        parent = owner_tag()
        batch = Parallel(n_jobs=n_jobs, return_as="generator")(
            delayed(_solve_watched)(pr, resolution_deg, parent) for pr in todo)
        for pr, out in zip(todo, batch, strict=True):
            rows.extend(out)
            done.append(layout_claim(pr))
            bar.update(1)
            if len(done) >= batch_layouts:
                flush()
        flush()
    finally:
        bar.close()
        store.release(claimed)  # after an interruption: the unanswered ones are free again
    return Answered(n_rows, len(todo), len(busy))


@dataclass
class FeasibilityOptions:
    """``feasibility.*``: the grid step on every joint [deg] and the worker processes."""

    resolution_deg: float = 1.5
    n_jobs: int = 2


@dataclass
class FeasibilityStore:
    path: str = MISSING  # the campaign's store.path


@dataclass
class FeasibilityAppConfig:
    """``clutter-feasibility``'s config (``conf/feasibility.yaml``)."""

    store: FeasibilityStore = field(default_factory=FeasibilityStore)
    feasibility: FeasibilityOptions = field(default_factory=FeasibilityOptions)


PROG = "clutter-feasibility"

#: The flags of the command before it took Hydra overrides, and what replaced each.
OLD_FLAGS = {"--store": "store.path=DIR", "--resolution": "feasibility.resolution_deg=DEG",
             "--n-jobs": "feasibility.n_jobs=N"}

ConfigStore.instance().store(name="feasibility_schema", node=FeasibilityAppConfig)


@hydra.main(version_base="1.3", config_path="pkg://conf", config_name="feasibility")
def _app(cfg: DictConfig) -> None:
    with exit_on_error(PROG, kept="the answers of the layouts finished before are stored "
                       "(one part per batch); rerun to answer the rest"):
        check_known_keys(cfg)
        if OmegaConf.is_missing(cfg.store, "path"):
            raise ConfigError("store.path", "???", "required: clutter-feasibility "
                              "store.path=<the campaign's store>")
        opts: FeasibilityOptions = OmegaConf.to_object(cfg.feasibility)  # type: ignore
        if opts.n_jobs == 0 or opts.n_jobs < -1:
            raise ConfigError("feasibility.n_jobs", opts.n_jobs, "must be ≥ 1, or -1 for all")
        store = to_absolute_path(str(cfg.store.path))
        n, layouts, busy = answer_store(store, opts.resolution_deg, opts.n_jobs)
    print(f"{PROG}: {n} trials answered from {layouts} layouts ({METHOD}, "
          f"{opts.resolution_deg:g}°) in {store}/feasibility"
          + (f"; {busy} layouts left to another live clutter-feasibility run (rerun after "
             "it ends to check)" if busy else ""))
    if busy:
        sys.exit(BUSY)


def main() -> None:
    """Console-script entry point (``clutter-feasibility``)."""
    refuse_old_flags(PROG, sys.argv[1:], OLD_FLAGS,
                     "clutter-feasibility store.path=results/paper")
    run_hydra_app(PROG, _app)


if __name__ == "__main__":
    main()
