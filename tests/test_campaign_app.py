"""The campaign app end to end: matched trials, resume, faults, invalid input, readers."""

from __future__ import annotations

import json

import duckdb
import pandas as pd
import pyarrow.parquet as pq
import pytest
from campaign_helpers import FAST, run_app, stored

from clutterbench.dataset import FORCES_SCHEMA, TRIALS_SCHEMA

pytestmark = pytest.mark.slow


def test_cell_runs_resumes_and_reads_back_everywhere(tmp_path):
    store = tmp_path / "ds"
    out = run_app(store, *FAST, "campaign.n_trials=3")
    assert "3 run, 0 already stored" in out.stdout
    assert "Table 1 of" in out.stdout and "naive" in out.stdout
    again = run_app(store, *FAST, "campaign.n_trials=4")
    assert "1 run, 3 already stored" in again.stdout  # resume: only the new trial runs
    trials, forces = stored(store)
    assert len(trials) == 4 and trials["trial_key"].is_unique
    assert sorted(trials["trial_index"]) == [0, 1, 2, 3]
    # Every documented column, with its documented type, in pyarrow ...
    part = sorted((store / "trials").glob("part-*.parquet"))[0]
    assert pq.read_schema(part).remove_metadata() == TRIALS_SCHEMA
    fpart = sorted((store / "forces").glob("part-*.parquet"))[0]
    assert pq.read_schema(fpart).remove_metadata() == FORCES_SCHEMA
    meta = json.loads(pq.read_schema(part).metadata[b"clutterbench"])
    assert meta["schema_version"] == 1 and meta["config"]["controller"]["name"] == "naive"
    assert "source" in meta  # the git revision of the code, or None outside a checkout
    # ... pandas ...
    df = pd.read_parquet(store / "trials")
    assert set(TRIALS_SCHEMA.names) <= set(df.columns) and len(df) == 4
    # ... and DuckDB, joining the force samples to their trials.
    con = duckdb.connect()
    n = con.execute(f"select count(*) from '{store}/forces/*.parquet' f join "
                f"'{store}/trials/*.parquet' t using (trial_key)").fetchone()[0]
    assert n == trials["n_force_samples"].sum() == len(forces)


def test_changed_parameter_is_a_new_trial_not_a_mix(tmp_path):
    store = tmp_path / "ds"
    run_app(store, *FAST, "campaign.n_trials=2")
    out = run_app(store, *FAST, "campaign.n_trials=2", "controller.params.speed=0.04",
                  check=False)
    assert "2 run, 0 already stored" in out.stdout
    # Both parameter sets are stored, and the summary refuses to pool them in one cell;
    # that failure shows in the exit status (3), not only as a warning.
    assert out.returncode == 3 and "several trials with trial_index=" in out.stderr
    trials, _ = stored(store)
    assert len(trials) == 4
    assert trials.groupby("trial_index")["layout_seed"].nunique().max() == 1  # same worlds


def test_trials_are_matched_across_controllers_and_thresholds(tmp_path):
    store = tmp_path / "ds"
    run_app(store, "-m", "controller=naive,quasistatic_mpc", "world.n_objects=20",
            "task.f_threshold=5,25", "task.timeout=2", "campaign.n_trials=2",
            "campaign.progress=false")
    trials, _ = stored(store)
    assert len(trials) == 8
    seeds = trials.groupby("trial_index")["layout_seed"].nunique()
    assert (seeds == 1).all()  # trial i: one layout in all four cells
    assert trials["layout_seed"].nunique() == 2


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("controller=no_such_controller", "controller"),
        ("task.f_threshold=-5", "task.f_threshold"),
        ("campaign.n_trials=0", "campaign.n_trials"),
        ("world.n_objects=lots", "world.n_objects"),
        ("world.obstacle_radius=-0.01", "world.obstacle_radius"),
        ("controller.params.speed=-1", "controller.params.speed"),
        ("world.n_objectz=3", "n_objectz"),
    ],
)
def test_invalid_override_fails_before_any_trial_and_writes_nothing(tmp_path, override, key):
    store = tmp_path / "ds"
    res = run_app(store, *FAST, override, check=False)
    assert res.returncode == 2  # invalid configuration, whether we or Hydra found it
    assert key in res.stderr
    assert not (store / "trials").exists()


def test_concurrent_jobs_share_one_dataset_without_clashing(tmp_path):
    """Hydra's submitit launcher runs the four cells as four simultaneous processes (as
    Slurm would), all writing into one store."""
    store = tmp_path / "ds"
    args = ["-m", "hydra/launcher=submitit_local", "controller=naive,quasistatic_mpc",
            "world.n_objects=20", "task.f_threshold=5,25", "task.timeout=3",
            "campaign.n_trials=3", "executor.n_jobs=1", "campaign.progress=false",
            "store.flush_every=1"]
    out = run_app(store, *args)
    assert "Table 1 of" in out.stdout
    trials, forces = stored(store)
    assert len(trials) == 12 and trials["trial_key"].is_unique
    writers = {p.name.rsplit("-", 1)[0] for p in (store / "trials").glob("part-*.parquet")}
    assert len(writers) == 4  # four processes, each with its own part files
    run_app(store, *args)  # everything already stored: nothing changes
    again, forces2 = stored(store)
    pd.testing.assert_frame_equal(trials, again)
