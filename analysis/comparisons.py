"""Pairwise comparisons of controllers within each setting: success rates (pooled
two-proportion z-test) and time to complete (speed-up on the pair's matched successes,
paired Wilcoxon signed-rank test).

For each setting, every pair (a, b) with a before b in report order is compared once.
"""

from __future__ import annotations

from itertools import combinations
from typing import Any

import numpy as np
import pandas as pd

from .cells import Cells
from .matched import pair_times
from .options import ReportOptions
from .stats import two_proportion_ztest
from .tables import Block, DisplayTable, fmt, fmt_ci, fmt_p, fmt_pct

__all__ = ["compute_comparisons", "significance_display", "speedup_display"]


def compute_comparisons(
    table1: pd.DataFrame, cells: Cells, wide: pd.DataFrame, options: ReportOptions
) -> pd.DataFrame:
    """One row per setting and controller pair: z-test on success rates, speed-up of a over
    b (mean time of b / mean time of a on the trials both completed) and its tests."""
    rows = []
    for sid, setting in cells.settings.iterrows():  # settings × pairs: a handful of rows
        sub = table1[table1["setting"] == setting["label"]].set_index("controller")
        ctrls = [c for c in cells.controllers_in(sid) if sub.at[c, "n_valid"] > 0]
        for a, b in combinations(ctrls, 2):
            ka, na = int(sub.at[a, "n_success"]), int(sub.at[a, "n_valid"])
            kb, nb = int(sub.at[b, "n_success"]), int(sub.at[b, "n_valid"])
            zt = two_proportion_ztest(ka, na, kb, nb)
            pt = pair_times(
                wide, sid, a, b, seed=options.seed, n_resamples=options.n_resamples,
                confidence=options.confidence, identity=(setting["label"], a, b),
            )
            rows.append({
                "setting": setting["label"],
                **{c: setting[c] for c in cells.setting_columns},
                "controller_a": a,
                "controller_b": b,
                "n_a": na, "success_a": ka, "rate_a": zt.p1,
                "n_b": nb, "success_b": kb, "rate_b": zt.p2,
                "z": zt.z,
                "p_value": zt.p_value,
                "significant": (zt.p_value < options.alpha) if np.isfinite(zt.p_value) else None,
                "n_matched": pt.n,
                "time_a": pt.mean_a,
                "time_b": pt.mean_b,
                "speedup": pt.speedup,
                "speedup_ci_low": pt.speedup_ci[0],
                "speedup_ci_high": pt.speedup_ci[1],
                "wilcoxon_p": pt.wilcoxon_p,
                "time_significant": (
                    (pt.wilcoxon_p < options.alpha) if np.isfinite(pt.wilcoxon_p) else None
                ),
            })
    columns = ["setting", *cells.setting_columns, "controller_a", "controller_b", "n_a",
               "success_a", "rate_a", "n_b", "success_b", "rate_b", "z", "p_value",
               "significant", "n_matched", "time_a", "time_b", "speedup", "speedup_ci_low",
               "speedup_ci_high", "wilcoxon_p", "time_significant"]
    return pd.DataFrame(rows, columns=columns)


def _yes_no(x: object) -> str:
    if x is None or (isinstance(x, float) and np.isnan(x)):
        return "n/a"
    return "yes" if bool(x) else "no"


def _why_no_z(r: Any) -> str:
    """Why a pair's z-test is undefined ("" when it is not): an empty sample, or a pooled
    rate of 0 or 1 (every trial of both failed, or succeeded: no variance)."""
    if not r.n_a or not r.n_b:
        return "a controller has no trials"
    if np.isfinite(r.z):
        return ""
    pooled = (r.success_a + r.success_b) / (r.n_a + r.n_b)
    return "every trial succeeded" if pooled >= 1 else ("no trial succeeded" if pooled <= 0
                                                        else "undefined")


def _blocks(comp: pd.DataFrame, render) -> list[Block]:
    blocks = []
    for label, sub in comp.groupby("setting", sort=False):
        blocks.append(Block(str(label), [render(r) for r in sub.itertuples(index=False)]))
    return blocks


def significance_display(comp: pd.DataFrame, options: ReportOptions) -> DisplayTable:
    """Two-proportion z-tests on success rates, one row per pair and setting."""
    header = ["Controllers (a vs b)", "Success a", "Success b", "z", "p-value",
              f"p < {options.alpha:g}"]
    def cells(r: Any) -> list[str]:
        why = _why_no_z(r)
        return [f"{r.controller_a} vs {r.controller_b}",
                f"{fmt_pct(r.rate_a)} ({r.success_a}/{r.n_a})",
                f"{fmt_pct(r.rate_b)} ({r.success_b}/{r.n_b})",
                *((fmt(r.z, 2), fmt_p(r.p_value), _yes_no(r.significant)) if not why
                  else (f"n/a: {why}",) * 3)]

    blocks = _blocks(comp, cells)
    return DisplayTable(
        header, blocks, "Success rates: pooled two-proportion z-test (two-sided)",
        ["z = (p_a − p_b) / sqrt(p(1 − p)(1/n_a + 1/n_b)), p pooled (McClave et al. 2008); "
         "n/a where a sample is empty or the pooled rate is 0 or 1."],
    )


def speedup_display(comp: pd.DataFrame, options: ReportOptions) -> DisplayTable:
    """Speed-ups and paired Wilcoxon tests on time to complete, one row per pair."""
    conf = f"{100 * options.confidence:g} %"
    header = ["Controllers (a vs b)", "Successes of this pair (not Table 1's)",
              "Time a [s]", "Time b [s]",
              f"Speed-up b/a [{conf} CI]", "Wilcoxon p", f"p < {options.alpha:g}"]
    def cells(r: Any) -> list[str]:
        if not r.n_matched:
            return [f"{r.controller_a} vs {r.controller_b}", "0",
                    *(("n/a: no shared successes",) * 5)]
        same = "n/a: every pair's times are equal"
        return [f"{r.controller_a} vs {r.controller_b}", str(r.n_matched), fmt(r.time_a, 2),
                fmt(r.time_b, 2), fmt_ci(r.speedup, r.speedup_ci_low, r.speedup_ci_high, 2),
                fmt_p(r.wilcoxon_p) if np.isfinite(r.wilcoxon_p) else same,
                _yes_no(r.time_significant) if np.isfinite(r.wilcoxon_p) else same]

    blocks = _blocks(comp, cells)
    return DisplayTable(
        header, blocks, "Time to complete on the trials both controllers of each pair "
        "completed (matched per pair: its n and times differ from Table 1's, which match "
        "across all controllers)",
        ["Speed-up = mean time of b / mean time of a (> 1: a is faster), paired bootstrap "
         "interval over matched trials; Wilcoxon signed-rank test on the paired times."],
    )
