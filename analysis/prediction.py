"""The §5 prediction-accuracy experiment (paper Figs. 8 and 10): per setting (``free``,
``contact``) and horizon step, the median and quartiles of the absolute prediction error
beside the median magnitude of the actual joint-angle change.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["summarise_prediction"]

ALL_JOINTS = "all"


def _summary(df: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    g = df.groupby(keys, sort=True)
    err = g["error"].quantile([0.25, 0.5, 0.75]).unstack()
    act = g["abs_actual"].quantile([0.25, 0.5, 0.75]).unstack()
    out = pd.DataFrame({
        "n": g.size(),
        "error_p25": err[0.25], "error_median": err[0.5], "error_p75": err[0.75],
        "actual_p25": act[0.25], "actual_median": act[0.5], "actual_p75": act[0.75],
    })
    return out.reset_index()


def summarise_prediction(prediction: pd.DataFrame) -> pd.DataFrame:
    """Quartiles of |error| and |actual change| [rad] per (setting, joint, horizon_step).

    Rows with ``joint == "all"`` pool the joints (what Figs. 8 and 10 show); the others are
    per joint. Quantiles use numpy's linear definition.
    """
    df = pd.DataFrame({
        "setting": prediction["setting"].astype(str).to_numpy(),
        "horizon_step": prediction["horizon_step"].to_numpy(np.int64),
        "joint": prediction["joint"].to_numpy(np.int64),
        "error": np.abs(prediction["error"].to_numpy(float)),
        "abs_actual": np.abs(prediction["actual_change"].to_numpy(float)),
    })
    pooled = _summary(df, ["setting", "horizon_step"])
    pooled.insert(1, "joint", ALL_JOINTS)
    per_joint = _summary(df, ["setting", "joint", "horizon_step"])
    per_joint["joint"] = per_joint["joint"].astype(str)
    cols = ["setting", "joint", "horizon_step", "n", "error_p25", "error_median", "error_p75",
            "actual_p25", "actual_median", "actual_p75"]
    out = pd.concat([pooled[cols], per_joint[cols]], ignore_index=True)
    # Free space first, as in the paper (Fig. 8 before Fig. 10); other settings after.
    rank = out["setting"].map({"free": 0, "contact": 1}).fillna(2)
    return out.assign(_rank=rank).sort_values(
        ["_rank", "setting", "joint", "horizon_step"], kind="stable"
    ).drop(columns="_rank").reset_index(drop=True)
