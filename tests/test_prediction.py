"""Paper §5: the linear model's prediction error is well below the actual motion."""

from __future__ import annotations

import pytest

from campaign.prediction import run_experiment, summarise

pytestmark = pytest.mark.slow


def test_prediction_error_is_well_below_actual_change(tmp_path):
    table = run_experiment(tmp_path, n_starts=2, n_goals=1, n_objects=80, every=10,
                           max_ticks=600, seed=1)
    assert (tmp_path / "prediction").is_dir()
    s = summarise(table)
    assert set(s["setting"]) == {"free", "contact"}
    contact = table[table["setting"] == "contact"]
    assert (contact["contacts"] > 0).mean() > 0.1  # the arm really worked in contact
    # As in the paper, statistics pool every tick of a setting. (Ticks with the arm pressed
    # and nearly still have errors of the order of their tiny actual change: friction holds
    # the arm where the frictionless contact model lets it slide.)
    for _setting, rows in s.groupby("setting"):
        # Every horizon step: median error at most a fifth of the median actual change
        # (the paper's Figs. 8 and 10 show the same ordering).
        assert (rows["error_median"] < 0.2 * rows["actual_change_median"]).all(), rows
        # Errors grow along the horizon, as the paper reports.
        assert rows["error_median"].iloc[-1] >= rows["error_median"].iloc[0]
