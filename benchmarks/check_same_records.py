"""Do two versions of the code give the same trials? Run a fixed set, save or compare.

    python benchmarks/check_same_records.py --save before.npz      # on the old code
    python benchmarks/check_same_records.py --compare before.npz   # on the new code

The set: every controller of ``+preset=paper`` and docs/design.md §2's quasistatic MPC, at
20 and 80 objects and 5 and 25 N, ``--per-cell`` trials each (grid goals, the paper's rules),
run in this process. Saved per trial: outcome, duration, ticks, solver failures, maximum force
and every recorded force sample. The comparison passes when outcomes, durations, ticks
and failure counts are equal and every force sample is within ``--tol`` N (1e-6); it
prints the largest force difference and exits 1 on any mismatch.

``--perturb EPS`` multiplies every command Δq_eq by (1 + EPS) before it is applied: with
EPS = 1e-15 (a few units in the last place) it shows how far the clutter's chaos carries
a last-digit change, that is, that only bit-for-bit changes pass this comparison.

``--solvers NAME`` runs every QP controller on that solver (controllers/solvers.py; default:
the controllers' own default). Records saved before controller revision 2 are piqp's:
compare a refactor against them with ``--solvers piqp``.

Each trial is built as a campaign builds it (``benchmarks/harness.py``:
``campaign.worker.build_trial``, the trial index of the layout and goal below, in a campaign
of seed ``--seed``) and run in its world kind.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from flags import add_solvers
from harness import PAPER_TASK, PAPER_WORLD, bench_spec, run_bench_trial

from controllers.perturbed import Perturbed
from controllers.registry import compile_kernels
from worlds.params import TaskParams, WorldParams

CONTROLLERS = ("dynamic_mpc", "quasistatic_mpc_paper", "quasistatic_mpc")


def run_set(per_cell: int, seed: int, perturb: float = 0.0, solver: str | None = None
            ) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for controller in CONTROLLERS:
        for n in (20, 80):
            for f in (5.0, 25.0):
                world = WorldParams(n_objects=n, **PAPER_WORLD)
                task = TaskParams(f_threshold=f, **PAPER_TASK)
                task.validate()
                for i in range(per_cell):
                    # Trial 3 i + 1 of the cell: layout (3 i + 1) // 8, grid goal (3 i + 1) % 8.
                    params = {} if solver is None else {"solver": solver}
                    spec = bench_spec(world, task, controller, i * 3 + 1, seed=seed,
                                      params=params)
                    rec = run_bench_trial(spec, wrap=(lambda c: Perturbed(c, perturb))
                                          if perturb else None)
                    tag = f"{controller}/{n}/{f:g}/{i}"
                    out[f"{tag}/summary"] = np.array(
                        [rec.duration, rec.n_steps, rec.solver_failures, rec.max_force])
                    out[f"{tag}/outcome"] = np.array(str(rec.outcome))
                    out[f"{tag}/forces"] = rec.force_samples
                    print(f"{tag}: {rec.outcome} {rec.duration:.2f} s, max "
                          f"{rec.max_force:.3f} N, {rec.wall_time:.2f} s wall", flush=True)
    return out


def compare(old: dict[str, np.ndarray], new: dict[str, np.ndarray], tol: float) -> int:
    bad, worst = 0, 0.0
    for key in sorted(k for k in old if k.endswith("/summary")):
        tag = key.rsplit("/", 1)[0]
        o_out, n_out = str(old[f"{tag}/outcome"]), str(new[f"{tag}/outcome"])
        o_sum, n_sum = old[key], new[key]
        fo, fn = old[f"{tag}/forces"], new[f"{tag}/forces"]
        same = o_out == n_out and np.array_equal(o_sum[:3], n_sum[:3]) and fo.shape == fn.shape
        diff = float(np.max(np.abs(fo.astype(float) - fn), initial=0.0)) if same else np.inf
        diff = max(diff, abs(float(o_sum[3]) - float(n_sum[3]))) if same else diff
        worst = max(worst, diff)
        if not same or diff > tol:
            bad += 1
            print(f"MISMATCH {tag}: {o_out} {o_sum} vs {n_out} {n_sum}, force diff {diff}")
    n = sum(k.endswith("/summary") for k in old)
    print(f"{n - bad}/{n} trials the same (outcome, duration, ticks, failures; forces within "
          f"{tol:g} N); largest force difference {worst:.3g} N")
    return 1 if bad else 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--save", metavar="FILE")
    g.add_argument("--compare", metavar="FILE")
    ap.add_argument("--per-cell", type=int, default=2)
    ap.add_argument("--seed", type=int, default=777)
    ap.add_argument("--tol", type=float, default=1e-6, help="force tolerance [N]")
    ap.add_argument("--perturb", type=float, default=0.0, metavar="EPS",
                    help="scale every command by (1 + EPS) (default 0: off)")
    add_solvers(ap, "the QP solver of every controller (controllers/solvers.py); default: "
                "the controllers' default", one=True)
    args = ap.parse_args()
    if not abs(args.perturb) < 1e-3:
        ap.error(f"--perturb {args.perturb}: meant for last-digit changes, |EPS| < 1e-3")
    compile_kernels(WorldParams().validate())
    t0 = time.perf_counter()
    records = run_set(args.per_cell, args.seed, args.perturb,
                      args.solvers[0] if args.solvers else None)
    print(f"{len(records) // 3} trials in {time.perf_counter() - t0:.1f} s")
    if args.save:
        np.savez_compressed(args.save, **records)
        return
    old = dict(np.load(args.compare))
    sys.exit(compare(old, records, args.tol))


if __name__ == "__main__":
    main()
