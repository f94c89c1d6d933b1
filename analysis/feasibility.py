"""Which failures were avoidable: the feasibility reference beside every success rate.

A dataset may hold a ``feasibility`` table (docs/dataset.md; written by
``clutter-feasibility``): for each trial, whether a collision-free path exists from the start
pose to the goal region among the fixed obstacles (a joint-grid search; dynamics, contact
and movable obstacles ignored). A controller's failure on a feasible problem was avoidable
in principle; a failure on an infeasible one was not avoidable without pushing through.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from clutterbench.commands import command_line

from .cells import Cells
from .stats import wilson_interval
from .tables import Block, DisplayTable, fmt_pct

__all__ = ["FAILURE_OUTCOMES", "compute_feasibility", "feasibility_display"]

#: Failure outcomes counted on feasible problems, in display order.
FAILURE_OUTCOMES: tuple[str, ...] = ("force_limit", "stuck", "timeout")


def compute_feasibility(trials: pd.DataFrame, cells: Cells, feasible: pd.Series,
                        confidence: float = 0.95) -> pd.DataFrame:
    """One row per cell: the setting's feasible share and the cell's success among them.

    Args:
        trials: the trials table (valid and error rows; error rows are left out).
        cells: cells of ``trials`` (:func:`analysis.cells.build_cells`).
        feasible: per trial row, True/False, or NaN where no answer is stored.
        confidence: level of the Wilson intervals.

    Returns:
        columns setting, controller, n_valid, n_known (trials with an answer), n_feasible,
        feasible_share (+ ci), success_rate, success_feasible (+ ci: successes among the
        feasible trials), n_success_infeasible, and one ``fail_<outcome>`` count per
        :data:`FAILURE_OUTCOMES` of failures on feasible trials.
    """
    f = pd.Series(feasible).reset_index(drop=True)
    known = f.notna().to_numpy() & cells.valid
    yes = known & (f.fillna(False).astype(bool).to_numpy())
    success = trials["success"].to_numpy(bool)
    outcome = trials["outcome"].to_numpy(object)
    rows = []
    for cid, cell in cells.cells.iterrows():
        here = (cells.trial_cell == cid) & cells.valid
        k, y = here & known, here & yes
        n_known, n_yes = int(k.sum()), int(y.sum())
        share_lo, share_hi = wilson_interval(n_yes, n_known, confidence)
        s_yes = int((y & success).sum())
        s_lo, s_hi = wilson_interval(s_yes, n_yes, confidence)
        row = {
            "setting": cells.settings.at[cell["setting"], "label"],
            "controller": cell["controller"],
            "n_valid": int(here.sum()),
            "n_known": n_known,
            "n_feasible": n_yes,
            "feasible_share": n_yes / n_known if n_known else np.nan,
            "feasible_ci_low": float(share_lo), "feasible_ci_high": float(share_hi),
            "success_rate": float(success[here].mean()) if here.any() else np.nan,
            "success_feasible": s_yes / n_yes if n_yes else np.nan,
            "success_feasible_ci_low": float(s_lo), "success_feasible_ci_high": float(s_hi),
            "n_success_infeasible": int((k & ~y & success).sum()),
        }
        for o in FAILURE_OUTCOMES:
            row[f"fail_{o}"] = int((y & (outcome == o)).sum())
        rows.append(row)
    return pd.DataFrame(rows)


def unanswered_note(frame: pd.DataFrame, store: str | Path) -> str | None:
    """The note saying how many valid trials have no feasibility answer (stored after the
    last ``clutter-feasibility`` run) and the command that answers them; None when all do."""
    missing = int((frame["n_valid"] - frame["n_known"]).sum())
    if not missing:
        return None
    command = command_line("clutter-feasibility", {"store.path": store})
    return (f"{missing:,} of the {int(frame['n_valid'].sum()):,} valid trials have no "
            "feasibility answer (stored after the last clutter-feasibility run, or it was "
            "interrupted): the feasible shares are over the answered trials only (the "
            f"\"known\" count). Run `{command}` to answer them.")


def feasibility_display(frame: pd.DataFrame, method: str, store: str | Path = "DIR"
                        ) -> DisplayTable:
    """The feasibility table for people: one block per setting, one row per controller;
    a note says how many trials lack an answer (:func:`unanswered_note`)."""
    header = ["Controller", "Feasible share [95 % CI] (feasible/known)", "Success rate",
              "Success on feasible [95 % CI]", "Failures on feasible: "
              + ", ".join(FAILURE_OUTCOMES), "Successes on infeasible"]
    blocks = []
    for setting, g in frame.groupby("setting", sort=False):
        rows = []
        for r in g.itertuples(index=False):
            fails = sum(getattr(r, f"fail_{o}") for o in FAILURE_OUTCOMES)
            rows.append([
                str(r.controller),
                fmt_pct(r.feasible_share, r.feasible_ci_low, r.feasible_ci_high)
                + f" ({r.n_feasible}/{r.n_known})",
                fmt_pct(r.success_rate),
                fmt_pct(r.success_feasible, r.success_feasible_ci_low,
                        r.success_feasible_ci_high),
                f"{fails}: " + ", ".join(str(getattr(r, f"fail_{o}")) for o in FAILURE_OUTCOMES),
                str(r.n_success_infeasible),
            ])
        blocks.append(Block(str(setting), rows))
    notes = [
        f"Feasible: a collision-free path from the start pose to the goal region exists among "
        f"the fixed obstacles ({method}); dynamics, contact and movable obstacles ignored.",
        "Failures on feasible problems were avoidable in principle; a success on an "
        "infeasible problem means the arm pushed its way through (compliant contact).",
    ]
    missing = unanswered_note(frame, store)
    if missing:
        notes.insert(0, missing)
    return DisplayTable(header, blocks, "Feasibility reference: which failures were avoidable",
                        notes)
