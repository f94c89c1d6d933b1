"""A plain-text Table 1 of a stored campaign, printed at the end of a run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.compute as pc

from campaign.store import ResultStore

__all__ = ["summary_table", "print_summary"]


def summary_table(store_path: str | Path, campaign: str | None = None) -> pd.DataFrame:
    """Per setting and controller: trials, success rate, force percentiles, mean time.

    Force percentiles pool every sample above the noise threshold of the cell's trials;
    the mean time to complete is over the trials every controller of the setting completed.
    """
    store = ResultStore(store_path)
    t = store.read_trials(["trial_key", "campaign", "trial_index", "layout_seed", "n_objects",
                           "f_threshold", "controller", "outcome", "success",
                           "time_to_complete", "max_force"]).to_pandas()
    if campaign is not None:
        t = t[t["campaign"] == campaign]
    if t.empty:
        return pd.DataFrame()
    f = store.read_forces()
    fk = pc.dictionary_decode(f["trial_key"]) if f.num_rows else f["trial_key"]
    forces = pd.DataFrame({"trial_key": np.asarray(fk), "force": f["force"].to_numpy()})
    rows = []
    for (n, thr), setting in t.groupby(["n_objects", "f_threshold"]):
        ok = setting[setting["success"]]
        # Trials (by index and layout) that every controller of this setting completed.
        n_ctrl = setting["controller"].nunique()
        shared = ok.groupby(["trial_index", "layout_seed"])["controller"].nunique()
        shared = set(shared[shared == n_ctrl].index)
        for ctrl, cell in setting.groupby("controller"):
            valid = cell[cell["outcome"] != "error"]
            samples = forces.loc[forces["trial_key"].isin(cell["trial_key"]), "force"].to_numpy()
            in_shared = np.array([(i, s) in shared for i, s in
                                  zip(cell["trial_index"], cell["layout_seed"], strict=True)],
                                 dtype=bool)
            both = cell[cell["success"].to_numpy() & in_shared]
            rows.append({
                "objects": n, "threshold [N]": thr, "controller": ctrl,
                "trials": len(valid), "errors": len(cell) - len(valid),
                "success": f"{valid['success'].mean():.1%}" if len(valid) else "n/a",
                "p99 [N]": f"{np.percentile(samples, 99):.1f}" if samples.size else "n/a",
                "p99.9 [N]": f"{np.percentile(samples, 99.9):.1f}" if samples.size else "n/a",
                "max [N]": f"{valid['max_force'].max():.1f}" if len(valid) else "n/a",
                "time (shared) [s]": (f"{both['time_to_complete'].mean():.1f} ({len(both)})"
                                      if len(both) else "n/a"),
            })
    return pd.DataFrame(rows)


def print_summary(store_path: str | Path, campaign: str | None = None) -> None:
    table = summary_table(store_path, campaign)
    print(f"\nSummary of {store_path}" + (f" (campaign {campaign})" if campaign else ""))
    print(table.to_string(index=False) if not table.empty else "(no trials stored)")
