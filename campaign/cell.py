"""One cell of a campaign: a world, a task and a controller, over ``n_trials`` matched trials.

:func:`plan_cell` checks every value and derives the trials' specs before anything runs;
:func:`run_cell` skips what is already stored, runs the rest and writes it in batches.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf
from tqdm.auto import tqdm

from campaign.config import (
    CampaignConf,
    ControllerConf,
    ExecutorConf,
    StoreConf,
    check_campaign,
    check_controller_selected,
    check_known_keys,
)
from campaign.execute import backend, check_backend, execute, stop_workers
from campaign.identity import (
    CONTROLLER_REVISION,
    SCHEMA_VERSION,
    TESTBED_REVISION,
    identity_json,
    layout_seed,
    trial_key,
)
from campaign.kernels import compile_first
from campaign.markers import clear_dead_inflight, owner_tag
from campaign.signals import StoppedError, stop_on_signals
from campaign.store import ResultStore
from campaign.worker import TrialResult, TrialSpec
from controllers.registry import make_controller, make_params
from worlds.params import TaskParams, WorldParams
from worlds.record import Outcome

__all__ = ["CellPlan", "CellReport", "plan_cell", "run_cell", "trial_spec"]


@dataclass
class CellPlan:
    """A checked cell: its label, its store and the specs of all its trials."""

    label: str
    store: ResultStore
    store_conf: StoreConf
    executor: ExecutorConf
    campaign: CampaignConf
    specs: list[TrialSpec]


@dataclass
class CellReport:
    """What running a cell did."""

    label: str
    total: int
    skipped: int
    ran: int
    succeeded: int
    errors: int
    worker_deaths: int
    busy: int  # trials skipped because another live process has claimed them
    wall_time: float  # [s]
    trial_time: float  # sum of the trials' own wall times [s]
    write_time: float  # time spent writing batches [s]


def _as(cls: type, node: Any) -> Any:
    """A dataclass instance from a (structured) OmegaConf node or a plain dataclass."""
    if dataclasses.is_dataclass(node):
        return node
    return OmegaConf.to_object(node) if isinstance(node, DictConfig) else cls(**node)


def trial_spec(campaign: CampaignConf, world: WorldParams, task: TaskParams, name: str,
               kind: str, params: dict[str, Any], index: int, *,
               ident: dict[str, str] | None = None, **extra: Any) -> TrialSpec:
    """The spec of trial ``index`` of the cell (``campaign``, ``world``, ``task``, controller
    ``name`` of ``kind`` with all its ``params``): its layout seed, goal and key;
    ``ident``: :func:`campaign.identity.identity_json` of the three, when the caller has it
    (a cell's trials share it); ``extra``: the spec's run-time fields (fault, in-flight
    folder, owner, trajectories)."""
    # Grid goals: consecutive trials share a layout (trial i: layout i // g, goal i % g).
    layout_index, goal_index = divmod(index, world.goals_per_layout)
    seed = layout_seed(campaign.seed, world.obstacle_count, layout_index)
    if ident is None:
        ident = identity_json(world, task, params)
    key = trial_key({"trial_index": index, "layout_seed": seed, "goal_index": goal_index,
                     "controller": name, "controller_kind": kind, **ident})
    return TrialSpec(key=key, campaign=campaign.name, trial_index=index, layout_seed=seed,
                     goal_index=goal_index, world=world, task=task, controller=name,
                     controller_kind=kind, controller_params=params, identity_json=ident,
                     **extra)


def plan_cell(cfg: DictConfig | Any, store_path: str | Path) -> CellPlan:
    """Check the configuration of one cell and derive its trial specs.

    Raises:
        ConfigError: naming the first bad key; nothing has been written.
    """
    check_known_keys(cfg)
    check_controller_selected(cfg)
    campaign: CampaignConf = _as(CampaignConf, cfg.campaign)
    store_conf: StoreConf = _as(StoreConf, cfg.store)
    executor: ExecutorConf = _as(ExecutorConf, cfg.executor)
    world: WorldParams = _as(WorldParams, cfg.world)
    task: TaskParams = _as(TaskParams, cfg.task)
    ctrl: ControllerConf = _as(ControllerConf, cfg.controller)
    check_campaign(campaign, store_conf, executor)
    arm = world.validate()
    task.validate()
    kind = ctrl.kind or ctrl.name
    params = dataclasses.asdict(make_params(kind, ctrl.param_values()))  # all defaults filled
    # Built once here, as every trial will build it, so that a controller that cannot run on
    # this arm is refused before any work starts: above all modelled gains other than the
    # simulated arm's (controller.params.Kp against world.arm.Kp, both named).
    make_controller(kind, params, arm, task.f_threshold, world.control_dt)
    faults = {i: "raise" for i in campaign.faults.raise_at}
    faults |= {i: "kill" for i in campaign.faults.kill_at}
    store = ResultStore(store_path, metadata={
        "config": OmegaConf.to_container(cfg) if isinstance(cfg, DictConfig) else None,
        # What the trial keys were hashed with, so a reader can recompute them.
        "revisions": {"schema": SCHEMA_VERSION, "testbed": TESTBED_REVISION,
                      "controller": CONTROLLER_REVISION}})
    store.check_writable()
    store.check_trajectories(store_conf.trajectories)
    # Once per cell, not per trial: at 10⁵ trials these two were 80 % of the planning time
    # (the owner tag reads /proc; the identity converts every dataclass).
    ident, parent = identity_json(world, task, params), owner_tag()
    specs = [
        trial_spec(campaign, world, task, ctrl.name, kind, params, i, ident=ident,
                   fault=faults.get(i, ""), inflight_dir=str(store.inflight_dir),
                   parent=parent, trajectories=store_conf.trajectories,
                   owns_cluster=executor.kind == "dask" and not executor.address)
        for i in range(campaign.first_trial, campaign.first_trial + campaign.n_trials)]
    label = f"{ctrl.name} | {world.kind.cell_label(world)} | {task.f_threshold:g} N"
    return CellPlan(label, store, store_conf, executor, campaign, specs)


@dataclasses.dataclass
class _Counts:
    """What :func:`run_cell` has seen so far: trials finished, succeeded, errors, rows
    written (kept), and the trials' and the writes' wall time [s]."""

    done: int = 0
    succeeded: int = 0
    errors: int = 0
    kept: int = 0
    trial_time: float = 0.0
    write_time: float = 0.0


def run_cell(plan: CellPlan) -> CellReport:
    """Run the trials of ``plan`` not yet stored; safe to interrupt at any moment.

    Trials are claimed in the store first, so another process running the same cell at the
    same time never runs them too. SIGTERM and SIGINT stop the run: the finished trials are
    written, the workers are stopped and :class:`campaign.signals.StoppedError` is raised.
    """
    t0 = time.perf_counter()
    store = plan.store
    check_backend(plan.executor)  # an unusable cluster is refused before the store is touched
    store.record_trajectories(plan.store_conf.trajectories)
    store.remove_orphans()
    clear_dead_inflight(store.inflight_dir)
    stored = store.stored_outcomes()
    want = [s for s in plan.specs if s.key not in stored
            or (plan.campaign.retry_errors and stored[s.key] == Outcome.ERROR)]
    mine, busy = store.claim(s.key for s in want)
    # Read again: a writer that finished a trial between our read and our claim has stored
    # it before releasing its claim, so it shows up now and is not run twice.
    stored = store.stored_outcomes() if mine else stored
    retry = {s.key for s in want if s.key in mine
             and plan.campaign.retry_errors and stored.get(s.key) == Outcome.ERROR}
    pending = [s for s in want if s.key in mine and (s.key not in stored or s.key in retry)]
    store.release(mine - {s.key for s in pending})
    rows: list[dict] = []
    forces: list = []
    truth: list = []
    trajectories: list = []
    counts = _Counts()
    last_flush = time.monotonic()

    def flush() -> None:
        nonlocal last_flush
        if rows:
            w0 = time.perf_counter()
            with guard.critical():  # a signal now waits until the batch is whole
                store.write_batch(rows, forces, truth, trajectories)
                store.release(r["trial_key"] for r in rows)
                counts.kept += len(rows)
                rows.clear()
                forces.clear()
                truth.clear()
                trajectories.clear()
            counts.write_time += time.perf_counter() - w0
        last_flush = time.monotonic()

    if pending:  # before the bar, which would sit at 0 while the workers compile
        compile_first(plan.specs[0].world.validate(), "clutter-campaign")
    bar = tqdm(total=len(plan.specs), initial=len(plan.specs) - len(pending), desc=plan.label,
               unit="trial", disable=not plan.campaign.progress or not pending, leave=True)

    def on_result(res: TrialResult) -> None:
        rows.append(res.row)
        forces.append(res.forces)
        truth.append(res.truth)
        trajectories.append(res.trajectory)
        counts.succeeded += bool(res.row["success"])
        counts.errors += res.row["outcome"] == Outcome.ERROR
        counts.trial_time += res.row["wall_time"] or 0.0
        counts.done += 1
        bar.set_postfix(success=f"{counts.succeeded}/{counts.done}", errors=counts.errors,
                        refresh=False)
        bar.update(1)
        if (len(rows) >= plan.store_conf.flush_every
                or time.monotonic() - last_flush >= plan.store_conf.flush_seconds):
            flush()

    deaths = 0
    with stop_on_signals() as guard:
        try:
            # Retried error rows are dropped only now that this process holds their claims.
            store.drop_keys(retry)
            if pending:
                with backend(plan.executor):
                    deaths = execute(pending, on_result, store.inflight_dir)
        except KeyboardInterrupt as err:  # SIGINT, or SIGTERM turned into it
            stop_workers()
            with guard.critical(deliver=False):
                flush()
            kept = counts.kept
            raise StoppedError(getattr(err, "signum", 2), plan.label, kept,
                               len(pending) - kept, str(store.path)) from None
        finally:  # even on an unexpected error: keep what has finished
            with guard.critical(deliver=False):
                flush()
                bar.close()
                store.release(mine)
    if guard.pending is not None:  # arrived while the last batch was written: all is stored
        kept = counts.kept
        raise StoppedError(guard.pending, plan.label, kept, len(pending) - kept,
                           str(store.path))
    return CellReport(
        label=plan.label, total=len(plan.specs),
        skipped=len(plan.specs) - len(pending) - len(busy),
        ran=len(pending), succeeded=counts.succeeded, errors=counts.errors,
        worker_deaths=deaths, busy=len(busy), wall_time=time.perf_counter() - t0,
        trial_time=counts.trial_time, write_time=counts.write_time,
    )
