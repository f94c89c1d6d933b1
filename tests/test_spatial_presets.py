"""The paper's §7-§8 presets, small: each runs from one command to its report (Table 2,
Fig. 18, Table 3), with the rules the presets promise (the arm, the worlds, the thresholds,
the controllers' §7.2 settings, the ground truth stored)."""

from __future__ import annotations

import json

import pytest
from campaign_helpers import run_app

from clutterbench import dataset


def _report(store):
    return (store / "report" / "report.md").read_text()


def test_foliage_preset_runs_both_controllers_to_table2(tmp_path):
    store = tmp_path / "foliage"
    run_app(store, "+preset=foliage", "campaign.n_trials=2", "campaign.progress=false",
            timeout=600)
    t = dataset.read_trials(store).to_pandas()
    assert sorted(t["controller"].unique()) == ["dynamic_mpc_darci", "quasistatic_mpc"]
    assert set(t["world"]) == {"foliage"} and set(t["f_threshold"]) == {5.0}
    world = json.loads(t["world_params"].iloc[0])
    assert world["arm"]["name"] == "darci" and world["control_dt"] == 0.04
    assert world["noise_threshold"] == 0.2 and world["space"]["n_leaves"] == 70
    task = json.loads(t["task_params"].iloc[0])
    assert (task["timeout"], task["success_radius"]) == (20.0, 0.04)
    dyn = json.loads(t.loc[t["controller"] == "dynamic_mpc_darci",
                           "controller_params"].iloc[0])
    assert (dyn["H_u"], dyn["H_y"], dyn["dt_d"]) == (2, 3, 0.04)
    assert dyn["tau_max"] and dyn["impulse_weight"] and dyn["grav_k_i"]
    md = _report(store)
    assert "Table 2: reaching in foliage" in md and "fig15_force_histogram.png" in md
    assert (store / "report" / "table2.csv").is_file()


@pytest.mark.parametrize("preset,worlds,thresholds", [
    ("post", {"post_left_to_right", "post_right_to_left"}, {5.0, 10.0, 15.0}),
    ("multicontact", {"multicontact_1", "multicontact_2", "multicontact_3"}, {5.0}),
])
def test_post_presets_store_ground_truth_on_their_posts_and_report(tmp_path, preset, worlds,
                                                                   thresholds):
    store = tmp_path / preset
    run_app(store, f"+preset={preset}", "campaign.n_trials=1", "campaign.progress=false",
            timeout=600)
    t = dataset.read_trials(store).to_pandas()
    assert set(t["world"]) == worlds and set(t["f_threshold"]) == thresholds
    assert len(t) == len(worlds) * len(thresholds) and (t["outcome"] != "error").all()
    impact = {json.loads(c)["impact_dt_a"] for c in t["controller_params"]}
    assert impact == {4.0}  # Δt_impulse = 4 s (§8)
    truth = dataset.read_truth(store).to_pandas()
    assert truth["body"].astype(str).str.startswith("post").any()
    md = _report(store)
    section = "Fig. 18" if preset == "post" else "Table 3"
    assert f"## {section}" in md
