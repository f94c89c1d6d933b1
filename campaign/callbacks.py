"""Hydra callback: checks every cell of a sweep before the first runs, and prints the
campaign summary when all jobs are done.

It collects each job's return value (errors and store path), prints the summary of every
dataset the run wrote to, and sets the exit status (:mod:`campaign.status`): 1 when any
trial of the run ended in an error row, 3 when the summary itself failed. Hydra turns a
callback's exceptions into warnings, so failures are caught here and end in ``sys.exit``,
which it lets through.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from hydra.experimental.callback import Callback
from hydra.utils import to_absolute_path
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from campaign.status import BAD_CONFIG, INTERNAL, LEFT_TO_OTHERS, OK, STATUS, TRIAL_ERRORS, worse
from clutterbench.entry import hydra_message, refuse, short_path
from clutterbench.errors import ClutterbenchError

__all__ = ["SummaryCallback", "sweep_configs", "check_sweep"]

_BASIC_SWEEPER = "hydra._internal.core_plugins.basic_sweeper.BasicSweeper"


def sweep_configs(config: DictConfig) -> list[tuple[list[str], DictConfig]]:
    """Every job config of a multirun, composed as Hydra's basic sweeper will compose them
    (its ``params`` first, then the command line); [] for other sweepers."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper

    if config.hydra.sweeper.get("_target_") != _BASIC_SWEEPER:
        return []
    loader = GlobalHydra.instance().config_loader()
    params = config.hydra.sweeper.get("params") or {}
    args = [f"{k}={v}" for k, v in params.items()]
    args += list(config.hydra.overrides.task)
    parsed = OverridesParser.create(config_loader=loader).parse_overrides(args)
    jobs = []
    for batch in BasicSweeper.split_arguments(parsed, None):
        for overrides in batch:
            jobs.append((list(overrides), loader.load_sweep_config(config, list(overrides))))
    return jobs


def _store_path(cfg: DictConfig) -> Path:
    # Called before any job changed directory: relative paths are from here.
    return Path(os.path.abspath(str(cfg.store.path)))


def check_sweep(config: DictConfig) -> int:
    """Plan every cell of the sweep (which checks every value and writes nothing); exit
    with status 2 naming the first bad cell and key. Returns the number of cells."""
    from campaign.cell import plan_cell  # the heavy imports only once Hydra has composed

    try:
        jobs = sweep_configs(config)
    except (HydraException, OmegaConfBaseException) as err:
        # A cell Hydra cannot compose (a config group option that does not exist): refused
        # here, before the sweeper writes its folder; Hydra would only warn about a
        # callback's exception and then fail on the same cell with a traceback.
        print(f"clutter-campaign: error: {hydra_message(err)}", file=sys.stderr, flush=True)
        sys.exit(STATUS.note(BAD_CONFIG))
    from campaign.execute import check_backend

    clusters: set[tuple[str, str | None]] = set()
    for overrides, cfg in jobs:
        try:
            plan = plan_cell(cfg, _store_path(cfg))
            # An existing cluster is asked once, here, before Hydra writes its run folder.
            cluster = (plan.executor.kind, plan.executor.address)
            if cluster not in clusters:
                clusters.add(cluster)
                check_backend(plan.executor)
        except ClutterbenchError as err:
            refuse("clutter-campaign", err, STATUS.note(BAD_CONFIG),
                   context=f" (in the sweep's cell "
                   f"{' '.join(map(short_path, overrides)) or '(no overrides)'}; "
                   "no cell was run)")
    return len(jobs)


class SummaryCallback(Callback):
    def __init__(self) -> None:
        self.errors = 0
        self.busy = 0
        self.failed_jobs = 0
        self.stores: dict[str, str] = {}

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        check_sweep(config)

    def on_job_end(self, config: DictConfig, job_return: Any, **kwargs: Any) -> None:
        value = getattr(job_return, "_return_value", None)
        if isinstance(value, dict):
            self.errors += int(value.get("errors", 0))
            self.busy += int(value.get("busy", 0))
            self.stores[value["store"]] = value["campaign"]
        elif isinstance(value, BaseException):  # Hydra kept a job's exception
            self.failed_jobs += 1

    def _finish(self, config: DictConfig) -> None:
        from campaign.store import ResultStore
        from campaign.summary import print_summary
        from clutterbench import dataset

        code = OK
        try:
            if not self.stores:
                # Jobs ran in other processes (e.g. the submitit launcher): their return
                # values never reach this one, so read the dataset the config names instead.
                store = to_absolute_path(config.store.path)
                self.stores[store] = config.campaign.name
                trials = ResultStore(store).read_trials(["campaign", "outcome"]).to_pandas()
                mine = trials[trials["campaign"] == config.campaign.name]
                self.errors = int((mine["outcome"] == "error").sum())
            for store in self.stores:
                if self.busy and not ResultStore(store).parts(dataset.TRIALS):
                    # Every trial was left to another live process, which has stored none
                    # yet: nothing to summarise, and nothing is wrong.
                    print(f"clutter-campaign: nothing stored in {store} yet; its trials are "
                          "being run by another live process", file=sys.stderr, flush=True)
                    continue
                print_summary(store)
        except Exception as err:  # noqa: BLE001 - any failure must reach the exit status
            print(f"clutter-campaign: the end-of-campaign summary failed: "
                  f"{type(err).__name__}: {err}. The trials are stored; run clutter-report "
                  "store.path=... once the cause is fixed", file=sys.stderr, flush=True)
            code = INTERNAL
        if self.failed_jobs:
            print(f"clutter-campaign: {self.failed_jobs} cell(s) failed", file=sys.stderr,
                  flush=True)
            code = INTERNAL
        if self.errors:
            print(f"clutter-campaign: {self.errors} trial(s) ended in an error; see the "
                  "'error' column of the trials table", file=sys.stderr, flush=True)
            code = worse(code, TRIAL_ERRORS)
        if self.busy:
            print(f"clutter-campaign: {self.busy} trial(s) were left to another live process "
                  "that claimed them and are not stored yet; rerun the same command after it "
                  "ends to check (exit status 4)", file=sys.stderr, flush=True)
            code = worse(code, LEFT_TO_OTHERS)
        STATUS.note(code)
        if code:
            sys.exit(code)

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        # A single run (hydra.mode=RUN): check the store before Hydra makes its run folder.
        from campaign.cell import plan_cell

        try:
            plan_cell(config, _store_path(config))
        except ClutterbenchError as err:
            refuse("clutter-campaign", err, STATUS.note(BAD_CONFIG))

    def on_run_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._finish(config)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._finish(config)
