"""Training-cost curves of several tuning runs in one figure (and a small table).

    python -m campaign.tune.curves results/tune/dual150 results/tune/orig150 \\
        --out docs/results/tuning_curves.png

Each run's evaluation log (``<run>/evaluations``) gives, per evaluation in the order run,
its training cost (dots) and the lowest cost so far (line), on a log scale; runs of one
training setting (the same world, task, training set and cost) are comparable. Printed:
per run, the evaluations, the start cost, the lowest cost and where it was reached.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from clutterbench.errors import DatasetError
from clutterbench.figures import save_figure

__all__ = ["read_log", "summary", "plot_curves", "main"]


def read_log(run: Path) -> pd.DataFrame:
    """A run's evaluations sorted by index.

    Raises:
        DatasetError: when ``run`` holds no evaluation log.
    """
    folder = Path(run) / "evaluations"
    if not any(folder.glob("eval-*.parquet")):
        raise DatasetError(f"{run}: no tuning log (expected {folder}/eval-*.parquet)")
    df = pd.read_parquet(folder)
    return df.sort_values("eval_index").reset_index(drop=True)


def summary(logs: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """One row per run: evaluations, start cost, lowest cost, its index and successes."""
    rows = []
    for name, df in logs.items():
        i = int(df["cost_total"].astype(float).idxmin())
        rows.append({"run": name, "evaluations": len(df),
                     "start_cost": float(df["cost_total"].iloc[0]),
                     "lowest_cost": float(df["cost_total"].iloc[i]),
                     "lowest_at": int(df["eval_index"].iloc[i]),
                     "lowest_success": f"{int(df['n_success'].iloc[i])}/"
                                       f"{int(df['n_trials'].iloc[i])}",
                     "settings": df["setting_key"].iloc[0][:8]})
    return pd.DataFrame(rows)


def plot_curves(logs: dict[str, pd.DataFrame], dest: Path) -> None:
    """Cost per evaluation and best so far, one colour per run, into ``dest`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.4), dpi=120)
    for k, (name, df) in enumerate(logs.items()):
        cost = df["cost_total"].to_numpy(float)
        idx = df["eval_index"].to_numpy()
        ax.scatter(idx, cost, s=9, color=f"C{k}", alpha=0.35)
        ax.plot(idx, np.minimum.accumulate(cost), color=f"C{k}", lw=2,
                label=f"{name}: lowest so far ({len(df)} evaluations)")
    ax.set_yscale("log")
    ax.set_xlabel("evaluation (30 training trials each)")
    ax.set_ylabel("training cost (sum over the trials)")
    ax.set_title("Tuning dynamic MPC: training cost per evaluation")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    save_figure(fig, dest, int(fig.dpi))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path, help="tuning output folders")
    ap.add_argument("--out", type=Path, required=True, help="PNG to write")
    ap.add_argument("--names", nargs="*", help="labels (default: folder names)")
    args = ap.parse_args(argv)
    names = args.names or [r.name for r in args.runs]
    if len(names) != len(args.runs):
        ap.error(f"--names: {len(names)} labels for {len(args.runs)} runs")
    try:
        logs = {n: read_log(r) for n, r in zip(names, args.runs, strict=True)}
    except DatasetError as err:
        ap.exit(2, f"clutter-tune curves: error: {err}\n")
    keys = {df["setting_key"].iloc[0] for df in logs.values()}
    if len(keys) > 1:
        print("warning: the runs have different training settings; their costs are not "
              "comparable")
    plot_curves(logs, args.out)
    print(summary(logs).to_string(index=False))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
