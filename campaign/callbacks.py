"""Hydra callback that prints the campaign summary when all jobs are done.

It collects each job's return value (errors and store path), prints the summary of every
dataset the run wrote to, and makes the process exit with status 1 when any trial of the
run ended in an error row, so scripts and schedulers can tell.
"""

from __future__ import annotations

import sys
from typing import Any

from hydra.experimental.callback import Callback
from hydra.utils import to_absolute_path
from omegaconf import DictConfig

from campaign.store import ResultStore
from campaign.summary import print_summary

__all__ = ["SummaryCallback"]


class SummaryCallback(Callback):
    def __init__(self) -> None:
        self.errors = 0
        self.stores: dict[str, str] = {}

    def on_job_end(self, config: DictConfig, job_return: Any, **kwargs: Any) -> None:
        value = getattr(job_return, "_return_value", None)
        if isinstance(value, dict):
            self.errors += int(value.get("errors", 0))
            self.stores[value["store"]] = value["campaign"]

    def _finish(self, config: DictConfig) -> None:
        if not self.stores:
            # Jobs ran in other processes (e.g. the submitit launcher): their return values
            # never reach this one, so read the dataset the config names instead.
            store = to_absolute_path(config.store.path)
            self.stores[store] = config.campaign.name
            trials = ResultStore(store).read_trials(["campaign", "outcome"]).to_pandas()
            mine = trials[trials["campaign"] == config.campaign.name]
            self.errors = int((mine["outcome"] == "error").sum())
        for store in self.stores:
            print_summary(store)
        if self.errors:
            print(f"clutter-campaign: {self.errors} trial(s) ended in an error; see the "
                  "'error' column of the trials table", file=sys.stderr, flush=True)
            sys.exit(1)

    def on_run_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._finish(config)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._finish(config)
