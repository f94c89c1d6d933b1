"""The training set and the memoised cost function the annealer minimises.

One *evaluation* runs every training trial with one parameter vector (in parallel, through
:func:`campaign.execute.execute` under the configured joblib backend, so a Dask cluster
speeds tuning up too) and sums the trial costs. Evaluations are keyed by a hash of the
training setting and the full controller parameters: a key already in the
:class:`~campaign.tune.log.EvaluationLog` is answered from the log without simulating.
``dual_annealing`` with the same seed proposes the same points in the same order, so a
killed tuner rerun with the same command replays its evaluations instantly and continues.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from campaign.execute import execute
from campaign.identity import (
    canonical_json,
    evaluation_key,
    identity_json,
    training_seed,
    trial_key,
    tuning_setting_key,
)
from campaign.markers import owner_tag
from campaign.tune.config import CostConf, TrainingConf
from campaign.tune.cost import TrialCost, summarise, trial_cost
from campaign.tune.log import EvaluationLog
from campaign.tune.space import SearchSpace
from campaign.worker import TrialResult, TrialSpec
from worlds.params import TaskParams, WorldParams

__all__ = ["TrainingTrial", "training_trials", "setting_key", "Objective"]


@dataclass(frozen=True)
class TrainingTrial:
    """One trial of every evaluation: environment ``env`` of its group, at one threshold."""

    n_objects: int
    env: int
    layout_seed: int
    f_threshold: float  # [N]
    goal_index: int = 0  # grid goal of the layout (world.goal_mode=grid), else 0


def training_trials(training: TrainingConf, goals_per_layout: int = 1) -> list[TrainingTrial]:
    """Every group's environments at every threshold (paper: 15 × 2 = 30 trials).

    With grid goals (``goals_per_layout`` > 1) environment e reaches grid goal
    e mod goals_per_layout, so the training goals spread over the evaluation's goals.
    """
    return [TrainingTrial(g.count(), e, training_seed(training.seed, g.count(), e), float(f),
                          e % goals_per_layout)
            for g in training.groups for e in range(g.environments)
            for f in training.thresholds]


def setting_key(world: WorldParams, task: TaskParams, trials: Sequence[TrainingTrial],
                cost: CostConf, base: dict[str, Any]) -> str:
    """Hash of everything that makes two evaluations' costs comparable
    (:func:`campaign.identity.tuning_setting_key`: with the testbed revision)."""
    return tuning_setting_key(world, task, cost, base, trials)


def _num(x: Any) -> float | None:
    """A float for JSON (None for NaN, which strict JSON readers refuse)."""
    return float(x) if x is not None and np.isfinite(x) else None


class Objective:
    """``f(u)``: the training cost at unit point u, divided by the energy scale.

    Counters: ``calls`` (every call), ``replayed`` (answered from the log), ``simulated``
    (evaluations run), ``trials_run`` (trials simulated).
    """

    def __init__(self, space: SearchSpace, trials: Sequence[TrainingTrial], world: WorldParams,
                 task: TaskParams, cost: CostConf, log: EvaluationLog, *, campaign: str,
                 inflight: Path, energy_scale: float | None = None,
                 progress: bool = True) -> None:
        self.space, self.trials, self.world, self.task = space, list(trials), world, task
        self.cost, self.log, self.campaign, self.inflight = cost, log, campaign, inflight
        self.energy_scale, self.progress = energy_scale, progress
        self.memo = log.memo()
        self.calls = self.replayed = self.simulated = self.trials_run = 0
        # eval_key -> its place among the distinct evaluations this run asked for: the
        # index a first run gave it, so one run again (its file lost) keeps its index.
        self.order: dict[str, int] = {}
        self.best: dict[str, Any] | None = None
        self.parent = owner_tag()
        # What the progress line calls the next evaluation; None: "eval <its index>".
        # The validation names its candidates by their training evaluation instead.
        self.label: str | None = None

    def eval_key(self, params: dict[str, Any]) -> str:
        return evaluation_key(self.log.setting_key, params)

    def __call__(self, u: np.ndarray) -> float:
        self.calls += 1
        values = self.space.values(u)
        params = self.space.params(values)
        key = self.eval_key(params)
        self.order.setdefault(key, len(self.order))
        rec = self.memo.get(key)
        if rec is None:
            rec = self._evaluate(np.asarray(u, float), values, params, key)
            self.memo[key] = rec
            self.simulated += 1
            tag = "ran"
        else:
            self.replayed += 1
            tag = "log"
        if self.best is None or rec["cost_total"] < self.best["cost_total"]:
            self.best = rec
        if self.energy_scale is None:  # the first call is x0: its cost sets the scale
            self.energy_scale = max(float(rec["cost_total"]), 1e-9)
        if self.progress:
            name = self.label or f"eval {rec['eval_index']:4d}"
            print(f"{name} [{tag}] cost {rec['cost_total']:11.1f} "
                  f"(best {self.best['cost_total']:.1f}), success {rec['n_success']}/"
                  f"{rec['n_trials']}, {rec['wall_time']:.0f} s", flush=True)
        return float(rec["cost_total"]) / self.energy_scale

    # ------------------------------------------------------------------ one evaluation
    def specs(self, params: dict[str, Any], key: str) -> list[TrialSpec]:
        out = []
        for i, t in enumerate(self.trials):
            world = dataclasses.replace(self.world, n_objects=t.n_objects)
            task = dataclasses.replace(self.task, f_threshold=t.f_threshold)
            ident = identity_json(world, task, params)
            out.append(TrialSpec(
                key=trial_key({"tune_eval": key, "trial": i, "layout_seed": t.layout_seed,
                               "goal_index": t.goal_index, "f_threshold": t.f_threshold}),
                campaign=self.campaign, trial_index=t.env, layout_seed=t.layout_seed,
                world=world, task=task, controller="dynamic_mpc_tuning",
                controller_kind="dynamic_mpc", controller_params=params, identity_json=ident,
                inflight_dir=str(self.inflight), goal_index=t.goal_index,
                parent=self.parent,  # workers exit soon after this tuner is gone
            ))
        return out

    def _evaluate(self, u: np.ndarray, values: dict[str, float], params: dict[str, Any],
                  key: str) -> dict[str, Any]:
        t0 = time.perf_counter()
        specs = self.specs(params, key)
        results: dict[str, TrialResult] = {}
        execute(specs, lambda r: results.__setitem__(r.row["trial_key"], r), self.inflight)
        self.trials_run += len(specs)
        costs: list[TrialCost] = []
        details = []
        for spec, t in zip(specs, self.trials, strict=True):
            res = results[spec.key]
            c = trial_cost(res.row, res.forces.force, t.f_threshold, self.task.timeout,
                           self.cost)
            costs.append(c)
            details.append({**dataclasses.asdict(t), "outcome": res.row["outcome"],
                            "duration": c.duration, "max_force": _num(res.row["max_force"]),
                            "n_over": c.n_over, "cost": c.total,
                            "error": (res.row["error"] or "")[:500] or None})
        index = self.log.index_of(key)  # an errored evaluation run again keeps its index
        if index is None:  # new, or its file was lost: its place in the search, if free
            place = self.order.get(key)
            index = (place if place is not None and not self.log.has_index(place)
                     else self.log.next_index())
        rec = {
            "eval_index": index,
            "eval_key": key, "setting_key": self.log.setting_key, **values,
            "unit": [float(x) for x in u], "params_json": canonical_json(params),
            **summarise(costs),
            "outcomes": [d["outcome"] for d in details],
            "trials_json": json.dumps(details, default=float),
            "wall_time": time.perf_counter() - t0,
            "finished_at": datetime.now(UTC).isoformat(timespec="seconds"),
        }
        self.log.write(rec)
        return rec
