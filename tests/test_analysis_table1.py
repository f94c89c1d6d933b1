"""Table 1, the pairwise tests and the report on hand-built datasets with known answers
(tests/synthetic_dataset.py)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from synthetic_dataset import DYN, QS, samples, write_tiny

from analysis.report import ReportOptions, build_report
from analysis.synthetic import write_dataset

FAST = 200  # bootstrap replicates: enough for these tests


@pytest.fixture(scope="module")
def tiny_report(tmp_path_factory: pytest.TempPathFactory):
    root = write_tiny(tmp_path_factory.mktemp("tiny") / "ds")
    return build_report(root, ReportOptions(n_resamples=FAST, figures=False))


def _row(frame: pd.DataFrame, setting: str, controller: str) -> pd.Series:
    sel = (frame["setting"] == setting) & (frame["controller"] == controller)
    assert sel.sum() == 1
    return frame[sel].iloc[0]


@pytest.mark.parametrize("n_obj,thr,ctrl", [(20, 5.0, DYN), (20, 5.0, QS), (80, 5.0, QS),
                                            (80, 25.0, DYN), (80, 25.0, QS)])
def test_percentiles_and_maxima_match_numpy(tiny_report, n_obj, thr, ctrl) -> None:
    r = _row(tiny_report.table1, f"{n_obj} objects, {thr:g} N", ctrl)
    x = samples(n_obj, thr, ctrl)
    assert r["force_p99"] == pytest.approx(np.percentile(x, 99), rel=1e-6)
    assert r["force_p99_9"] == pytest.approx(np.percentile(x, 99.9), rel=1e-6)
    assert r["force_max"] == pytest.approx(x.max())
    assert r["n_force_samples"] == x.size
    assert r["force_p99_ci_low"] <= r["force_p99"] <= r["force_p99_ci_high"]


def test_report_goes_to_store_path_report_by_default(tiny_report) -> None:
    assert tiny_report.out.name == "report" and tiny_report.out.parent.name == "ds"
    assert (tiny_report.out / "report.md").is_file()


def test_error_trials_are_excluded_and_counted(tiny_report) -> None:
    r = _row(tiny_report.table1, "20 objects, 5 N", DYN)
    assert (r["n_trials"], r["n_errors"], r["n_valid"], r["n_success"]) == (4, 1, 3, 3)
    assert r["success_rate"] == 1.0
    assert r["force_max"] == pytest.approx(5.5)  # the error trial's 100 N is left out
    q = _row(tiny_report.table1, "20 objects, 5 N", QS)
    assert (q["n_valid"], q["n_success"], q["success_rate"]) == (4, 3, 0.75)


def test_time_on_the_intersection_by_hand(tiny_report) -> None:
    d = _row(tiny_report.table1, "20 objects, 5 N", DYN)
    q = _row(tiny_report.table1, "20 objects, 5 N", QS)
    assert d["n_matched"] == q["n_matched"] == 2  # trials 0 and 2
    assert d["time_mean"] == pytest.approx((10 + 14) / 2)
    assert q["time_mean"] == pytest.approx((20 + 30) / 2)
    assert d["time_ci_low"] <= 12 <= d["time_ci_high"]
    comp = tiny_report.comparisons.set_index("setting")
    assert comp.at["20 objects, 5 N", "speedup"] == pytest.approx(25 / 12)
    assert comp.at["20 objects, 5 N", "n_matched"] == 2


def test_ztests_by_hand(tiny_report) -> None:
    comp = tiny_report.comparisons.set_index("setting")
    for setting, (k1, n1, k2, n2) in {"20 objects, 5 N": (3, 3, 3, 4),
                                      "80 objects, 5 N": (0, 2, 1, 2)}.items():
        p = (k1 + k2) / (n1 + n2)
        z = (k1 / n1 - k2 / n2) / math.sqrt(p * (1 - p) * (1 / n1 + 1 / n2))
        assert comp.at[setting, "z"] == pytest.approx(z)
        assert comp.at[setting, "p_value"] == pytest.approx(math.erfc(abs(z) / math.sqrt(2)))
        assert comp.at[setting, "significant"] == (comp.at[setting, "p_value"] < 0.05)
    assert np.isnan(comp.at["80 objects, 25 N", "p_value"])  # both 0 %: undefined


def test_undefined_cells_print_na_never_nan(tiny_report) -> None:
    md = (tiny_report.out / "table1.md").read_text()
    tex = (tiny_report.out / "table1.tex").read_text()
    for text in (md, tex, (tiny_report.out / "significance.md").read_text(),
                 (tiny_report.out / "speedup.md").read_text(),
                 (tiny_report.out / "report.md").read_text()):
        assert "nan" not in text.lower().replace("n/a", "")
    block = md.split("**80 objects, 5 N**")[1].split("**80 objects, 25 N**")[0]
    p99 = next(line for line in block.splitlines() if line.startswith("| 99th"))
    assert p99.split("|")[2].strip() == "n/a: no contact"  # dyn: no contact at all
    time_row = next(line for line in block.splitlines() if line.startswith("| Avg. time"))
    # No shared successes, and the table says so in each cell.
    assert time_row.count("n/a: no trial every controller completed (n=0)") == 2
    # Both controllers 0/2 at 80 objects, 25 N: the z-test is undefined, and says why.
    sig = (tiny_report.out / "significance.md").read_text()
    assert sig.split("**80 objects, 25 N**")[1].count("n/a: no trial succeeded") == 3
    assert "n/a: no shared successes" in (tiny_report.out / "speedup.md").read_text()
    csv = (tiny_report.out / "table1.csv").read_text()
    assert "nan" not in csv.lower().replace("n/a", "")
    back = pd.read_csv(tiny_report.out / "table1.csv")  # "n/a" reads back as missing
    assert back["time_mean"].isna().sum() == 4


def test_orphan_samples_are_dropped_and_reported(tiny_report) -> None:
    md = (tiny_report.out / "report.md").read_text()
    assert "1 without a trial row dropped" in md
    assert "1 of error, other-revision or unselected trials left out" in md
    assert tiny_report.table1["force_max"].max() < 77.0


def test_any_controllers_and_setting_columns(tmp_path: Path) -> None:
    """Three controllers with arbitrary names and a varying `movable` column."""
    rows = []
    times = {"alpha": [5, 6, np.nan, 8], "beta": [10, np.nan, 30, 16], "gamma": [2, 3, 4, 4]}
    for movable in (False, True):
        for ctrl, ts in times.items():
            for i, t in enumerate(ts):
                rows.append({"movable": movable, "controller": ctrl, "trial_index": i,
                             "outcome": "timeout" if np.isnan(t) else "success",
                             "duration": 100.0 if np.isnan(t) else t})
    forces = {}
    root = write_dataset(tmp_path / "ds", pd.DataFrame(rows), forces)
    res = build_report(root, ReportOptions(n_resamples=FAST, figures=False,
                                           controllers=("gamma",)))
    t1 = res.table1
    assert set(t1["setting"]) == {"20 objects, fixed, 5 N", "20 objects, movable, 5 N"}
    assert list(t1["controller"][:3]) == ["gamma", "alpha", "beta"]  # preferred first
    r = _row(t1, "20 objects, movable, 5 N", "alpha")
    assert r["n_matched"] == 2 and r["time_mean"] == pytest.approx((5 + 8) / 2)  # 0 and 3
    assert np.isnan(r["force_p99"])  # no samples at all: n/a, no exception
    comp = res.comparisons[res.comparisons["setting"] == "20 objects, fixed, 5 N"]
    assert len(comp) == 3
    ab = comp[(comp["controller_a"] == "alpha") & (comp["controller_b"] == "beta")].iloc[0]
    assert ab["n_matched"] == 2 and ab["speedup"] == pytest.approx(((10 + 16) / 2) / 6.5)
    assert "n/a" in (res.out / "table1.md").read_text()
