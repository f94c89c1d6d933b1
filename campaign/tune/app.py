"""``clutter-tune`` (also ``python -m campaign.tune``): simulated annealing of dynamic MPC.

Tunes the nine parameters of docs/design.md §3 with ``scipy.optimize.dual_annealing`` (local search
off: the cost comes from simulation) over the unit cube, on a training set of environments
disjoint from every evaluation campaign, e.g.::

    clutter-tune tune.name=paper anneal.maxfun=225 task.timeout=40

Every evaluation is logged under ``output.path``; rerunning the same command continues from
the log without repeating an evaluation (a larger ``anneal.maxfun`` extends the run). At
the end it writes the Pareto front and the best parameters as ``controller=dynamic_mpc_tuned``.
"""

from __future__ import annotations

import dataclasses
import json
import shlex
import sys
from pathlib import Path
from typing import Any

import hydra
import numpy as np
import pandas as pd
import pyarrow as pa
from hydra.utils import to_absolute_path
from omegaconf import DictConfig, OmegaConf
from scipy.optimize import dual_annealing

from campaign.config import check_controller_selected, check_known_keys
from campaign.execute import backend
from campaign.kernels import compile_first
from campaign.markers import INFLIGHT, clear_dead_inflight
from campaign.tune.config import (
    EnvGroup,
    TrainingConf,
    TuneConfig,
    check_tune,
    register_tune_configs,
)
from campaign.tune.log import EvaluationLog, TuneBusyError, run_lock
from campaign.tune.objective import Objective, setting_key, training_trials
from campaign.tune.report import markdown, tuned_config_text, write_pareto, write_text_atomic
from campaign.tune.schedule import original_annealing
from campaign.tune.space import SearchSpace
from clutterbench import dataset
from clutterbench.entry import BUSY, exit_on_error, refuse, run_hydra_app
from clutterbench.errors import ConfigError
from controllers.dynamic_mpc import DynamicMPCParams
from controllers.params import MODEL_GAINS
from controllers.registry import make_controller
from worlds.params import WorldParams
from worlds.registry import WorldKind, require, world_kind

__all__ = ["TuneResult", "main", "run", "command_line"]

register_tune_configs()


def command_line() -> str:
    """The command that started this process, for the tuned config's header."""
    prog = "python -m campaign.tune" if sys.argv[0].endswith("__main__.py") else "clutter-tune"
    return " ".join([prog, *map(shlex.quote, sys.argv[1:])])


def _header(c: TuneConfig, command: str, best: dict[str, Any], start: dict[str, Any] | None,
            space: SearchSpace, n_evals: int, n_workers: int,
            tuned: dict[str, Any] | None = None) -> list[str]:
    """The tuned config's comment header; ``tuned``: the evaluation written (the
    validation's choice; None: ``best``, the lowest training cost)."""
    tuned = best if tuned is None else tuned
    groups = _envs(c.training.groups, c.world)
    thr = _thresholds(c.training.thresholds)
    w = c.cost

    def line(tag: str, r: dict[str, Any]) -> str:
        return (f"{tag}: evaluation {int(r['eval_index'])}, cost {r['cost_total']:.1f} = "
                f"time {r['cost_time']:.1f} + force samples {r['cost_force_samples']:.1f} + "
                f"max force {r['cost_max_force']:.1f} + failures {r['cost_failure']:.0f}; "
                f"{int(r['n_success'])}/{int(r['n_trials'])} reached the goal" +
                (f", mean time {r['mean_time_to_complete']:.2f} s"
                 if np.isfinite(r["mean_time_to_complete"]) else ""))

    out = [
        "Dynamic MPC tuned by simulated annealing (campaign/tune); written by clutter-tune, "
        "do not edit: rerun the tuner.",
        f"command: {command}",
        (f"budget: anneal.maxfun={c.anneal.maxfun} (dual_annealing, no local search, seed "
         f"{c.anneal.seed}, initial_temp {c.anneal.initial_temp}); "
         if c.anneal.method == "dual_annealing" else
         f"budget: {c.anneal.schedule().budget} (anneal.method=original: the lab's schedule, "
         f"{c.anneal.cycles} cycles × {c.anneal.moves} moves, acceptance {c.anneal.p_start:g} "
         f"→ {c.anneal.p_end:g}, moves ±{100 * c.anneal.step:g} % of each range, seed "
         f"{c.anneal.seed}); ")
        + f"{n_evals} evaluations "
        f"logged in {c.output.path}; {n_workers} workers",
        f"training set: {groups} (seed {c.training.seed}, 'tune/' seed namespace) at "
        f"{thr} N = {int(best['n_trials'])} trials per evaluation, task.timeout "
        f"{c.task.timeout:g} s",
        f"cost per trial: {w.time:g}·duration + {w.force_sample:g}·#(f ≥ f_thr) + "
        f"{w.max_force:g}·max(0, f_max − f_thr) + {w.failure:g}·(goal not reached)",
        line("best", best),
    ]
    if start is not None:
        out.append(line("start (x0)", start))
    out.append(f"searched (value: start → tuned = evaluation {int(tuned['eval_index'])}, "
               "range, scale):")
    for d in space.dims:
        out.append(f"  {d.name}: {d.x0:g} → {tuned[d.name]:g}, [{d.lo:g}, {d.hi:g}], "
                   f"{'log' if d.log else 'linear'}")
    return out


def validate(c: TuneConfig, space: SearchSpace, evals: pd.DataFrame, front: pd.DataFrame,
             start: dict[str, Any] | None, out: Path, inflight: Path) -> pd.DataFrame:
    """Run the candidates on the validation environments; one row per candidate.

    Candidates: the ``validation.candidates`` evaluations of lowest training cost (without
    errors), the Pareto front and x0, in that order without repeats. Validation runs are
    logged (``<out>/validation/evaluations``) and replayed like training evaluations.
    Columns: ``eval_index``, the training cost and successes, the validation cost, its
    successes, mean time to complete, force cost per trial, the largest force over its
    trials [N] and ``chosen`` (the lowest validation cost). Also written as
    ``validation.csv`` and ``validation.md``.
    """
    v = c.validation
    trials = training_trials(TrainingConf(seed=v.seed, groups=v.groups,
                                          thresholds=list(v.thresholds), also_used_at=[]),
                             c.world.goals_per_layout)
    vlog = EvaluationLog(out / "validation",
                         setting_key(c.world, c.task, trials, c.cost, space.base), space.names,
                         metadata={"validation_of": str(out)})
    obj = Objective(space, trials, c.world, c.task, c.cost, vlog,
                    campaign=f"tune/{c.tune.name}/validation", inflight=inflight,
                    energy_scale=1.0, progress=c.tune.progress)
    ok = evals[evals["n_errors"] == 0]
    picks = [*ok.nsmallest(v.candidates, "cost_total")["eval_index"],
             *front["eval_index"], *([start["eval_index"]] if start else [])]
    picks = list(dict.fromkeys(int(i) for i in picks))
    if c.tune.progress:
        print(f"clutter-tune: validating {len(picks)} candidates on {len(trials)} trials each "
              f"(seed {v.seed}, thresholds {_thresholds(v.thresholds)} N)", flush=True)
    rows = []
    for idx in picks:
        r = evals.loc[evals["eval_index"] == idx].iloc[0]
        u = np.asarray(r["unit"], dtype=float)
        obj.label = f"validation of training eval {idx}"
        obj(u)
        rec = obj.memo[obj.eval_key(space.params(space.values(u)))]
        forces = [t["max_force"] for t in json.loads(rec["trials_json"])
                  if t["max_force"] is not None]
        rows.append({
            "eval_index": idx, "train_cost": float(r["cost_total"]),
            "train_success": f"{int(r['n_success'])}/{int(r['n_trials'])}",
            "val_cost": float(rec["cost_total"]),
            "val_success": f"{int(rec['n_success'])}/{int(rec['n_trials'])}",
            "val_mean_time": float(rec["mean_time_to_complete"]),
            "val_force_cost": float(rec["force_cost"]),
            "val_max_force": max(forces, default=float("nan")),
            "x0": bool(start is not None and idx == int(start["eval_index"])),
        })
    table = pd.DataFrame(rows)
    table["chosen"] = table.index == table["val_cost"].idxmin()
    with dataset.atomic_path(out / "validation.csv") as tmp:
        table.to_csv(tmp, index=False)
    write_text_atomic(out / "validation.md", (
        f"Validation of {len(table)} candidates on {len(trials)} held-out trials each "
        f"({_envs(v.groups, c.world)}, seed {v.seed}, at {_thresholds(v.thresholds)} N). The "
        f"chosen point has the lowest validation cost.\n\n" + markdown(table)))
    return table


def _validation_lines(c: TuneConfig, table: pd.DataFrame, chosen: dict[str, Any]) -> list[str]:
    row = table.loc[table["chosen"]].iloc[0]
    v = c.validation
    return [f"chosen: evaluation {int(chosen['eval_index'])}, the lowest validation cost of "
            f"{len(table)} candidates ({row['val_cost']:.1f}; {row['val_success']} reached the "
            f"goal, largest force {row['val_max_force']:.1f} N) on {_envs(v.groups, c.world)} "
            f"(seed {v.seed}) at {_thresholds(v.thresholds)} N; the table is validation.md "
            f"beside the evaluation log"]


def world_references(params: DictConfig, exclude: list[str]) -> dict[str, str]:
    """The base controller's parameters that are references into the world
    (``${world.arm.tau_max}``), as written, but those in ``exclude`` (the searched)."""
    raw = OmegaConf.to_container(params, resolve=False)
    assert isinstance(raw, dict)
    return {str(k): v for k, v in raw.items()
            if isinstance(v, str) and v.startswith("${world.") and k not in exclude}


def resolve_groups(key: str, groups: list[EnvGroup], world: WorldParams, kind: WorldKind
                   ) -> None:
    """Give every group its obstacle count, in place: a planar group without one takes
    ``world.n_objects``; in a world whose obstacles are not counted by ``world.n_objects``
    (its kind leaves the key out of the trials' identity: a 3-D world, where
    ``world.space`` holds them) every group has the world's own count, and a group that
    names another is refused (it would relabel the same layouts, not change them).

    Raises:
        ConfigError: ``<key>.<i>.n_objects`` in such a world.
    """
    counted = "n_objects" not in kind.omits
    own = world.n_objects if counted else kind.obstacle_count(world)
    for i, g in enumerate(groups):
        if g.n_objects is None:
            g.n_objects = own
        elif not counted:
            raise ConfigError(f"{key}.{i}.n_objects", g.n_objects,
                              f"this world's obstacles are world.space's ({own} "
                              f"{kind.noun}); leave n_objects out of the group "
                              "(clutter-tune +preset=tune_foliage sets a 3-D training set)")


def _envs(groups: Any, world: WorldParams) -> str:
    noun = world_kind(world).noun
    return " + ".join(f"{g.environments} × {g.n_objects} {noun}" for g in groups)


def _thresholds(values: Any) -> str:
    return ", ".join(f"{f:g}" for f in values)


@dataclasses.dataclass
class TuneResult:
    """What a tuning run did and wrote (:func:`run`).

    Attributes:
        calls: objective calls; simulated: of them, evaluations simulated; replayed: of
            them, answered from the evaluation log; trials_run: trials simulated.
        evaluations: evaluations in the log after the run.
        best: the lowest-cost evaluation (a log row); start: the x0 evaluation's row, None
            when the log has none; chosen: the evaluation written as the tuned config (the
            validation's pick when there is one, else ``best``).
        front: the Pareto front (success rate against cost) of the log.
        validation: the validation table, None without ``validation.candidates``.
        tuned_config: the tuned controller config written; output: the output folder.
        message: the annealer's closing message.
    """

    calls: int
    simulated: int
    replayed: int
    trials_run: int
    evaluations: int
    best: dict[str, Any]
    start: dict[str, Any] | None
    chosen: dict[str, Any]
    front: pd.DataFrame
    validation: pd.DataFrame | None
    tuned_config: Path
    output: Path
    message: list[str]


def run(cfg: DictConfig, command: str | None = None) -> TuneResult:
    """Tune; returns counts, the best evaluation, the Pareto front and the paths written.

    Raises:
        ConfigError: naming the first bad key; nothing has been run or written.
    """
    check_known_keys(cfg)
    check_controller_selected(cfg)
    c: TuneConfig = OmegaConf.to_object(cfg)  # type: ignore[assignment]
    check_tune(c)
    c.task.validate()
    kind = require(c.world, "clutter-tune")  # a kind the tuner does not run on, before any work
    resolve_groups("training.groups", c.training.groups, c.world, kind)
    if c.validation.candidates:
        resolve_groups("validation.groups", c.validation.groups, c.world, kind)
    groups = [*c.training.groups, *(c.validation.groups if c.validation.candidates else [])]
    for n in dict.fromkeys(g.count() for g in groups):  # each count once (a 3-D world: one)
        dataclasses.replace(c.world, n_objects=n).validate()
    space = SearchSpace(c.space, c.controller.param_values(),
                        [*c.training.thresholds, *c.training.also_used_at,
                         *(c.validation.thresholds if c.validation.candidates else [])])
    # Built once here so that gains other than the simulated arm's (controller.params.Kp
    # against world.arm.Kp) are refused before any evaluation runs.
    arm = c.world.validate()
    make_controller("dynamic_mpc", space.base, arm, c.training.thresholds[0],
                    c.world.control_dt)
    trials = training_trials(c.training, c.world.goals_per_layout)
    out = Path(to_absolute_path(c.output.path))
    with run_lock(out, c.tune.name):  # one tuner per output folder at a time
        meta = {"config": OmegaConf.to_container(cfg, resolve=True)}
        log = EvaluationLog(out, setting_key(c.world, c.task, trials, c.cost, space.base),
                            space.names, metadata=meta)
        inflight = out / INFLIGHT
        clear_dead_inflight(inflight)
        objective = Objective(space, trials, c.world, c.task, c.cost, log,
                              campaign=f"tune/{c.tune.name}", inflight=inflight,
                              energy_scale=c.anneal.energy_scale, progress=c.tune.progress)
        a = c.anneal
        compile_first(arm, "clutter-tune")
        with backend(c.executor) as n_workers:
            if c.tune.progress:
                budget = a.maxfun if a.method == "dual_annealing" else a.schedule().budget
                print(f"clutter-tune: {len(trials)} trials per evaluation, {a.method}, budget "
                      f"{budget} evaluations, {n_workers} workers, {len(log.frame)} already "
                      f"logged in {out}", flush=True)
            if a.method == "original":
                result = original_annealing(objective, space.x0_unit(), a.schedule(), seed=a.seed)
            else:
                result = dual_annealing(objective, space.bounds, maxfun=a.maxfun, seed=a.seed,
                                        x0=space.x0_unit(), no_local_search=True,
                                        initial_temp=a.initial_temp, visit=a.visit,
                                        accept=a.accept, restart_temp_ratio=a.restart_temp_ratio)
        evals = log.frame
        best = evals.loc[evals["cost_total"].astype(float).idxmin()].to_dict()
        x0_key = objective.eval_key(space.params(space.values(space.x0_unit())))
        start_rows = evals[evals["eval_key"] == x0_key]
        start = start_rows.iloc[0].to_dict() if len(start_rows) else None
        front = write_pareto(evals, space.names, c.output.success_tolerance,
                             int(best["eval_index"]), out)
        dataset.write_parquet(pa.Table.from_pandas(evals, preserve_index=False),
                              out / "evaluations.parquet")
        chosen, validation = best, None
        if c.validation.candidates:
            with backend(c.executor):
                validation = validate(c, space, evals, front, start, out, inflight)
            pick = validation.loc[validation["chosen"]].iloc[0]
            chosen = evals.loc[evals["eval_index"] == pick["eval_index"]].iloc[0].to_dict()
        stored = json.loads(chosen["params_json"])
        params = {f.name: stored[f.name] for f in dataclasses.fields(DynamicMPCParams)}
        # The modelled gains are the arm's: refer to world.arm, as conf/controller/dynamic_mpc.yaml
        # does (the values tuned with are in the evaluation log); so is every unsearched
        # parameter the base config takes from the world (dynamic_mpc_darci's τ_max), so that
        # the tuned config fits the arm it is run with, as its base did.
        params |= {g: f"${{world.arm.{g}}}" for g in MODEL_GAINS} | world_references(
            cfg.controller.params, exclude=space.names)
        header = _header(c, command or command_line(), best, start, space, len(evals), n_workers,
                         chosen)
        if validation is not None:
            header += _validation_lines(c, validation, chosen)
        text = tuned_config_text(c.output.tuned_name, params, header)
        dest = (Path(to_absolute_path(c.output.tuned_config)) if c.output.tuned_config
                else out / "conf" / "controller" / f"{c.output.tuned_name}.yaml")
        write_text_atomic(dest, text)
        if dest != out / f"{c.output.tuned_name}.yaml":
            write_text_atomic(out / f"{c.output.tuned_name}.yaml", text)
        report = TuneResult(
            calls=objective.calls, simulated=objective.simulated,
            replayed=objective.replayed, trials_run=objective.trials_run,
            evaluations=len(evals), best=best, start=start, front=front, chosen=chosen,
            validation=validation, tuned_config=dest, output=out,
            message=list(result.message))
        if c.tune.progress:
            print(f"clutter-tune: {objective.calls} calls ({objective.simulated} simulated, "
                  f"{objective.replayed} from the log); best evaluation {int(best['eval_index'])} "
                  f"cost {best['cost_total']:.1f}" + (f" (start {start['cost_total']:.1f})"
                                                       if start else "")
                  + f", {int(best['n_success'])}/{int(best['n_trials'])} successes; Pareto front "
                  f"of {len(front)} in {out / 'pareto.md'}; "
                  + (f"chosen by validation: evaluation {int(chosen['eval_index'])} "
                     f"({out / 'validation.md'}); " if validation is not None else "")
                  + f"tuned config {dest}", flush=True)
        return report


@hydra.main(version_base="1.3", config_path="../../conf", config_name="tune")
def _hydra_main(cfg: DictConfig) -> None:
    with exit_on_error("clutter-tune"):
        try:
            run(cfg)
        except TuneBusyError as err:  # not a bad value: the work is another process's
            refuse("clutter-tune", err, BUSY)


def main() -> None:
    """Console entry point (``clutter-tune``)."""
    run_hydra_app("clutter-tune", _hydra_main)

