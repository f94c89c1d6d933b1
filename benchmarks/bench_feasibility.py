"""Feasibility reference: seconds per layout and feasible share at 20 and 80 objects.

    python benchmarks/bench_feasibility.py [--layouts 30] [--resolution 1.5] [--seed 0]
                                           [--objects 10,20,40,60,80,100] [--rules paper]

Two rule sets: ``paper`` (+preset=paper: grid goals, 8 per layout, goal_clearance false,
success_radius 0.015 m) and ``default`` (uniform goals, goal clearance, 0.02 m). Layouts
are the campaign's own (campaign seed ``--seed``). The share is over problems (layout and
goal). Seconds are per layout (in paper rules one search answers all 8 goals): CPU time of
the search in this single-threaded process, which a busy machine inflates less than wall
time, and wall time beside it. The first search compiles the kernels (or loads them from
the numba cache) and is not counted.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from campaign.feasibility import feasibility_for_campaign
from worlds.params import WorldParams


def _rules(name: str, n_objects: int) -> tuple[WorldParams, float]:
    if name == "paper":
        return WorldParams(n_objects=n_objects, goal_mode="grid", goal_clearance=False), 0.015
    return WorldParams(n_objects=n_objects), 0.02


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layouts", type=int, default=30)
    ap.add_argument("--resolution", type=float, default=1.5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--objects", default="20,80",
                    help="comma-separated obstacle counts, e.g. 10,20,40,60,80,100")
    ap.add_argument("--rules", default="paper,default", help="paper, default or both")
    args = ap.parse_args()
    warm, r = _rules("default", 20)
    feasibility_for_campaign(warm, r, args.seed, 1, resolution_deg=args.resolution)
    print(f"resolution {args.resolution} deg, {args.layouts} layouts per row, "
          f"campaign seed {args.seed}")
    print("| rules | objects | problems | feasible share | CPU s/layout (median, max) "
          "| wall s/layout (median) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for rules in args.rules.split(","):
        for n in (int(x) for x in args.objects.split(",")):
            world, radius = _rules(rules, n)
            cpu, wall, feasible = [], [], []
            for layout in range(args.layouts):
                c0, w0 = time.process_time(), time.perf_counter()
                recs = feasibility_for_campaign(world, radius, args.seed, 1, layout,
                                                resolution_deg=args.resolution)
                cpu.append(time.process_time() - c0)
                wall.append(time.perf_counter() - w0)
                feasible += [x.result.feasible for x in recs]
            print(f"| {rules} | {n} | {len(feasible)} | {100 * np.mean(feasible):.1f} % "
                  f"| {statistics.median(cpu):.2f}, {max(cpu):.2f} "
                  f"| {statistics.median(wall):.2f} |", flush=True)


if __name__ == "__main__":
    main()
