"""Where the tail comes from, on a hand-built store whose answer is known: run positions
(impacts), links pressed together, outcomes, and the lab's 20 000-sample buffer."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from analysis.cells import build_cells
from analysis.load import load_dataset
from analysis.synthetic import write_dataset
from analysis.tails import IMPACT_TICKS, LAB_BUFFER, _runs, tail_sources
from worlds.record import ForceSamples


def _samples(force, tick, link, taxel) -> ForceSamples:
    n = len(force)
    return ForceSamples(np.asarray(force, np.float32), np.asarray(tick, np.int32),
                        np.full(n, link, np.int16) if np.isscalar(link)
                        else np.asarray(link, np.int16),
                        np.full(n, taxel, np.int32) if np.isscalar(taxel)
                        else np.asarray(taxel, np.int32), np.zeros(n, np.float32))


def test_run_positions_restart_at_every_new_contact_of_a_taxel():
    tick = np.array([0, 1, 2, 5, 6, 1, 2])
    taxel = np.array([3, 3, 3, 3, 3, 7, 7])
    assert list(_runs(tick, taxel)) == [0, 1, 2, 0, 1, 0, 1]


def test_the_tail_s_sources_are_counted_as_built(tmp_path):
    # Trial a (a failure): one taxel pressed from tick 0 to 29, 1 N except a 40 N spike at
    # ticks 2-3 (an impact) and 30 N at ticks 20-24 while a second link is pressed too.
    # Trial b (a success): LAB_BUFFER + 500 samples, the first 500 at 45 N (dropped by the
    # lab's buffer, which keeps the last LAB_BUFFER), the rest at 1 N.
    fa = np.ones(30)
    fa[2:4] = 40.0
    fa[20:25] = 30.0
    a = _samples(np.r_[fa, np.full(5, 2.0)], np.r_[np.arange(30), np.arange(20, 25)],
                 np.r_[np.full(30, 2), np.full(5, 1)], np.r_[np.full(30, 9), np.full(5, 4)])
    nb = LAB_BUFFER + 500
    fb = np.r_[np.full(500, 45.0), np.ones(LAB_BUFFER)]
    b = _samples(fb, np.arange(nb), 2, 11)
    root = write_dataset(tmp_path / "ds", {
        "trial_key": ["a", "b"], "controller": ["dynamic_mpc"] * 2,
        "outcome": ["timeout", "success"], "success": [False, True],
        "world_params": ['{"control_dt": 0.01}'] * 2}, forces={"a": a, "b": b})
    ds = load_dataset(root)
    cells = build_cells(ds.trials, ds.setting_columns, ("dynamic_mpc",))
    frame = tail_sources(root, ds.trials, cells.trial_cell, list(cells.cells["label"]),
                         q=95.0)
    (row,) = frame.to_dict("records")
    f = np.r_[a.force, b.force].astype(float)
    p = np.percentile(f, 95.0)
    above = f > p
    assert p == 1.0 and row["p95"] == p and row["samples_above"] == above.sum()
    assert row["trials_above"] == 2
    # Above p (about 1 N): a's 2 spikes + 5 wedged samples + 5 second-link samples, and
    # b's 500 samples, of which the first IMPACT_TICKS are an impact.
    n = above.sum()
    assert n == 2 + 5 + 5 + 500
    assert row["outcome:success"] == pytest.approx(500 / n)
    assert row["phase:impact"] == pytest.approx((2 + 5 + IMPACT_TICKS) / n)  # 5: b's link-1
    assert row["several links pressed"] == pytest.approx(10 / n)
    assert row["phase:several links"] == pytest.approx(5 / n)  # a's wedged 30 N samples
    assert row["samples dropped by the lab's buffer"] == 500
    assert row["max"] == 45.0 and row["lab buffer max"] == 40.0
    assert row["lab buffer p95"] == pytest.approx(
        np.percentile(np.r_[a.force, b.force[500:]].astype(float), 95.0))
    assert isinstance(frame, pd.DataFrame)


def test_a_link_pressed_in_two_places_counts_as_pinned(tmp_path):
    # One link: taxels 5 (s = 5 cm) and 9 (s = 6 cm, the same place) at 1 N for ticks
    # 0-99; taxel 30 (s = 25 cm) at 20 N for ticks 50-59 (two places: pinned); taxel 9 up
    # to 20 N for ticks 80-84 (one place, 1 cm from taxel 5: not pinned).
    f5, f9 = np.ones(100), np.ones(100)
    f9[80:85] = 20.0
    tick = np.r_[np.arange(100), np.arange(100), np.arange(50, 60)]
    taxel = np.r_[np.full(100, 5), np.full(100, 9), np.full(10, 30)]
    s = np.r_[np.full(100, 0.05), np.full(100, 0.06), np.full(10, 0.25)]
    force = np.r_[f5, f9, np.full(10, 20.0)]
    a = ForceSamples(force.astype(np.float32), tick.astype(np.int32),
                     np.full(len(force), 1, np.int16), taxel.astype(np.int32),
                     s.astype(np.float32))
    root = write_dataset(tmp_path / "ds", {
        "trial_key": ["a"], "controller": ["dynamic_mpc"], "outcome": ["stuck"],
        "success": [False], "world_params": ['{"control_dt": 0.01}']}, forces={"a": a})
    ds = load_dataset(root)
    cells = build_cells(ds.trials, ds.setting_columns, ("dynamic_mpc",))
    (row,) = tail_sources(root, ds.trials, cells.trial_cell, list(cells.cells["label"]),
                          q=90.0).to_dict("records")
    assert row["samples_above"] == 15
    assert row["pinned: one link pressed in two places"] == pytest.approx(10 / 15)
    assert row["several links pressed"] == 0.0  # one link throughout
