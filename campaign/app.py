"""``clutter-campaign`` (also ``python -m campaign``): the Hydra app that runs campaigns.

Every Hydra job is one cell (world × task × controller). The primary config
``conf/config.yaml`` is a multirun over both MPCs and the naive baseline at 20 and 80
objects and 5 and 25 N, so the bare command runs a small complete campaign; command-line
overrides replace any of its sweeps, e.g.::

    clutter-campaign -m world.n_objects=20,80 task.f_threshold=5,25 \\
        controller=dynamic_mpc,quasistatic_mpc campaign.n_trials=1200

All jobs write into one dataset (``store.path``), which the summary at the end reads.
Exit status (:mod:`campaign.status`): 0 success, 1 some trials stored as error rows, 2
invalid configuration (nothing written), 3 internal failure, 4 trials left to another live
process, 5 a full disk, 128 + signal when stopped.
"""

from __future__ import annotations

import sys
import traceback
from pathlib import Path

import hydra
from hydra.utils import to_absolute_path
from omegaconf import DictConfig

from campaign.cell import CellPlan, plan_cell, run_cell
from campaign.config import register_configs
from campaign.signals import StoppedError
from campaign.status import BAD_CONFIG, DISK_FULL, INTERNAL, LEFT_TO_OTHERS, STATUS
from clutterbench.entry import DISK_FULL_ERRORS, disk_full, refuse, run_hydra_app
from clutterbench.errors import ConfigError, DatasetError

__all__ = ["main", "run"]

PROG = "clutter-campaign"

register_configs()


def store_path(cfg: DictConfig) -> Path:
    """The dataset directory; relative paths are from where the command was started."""
    return Path(to_absolute_path(cfg.store.path))


def run(cfg: DictConfig) -> dict:
    """Run one cell; returns counts for the summary callback."""
    plan = plan_cell(cfg, store_path(cfg))
    try:
        rep = run_cell(plan)
    except OSError as err:
        if err.errno not in DISK_FULL_ERRORS:
            raise
        STATUS.note(DISK_FULL)
        disk_full(PROG, err, kept=_kept_and_lost(plan))
    if plan.store.taken_over:
        shown = "; ".join(plan.store.taken_over[:3])
        more = (f"; and {len(plan.store.taken_over) - 3} more"
                if len(plan.store.taken_over) > 3 else "")
        print(f"{PROG}: {rep.label}: took over {len(plan.store.taken_over)} claim(s) in "
              f"{plan.store.claims_dir} that no live process can hold ({shown}{more})",
              file=sys.stderr, flush=True)
    busy = rep.busy
    if busy:  # left to another process: those it has stored meanwhile are stored
        stored = plan.store.stored_outcomes()
        busy = min(busy, sum(s.key not in stored for s in plan.specs))
    if busy:
        STATUS.note(LEFT_TO_OTHERS)
    busy_note = (f", {rep.busy} left to another live process running this cell"
                 + (" (rerun after it ends to check)" if busy else " (stored by it since)")
                 if rep.busy else "")
    print(
        # "of those run": a resumed cell's "0 succeeded" must not read as its trials failing
        f"{rep.label}: {rep.ran} run, {rep.skipped} already stored; of those run "
        f"{rep.succeeded} succeeded, {rep.errors} errors, {rep.worker_deaths} worker deaths"
        f"{busy_note}, {rep.wall_time:.1f} s",
        flush=True,
    )
    return {"errors": rep.errors, "busy": busy, "store": str(plan.store.path),
            "campaign": plan.campaign.name}


def _kept_and_lost(plan: CellPlan) -> str:
    """What a cell stopped by a full disk kept and lost, for the one line that says so."""
    try:
        stored = plan.store.stored_outcomes()
    except Exception:  # noqa: BLE001 - the line must be printed whatever the store says
        return (f"cell '{plan.label}': the batch being written and the trials not yet run "
                "are lost; every batch written before is stored whole")
    n = sum(s.key in stored for s in plan.specs)
    return (f"cell '{plan.label}': {n} of its {len(plan.specs)} trials are stored (every "
            f"batch written before is whole); the batch being written and the "
            f"{len(plan.specs) - n} trials not stored are lost, no part is half-written")


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def _hydra_main(cfg: DictConfig) -> dict:
    try:
        return run(cfg)
    except ConfigError as err:
        # A clean message naming the key, not a traceback; nothing was written.
        refuse(PROG, err, STATUS.note(BAD_CONFIG))
    except DatasetError as err:  # a damaged or inconsistent store
        refuse(PROG, err, STATUS.note(INTERNAL))
    except StoppedError as err:
        print(f"{PROG}: {err}", file=sys.stderr, flush=True)
        sys.exit(STATUS.note(err.exit_code))
    except Exception:  # a bug: say so, with the traceback, and a distinct status
        traceback.print_exc()
        print(f"{PROG}: internal error (the traceback above); trials finished before it "
              "are stored", file=sys.stderr, flush=True)
        sys.exit(STATUS.note(INTERNAL))


def main() -> None:
    """Console entry point; exits with the status documented in :mod:`campaign.status`."""
    try:
        run_hydra_app(PROG, _hydra_main, BAD_CONFIG)
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    if code == 1 and STATUS.code is None:
        code = BAD_CONFIG  # Hydra refused the command line or the config before any job ran
    elif STATUS.code is not None:
        code = STATUS.note(code)
    sys.exit(code)
