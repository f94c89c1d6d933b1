"""report.only: a report of some of a store's controllers equals the report of a store that
holds only them (shared successes are over the selected controllers alone)."""

from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
import pytest

from analysis.load import load_dataset, read_grouped_forces
from analysis.report import ReportOptions, build_report
from analysis.synthetic import synthetic_campaign
from clutterbench.errors import DatasetError

CONTROLLERS = ("dynamic_mpc", "quasistatic_mpc", "quasistatic_mpc_paper")


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    base = tmp_path_factory.mktemp("select")
    kw = dict(trials_per_cell=60, n_objects=(20,), thresholds=(5.0,), mean_samples=50.0)
    three = synthetic_campaign(base / "three", controllers=CONTROLLERS, **kw)
    # The same trials, only two controllers: the first two of the same seed's draws.
    two = base / "two"
    shutil.copytree(three, two)
    t = pd.read_parquet(two / "trials")
    for f in (two / "trials").glob("*.parquet"):
        part = pd.read_parquet(f)
        if (part["controller"] == CONTROLLERS[2]).all():
            f.unlink()
            (two / "forces" / f.name).unlink()
    assert set(pd.read_parquet(two / "trials")["controller"]) == set(CONTROLLERS[:2])
    assert len(t) == 180
    return three, two


def test_selecting_controllers_matches_a_store_without_the_others(stores, tmp_path):
    three, two = stores
    sel = load_dataset(three, controllers=CONTROLLERS[:2])
    ref = load_dataset(two)
    assert len(sel.trials) == len(ref.trials) == 120
    assert len(sel.unselected_keys) == 60
    g = read_grouped_forces(sel, np.zeros(len(sel.trials), int), 1)
    assert g.n_orphans == 0 and g.n_excluded > 0
    a = build_report(three, ReportOptions(out=tmp_path / "a", figures=False,
                                          controllers=CONTROLLERS[:2],
                                          only=CONTROLLERS[:2]))
    b = build_report(two, ReportOptions(out=tmp_path / "b", figures=False,
                                        controllers=CONTROLLERS[:2]))
    assert "(report.only; 60 stored trials of other controllers left out)" in (
        a.out / "report.md").read_text()
    cols = ["controller", "n_valid", "n_success", "force_p99", "n_matched", "time_mean"]
    pd.testing.assert_frame_equal(a.table1[cols].reset_index(drop=True),
                                  b.table1[cols].reset_index(drop=True))
    # With all three, the time is over fewer shared successes.
    c = build_report(three, ReportOptions(out=tmp_path / "c", figures=False))
    assert int(c.table1["n_matched"].iloc[0]) < int(a.table1["n_matched"].iloc[0])


def test_an_unknown_controller_is_named(stores):
    three, _ = stores
    with pytest.raises(DatasetError, match="no trials of controller.*naive.*the store holds"):
        load_dataset(three, controllers=("dynamic_mpc", "naive"))
