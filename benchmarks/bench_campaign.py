"""Campaign runner throughput: trials per second of a high-clutter cell with 1 and 2
workers, and the runner's overhead per trial beside the trial's own time.

    python benchmarks/bench_campaign.py [--trials 16] [--controller dynamic_mpc] [--timeout 30]

Each run goes through the real path (Hydra config → plan → joblib workers → Parquet store)
into a fresh temporary store. Overhead per trial = (wall time × workers − Σ trial wall
times) / trials: everything that is not a trial running in a worker (pool start-up,
pickling, the store's writes, the progress bar, waiting at the end for the slowest trial).
The worker pool is started before timing, as a campaign starts it once for all its cells;
that start-up is printed on its own.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

import pyarrow.compute as pc
from flags import add_f_threshold
from hydra import compose, initialize_config_module
from joblib import Parallel, delayed, parallel_config

from campaign.cell import plan_cell, run_cell
from campaign.config import register_configs


def warm_pool(n_jobs: int) -> float:
    """Start the worker processes (and their imports) once, as a campaign does for its first
    cell; returns how long that took [s]."""
    t0 = time.perf_counter()
    with parallel_config(backend="loky", n_jobs=n_jobs):
        Parallel()(delayed(_import_worker)() for _ in range(2 * n_jobs))
    return time.perf_counter() - t0


def _import_worker() -> None:
    import campaign.worker  # noqa: F401 - the imports a trial needs


def run_once(n_jobs: int, args: argparse.Namespace, store: str
             ) -> tuple[float, float, int, float]:
    with initialize_config_module(config_module="conf", version_base="1.3"):
        cfg = compose("config", overrides=[
            f"controller={args.controller}", f"world.n_objects={args.objects}",
            f"task.f_threshold={args.f_threshold}", f"task.timeout={args.timeout}",
            f"campaign.n_trials={args.trials}", f"executor.n_jobs={n_jobs}",
            "campaign.progress=false", f"store.path={store}",
        ])
    plan = plan_cell(cfg, store)
    t0 = time.perf_counter()
    rep = run_cell(plan)
    wall = time.perf_counter() - t0
    simulated = float(pc.sum(plan.store.read_trials(["duration"])["duration"]).as_py())
    return wall, rep.trial_time, rep.ran, simulated


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=24)
    ap.add_argument("--controller", default="dynamic_mpc")
    ap.add_argument("--objects", type=int, default=80)
    add_f_threshold(ap)
    ap.add_argument("--timeout", type=float, default=30.0, help="trial timeout [s]")
    ap.add_argument("--repeats", type=int, default=1)
    args = ap.parse_args()
    register_configs()
    rates = {}
    print(f"cell: {args.controller}, {args.objects} objects, {args.f_threshold:g} N, "
          f"{args.trials} trials of at most {args.timeout:g} s")
    for n_jobs in (1, 2):
        if n_jobs > 1:
            print(f"  starting {n_jobs} worker processes (once per campaign): "
                  f"{warm_pool(n_jobs):.2f} s")
        walls, overheads, trial_means, rtfs = [], [], [], []
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory() as tmp:
                wall, trial_time, ran, simulated = run_once(n_jobs, args, tmp)
            walls.append(wall)
            rtfs.append(simulated / trial_time)
            overheads.append((wall * n_jobs - trial_time) / ran)
            trial_means.append(trial_time / ran)
        wall = statistics.median(walls)
        rates[n_jobs] = args.trials / wall
        print(f"  {n_jobs} worker(s): {rates[n_jobs]:.3f} trials/s (wall {wall:.1f} s); "
              f"trial {statistics.median(trial_means):.3f} s, runner overhead "
              f"{statistics.median(overheads) * 1e3:.1f} ms/trial "
              f"({statistics.median(overheads) / statistics.median(trial_means):.1%}); "
              f"real-time factor per worker {statistics.median(rtfs):.1f}x")
    print(f"  speed-up with 2 workers: {rates[2] / rates[1]:.2f}x")


if __name__ == "__main__":
    main()
