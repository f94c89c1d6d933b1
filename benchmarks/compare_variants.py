"""Controller variants on the same trials: outcomes, solver failures and force tails.

Each store holds one variant's campaign over the same cells and trial indices (the same
layouts and goals). For every cell of one controller, the trials all stores share are
compared: success rate, solver failures, the 99th / 99.9th percentiles and the maximum of
their force samples with layout-clustered bootstrap intervals (the report's,
:mod:`analysis.forces`), and the share of trials whose maximum force fell, and rose,
against the first store's::

    python benchmarks/compare_variants.py results/paper27=paper results/lab27_v1=lab-rows \\
        --controller dynamic_mpc
    python benchmarks/compare_variants.py results/paper27=paper \\
        results/paper27lab=lab@dynamic_mpc_lab   # a store's own controller after '@'

Reads the datasets only (the report's loaders); prints a Markdown table.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.dataset as pads
from flags import add_resamples

from analysis.forces import (
    bootstrap_max_interval,
    bootstrap_percentile_intervals,
    exact_percentiles,
)

MATCH = ["n_objects", "f_threshold", "layout_seed", "goal_index"]
Q = (99.0, 99.9)


def _trials(store: Path, controller: str) -> pd.DataFrame:
    t = pads.dataset(store / "trials").to_table().to_pandas()
    t = t[(t.controller == controller) & t.error.isna()]
    return t.drop_duplicates("trial_key", keep="last")


def _forces(store: Path, keys: list[str]) -> pd.DataFrame:
    table = pads.dataset(store / "forces").to_table(
        columns=["trial_key", "force"], filter=pads.field("trial_key").isin(keys))
    return table.to_pandas()


def _tail(forces: pd.DataFrame, trials: pd.DataFrame, n_boot: int, seed: int) -> dict:
    """Percentiles and the maximum with layout-clustered 95 % intervals."""
    layout = {k: i for i, k in enumerate(sorted(trials.layout_seed.unique()))}
    unit_of = dict(zip(trials.trial_key, trials.layout_seed.map(layout), strict=True))
    force = forces.force.to_numpy(np.float64)
    unit = forces.trial_key.map(unit_of).to_numpy(np.int64)
    n_units = len(layout)
    rng = np.random.default_rng(seed)
    est = exact_percentiles(force, Q)
    ci = bootstrap_percentile_intervals(force, unit, n_units, Q, rng, n_boot, 0.95)
    mlo, mhi = bootstrap_max_interval(force, unit, n_units, rng, n_boot, 0.95)
    out = {}
    for q, e, (a, b) in zip(Q, est, ci, strict=True):
        out[f"p{q:g}"] = f"{e:.1f} [{a:.1f}, {b:.1f}]"
    out["max"] = f"{force.max():.1f} [{mlo:.1f}, {mhi:.1f}]"
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("stores", nargs="+",
                    help="DIR=label[@controller], the first is the reference")
    ap.add_argument("--controller", default="dynamic_mpc")
    add_resamples(ap, 2000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    stores, controllers = [], []
    for s in args.stores:
        path, _, label = s.partition("=")
        label, _, controller = label.partition("@")
        if not (Path(path) / "trials").is_dir():
            ap.error(f"{path}: no trials/ folder; pass a campaign's store.path")
        stores.append((Path(path), label or Path(path).name))
        controllers.append(controller or args.controller)
    tables = [(label, _trials(p, c))
              for (p, label), c in zip(stores, controllers, strict=True)]
    common = tables[0][1][MATCH]
    for _, t in tables[1:]:
        common = common.merge(t[MATCH], on=MATCH)
    if common.empty:
        print("the stores share no trial", file=sys.stderr)
        return 1
    ref = tables[0][1].merge(common, on=MATCH)
    rows = []
    for (path, label), (_, t) in zip(stores, tables, strict=True):
        t = t.merge(common, on=MATCH)
        for (n_obj, f_thr), cell in t.groupby(["n_objects", "f_threshold"]):
            forces = _forces(path, cell.trial_key.tolist())
            paired = cell.merge(ref, on=MATCH, suffixes=("", "_ref"))
            change = paired.max_force - paired.max_force_ref
            rows.append({
                "cell": f"{n_obj} obj, {f_thr:g} N", "variant": label, "trials": len(cell),
                "success": f"{cell.success.mean():.2f}",
                "force limit": int((cell.outcome == "force_limit").sum()),
                "trials with solver failures": int((cell.solver_failures > 0).sum()),
                **_tail(forces, cell, args.resamples, args.seed),
                "trials whose max fell / rose": f"{(change < 0).mean():.2f} / "
                                                f"{(change > 0).mean():.2f}",
            })
    frame = pd.DataFrame(rows).sort_values(["cell", "variant"], kind="stable")
    cols = list(frame.columns)
    print("| " + " | ".join(cols) + " |\n|" + "---|" * len(cols))
    for row in frame.itertuples(index=False):
        print("| " + " | ".join(str(v) for v in row) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
