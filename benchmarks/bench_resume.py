"""What resuming a large campaign costs before its first new trial.

    python benchmarks/bench_resume.py [--trials 100000] [--files-per-cell 20]

Plans the default campaign's 8 cells (2 densities × 2 thresholds × 2 controllers) with
``--trials`` trials in all, as ``clutter-campaign`` plans them (:func:`campaign.cell.plan_cell`,
every trial's key), and fills a store with a row for every one of them: error rows, written
by the store's own writer in ``--files-per-cell`` parts per cell, as many writers would
leave them. Then, in a fresh process, it resumes the whole sweep (plan and
:func:`campaign.cell.run_cell` of each cell, which reads the store, finds every trial stored
and runs nothing) and prints its wall time, the parent's peak memory, and the part-file
count. Targets (issue 41): resume planning of 10⁵ trials in ≤ 15 s, ≤ 1 GiB.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CELLS = [("dynamic_mpc", 20, 5.0), ("dynamic_mpc", 20, 25.0), ("dynamic_mpc", 80, 5.0),
         ("dynamic_mpc", 80, 25.0), ("quasistatic_mpc", 20, 5.0), ("quasistatic_mpc", 20, 25.0),
         ("quasistatic_mpc", 80, 5.0), ("quasistatic_mpc", 80, 25.0)]


def _plans(store: Path, per_cell: int):
    from hydra import compose, initialize_config_module

    from campaign.cell import plan_cell
    from campaign.config import register_configs

    register_configs()
    with initialize_config_module(config_module="conf", version_base="1.3"):
        for controller, n, f in CELLS:
            cfg = compose("config", overrides=[
                f"controller={controller}", f"world.n_objects={n}", f"task.f_threshold={f}",
                f"campaign.n_trials={per_cell}", "campaign.progress=false"])
            yield plan_cell(cfg, store)


def fill(store: Path, per_cell: int, files_per_cell: int) -> None:
    """A row for every trial of the sweep, in ``files_per_cell`` parts per cell."""
    from campaign.worker import error_result

    for plan in _plans(store, per_cell):
        size = -(-len(plan.specs) // files_per_cell)
        for i in range(0, len(plan.specs), size):
            results = [error_result(s, "synthetic row (bench_resume)")
                       for s in plan.specs[i:i + size]]
            plan.store.write_batch([r.row for r in results], [r.forces for r in results])


def resume(store: Path, per_cell: int) -> None:
    """The resumed sweep: every cell planned and run (nothing left to run)."""
    from campaign.cell import run_cell

    t0 = time.perf_counter()
    skipped = ran = 0
    for plan in _plans(store, per_cell):
        rep = run_cell(plan)
        skipped, ran = skipped + rep.skipped, ran + rep.ran
    assert ran == 0, f"{ran} trials ran: the store should have held them all"
    print(f"resume: {skipped:,} trials found stored, none run, in "
          f"{time.perf_counter() - t0:.1f} s; peak RSS "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.2f} GiB", flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100_000, help="trials in all")
    ap.add_argument("--files-per-cell", type=int, default=20, help="part files per cell")
    ap.add_argument("--resume-only", type=Path, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    per_cell = args.trials // len(CELLS)
    if args.resume_only is not None:
        resume(args.resume_only, per_cell)
        return 0
    with tempfile.TemporaryDirectory(prefix="bench-resume-") as tmp:
        store = Path(tmp) / "ds"
        t0 = time.perf_counter()
        fill(store, per_cell, args.files_per_cell)
        parts = len(list((store / "trials").glob("*.parquet")))
        print(f"store: {per_cell * len(CELLS):,} trials in {parts} trial parts, written in "
              f"{time.perf_counter() - t0:.1f} s", flush=True)
        res = subprocess.run([sys.executable, __file__, "--trials", str(args.trials),
                              "--resume-only", str(store)], check=True)
        return res.returncode


if __name__ == "__main__":
    sys.exit(main())
