"""The trials whose largest force passes a level, and what was touching when it did.

For every trial of a store whose maximum force is at least ``--above`` newtons, from its
force samples (tick, link, taxel, s): when the force first passed the level, the taxel and
link that held it, how many distinct places (taxels more than 3 cm apart) of that link
were pressed at that tick, and how long before it the last of them began to press (a link
pinned between two obstacles shows as two places, the second one new). Prints a Markdown
table and a one-line summary per cell::

    python benchmarks/force_spikes.py results/paper27lab --above 30

Reads the dataset only.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.dataset as pads

#: Taxels of one link closer than this are one place of contact [m].
SAME_PLACE = 0.03


def _places(s: np.ndarray) -> np.ndarray:
    """Group positions along a link into places: a new place where the sorted gap exceeds
    :data:`SAME_PLACE`; returns each position's place index, shape like ``s``."""
    order = np.argsort(s)
    label = np.empty(len(s), dtype=int)
    label[order] = np.concatenate(([0], np.cumsum(np.diff(s[order]) > SAME_PLACE)))
    return label


def spikes(store: Path, above: float) -> pd.DataFrame:
    trials = pads.dataset(store / "trials").to_table(
        columns=["trial_key", "controller", "n_objects", "f_threshold", "trial_index",
                 "outcome", "max_force", "world_params"]).to_pandas()
    hot = trials[trials.max_force >= above]
    if hot.empty:
        return pd.DataFrame()
    forces = pads.dataset(store / "forces").to_table(
        columns=["trial_key", "tick", "link", "taxel", "s", "force"],
        filter=pads.field("trial_key").isin(hot.trial_key.tolist())).to_pandas()
    rows = []
    for t in hot.itertuples(index=False):
        f = forces[forces.trial_key == t.trial_key].sort_values("tick")
        if f["tick"].isna().all():
            continue  # samples written before the forces table had ticks
        dt = float(json.loads(t.world_params).get("control_dt", 0.01))  # sample period [s]
        first = f[f.force >= above].iloc[0]
        link, tick = int(first.link), int(first.tick)
        now = f[(f.tick == tick) & (f.link == link)]
        place = _places(now.s.to_numpy())
        # When each place of the link at that tick began: the earliest tick of the
        # unbroken run of samples near it that reaches this tick.
        starts = []
        on_link = f[f.link == link]
        for k in np.unique(place):
            s_k = now.s.to_numpy()[place == k].mean()
            near = on_link[np.abs(on_link.s - s_k) <= SAME_PLACE].tick.unique()
            near = np.sort(near[near <= tick])
            gaps = np.flatnonzero(np.diff(near) > 1)
            starts.append(int(near[gaps[-1] + 1] if gaps.size else near[0]))
        newest = max(starts)
        before = f[(f.tick == tick - int(round(0.1 / dt))) & (f.link == link)].force
        rows.append({
            "controller": t.controller, "cell": f"{t.n_objects} obj, {t.f_threshold:g} N",
            "trial": int(t.trial_index), "outcome": t.outcome,
            "max [N]": round(float(t.max_force), 1),
            f"t at {above:g} N [s]": round(tick * dt, 2), "link": link,
            "places pressed on it": int(len(starts)),
            "newest place began [s before]": round((tick - newest) * dt, 2),
            "force 0.1 s before [N]": round(float(before.max()), 1) if len(before) else 0.0,
        })
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("store")
    ap.add_argument("--above", type=float, default=30.0, help="force level [N]")
    args = ap.parse_args(argv)
    store = Path(args.store)
    if not (store / "trials").is_dir():
        ap.error(f"{store}: no trials/ folder; pass a campaign's store.path")
    frame = spikes(store, args.above)
    if frame.empty:
        print(f"no trial reaches {args.above:g} N")
        return 0
    cols = list(frame.columns)
    print("| " + " | ".join(cols) + " |\n|" + "---|" * len(cols))
    for row in frame.sort_values(["controller", "cell", "trial"]).itertuples(index=False):
        print("| " + " | ".join(str(v) for v in row) + " |")
    print()
    for (ctrl, cell), g in frame.groupby(["controller", "cell"]):
        pinned = g[g["places pressed on it"] >= 2]
        lag = pinned["newest place began [s before]"].median()
        since = f", the newest begun a median {lag:.2f} s before" if len(pinned) else ""
        print(f"- {ctrl}, {cell}: {len(g)} trial(s) reach {args.above:g} N; in {len(pinned)} "
              f"of them the link was pressed in two places or more{since}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
