"""Solver failures and sustained forces, per cell (issue 39; issue 38 item 3).

Two per-trial measures, summed up per cell:

- **Solver failures.** The ticks whose controller did not solve its problem as designed, by
  kind: the trial's ``step_statuses`` (``{"elastic:impulse+box": 12, …}``, every issued
  command whose status is not ``"solved"``; controllers/base.py, ``Command.status``). A
  status ``action:kind`` names what the controller did (``held``: q_eq kept, the behaviour
  before controller revision 3; ``elastic``: the QP with its rows as exact penalties;
  ``fallback``: q_eq moved toward q) and which constraint families conflicted
  (:mod:`controllers.elastic`: ``impulse+box``, ``joint_limits+box``, …; ``consistent``: the
  rows were feasible and the solver's failure numerical). Rows stored before the column
  existed count their ``solver_failures`` instead, of kind ``unrecorded``.
- **The sustained-force rule.** The longest run of consecutive ticks at which some taxel
  read more than :data:`HOLD_FACTOR` × f_thr, in seconds (ticks × the trial's control
  period, ``duration / n_steps``), from the forces table's ticks (forces version 2); a
  trial breaks the rule when that run is longer than :data:`HOLD_LIMIT`.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.compute as pc

from clutterbench import dataset

from .cells import Cells
from .schema import STATUSES_COLUMN

__all__ = ["HOLD_FACTOR", "HOLD_LIMIT", "FLAG_SHARE", "failure_kinds", "force_runs",
           "failure_table", "failure_markdown", "longest_run"]

#: A sustained force is one above this multiple of the trial's f_thr.
HOLD_FACTOR = 3.0
#: ... held for longer than this, in a row [s].
HOLD_LIMIT = 1.0
#: A cell is named when more than this share of its ticks had a solver failure.
FLAG_SHARE = 0.01


def failure_kinds(trials: pd.DataFrame) -> list[Counter[str]]:
    """Per trial row, its ticks by failure status: the ``step_statuses`` JSON, or, where it
    is null (or the column absent), ``{"unrecorded": solver_failures}`` (nothing when that
    is 0 or unknown)."""
    n_rows = len(trials)
    # Plain lists: indexing a pandas Series row by row cost ~45 µs a row (9 s at 10⁵ rows).
    statuses = (trials[STATUSES_COLUMN].astype(object).tolist() if STATUSES_COLUMN in trials
                else [None] * n_rows)
    fails = (trials["solver_failures"].astype(object).tolist() if "solver_failures" in trials
             else [None] * n_rows)
    out: list[Counter[str]] = []
    for s, n in zip(statuses, fails, strict=True):
        if isinstance(s, str):
            out.append(Counter({str(k): int(v) for k, v in json.loads(s).items()}))
            continue
        out.append(Counter({"unrecorded": int(n)}) if n is not None and not pd.isna(n)
                   and n > 0 else Counter())
    return out


def longest_run(ticks: np.ndarray) -> int:
    """The longest run of consecutive integers in ``ticks`` (any order, repeats allowed)."""
    t = np.unique(np.asarray(ticks, np.int64))
    if t.size == 0:
        return 0
    breaks = np.flatnonzero(np.diff(t) != 1)
    edges = np.concatenate(([-1], breaks, [t.size - 1]))
    return int(np.diff(edges).max())


def force_runs(root: str | Path, trials: pd.DataFrame, factor: float = HOLD_FACTOR
               ) -> pd.Series | None:
    """Per trial row (index aligned with ``trials``), the longest run of ticks with some
    taxel above ``factor`` × its f_thr, in seconds; None when the store's forces hold no
    ticks (forces version 1). Reads ``trial_key``, ``force`` and ``tick`` part by part,
    keeping only the samples above ``factor`` × the smallest threshold."""
    parts = dataset.committed_forces(root)
    runs = pd.Series(0.0, index=trials.index)
    if not parts:
        return runs
    if "tick" not in dataset.read_part_schema(parts[0]).names:
        return None
    thr = trials.set_index(trials["trial_key"].astype(str))["f_threshold"].astype(float)
    thr = thr[~thr.index.duplicated()]
    floor = factor * float(thr.min()) if len(thr) else np.inf
    ticks: dict[str, list[np.ndarray]] = {}
    for part in parts:
        t = dataset.read_part(part, ["trial_key", "force", "tick"])
        t = t.filter(pc.greater(t["force"], floor)).to_pandas()
        if t.empty:
            continue
        if t["tick"].isna().any():
            return None
        t["trial_key"] = t["trial_key"].astype(str)
        t = t[t["trial_key"].isin(thr.index)]
        t = t[t["force"].to_numpy(float) > factor * thr[t["trial_key"]].to_numpy()]
        for key, g in t.groupby("trial_key", sort=False):
            ticks.setdefault(str(key), []).append(g["tick"].to_numpy())
    dt = (trials["duration"].astype(float) / trials["n_steps"].astype(float)
          if {"duration", "n_steps"} <= set(trials) else pd.Series(np.nan, trials.index))
    keys = trials["trial_key"].astype(str).to_numpy()
    for i, key in enumerate(keys):
        if key in ticks:
            runs.iloc[i] = longest_run(np.concatenate(ticks[key])) * float(dt.iloc[i])
    return runs


def failure_table(trials: pd.DataFrame, cells: Cells, runs: pd.Series | None) -> pd.DataFrame:
    """One row per cell (valid trials only): trials, ticks, the ticks with a solver failure
    (and their share), the trials with one, the failures by kind, the fallbacks that q_eq
    was not solved for (``solver_failures``), and, from ``runs``, the longest sustained-force
    run and the trials above :data:`HOLD_LIMIT`."""
    kinds = failure_kinds(trials)
    valid = cells.valid
    steps = (trials["n_steps"].fillna(0).astype(float).to_numpy() if "n_steps" in trials
             else np.zeros(len(trials)))
    unsolved = (trials["solver_failures"].fillna(0).astype(float).to_numpy()
                if "solver_failures" in trials else np.zeros(len(trials)))
    rows = []
    for cid, cell in cells.cells.iterrows():
        sel = np.flatnonzero((cells.trial_cell == cid) & valid)
        total: Counter[str] = Counter()
        for i in sel:
            total.update(kinds[i])
        ticks = float(steps[sel].sum())
        failed = float(sum(total.values()))
        row: dict[str, object] = {
            "cell": cell["label"], "controller": cell["controller"], "trials": int(sel.size),
            "ticks": int(ticks), "failed_ticks": int(failed),
            "failed_share": failed / ticks if ticks else np.nan,
            "trials_with_failures": int(sum(1 for i in sel if kinds[i])),
            "unsolved_ticks": int(unsolved[sel].sum()),
            "kinds": "; ".join(f"{k} {v}" for k, v in sorted(
                total.items(), key=lambda kv: (-kv[1], kv[0]))),
        }
        if runs is not None:
            r = runs.to_numpy(float)[sel]
            row["longest_hold_s"] = float(r.max()) if r.size else np.nan
            row["trials_holding"] = int((r > HOLD_LIMIT).sum())
        rows.append(row)
    return pd.DataFrame(rows)


def failure_markdown(table: pd.DataFrame) -> list[str]:
    """The section's lines: which cells had more than :data:`FLAG_SHARE` of their ticks
    fail, with the kinds, then the table of every cell."""
    flagged = table[table["failed_share"] > FLAG_SHARE]
    lines = [f"Cells where more than {100 * FLAG_SHARE:g} % of ticks had a solver failure:"
             + (" none." if flagged.empty else ""), *([] if flagged.empty else [""])]
    for r in flagged.itertuples(index=False):
        lines.append(f"- **{r.cell}**: {100 * float(r.failed_share):.2f} % of ticks "
                     f"({r.failed_ticks:,} of {r.ticks:,}, in {r.trials_with_failures} of "
                     f"{r.trials} trials): {r.kinds}")
    holds = "longest_hold_s" in table
    head = ("| cell | trials | ticks | failed ticks | share | trials with failures | "
            "failures by kind | q_eq unsolved |")
    rule = "| --- | --- | --- | --- | --- | --- | --- | --- |"
    if holds:
        head += (f" longest run above {HOLD_FACTOR:g} × f_thr [s] | trials above it for "
                 f"> {HOLD_LIMIT:g} s |")
        rule += " --- | --- |"
    lines += ["", head, rule]
    for r in table.itertuples(index=False):
        share = float(r.failed_share)
        line = (f"| {r.cell} | {r.trials} | {r.ticks:,} | {r.failed_ticks:,} | "
                f"{'—' if not np.isfinite(share) else f'{100 * share:.3f} %'} | "
                f"{r.trials_with_failures} | {r.kinds or '—'} | {r.unsolved_ticks:,} |")
        if holds:
            line += f" {float(r.longest_hold_s):.2f} | {r.trials_holding} |"
        lines.append(line)
    return lines
