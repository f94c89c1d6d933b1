"""The dataset module owns the format: rows are the schema, parts are listed, written and
read by one set of rules, and the on-disk format is the documented one."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from synthetic_dataset import tiny_frames

from analysis import schema as reader
from analysis.load import load_dataset
from analysis.synthetic import complete_trials, write_dataset
from campaign.store import ResultStore
from campaign.worker import TrialSpec, trial_row
from clutterbench import dataset
from clutterbench.environment import numeric_environment
from clutterbench.errors import DatasetError
from worlds.params import TaskParams, WorldParams
from worlds.record import ForceSamples, TrialRecord, TruthSamples

#: The trials and forces columns as docs/dataset.md documents them (schema version 1):
#: stores written since must keep every one of them, with its type.
DOCUMENTED_TRIALS = {
    **dict.fromkeys(["trial_key", "campaign", "controller", "controller_kind",
                     "controller_params", "world_params", "task_params", "outcome", "error",
                     "version", "environment", "world"], pa.string()),
    **dict.fromkeys(["trial_index", "layout_seed", "goal_index", "testbed_revision",
                     "n_objects", "n_force_samples", "n_steps", "solver_failures",
                     "attempts"], pa.int64()),
    **dict.fromkeys(["movable", "success"], pa.bool_()),
    **dict.fromkeys(["f_threshold", "duration", "time_to_complete", "path_length",
                     "final_distance", "max_force", "max_force_truth", "step_time_median",
                     "step_time_p99", "step_time_max", "build_time_median",
                     "solve_time_median", "wall_time"], pa.float64()),
}


def _spec() -> TrialSpec:
    return TrialSpec(key="k" * 32, campaign="c", trial_index=3, layout_seed=11,
                     world=WorldParams(), task=TaskParams(), controller="naive",
                     controller_kind="naive", controller_params={},
                     identity_json={"world": "{}", "task": "{}", "controller_params": "{}"},
                     goal_index=2)


def _record() -> TrialRecord:
    return TrialRecord(outcome=dataset.Outcome.SUCCESS, duration=2.0, time_to_complete=2.0,
                       path_length=0.4, final_distance=0.01,
                       forces=ForceSamples(np.array([1.0, 6.0], np.float32),
                                           np.array([3, 150], np.int32),
                                           np.array([2, 1], np.int16),
                                           np.array([90, 40], np.int32),
                                           np.array([0.2, 0.05], np.float32)),
                       max_force=6.0,
                       n_steps=200, solver_failures=1, step_times=np.full(200, 1e-3),
                       build_times=np.full(200, 4e-4), solve_times=np.full(200, 6e-4),
                       wall_time=3.0, physics_steps=2000)


def test_the_workers_rows_have_exactly_the_schemas_columns():
    for row in (trial_row(_spec(), _record(), None, 9.0), trial_row(_spec(), None, "Boom", 9.0)):
        assert list(row) == dataset.TRIALS_SCHEMA.names
        table = pa.Table.from_pylist([row], schema=dataset.TRIALS_SCHEMA)  # types accepted
        assert table.num_rows == 1
    ok, err = trial_row(_spec(), _record(), None, 9.0), trial_row(_spec(), None, "Boom", 9.0)
    assert (ok["outcome"], ok["n_force_samples"], ok["wall_time"], ok["error"]) == (
        "success", 2, 3.0, None)
    assert (err["outcome"], err["n_force_samples"], err["wall_time"], err["error"]) == (
        "error", 0, 9.0, "Boom")
    assert np.isnan(err["duration"]) and np.isnan(err["step_time_max"])


def test_format_keeps_every_documented_column_and_type():
    schema = dataset.TRIALS_SCHEMA
    for name, typ in DOCUMENTED_TRIALS.items():
        assert schema.field(name).type == typ, name
    assert dataset.FORCES_SCHEMA.field("trial_key").type == pa.dictionary(pa.int32(),
                                                                          pa.string())
    assert dataset.FORCES_SCHEMA.field("force").type == pa.float32()
    # The synthetic datasets fill exactly the schema too.
    assert list(complete_trials({"controller": ["a"], "outcome": ["success"]})) == schema.names


def test_the_readers_columns_are_the_schemas():
    trials = set(dataset.TRIALS_SCHEMA.names)
    assert set(reader.TRIAL_COLUMNS) | set(reader.DEFAULT_SETTING_COLUMNS) <= trials
    assert {reader.SAMPLES_COLUMN, reader.REVISION_COLUMN} <= trials
    assert set(reader.FEASIBILITY_COLUMNS) <= set(dataset.FEASIBILITY_SCHEMA.names)
    assert set(reader.PREDICTION_COLUMNS) <= set(dataset.PREDICTION_SCHEMA.names)
    # The report reads the columns every forces part has had (FORCES_VERSION 1's two).
    assert set(reader.FORCE_COLUMNS) == {"trial_key", "force"} <= set(dataset.FORCES_SCHEMA.names)


def test_a_row_that_does_not_match_the_schema_is_refused_naming_the_column(tmp_path):
    row = trial_row(_spec(), _record(), None, 9.0)
    writer = dataset.PartWriter(tmp_path)
    with pytest.raises(DatasetError, match="missing \\['path_length'\\]"):
        writer.write_batch([{k: v for k, v in row.items() if k != "path_length"}],
                           [np.zeros(0, np.float32)])
    with pytest.raises(DatasetError, match="unknown \\['colour'\\]"):
        writer.write_batch([row | {"colour": "red"}], [np.zeros(0, np.float32)])
    assert not dataset.list_parts(tmp_path, dataset.TRIALS)
    with pytest.raises(TypeError, match="FeasibilityRow"):
        writer.write(dataset.FEASIBILITY, [row])  # type: ignore[list-item]


def test_batch_round_trip_with_provenance(tmp_path):
    rows = [trial_row(_spec(), _record(), None, 9.0)]
    part = dataset.PartWriter(tmp_path, {"config": {"a": 1}}).write_batch(
        rows, [np.array([1.0, 6.0], np.float32)])
    assert dataset.PART_RE.fullmatch(part.name)
    assert (tmp_path / dataset.FORCES / part.name).is_file()  # the twin, same name
    meta = dataset.read_provenance(pq.read_schema(part))
    assert meta is not None and meta["config"] == {"a": 1}
    assert meta["schema_version"] == dataset.SCHEMA_VERSION and "source" in meta
    assert meta["environment"] == numeric_environment()
    assert json.loads(pq.read_schema(part).metadata[dataset.META_KEY.encode()]) == meta
    back = dataset.read_trials(tmp_path).to_pylist()
    assert back[0]["trial_key"] == rows[0]["trial_key"] and back[0]["error"] is None
    forces = dataset.read_forces(tmp_path)
    assert forces["force"].to_pylist() == [1.0, 6.0]


def test_forces_count_only_beside_their_trials_twin_and_listing_skips_foreign_files(
        tmp_path):
    writer = dataset.PartWriter(tmp_path)
    part = writer.write_batch([trial_row(_spec(), _record(), None, 9.0)],
                              [np.array([1.0], np.float32)])
    lone = tmp_path / dataset.FORCES / "part-crashed-1-abcdef-00001.parquet"
    lone.write_bytes((tmp_path / dataset.FORCES / part.name).read_bytes())
    (tmp_path / dataset.TRIALS / ".tmp-part-x-1-abcdef-00009.parquet").write_bytes(b"half")
    (tmp_path / dataset.TRIALS / "notes.parquet").write_bytes(b"not a part")
    (tmp_path / dataset.TRIALS / "part-dir.parquet").mkdir()
    assert dataset.list_parts(tmp_path, dataset.TRIALS) == [part]
    assert dataset.committed_forces(tmp_path) == [tmp_path / dataset.FORCES / part.name]
    assert dataset.read_forces(tmp_path).num_rows == 1  # the lone copy is not counted
    assert ResultStore(tmp_path).read_forces().num_rows == 1


def _truth(ticks: list[int], bodies: list[str], forces: list[float]) -> TruthSamples:
    return TruthSamples(np.array(ticks, np.int32), np.array(bodies, dtype=object),
                        np.array(forces, np.float32), np.arange(len(ticks), dtype=np.int16),
                        np.array(forces, np.float32) / 2)


def test_truth_round_trip_counts_only_beside_its_twin_and_follows_drops(tmp_path):
    specs = [dataclasses.replace(_spec(), key=k * 32) for k in "ab"]
    rows = [trial_row(s, _record(), None, 1.0) for s in specs]
    store = ResultStore(tmp_path)
    part = store.write_batch(rows, [np.array([1.0], np.float32)] * 2,
                             [_truth([0, 0, 3], ["post0", "post1", "post0"], [1.5, 2.5, 7.0]),
                              None])
    truth = dataset.read_truth(tmp_path)
    assert truth.schema.equals(dataset.TRUTH_SCHEMA)
    back = truth.to_pydict()
    assert back["trial_key"] == ["a" * 32] * 3 and back["tick"] == [0, 0, 3]
    assert back["body"] == ["post0", "post1", "post0"]
    assert back["force"] == pytest.approx([1.5, 2.5, 7.0])
    assert back["taxels"] == [0, 1, 2] and back["taxel_max"] == pytest.approx([0.75, 1.25, 3.5])
    assert dataset.read_truth(tmp_path, ["b" * 32]).num_rows == 0
    # A truth part without its trials twin (a crash between the renames) does not count,
    # and the store removes it once it is old.
    lone = tmp_path / dataset.TRUTH / "part-crashed-1-abcdef-00001.parquet"
    lone.write_bytes((tmp_path / dataset.TRUTH / part.name).read_bytes())
    assert dataset.read_truth(tmp_path).num_rows == 3
    assert lone in store.remove_orphans(min_age=-1.0)
    store.drop_keys({"a" * 32})
    assert dataset.read_truth(tmp_path).num_rows == 0
    assert dataset.read_trials(tmp_path)["trial_key"].to_pylist() == ["b" * 32]


def test_a_batch_without_ground_truth_writes_no_truth_part(tmp_path):
    dataset.PartWriter(tmp_path).write_batch([trial_row(_spec(), _record(), None, 1.0)],
                                             [np.zeros(0, np.float32)], [None])
    assert not (tmp_path / dataset.TRUTH).exists()
    assert dataset.read_truth(tmp_path).num_rows == 0


def test_atomic_write_leaves_the_old_file_when_interrupted(tmp_path):
    dest = tmp_path / "sub" / "a.txt"
    dataset.write_text(dest, "first")
    with pytest.raises(RuntimeError), dataset.atomic_path(dest) as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed")
    assert dest.read_text() == "first"
    assert sorted(p.name for p in dest.parent.iterdir()) == ["a.txt"]


def test_old_prediction_parts_with_large_strings_are_read_beside_new_ones(tmp_path):
    """The first §5 parts were written through pandas (``setting`` as large_string)."""
    trials, forces = tiny_frames()
    root = write_dataset(tmp_path / "ds", trials, forces)
    old = pa.table({"setting": pa.array(["free"], pa.large_string()), "start": [0],
                    "goal": [0], "tick": [0], "contacts": [0], "horizon_step": [1],
                    "joint": [0], "predicted_change": [0.1], "actual_change": [0.2],
                    "error": [0.1]})
    (root / dataset.PREDICTION).mkdir()
    pq.write_table(old, root / dataset.PREDICTION / "part-62962050.parquet")
    dataset.PartWriter(root).write(dataset.PREDICTION, [dataset.PredictionRow(
        "contact", 1, 0, 5, 2, 1, 0, 0.3, 0.25, 0.05)])
    pred = load_dataset(root).prediction
    assert pred is not None and sorted(pred["setting"]) == ["contact", "free"]


def test_one_rule_for_a_trial_stored_twice_its_first_row(tmp_path):
    mask = dataset.first_of_each(["a", "b", "a", "c", "b"])
    assert mask.tolist() == [True, True, False, True, False]
    assert dataset.first_of_each([]).shape == (0,)
    # The store's resume reads the rule the report keeps (parts in name order).
    writer = dataset.PartWriter(tmp_path)
    err = trial_row(_spec(), None, "Boom", 1.0)
    ok = trial_row(_spec(), _record(), None, 9.0)
    first = writer.write_batch([err], [np.zeros(0, np.float32)])
    second = writer.write_batch([ok], [np.zeros(2, np.float32)])
    assert first.name < second.name
    assert ResultStore(tmp_path).stored_outcomes() == {err["trial_key"]: "error"}
