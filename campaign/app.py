"""``clutter-campaign`` (also ``python -m campaign``): the Hydra app that runs campaigns.

Every Hydra job is one cell (world × task × controller). The primary config
``conf/config.yaml`` is a multirun over both MPCs and the naive baseline at 20 and 80
objects and 5 and 25 N, so the bare command runs a small complete campaign; command-line
overrides replace any of its sweeps, e.g.::

    clutter-campaign -m world.n_objects=20,80 task.f_threshold=5,25 \\
        controller=dynamic_mpc,quasistatic_mpc campaign.n_trials=1200

All jobs write into one dataset (``store.path``), which the summary at the end reads.
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.utils import to_absolute_path
from omegaconf import DictConfig

from campaign.cell import plan_cell, run_cell
from campaign.config import register_configs
from clutterbench.errors import ClutterbenchError

__all__ = ["main", "run"]

register_configs()


def store_path(cfg: DictConfig) -> Path:
    """The dataset directory; relative paths are from where the command was started."""
    return Path(to_absolute_path(cfg.store.path))


def run(cfg: DictConfig) -> dict:
    """Run one cell; returns counts for the summary callback."""
    plan = plan_cell(cfg, store_path(cfg))
    rep = run_cell(plan)
    print(
        f"{rep.label}: {rep.ran} run, {rep.skipped} already stored, {rep.succeeded} succeeded, "
        f"{rep.errors} errors, {rep.worker_deaths} worker deaths, {rep.wall_time:.1f} s",
        flush=True,
    )
    return {"errors": rep.errors, "store": str(plan.store.path), "campaign": plan.campaign.name}


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def _hydra_main(cfg: DictConfig) -> dict:
    try:
        return run(cfg)
    except ClutterbenchError as err:
        # A clean message naming the key, not a traceback; nothing was written.
        print(f"clutter-campaign: error: {err}", file=sys.stderr, flush=True)
        sys.exit(2)


def main() -> None:
    """Console entry point."""
    _hydra_main()
