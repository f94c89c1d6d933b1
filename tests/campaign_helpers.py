"""Running the campaign app as a subprocess and reading what it stored."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd

from campaign.store import ResultStore

#: Columns that measure wall time and so differ between runs; everything else must not.
TIMING = ["step_time_median", "step_time_p99", "step_time_max", "build_time_median",
          "solve_time_median", "wall_time"]

#: A fast cell: the naive controller, short trials, no progress bar.
FAST = ["controller=naive", "world.n_objects=20", "task.f_threshold=5", "task.timeout=4",
        "campaign.progress=false"]


def run_app(store: Path, *overrides: str, check: bool = True, timeout: float = 300,
            **kw) -> subprocess.CompletedProcess:
    flags = [o for o in overrides if o.startswith("-")]  # Hydra wants flags first
    rest = [o for o in overrides if not o.startswith("-")]
    cmd = [sys.executable, "-m", "campaign", *flags, f"store.path={store}", *rest]
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, **kw)
    if check and res.returncode != 0:
        raise AssertionError(
            f"exit {res.returncode}\nstdout:\n{res.stdout}\nstderr:\n{res.stderr}")
    return res


def stored(store: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Trials (sorted by key, timing columns dropped) and forces (sorted) of a dataset."""
    s = ResultStore(store)
    trials = s.read_trials().to_pandas().drop(columns=TIMING)
    trials = trials.sort_values("trial_key").reset_index(drop=True)
    f = s.read_forces().to_pandas()
    f["trial_key"] = f["trial_key"].astype(str)
    # Within a trial the samples keep their time order; trials are sorted by key.
    f = f.sort_values("trial_key", kind="stable").reset_index(drop=True)
    return trials, f
