"""How sure a tail statistic is: the layout-clustered bootstrap of Table 1's maximum
against a direct resampling, the clustering by layout, and the count of trials carrying the
samples above each percentile against pandas."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from analysis.cells import build_cells
from analysis.forces import bootstrap_max_interval
from analysis.load import load_dataset
from analysis.report import ReportOptions, build_report
from analysis.stats import percentile_interval
from analysis.synthetic import synthetic_campaign
from analysis.table1 import layout_clusters


def test_the_maximum_s_interval_is_the_max_over_resampled_layouts():
    rng = np.random.default_rng(3)
    n_units = 12
    unit = rng.integers(0, n_units, 400)
    force = rng.gamma(2.0, 3.0, 400)
    got = bootstrap_max_interval(force, unit, n_units, np.random.default_rng(7), 500, 0.9)
    # Directly: draw n_units layouts with replacement, take the largest sample among them.
    draws = np.random.default_rng(7).integers(0, n_units, size=(500, n_units))
    reps = [max((force[unit == u].max() for u in set(d) if (unit == u).any()), default=0.0)
            for d in draws]
    np.testing.assert_allclose(got, percentile_interval(np.array(reps), 0.9))
    assert got[1] <= force.max()


def test_trials_of_a_layout_share_a_cluster_and_the_trials_above_are_counted(tmp_path):
    store = synthetic_campaign(tmp_path / "s", trials_per_cell=24, mean_samples=60)
    ds = load_dataset(store)
    cells = build_cells(ds.trials, ds.setting_columns, ("dynamic_mpc", "quasistatic_mpc"))
    cluster, n_clusters = layout_clusters(ds.trials, cells)
    t = ds.trials.assign(cell=cells.trial_cell, cluster=cluster)
    valid = t[cells.valid]
    for _, g in valid.groupby("cell"):  # one cluster per layout seed, numbered 0..k-1
        assert g.groupby("layout_seed")["cluster"].nunique().eq(1).all()
        assert sorted(g["cluster"].unique()) == list(range(g["layout_seed"].nunique()))
    assert (n_clusters == valid.groupby("cell")["layout_seed"].nunique().to_numpy()).all()

    res = build_report(store, ReportOptions(n_resamples=50, figures=False))
    forces = pd.read_parquet(store / "forces")
    forces["trial_key"] = forces["trial_key"].astype(str)
    forces = forces.merge(ds.trials[cells.valid][["trial_key"]].assign(
        cell=cells.trial_cell[cells.valid]), on="trial_key")
    for c, g in forces.groupby("cell"):
        row = res.table1.iloc[int(c)]
        for q, col in ((99.0, "force_p99"), (99.9, "force_p99_9")):
            p = np.percentile(g["force"].to_numpy(), q)
            assert row[col] == pytest.approx(p)
            assert row[col + "_trials"] == g.loc[g["force"] > p, "trial_key"].nunique()
        assert row["force_max_ci_low"] <= row["force_max"] == row["force_max_ci_high"]
