"""What the report draws and writes depends on what the store holds: a sweep of three or
more densities gets its lines, a single controller gets no empty comparison tables."""

from __future__ import annotations

from pathlib import Path

import pytest

from analysis.report import ReportOptions, build_report
from analysis.synthetic import synthetic_campaign


def test_a_single_controller_store_writes_no_comparison_tables_and_says_why(tmp_path: Path):
    store = synthetic_campaign(tmp_path / "s", trials_per_cell=15, mean_samples=20,
                               controllers=("dynamic_mpc",))
    res = build_report(store, ReportOptions(n_resamples=10))
    names = {p.name for p in res.out.iterdir()}
    assert "table1.md" in names
    assert not {n for n in names if n.startswith(("significance", "speedup"))}
    md = (res.out / "report.md").read_text()
    assert md.count("No pair of controllers shares a setting") == 2


@pytest.mark.parametrize(("densities", "drawn"), [((20, 80), False), ((10, 20, 40), True)])
def test_a_density_sweep_of_three_values_is_drawn_as_lines(tmp_path: Path, densities, drawn):
    store = synthetic_campaign(tmp_path / "s", trials_per_cell=15, mean_samples=20,
                               n_objects=densities)
    res = build_report(store, ReportOptions(n_resamples=10))
    assert (res.out / "sweep_n_objects.png").exists() == drawn
    assert not (res.out / "sweep_f_threshold.png").exists()  # two thresholds only
    assert ("sweep_n_objects.png" in (res.out / "report.md").read_text()) == drawn
    # The speed-up table says its matching is per pair, in the table itself.
    assert "not Table 1's" in (res.out / "speedup.md").read_text()
