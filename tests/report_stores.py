"""Small stores of each world kind for the report's figure tests: planar (a sweep of three
densities and three thresholds, three controllers, a feasibility reference and a §5
prediction table) and 3-D (foliage, one post in both directions, a multi-contact test),
with the shapes the campaigns write (a one-setting foliage store, a post store without
any skin contact at one threshold). Nothing here simulates: the samples are drawn."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from analysis.synthetic import complete_trials, synthetic_campaign, synthetic_prediction
from clutterbench import dataset
from worlds.record import TruthSamples

__all__ = ["planar_store", "spatial_store", "trial_tables"]

_META = dataset.provenance({"schema_version": dataset.SCHEMA_VERSION,
                            "config": {"synthetic": True}})


def planar_store(root: Path) -> Path:
    """A planar sweep: 1, 10 and 40 objects (one object: the singular), 5, 10 and 25 N,
    dynamic MPC, quasistatic MPC and naive; every trial answered by a feasibility
    reference; a prediction table."""
    synthetic_campaign(root, trials_per_cell=6, mean_samples=30, n_objects=(1, 10, 40),
                       thresholds=(5.0, 10.0, 25.0),
                       controllers=("dynamic_mpc", "quasistatic_mpc", "naive"))
    keys = dataset.read_trials(root, ["trial_key"]).to_pandas()["trial_key"]
    feasible = pd.DataFrame({"trial_key": keys, "feasible": np.arange(len(keys)) % 3 > 0,
                             "method": "synthetic", "resolution_deg": 5.0, "seconds": 0.1})
    dataset.write_part(root, dataset.FEASIBILITY, "part-synthetic-00000.parquet",
                       pa.Table.from_pandas(feasible, schema=dataset.FEASIBILITY_SCHEMA,
                                            preserve_index=False), _META)
    pred = synthetic_prediction(n_predictions=20)
    dataset.write_part(root, dataset.PREDICTION, "part-synthetic-00000.parquet",
                       pa.Table.from_pandas(pred, schema=dataset.PREDICTION_SCHEMA,
                                            preserve_index=False), _META)
    return root


#: The 3-D worlds of :func:`spatial_store`: name → (space, n_objects, thresholds [N]). The
#: space documents hold what the report reads from a trial's ``world_params``.
SPATIAL_WORLDS: dict[str, tuple[dict[str, Any], int, tuple[float, ...]]] = {
    "foliage": ({"kind": "foliage", "name": "foliage", "n_trunks": 8, "n_leaves": 70,
                 "posts": []}, 78, (5.0,)),
    "post_left_to_right": ({"kind": "posts", "name": "post_left_to_right",
                            "posts": [[0.5, 0.0]]}, 20, (5.0, 10.0, 15.0)),
    "post_right_to_left": ({"kind": "posts", "name": "post_right_to_left",
                            "posts": [[0.5, 0.0]]}, 20, (5.0, 10.0, 15.0)),
    "multicontact_2": ({"kind": "posts", "name": "multicontact_2",
                        "posts": [[0.5, 0.0], [0.5, 0.2]]}, 20, (5.0,)),
}


#: The worlds of each 3-D campaign, as its preset runs them (conf/preset/).
CAMPAIGNS: dict[str, tuple[str, ...]] = {
    "foliage": ("foliage",),
    "post": ("post_left_to_right", "post_right_to_left"),
    "multicontact": ("multicontact_2",),
}


def spatial_store(root: Path, campaign: str, n: int = 3, seed: int = 0) -> Path:
    """The worlds of ``campaign`` (:data:`CAMPAIGNS`), ``n`` trials per world and
    threshold; dynamic MPC (§7.2) everywhere and quasistatic MPC in foliage; at 15 N right
    to left no trial touches anything (an empty Fig. 12 panel)."""
    rng = np.random.default_rng(seed)
    frames, skins, truths = [], [], []
    for world in CAMPAIGNS[campaign]:
        space, n_objects, thresholds = SPATIAL_WORLDS[world]
        controllers = (("dynamic_mpc_darci", "quasistatic_mpc") if world == "foliage"
                       else ("dynamic_mpc_darci",))
        for ctrl in controllers:
            for f_thr in thresholds:
                for i in range(n):
                    untouched = world == "post_right_to_left" and f_thr == 15.0
                    k = 0 if untouched else int(rng.integers(5, 40))
                    skin = rng.gamma(2.0, f_thr / 3, k).astype(np.float32)
                    body = np.array(["post0" if space["posts"] else "leaf3"] * k, object)
                    truth = TruthSamples(np.arange(k, dtype=np.int32), body,
                                         (skin * 1.1).astype(np.float32),
                                         np.ones(k, np.int16), skin)
                    skins.append(skin)
                    truths.append(truth)
                    key = f"{world}-{ctrl}-{f_thr:g}-{i}".ljust(32, "x")
                    frames.append({
                        "trial_key": key, "controller": ctrl, "campaign": campaign,
                        "outcome": "success" if i % 3 else "timeout", "world": world,
                        "n_objects": n_objects, "f_threshold": f_thr, "trial_index": i,
                        "layout_seed": i, "duration": 2.0 + i, "path_length": 0.3,
                        "max_force": float(skin.max()) if k else 0.0,
                        "max_force_truth": float(skin.max() * 1.1) if k else 0.0,
                        "n_force_samples": k,
                        "world_params": json.dumps({"space": space})})
    trials = complete_trials(pd.DataFrame(frames))
    name, keys = "part-synthetic-00001.parquet", list(trials["trial_key"])
    # Samples first, then their trials twin, as the dataset's writer orders them.
    dataset.write_part(root, dataset.FORCES, name, dataset.forces_table(keys, skins), _META)
    dataset.write_part(root, dataset.TRUTH, name, dataset.truth_table(keys, truths), _META)
    dataset.write_part(root, dataset.TRIALS, name,
                       pa.Table.from_pandas(trials, schema=dataset.TRIALS_SCHEMA,
                                            preserve_index=False), _META)
    return root


def trial_tables(ticks: int = 120, m: int = 7, contact: bool = True
                 ) -> tuple[pa.Table, pa.Table]:
    """One trial's ``trajectories`` and ``forces`` rows for :mod:`analysis.trial_plots`:
    a hand closing from 40 cm to 3 cm (less than a decade: the log axis's minor labels),
    and two taxels pressing for a while (or none)."""
    t = np.arange(ticks) * 0.04
    q = np.linspace(0.0, 1.0, ticks)[:, None] * np.ones(m)
    traj = pa.table({"t": t, "q": list(q), "q_eq": list(q + 0.05),
                     "goal_distance": np.geomspace(0.4, 0.03, ticks)})
    k = 40 if contact else 0
    forces = pa.table({"tick": np.r_[np.arange(20, 20 + k // 2), np.arange(60, 60 + k // 2)],
                       "link": np.repeat([3, 5], k // 2),
                       "taxel": np.repeat([12, 40], k // 2),
                       "force": np.linspace(0.5, 6.0, k)})
    return traj, forces
