"""A campaign on an existing Dask cluster, one worker killed and restarted mid-run, against
the same campaign on the local pool.

    python benchmarks/bench_cluster.py [--trials 40] [--objects 20]

Starts a scheduler and two single-thread workers as separate processes (``dask scheduler``,
``dask worker --nthreads 1 --no-nanny``, as a user would) and runs one cell of
``+preset=paper`` (``controller=dynamic_mpc``, ``--objects`` objects, 5 N, ``--trials``
trials) on it; then again into a new store, SIGKILLing one worker once a few trials are
stored and starting a new one; then on the local pool of 2 workers. It prints the wall
times, the cluster's overhead per trial against the local pool (target: at most 5 %), and
checks that every trial of the killed run is stored once and that its records equal the
local run's.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from campaign_helpers import stored  # noqa: E402


def _campaign(store: Path, trials: int, objects: int, *extra: str) -> list[str]:
    return [sys.executable, "-m", "campaign", "+preset=paper", "controller=dynamic_mpc",
            f"world.n_objects={objects}", "task.f_threshold=5", f"campaign.n_trials={trials}",
            "campaign.progress=false", "store.flush_every=1", f"store.path={store}", *extra]


def _worker(address: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address,
                             "--nthreads", "1", "--no-nanny", "--no-dashboard"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--objects", type=int, default=20)
    args = ap.parse_args()
    from distributed import Client

    with tempfile.TemporaryDirectory(prefix="bench-cluster-") as tmp:
        root = Path(tmp)
        sched = subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--port", "0",
             "--no-dashboard", "--scheduler-file", str(root / "s.json")],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        procs = [sched]
        try:
            while not (root / "s.json").exists() or not (root / "s.json").stat().st_size:
                time.sleep(0.1)
            address = json.loads((root / "s.json").read_text())["address"]
            workers = [_worker(address), _worker(address)]
            procs += workers
            with Client(address, timeout=30) as c:
                c.wait_for_workers(2, timeout=60)
            clean = root / "clean"  # no kill: the cluster's own overhead
            t0 = time.perf_counter()
            subprocess.run(_campaign(clean, args.trials, args.objects, "executor=dask",
                                     f"executor.address={address}"),
                           check=True, capture_output=True)
            t_clean = time.perf_counter() - t0
            cluster = root / "cluster"
            t0 = time.perf_counter()
            run = subprocess.Popen(_campaign(cluster, args.trials, args.objects,
                                             "executor=dask", f"executor.address={address}"),
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            killed = False
            while run.poll() is None:
                if not killed and len(list((cluster / "trials").glob("*.parquet"))) >= 3:
                    os.kill(workers[0].pid, signal.SIGKILL)
                    workers[0].wait()
                    procs.append(_worker(address))  # restarted, as a supervisor would
                    killed = True
                time.sleep(0.05)
            out = run.communicate()[0]
            t_cluster = time.perf_counter() - t0
            if run.returncode != 0:
                print(out)
                return 1
            local = root / "local"
            t0 = time.perf_counter()
            subprocess.run(_campaign(local, args.trials, args.objects, "executor.n_jobs=2"),
                           check=True, capture_output=True)
            t_local = time.perf_counter() - t0
        finally:
            for p in reversed(procs):
                p.kill()
                p.wait()
        a, b = stored(local), stored(cluster)
        once = b[0]["trial_key"].is_unique and len(b[0]) == args.trials
        same = (a[0].drop(columns=["attempts"]).equals(b[0].drop(columns=["attempts"]))
                and a[1].equals(b[1]))
        trial_time = float(pd.Series(a[0]["duration"]).sum())  # simulated [s], for scale
        print(f"{args.trials} trials ({trial_time:.0f} s simulated): local pool (2 workers) "
              f"{t_local:.1f} s; cluster (2 single-thread workers) {t_clean:.1f} s; the same "
              f"with one worker killed and restarted ({killed}) {t_cluster:.1f} s")
        print(f"cluster overhead: {(t_clean - t_local) / args.trials * 1e3:.0f} ms per trial, "
              f"{100 * (t_clean - t_local) / t_local:.1f} % of the local run's wall time "
              "(one run each, in this order: cluster, killed cluster, local)")
        print(f"every trial stored once: {once}; records equal the local run's: {same}")
        return 0 if once and same else 1


if __name__ == "__main__":
    sys.exit(main())
