"""What a tuning run leaves behind: the Pareto front (CSV, Markdown, PNG) and the tuned
controller config (``conf/controller/dynamic_mpc_tuned.yaml``, with a copy in the output).

The Pareto front is over the logged evaluations with *comparable success*: those whose
success count is within ``success_tolerance`` of the best count (the paper tuned "mostly in
the space where success rates remained on the same order of magnitude"). Among them an
evaluation is on the front when no other is both faster (mean time to complete over its
successful trials) and gentler (force cost per trial: the two force terms of the cost).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from clutterbench.dataset import atomic_path, write_text
from clutterbench.figures import save_figure

__all__ = ["comparable", "pareto_mask", "pareto_table", "write_pareto", "markdown",
           "tuned_config_text", "write_text_atomic"]

X, Y = "mean_time_to_complete", "force_cost"


def comparable(evals: pd.DataFrame, tolerance: int) -> pd.DataFrame:
    """Evaluations with at least one success and a success count ≥ best − tolerance."""
    ok = evals[evals["n_success"] > 0]
    if ok.empty:
        return ok
    return ok[ok["n_success"] >= ok["n_success"].max() - tolerance]


def pareto_mask(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """True where no other point is ≤ in both coordinates and < in one (minimising both)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    le = (x[None, :] <= x[:, None]) & (y[None, :] <= y[:, None])
    lt = (x[None, :] < x[:, None]) | (y[None, :] < y[:, None])
    return np.asarray(~(le & lt).any(axis=1), dtype=bool)


def pareto_table(evals: pd.DataFrame, names: Sequence[str], tolerance: int) -> pd.DataFrame:
    """The front, sorted by time: index, successes, time, force cost, total, parameters."""
    cand = comparable(evals, tolerance)
    cols = ["eval_index", "n_success", "n_trials", X, Y, "cost_total", *names]
    if cand.empty:
        return pd.DataFrame(columns=cols)
    front = cand[pareto_mask(cand[X].to_numpy(), cand[Y].to_numpy())]
    return front[cols].sort_values([X, Y]).reset_index(drop=True)


def markdown(df: pd.DataFrame, digits: int = 4) -> str:
    """A GitHub Markdown table (no extra dependency)."""
    def cell(v: Any) -> str:
        if isinstance(v, float | np.floating):
            return "n/a" if not math.isfinite(v) else f"{v:.{digits}g}"
        return str(v)
    head = "| " + " | ".join(map(str, df.columns)) + " |"
    rule = "| " + " | ".join("---" for _ in df.columns) + " |"
    body = ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join([head, rule, *body]) + "\n"


def write_text_atomic(dest: Path, text: str) -> None:
    """Write ``text`` to ``dest`` atomically (the dataset's one atomic write)."""
    write_text(dest, text)


def _plot(evals: pd.DataFrame, cand: pd.DataFrame, front: pd.DataFrame, best: int,
          dest: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import LogLocator, MaxNLocator, ScalarFormatter

    fig, ax = plt.subplots(figsize=(6.4, 4.6), dpi=120)
    rest = evals[(evals["n_success"] > 0) & ~evals["eval_index"].isin(cand["eval_index"])]
    ax.scatter(rest[X], rest[Y], s=14, c="0.8", label="lower success")
    sc = ax.scatter(cand[X], cand[Y], s=18, c=cand["eval_index"], cmap="viridis",
                    label="comparable success")
    ax.plot(front[X], front[Y], "o-", mfc="none", c="C3", ms=9, label="Pareto front")
    # The start as a hollow square under a filled star, so that either shows when they are
    # the same evaluation.
    start_style: dict[str, Any] = dict(marker="s", s=170, facecolors="none", edgecolors="k",
                                       linewidths=1.5, zorder=5)
    marks: tuple[tuple[str, int, dict[str, Any]], ...] = (
             ("start (x0)", 0, start_style),
             ("best cost" + (" (= start)" if best == 0 else ""), best,
              dict(marker="*", s=200, c="gold", edgecolors="k", linewidths=0.8, zorder=6)))
    for name, idx, style in marks:
        row = evals[evals["eval_index"] == idx]
        if len(row) and row["n_success"].iloc[0] > 0:
            ax.scatter(row[X], row[Y], label=name, **style)
    bar = fig.colorbar(sc, ax=ax, label="evaluation index")
    bar.locator = MaxNLocator(integer=True)  # evaluations are counted, not measured
    bar.update_ticks()
    ax.set_xlabel("mean time to complete over successful trials [s]")
    ax.set_ylabel("force cost per trial")
    shown = pd.concat([rest[Y], cand[Y]])
    if len(shown) and (shown > 0).all():
        ax.set_yscale("log")
        ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        ax.yaxis.set_major_formatter(ScalarFormatter())
        ax.yaxis.set_minor_formatter(plt.NullFormatter())
    else:  # a zero force cost: linear near zero
        ax.set_yscale("symlog", linthresh=1.0)
    ax.set_title(f"Tuning evaluations: time against force ({len(evals)} evaluations)")
    ax.legend(fontsize=8, loc="best")
    save_figure(fig, dest, int(fig.dpi))


def write_pareto(evals: pd.DataFrame, names: Sequence[str], tolerance: int, best: int,
                 out: Path) -> pd.DataFrame:
    """Write ``pareto.csv``, ``pareto.md`` and ``pareto.png`` into ``out``; returns the front."""
    front = pareto_table(evals, names, tolerance)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "pareto.csv") as tmp:
        front.to_csv(tmp, index=False)
    top = int(evals["n_success"].max()) if len(evals) else 0
    write_text_atomic(out / "pareto.md", (
        f"Pareto front of {len(evals)} evaluations: mean time to complete [s] against force "
        f"cost per trial, among evaluations with ≥ {max(top - tolerance, 1)} successes "
        f"(best: {top}).\n\n" + markdown(front)))
    _plot(evals, comparable(evals, tolerance), front, best, out / "pareto.png")
    return front


def tuned_config_text(name: str, params: dict[str, Any], header: Sequence[str]) -> str:
    """The tuned controller config (fields of campaign.config.ControllerConf) with a
    comment header: composed over ``dynamic_mpc_schema`` as the package's controller configs
    are (a key that is no parameter is refused as it is composed), and, a record of the
    tuned point, with every parameter written out."""
    # Block style, as the hand-written controller configs: the params are all scalars now
    # (the gains are ${world.arm.*} references), which flow style would put on one line.
    body = yaml.safe_dump({"defaults": ["dynamic_mpc_schema", "_self_"], "name": name,
                           "kind": "dynamic_mpc", "params": params},
                          sort_keys=False, default_flow_style=False, allow_unicode=True)
    return "".join(f"# {line}\n" if line else "#\n" for line in header) + body
