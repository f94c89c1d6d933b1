"""Where a cell's force tail comes from: the samples above its 99.9th percentile, by the
outcome of their trials, by link, by how many links were pressed at their tick, and by the
phase of contact they belong to.

Read from the dataset only: the forces table's tick, link and taxel (forces version 2) and,
where the store kept them (``store.trajectories=true``), the trajectories (the hand's
speed, the joints' speed at each impact). A *contact run* is a taxel's consecutive ticks
of contact; its first tick is an *impact*. A tail sample's phase, in this order:

- ``impact``: within :data:`IMPACT_TICKS` ticks of its run's first tick;
- ``stuck``: the hand moved less than :data:`STUCK_SPEED` over the last
  :data:`STUCK_WINDOW` seconds (trajectories needed; else ``unknown``);
- ``several links``: two links or more pressed at that tick (wedged between obstacles);
- ``sliding``: the rest (one link pressed, the hand moving).

Beside the phases, the share of tail samples taken while their link was *pinned*: pressed
at that tick in places at least :data:`PINNED_SPAN` apart along it (two obstacles on one
link, the wedge the stuck phase often is).

It also gives the percentiles as the original lab's logger would have kept them: every
trial's *last* :data:`LAB_BUFFER` samples only (its ``CircularBuffer(20000)``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc

from clutterbench import dataset

__all__ = ["tail_sources", "tail_markdown", "IMPACT_TICKS", "STUCK_SPEED", "STUCK_WINDOW",
           "LAB_BUFFER", "PHASES", "PINNED_SPAN"]

IMPACT_TICKS = 10  # a run's first 10 ticks (0.1 s at 100 Hz) are its impact
STUCK_SPEED = 0.001  # [m/s]
STUCK_WINDOW = 0.5  # [s]
#: Samples the lab's campaign code kept per trial (the last ones): hist_size = 20000.
LAB_BUFFER = 20_000
#: Two taxels of one link this far apart or more are two places of contact [m].
PINNED_SPAN = 0.03
PHASES = ("impact", "stuck", "several links", "sliding", "unknown")


def _runs(tick: np.ndarray, taxel: np.ndarray) -> np.ndarray:
    """Each sample's index within its taxel's contact run (0 at an impact), for one trial's
    samples in time order."""
    order = np.lexsort((tick, taxel))
    t, x = tick[order], taxel[order]
    new = np.ones(t.size, bool)
    new[1:] = (x[1:] != x[:-1]) | (t[1:] != t[:-1] + 1)
    start = np.maximum.accumulate(np.where(new, np.arange(t.size), 0))
    pos = np.empty(t.size, np.int64)
    pos[order] = np.arange(t.size) - start
    return pos


def _speed(traj: pd.DataFrame, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Per tick of one trial: the hand's speed over the last STUCK_WINDOW [m/s] and the
    joints' speed ‖q̇‖ [rad/s]."""
    x = np.array(traj["x_ee"].tolist(), float)
    lag = max(1, int(round(STUCK_WINDOW / dt)))
    hand = np.full(len(x), np.inf)
    if len(x) > lag:
        hand[lag:] = np.linalg.norm(x[lag:] - x[:-lag], axis=1) / (lag * dt)
    qd = np.linalg.norm(np.array(traj["qdot"].tolist(), float), axis=1)
    return hand, qd


def tail_sources(root: str | Path, trials: pd.DataFrame, cell_of: np.ndarray,
                 labels: Sequence[str], q: float = 99.9) -> pd.DataFrame | None:
    """One row per cell: its q-th percentile, the samples above it and the trials holding
    them, their shares by outcome, phase, link and links pressed, the joints' speed at the
    impacts of tail runs and of all runs, and the lab's-buffer percentiles. None when the
    store's forces have no ticks (forces version 1), or no valid trial has a sample.

    The forces are read part by part (a trial's samples are all in one part), so a store of
    tens of millions of samples is read in bounded memory: the forces themselves (float32,
    for the percentiles) and the tail samples' details.

    Args:
        trials: the valid trials (``trial_key``, ``outcome``); cell_of: their cell ids,
            (n,); labels: each cell's label.
    """
    parts = dataset.committed_forces(root)
    if not parts or not _has_ticks(parts[0]):
        return None
    stored = dataset.read_trials(root, ["trial_key", "world_params"]).to_pandas()
    info = trials[["trial_key", "outcome"]].assign(cell=cell_of).merge(
        stored.drop_duplicates("trial_key"), on="trial_key", how="left").set_index("trial_key")
    cols = ["trial_key", "force", "tick", "link", "taxel", "s"]
    per_trial: dict[str, pd.DataFrame] = {}
    for part in parts:
        t = dataset.read_part(part, cols).to_pandas()
        if t.empty:
            continue
        if t["tick"].isna().any():
            return None
        t["trial_key"] = t["trial_key"].astype(str)
        t = t[t["trial_key"].isin(info.index)]
        for key, g in t.groupby("trial_key", sort=False):
            g = g.drop(columns="trial_key")
            g["run_pos"] = _runs(g["tick"].to_numpy(), g["taxel"].to_numpy())
            g["links_at_tick"] = g.groupby("tick")["link"].transform("nunique").to_numpy()
            along = g.groupby(["tick", "link"])["s"]
            g["span"] = (along.transform("max") - along.transform("min")).to_numpy()
            per_trial[str(key)] = g
    cells_of_trial = info["cell"]
    forces_by_cell: dict[int, list[np.ndarray]] = {}
    lab_by_cell: dict[int, list[np.ndarray]] = {}
    for key, g in per_trial.items():
        c = int(cells_of_trial[key])
        f = g["force"].to_numpy(np.float32)
        forces_by_cell.setdefault(c, []).append(f)
        lab_by_cell.setdefault(c, []).append(f[-LAB_BUFFER:])
    # Per trial: a store may hold trials with and without trajectories (written before
    # stores recorded which they keep); a trial without one has no stuck or sliding phase.
    traj_keys = _trajectory_keys(root)
    rows = []
    for c in sorted(forces_by_cell):
        f = np.concatenate(forces_by_cell[c]).astype(float)
        p = float(np.percentile(f, q))
        keys = [k for k in per_trial if int(cells_of_trial[k]) == c]
        tails = {k: per_trial[k][per_trial[k]["force"] > p] for k in keys}
        tails = {k: v for k, v in tails.items() if len(v)}
        tail = (pd.concat([v.assign(trial_key=k) for k, v in tails.items()])
                if tails else pd.DataFrame(columns=[*cols, "run_pos", "links_at_tick", "span"]))
        phase = np.where(tail["run_pos"].to_numpy() < IMPACT_TICKS, "impact", "")
        has_traj = np.isin(tail["trial_key"].to_numpy(object), list(traj_keys))
        impact_speed_tail = impact_speed_all = np.nan
        with_traj = [k for k in keys if k in traj_keys]
        if with_traj and tails:
            dt = _control_dt(info.loc[keys[0], "world_params"])
            stuck = np.zeros(len(tail), bool)
            speeds_tail: list[float] = []
            speeds_all: list[float] = []
            trajs = dataset.read_trajectories(root, with_traj).to_pandas()
            trajs["trial_key"] = trajs["trial_key"].astype(str)
            tail_key = tail["trial_key"].to_numpy()
            for key, tr in trajs.groupby("trial_key"):
                hand, qd = _speed(tr.sort_values("tick"), dt)
                g = per_trial[str(key)]
                starts = g.loc[g["run_pos"] == 0, "tick"].to_numpy()
                speeds_all += list(qd[np.minimum(starts, len(qd) - 1)])
                sel = tail_key == key
                if sel.any():
                    tt = np.minimum(tail["tick"].to_numpy()[sel], len(hand) - 1)
                    stuck[sel] = hand[tt] < STUCK_SPEED
                    first = tt - tail["run_pos"].to_numpy()[sel]
                    speeds_tail += list(qd[np.minimum(np.unique(first), len(qd) - 1)])
            phase = np.where(phase != "", phase, np.where(stuck, "stuck", ""))
            impact_speed_tail = float(np.median(speeds_tail)) if speeds_tail else np.nan
            impact_speed_all = float(np.median(speeds_all)) if speeds_all else np.nan
        multi = tail["links_at_tick"].to_numpy() >= 2
        phase = np.where(phase != "", phase, np.where(
            multi, "several links", np.where(has_traj, "sliding", "unknown")))
        n = max(len(tail), 1)
        row: dict[str, object] = {"cell": labels[c], f"p{q:g}": p,
                                  "samples_above": len(tail), "trials_above": len(tails)}
        outcomes = info.loc[tail["trial_key"], "outcome"] if len(tail) else pd.Series([])
        for o, k in outcomes.value_counts().items():
            row[f"outcome:{o}"] = k / n
        for ph in PHASES:
            row[f"phase:{ph}"] = float(np.mean(phase == ph)) if len(tail) else np.nan
        for lk, k in tail["link"].value_counts().sort_index().items():
            row[f"link {int(lk)}"] = k / n
        row["several links pressed"] = float(np.mean(multi)) if len(tail) else np.nan
        row["pinned: one link pressed in two places"] = (
            float(np.mean(tail["span"].to_numpy(float) >= PINNED_SPAN)) if len(tail)
            else np.nan)
        row["joint speed at tail impacts [rad/s]"] = impact_speed_tail
        row["joint speed at all impacts [rad/s]"] = impact_speed_all
        lab = np.concatenate(lab_by_cell[c]).astype(float)
        row[f"lab buffer p{q:g}"] = float(np.percentile(lab, q))
        row["lab buffer max"] = float(lab.max())
        row["max"] = float(f.max())
        row["samples dropped by the lab's buffer"] = int(len(f) - len(lab))
        rows.append(row)
    return pd.DataFrame(rows) if rows else None


def _trajectory_keys(root: str | Path) -> set[str]:
    """The keys of the trials whose trajectory is stored."""
    keys: set[str] = set()
    for part in dataset.committed_samples(root, dataset.TRAJECTORIES):
        col = dataset.read_part(part, ["trial_key"])["trial_key"]
        keys.update(str(k) for k in pc.unique(col.cast(pa.string())).to_pylist())
    return keys


def _has_ticks(part: Path) -> bool:
    """Whether a forces part holds ticks (forces version 2): read from its schema."""
    return "tick" in dataset.read_part_schema(part).names


def _control_dt(world_json: str) -> float:
    import json

    return float(json.loads(world_json).get("control_dt", 0.01))


_COUNTS = ("samples_above", "trials_above", "samples dropped by the lab's buffer")
_ORDER = ("outcome:", "phase:", "link ", "several", "pinned", "joint speed", "max",
          "lab buffer")


def tail_markdown(frame: pd.DataFrame) -> str:
    """The table transposed (one column per cell): counts as integers, shares as
    percentages, forces and speeds with two decimals; '—' where undefined."""
    shown = frame.set_index("cell").T
    first = [r for r in shown.index if not r.startswith(_ORDER)]
    rest = [r for prefix in _ORDER for r in sorted(shown.index) if r.startswith(prefix)]
    shown = shown.loc[first + rest]
    lines = ["| | " + " | ".join(shown.columns) + " |",
             "| --- |" + " --- |" * len(shown.columns)]
    for name, values in shown.iterrows():
        share = str(name).startswith(("outcome:", "phase:", "link ", "several", "pinned"))
        cells = []
        for v in values:
            x = float(v) if v is not None else float("nan")
            if not np.isfinite(x):
                cells.append("—")
            elif share:
                cells.append(f"{100 * x:.0f} %")
            elif name in _COUNTS:
                cells.append(f"{int(x):,}")
            else:
                cells.append(f"{x:.2f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
