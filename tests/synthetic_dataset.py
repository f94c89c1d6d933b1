"""Tiny hand-built results datasets whose report is known by hand (used by the
``test_analysis_*`` tests; built with :mod:`analysis.synthetic`, schema as docs/dataset.md).

Setting "20 objects, 5 N" (trials 0-3 are the same environments for both controllers):

    trial  dyn                         qs
    0      success 10 s  [1, 2, 3, 4]  success 20 s  [8, 9]
    1      success 12 s  [5.5, 0.7]    force_limit   [50, 3, 2]
    2      success 14 s  []            success 30 s  [6]
    3      error         [100]         success 25 s  [4.5, 7.5]

    dyn: 3/3 valid (1 error excluded), qs: 3/4; completed by both: trials 0 and 2,
    mean time dyn (10 + 14) / 2 = 12 s, qs (20 + 30) / 2 = 25 s, speed-up 25 / 12.

Setting "80 objects, 5 N": dyn timeout, timeout (0/2; no successes, no samples);
qs success 40 s, timeout (1/2) -> no shared successes: time n/a.
Setting "80 objects, 25 N": both controllers 0/2 -> z-test undefined (n/a).
One force sample has a trial_key with no trial row (an orphan).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from analysis.synthetic import complete_trials, write_dataset, write_forces_part

DYN, QS = "dyn", "qs"

#: (n_objects, f_threshold, controller, trial_index, outcome, time, forces)
ROWS = [
    (20, 5.0, DYN, 0, "success", 10.0, [1, 2, 3, 4]),
    (20, 5.0, DYN, 1, "success", 12.0, [5.5, 0.7]),
    (20, 5.0, DYN, 2, "success", 14.0, []),
    (20, 5.0, DYN, 3, "error", np.nan, [100]),
    (20, 5.0, QS, 0, "success", 20.0, [8, 9]),
    (20, 5.0, QS, 1, "force_limit", 31.0, [50, 3, 2]),
    (20, 5.0, QS, 2, "success", 30.0, [6]),
    (20, 5.0, QS, 3, "success", 25.0, [4.5, 7.5]),
    (80, 5.0, DYN, 0, "timeout", 100.0, []),
    (80, 5.0, DYN, 1, "timeout", 100.0, []),
    (80, 5.0, QS, 0, "success", 40.0, [2.5]),
    (80, 5.0, QS, 1, "timeout", 100.0, [1.5, 30]),
    (80, 25.0, DYN, 0, "timeout", 100.0, [26]),
    (80, 25.0, DYN, 1, "timeout", 100.0, []),
    (80, 25.0, QS, 0, "timeout", 100.0, []),
    (80, 25.0, QS, 1, "timeout", 100.0, [27, 28]),
]


def tiny_frames() -> tuple[pd.DataFrame, dict[str, np.ndarray]]:
    """The trials table and the samples per trial_key of the tiny dataset."""
    trials = complete_trials(pd.DataFrame({
        "n_objects": [r[0] for r in ROWS],
        "f_threshold": [r[1] for r in ROWS],
        "controller": [r[2] for r in ROWS],
        "trial_index": [r[3] for r in ROWS],
        "outcome": [r[4] for r in ROWS],
        "duration": [r[5] for r in ROWS],
    }))
    forces = {k: np.asarray(r[6], np.float32) for k, r in zip(trials["trial_key"], ROWS,
                                                             strict=True)}
    return trials, forces


def samples(n_objects: int, f_threshold: float, controller: str, valid_only: bool = True):
    """The concatenated samples of one cell, as the report must pool them [N]."""
    out = [np.asarray(r[6], np.float32) for r in ROWS
           if r[:3] == (n_objects, f_threshold, controller)
           and not (valid_only and r[4] == "error")]
    return np.concatenate(out) if out else np.empty(0, np.float32)


def write_tiny(root: Path, n_parts: int = 2, orphan: bool = True, prediction=None) -> Path:
    """Write the tiny dataset (and one orphan sample) to ``root``."""
    trials, forces = tiny_frames()
    write_dataset(root, trials, forces, prediction=prediction, n_parts=n_parts)
    if orphan:
        write_forces_part(root, "part-orphan-00000.parquet", ["no-such-trial"],
                          [np.array([77.0], np.float32)])
        # A forces part counts only beside its trials twin; this one holds no rows.
        schema = pq.read_schema(next((root / "trials").glob("*.parquet")))
        pq.write_table(schema.empty_table(), root / "trials" / "part-orphan-00000.parquet")
    return root
