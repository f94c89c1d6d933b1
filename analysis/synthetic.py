"""Synthetic results datasets with the exact schema of ``docs/dataset.md``, for tests and the
benchmark. Nothing here runs a simulation: the values are drawn (or given by hand) so that
the report's answers are known.

    write_dataset(tmp / "ds", trials_frame, {"key-a": np.array([1.0, 2.0], np.float32)})
    synthetic_campaign(tmp / "big", trials_per_cell=1250, mean_samples=5000)
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from clutterbench import dataset
from clutterbench.dataset import PREDICTION_SCHEMA, TRIALS_SCHEMA, forces_table

__all__ = [
    "complete_trials",
    "write_dataset",
    "write_forces_part",
    "synthetic_campaign",
    "synthetic_prediction",
]

_META = dataset.provenance({"schema_version": dataset.SCHEMA_VERSION,
                            "config": {"synthetic": True}})


def _key(*parts: object) -> str:
    return hashlib.sha1("/".join(map(str, parts)).encode()).hexdigest()[:20]


def complete_trials(partial: pd.DataFrame | Mapping[str, Sequence]) -> pd.DataFrame:
    """Fill every schema column that ``partial`` lacks with a plausible value.

    ``partial`` needs at least ``controller`` and ``outcome``; ``trial_key``,
    ``trial_index``, ``layout_seed`` and the settings default to distinct / paper values.
    A schema column with no default here is left null.
    """
    df = pd.DataFrame(partial).reset_index(drop=True)
    n = len(df)
    defaults: dict[str, object] = {
        "campaign": "synthetic", "n_objects": 20, "movable": False, "f_threshold": 5.0,
        "trial_index": np.arange(n), "controller_params": "{}", "world_params": "{}",
        "task_params": "{}", "path_length": 1.0, "final_distance": 0.01, "max_force": 0.0,
        "n_force_samples": 0, "n_steps": 100, "solver_failures": 0,
        "step_time_median": 1e-3, "step_time_p99": 2e-3, "step_time_max": 3e-3,
        "build_time_median": 4e-4, "solve_time_median": 6e-4, "wall_time": 1.0,
        "attempts": 1, "version": "0.1.0", "goal_index": 0, "testbed_revision": 2,
        "world": "planar",
    }
    for col, val in defaults.items():
        if col not in df:
            df[col] = val
    if "layout_seed" not in df:
        df["layout_seed"] = 1000 * df["n_objects"].astype(np.int64) + df["trial_index"]
    if "controller_kind" not in df:
        df["controller_kind"] = df["controller"]
    if "success" not in df:
        df["success"] = df["outcome"] == "success"
    if "duration" not in df:
        df["duration"] = np.where(df["outcome"] == "error", np.nan, 10.0)
    if "time_to_complete" not in df:
        df["time_to_complete"] = np.where(df["success"], df["duration"], np.nan)
    if "error" not in df:
        df["error"] = pd.Series("RuntimeError: synthetic", index=df.index).where(
            df["outcome"] == "error", None
        )
    if "trial_key" not in df:
        df["trial_key"] = [
            _key(*r) for r in df[["campaign", "n_objects", "movable", "f_threshold",
                                  "controller", "trial_index"]].itertuples(index=False)
        ]
    for col in TRIALS_SCHEMA.names:
        if col not in df:
            df[col] = None
    return df[TRIALS_SCHEMA.names]


def _write(root: Path, table_name: str, name: str, frame: pd.DataFrame | pa.Table,
           schema: pa.Schema | None = None) -> Path:
    """One part through the dataset's writer (atomic, with checksums and provenance)."""
    table = (frame if isinstance(frame, pa.Table)
             else pa.Table.from_pandas(frame, schema=schema, preserve_index=False))
    return dataset.write_part(root, table_name, name, table, _META)


def write_forces_part(root: str | Path, name: str, keys: Sequence[str],
                      samples: Sequence[np.ndarray]) -> Path:
    """Write one forces part file (samples per trial_key [N]) into ``root/forces``."""
    return _write(Path(root), dataset.FORCES, name, forces_table(keys, samples))


def write_dataset(
    root: str | Path,
    trials: pd.DataFrame | Mapping[str, Sequence],
    forces: Mapping[str, np.ndarray] | None = None,
    prediction: pd.DataFrame | None = None,
    n_parts: int = 1,
) -> Path:
    """Write a dataset directory from hand-made tables.

    Args:
        root: dataset directory to create.
        trials: trial rows (see :func:`complete_trials` for the columns that may be left out).
        forces: force samples per ``trial_key`` (arrays [N], or
            :class:`worlds.record.ForceSamples`-like objects); ``n_force_samples`` and
            (when left at 0) ``max_force`` of the trials are set from them.
        prediction: optional prediction rows in the dataset's ``PREDICTION_SCHEMA``.
        n_parts: split the trials (and their forces) over this many part files.
    """
    root = Path(root)
    df = complete_trials(trials)
    forces = dict(forces or {})
    counts = np.array([len(forces.get(k, ())) for k in df["trial_key"]], np.int64)
    df["n_force_samples"] = counts
    # A trial's samples: an array of forces, or anything with the forces table's columns
    # as attributes (its tick, link, taxel and s too).
    fmax = np.array([float(np.max(getattr(forces[k], "force", forces[k])))
                     if len(forces.get(k, ())) else 0.0 for k in df["trial_key"]])
    df["max_force"] = np.where(df["max_force"] > 0, df["max_force"], fmax)
    for p, part in enumerate(np.array_split(np.arange(len(df)), max(n_parts, 1))):
        sub = df.iloc[part]
        name = f"part-synthetic-{p:05d}.parquet"
        _write(root, dataset.TRIALS, name, sub, TRIALS_SCHEMA)
        keys = [k for k in sub["trial_key"] if len(forces.get(k, ()))]
        _write(root, dataset.FORCES, name, forces_table(keys, [forces[k] for k in keys]))
    if prediction is not None:
        _write(root, dataset.PREDICTION, "part-synthetic-00000.parquet",
               pd.DataFrame(prediction), PREDICTION_SCHEMA)
    return root


def synthetic_prediction(seed: int = 0, n_predictions: int = 200, horizon: int = 5,
                         n_joints: int = 3) -> pd.DataFrame:
    """A §5 prediction table: errors that grow with the horizon step, larger in contact."""
    rng = np.random.default_rng(seed)
    frames = []
    for setting, scale in (("free", 1e-3), ("contact", 4e-3)):
        n = n_predictions * horizon * n_joints
        step = np.tile(np.repeat(np.arange(1, horizon + 1), n_joints), n_predictions)
        actual = rng.normal(0.0, 0.02, n) * step
        predicted = actual + rng.normal(0.0, scale, n) * step
        frames.append(pd.DataFrame({
            "setting": setting, "start": np.repeat(np.arange(n_predictions), horizon * n_joints),
            "goal": 0, "tick": 0, "contacts": 0 if setting == "free" else 2,
            "horizon_step": step,
            "joint": np.tile(np.arange(n_joints), n_predictions * horizon),
            "predicted_change": predicted, "actual_change": actual,
            "error": np.abs(predicted - actual),
        }))
    return pd.concat(frames, ignore_index=True)


def synthetic_campaign(
    root: str | Path,
    *,
    trials_per_cell: int = 1250,
    n_objects: Sequence[int] = (20, 80),
    thresholds: Sequence[float] = (5.0, 25.0),
    controllers: Sequence[str] = ("dynamic_mpc", "quasistatic_mpc"),
    mean_samples: float = 5000.0,
    error_rate: float = 0.002,
    files_per_cell: int = 1,
    seed: int = 0,
) -> Path:
    """Write a campaign-sized dataset with realistic shapes, cell by cell (bounded memory).

    Forces: a lognormal bulk near the threshold with a heavier tail for quasistatic MPC;
    contact trials only (about 10 % of trials have no samples). Success rates fall with
    clutter; times are longer for quasistatic MPC. Matched trials share trial_index and
    layout_seed across controllers and thresholds.
    """
    root = Path(root)
    rng = np.random.default_rng(seed)
    for n_obj in n_objects:
        for thr in thresholds:
            for ci, ctrl in enumerate(controllers):
                n = trials_per_cell
                idx = np.arange(n)
                p_success = 0.78 if n_obj <= 20 else 0.28
                u = rng.random(n)
                outcome = np.where(u < error_rate, "error",
                                   np.where(u < p_success, "success",
                                            np.where(u < p_success + 0.1, "force_limit",
                                                     "timeout")))
                base = 11.0 if ci == 0 else 21.0
                duration = np.where(outcome == "error", np.nan,
                                    rng.gamma(9.0, base / 9.0, n))
                n_samples = np.where(rng.random(n) < 0.1, 0,
                                     rng.geometric(1.0 / mean_samples, n)).astype(np.int64)
                keys = [_key("synthetic", n_obj, False, thr, ctrl, i) for i in idx]
                trials = pd.DataFrame({
                    "trial_key": keys, "trial_index": idx, "layout_seed": 1000 * n_obj + idx,
                    "n_objects": n_obj, "f_threshold": float(thr), "controller": ctrl,
                    "outcome": outcome, "duration": duration,
                })
                tail = 0.25 if ci == 0 else 0.45
                parts = np.array_split(idx, files_per_cell)
                for p, part in enumerate(parts):
                    sub_n = n_samples[part]
                    total = int(sub_n.sum())
                    force = (0.5 + thr * 0.7 * rng.lognormal(0.0, tail, total)).astype(np.float32)
                    splits = np.split(force, np.cumsum(sub_n)[:-1])
                    sub = trials.iloc[part].copy()
                    sub["n_force_samples"] = sub_n
                    sub["max_force"] = [float(s.max()) if s.size else 0.0 for s in splits]
                    full = complete_trials(sub)
                    name = f"part-synth-{n_obj}-{thr:g}-{ctrl}-{p:05d}.parquet"
                    _write(root, dataset.TRIALS, name, full, TRIALS_SCHEMA)
                    ks = [keys[i] for i in part]
                    _write(root, dataset.FORCES, name, forces_table(ks, splits))
    return root
