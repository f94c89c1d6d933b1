"""Faults, third round (issue 37): no command deletes a folder it did not write, a replay
says "bit for bit" only of a row whose key it recomputed, a store never mixes trials with
and without their sample tables, and a damaged or moved twin makes its batch absent."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from campaign_helpers import FAST, run_app
from hydra import compose, initialize_config_module
from synthetic_dataset import tiny_frames

from analysis import ReportOptions, build_report
from analysis.cells import build_cells
from analysis.load import load_dataset
from analysis.report import MARKER
from analysis.synthetic import complete_trials, write_dataset
from analysis.tails import tail_sources
from campaign import trial_app
from campaign.identity import older_row_key, row_key
from campaign.store import MANIFEST, ResultStore
from clutterbench import dataset
from clutterbench.errors import ConfigError, DatasetError
from worlds.record import ForceSamples, StepLog, TruthSamples


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


# ---------------------------------------------------------------------- report.out
@pytest.fixture
def store(tmp_path: Path) -> Path:
    trials, forces = tiny_frames()
    return write_dataset(tmp_path / "ds", trials, forces)


@pytest.mark.parametrize("where", ["store", "trials", "forces", "parent", "inside"])
def test_report_out_never_replaces_the_store_or_its_folders(store, where):
    out = {"store": store, "trials": store / "trials", "forces": store / "forces",
           "parent": store.parent, "inside": store / "notes"}[where]
    before = _tree(store.parent)
    with pytest.raises(ConfigError, match="report.out") as err:
        build_report(store, ReportOptions(out=out, figures=False))
    assert "store" in str(err.value)
    assert _tree(store.parent) == before  # nothing written, nothing deleted


def test_report_out_replaces_only_an_empty_folder_or_a_report_it_wrote(store, tmp_path,
                                                                     monkeypatch):
    mine = tmp_path / "my-notes"
    mine.mkdir()
    (mine / "thesis.tex").write_text("years of work")
    with pytest.raises(ConfigError, match="neither empty nor a report"):
        build_report(store, ReportOptions(out=mine, figures=False))
    assert (mine / "thesis.tex").read_text() == "years of work"
    # '.' is the working folder: refused while it holds the user's files, not a traceback.
    monkeypatch.chdir(mine)
    with pytest.raises(ConfigError, match="neither empty nor a report"):
        build_report(store, ReportOptions(out=Path("."), figures=False))
    empty = tmp_path / "empty"
    empty.mkdir()
    first = build_report(store, ReportOptions(out=empty, figures=False))
    assert (first.out / MARKER).is_file() and (first.out / "report.md").is_file()
    (first.out / "stale.csv").write_text("from the first report")
    second = build_report(store, ReportOptions(out=empty, figures=False))  # its own: replaced
    assert second.out == first.out and not (second.out / "stale.csv").exists()


def test_report_out_refusal_is_one_line_with_status_2(store, tmp_path):
    env = {"HYDRA_FULL_ERROR": "0", "PATH": ""}
    res = subprocess.run([sys.executable, "-m", "analysis", f"store.path={store}",
                          f"report.out={store}"], capture_output=True, text=True,
                         cwd=tmp_path, env=env, timeout=120)
    assert res.returncode == 2, res.stderr
    assert res.stderr.count("\n") == 1 and "report.out=" in res.stderr
    assert (store / "trials").is_dir() and any((store / "trials").iterdir())


# ---------------------------------------------------------------------- twins
def _rows(keys: list[str], **cols) -> list[dict]:
    frame = complete_trials({"trial_key": keys, "controller": ["naive"] * len(keys),
                             "outcome": ["success"] * len(keys), **cols})
    frame["n_force_samples"] = 2
    return frame.astype(object).where(frame.notna(), None).to_dict("records")


def _forces(n: int) -> list[ForceSamples]:
    return [ForceSamples(np.array([1.0, 2.0], np.float32), np.array([0, 1], np.int32),
                         np.array([1, 1], np.int16), np.array([3, 3], np.int32),
                         np.zeros(2, np.float32)) for _ in range(n)]


def _truth(n: int) -> list[TruthSamples]:
    return [TruthSamples(np.array([0], np.int32), np.array(["post0"]),
                         np.array([3.0], np.float32), np.array([1], np.int16),
                         np.array([2.0], np.float32)) for _ in range(n)]


def _logs(n: int, ticks: int = 3) -> list[tuple[StepLog, np.ndarray]]:
    z = np.zeros((ticks, 3))
    return [(StepLog(t=np.arange(ticks) * 0.01, q=z, qdot=z, q_eq=z, x_ee=z, dq_eq=z,
                     contacts=[[] for _ in range(ticks)], distance=np.ones(ticks),
                     solved=np.ones(ticks, bool)), np.zeros(ticks)) for _ in range(n)]


def test_a_batch_missing_any_twin_is_absent_and_the_message_names_every_twin(tmp_path):
    root = tmp_path / "s"
    w = dataset.PartWriter(root)
    part = w.write_batch(_rows(["a", "b"]), _forces(2), _truth(2), _logs(2))
    w.write_batch(_rows(["c"]), _forces(1), _truth(1), _logs(1))
    assert dataset.declared_twins(pq.read_schema(part)) == ("forces", "trajectories", "truth")
    keys = set(dataset.read_trials(root, ["trial_key"])["trial_key"].to_pylist())
    assert keys == {"a", "b", "c"}
    # A damaged truth part: its message names the trials, forces and trajectories twins.
    truth = root / "truth" / part.name
    truth.write_bytes(truth.read_bytes()[: truth.stat().st_size // 2])  # truncated
    with pytest.raises(DatasetError) as err:
        dataset.read_part(truth)
    msg = str(err.value)
    for twin in (f"trials/{part.name}", f"forces/{part.name}", f"trajectories/{part.name}"):
        assert twin in msg
    # Truncated, the batch does not count: its trials are not stored (the resume reruns
    # them), and no reader sees them with samples missing.
    assert dataset.incomplete_trial_parts(root) == [(part, ["truth"])]
    keys = set(dataset.read_trials(root, ["trial_key"])["trial_key"].to_pylist())
    assert keys == {"c"}
    assert set(dataset.read_forces(root)["trial_key"].to_pylist()) == {"c"}
    # Moved out alone (the old advice): the same.
    truth.unlink()
    assert set(ResultStore(root).stored_outcomes()) == {"c"}


def test_a_report_refuses_a_batch_missing_a_twin_until_its_trials_are_run_again(tmp_path):
    root = tmp_path / "s"
    w = dataset.PartWriter(root)
    part = w.write_batch(_rows(["a", "b"]), _forces(2), _truth(2))
    w.write_batch(_rows(["c"], trial_index=[2]), _forces(1), _truth(1))
    (root / "truth" / part.name).unlink()
    with pytest.raises(DatasetError, match="lacks its truth part"):
        load_dataset(root)
    w.write_batch(_rows(["a", "b"]), _forces(2), _truth(2))  # the rerun
    ds = load_dataset(root)
    assert sorted(ds.trials["trial_key"]) == ["a", "b", "c"]
    assert ds.incomplete == ((part, ("truth",)),)


# ---------------------------------------------------------------------- trajectories
def test_a_resume_that_asks_for_other_sample_tables_is_refused(tmp_path):
    store = tmp_path / "store"
    run_app(store, *FAST, "campaign.n_trials=1", "store.trajectories=true")
    assert json.loads((store / MANIFEST).read_text()) == {"trajectories": True}
    before = _tree(store / "trials")
    res = run_app(store, *FAST, "campaign.n_trials=2", check=False)
    assert res.returncode == 2 and "store.trajectories=False" in res.stderr
    assert "rerun with store.trajectories=true" in res.stderr
    assert _tree(store / "trials") == before
    # A store written before the manifest existed: what it keeps is read from its parts.
    (store / MANIFEST).unlink()
    assert ResultStore(store).kept_trajectories() is True
    res = run_app(store, *FAST, "campaign.n_trials=2", check=False)
    assert res.returncode == 2 and "store.trajectories=False" in res.stderr
    run_app(store, *FAST, "campaign.n_trials=2", "store.trajectories=true")
    keys = set(dataset.read_trials(store, ["trial_key"])["trial_key"].to_pylist())
    assert keys == set(dataset.read_trajectories(store)["trial_key"].to_pylist())
    assert len(keys) == 2


def test_tail_phases_follow_each_trial_s_own_trajectory(tmp_path):
    """A store holding trials with and without trajectories (an older version's mix): a
    trial without one has no stuck or sliding phase, whatever the others have."""
    root = tmp_path / "s"
    w = dataset.PartWriter(root)
    n = 100  # past the stuck rule's window (0.5 s at 100 Hz)
    force = np.r_[np.ones(n - 10), np.full(10, 30.0)].astype(np.float32)
    samples = ForceSamples(force, np.arange(n, dtype=np.int32), np.ones(n, np.int16),
                           np.full(n, 3, np.int32), np.zeros(n, np.float32))
    z = np.zeros((n, 3))
    still = StepLog(t=np.arange(n) * 0.01, q=z, qdot=z, q_eq=z, x_ee=z, dq_eq=z,
                    contacts=[[] for _ in range(n)], distance=np.ones(n),
                    solved=np.ones(n, bool))
    rows = _rows(["with", "without"], world_params=['{"control_dt": 0.01}'] * 2)
    for r in rows:
        r["n_force_samples"] = n
    w.write_batch(rows[:1], [samples], trajectories=[(still, np.zeros(n))])
    w.write_batch(rows[1:], [samples])
    ds = load_dataset(root)
    cells = build_cells(ds.trials, ds.setting_columns, ("naive",))
    (row,) = tail_sources(root, ds.trials, cells.trial_cell, list(cells.cells["label"]),
                          q=50.0).to_dict("records")
    # 10 tail samples each, past the impact: the trial with a still hand is stuck, the
    # other's phase is unknown (before: all stuck, or all unknown, by the first part).
    assert row["samples_above"] == 20
    assert row["phase:stuck"] == pytest.approx(0.5)
    assert row["phase:unknown"] == pytest.approx(0.5)


# ---------------------------------------------------------------------- replay
def _cfg(*overrides: str):
    with initialize_config_module(config_module="conf", version_base="1.3"):
        return compose("trial", overrides=list(overrides))


def _edit_row(store: Path, key: str, edit) -> Path:
    part = next(p for p in dataset.list_parts(store, dataset.TRIALS)
                if key in pq.read_table(p, columns=["trial_key"])["trial_key"].to_pylist())
    t = pq.read_table(part)
    rows = t.to_pylist()
    for r in rows:
        if r["trial_key"] == key:
            edit(r)
    pq.write_table(pa.Table.from_pylist(rows, schema=t.schema), part)
    return part


@pytest.fixture
def replay_store(tmp_path: Path) -> Path:
    store = tmp_path / "store"
    run_app(store, *FAST, "campaign.n_trials=3", "campaign.faults.raise_at=[2]",
            check=False)
    return store


def test_a_replay_refuses_a_row_that_does_not_hash_to_its_key(replay_store, tmp_path,
                                                             monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    trials = dataset.read_trials(replay_store).to_pylist()
    ok = [r for r in trials if r["outcome"] != "error"]
    assert all(row_key(r) == r["trial_key"] for r in trials)  # intact rows: their keys
    key = ok[0]["trial_key"]

    def harmless(r):  # a value that changes nothing in this trial, but its identity
        p = json.loads(r["controller_params"])
        p["dq_max"] = 0.5
        r["controller_params"] = json.dumps(p, sort_keys=True, separators=(",", ":"))

    part = _edit_row(replay_store, key, harmless)
    with pytest.raises(DatasetError, match="does not hash to its key") as err:
        trial_app.run(_cfg(f"store.path={replay_store}", f"trial.key={key}",
                           "trial.picture=null"))
    assert part.name in str(err.value) and key in str(err.value)
    assert "bit for bit" not in capsys.readouterr().out
    # trial.key=all refuses the store before any trial runs.
    with pytest.raises(DatasetError, match="does not hash to its key"):
        trial_app.run(_cfg(f"store.path={replay_store}", "trial.key=all"))

    def not_json(r):
        r["controller_params"] = "{not json"

    _edit_row(replay_store, key, not_json)
    with pytest.raises(DatasetError, match="does not hash to its key"):
        trial_app.run(_cfg(f"store.path={replay_store}", f"trial.key={key}",
                           "trial.picture=null"))


def test_a_row_of_another_revision_is_never_called_bit_for_bit(replay_store, tmp_path,
                                                               monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    row = next(r for r in dataset.read_trials(replay_store).to_pylist()
               if r["outcome"] != "error")
    old = older_row_key(row)  # the key controller revision 1 gave this row

    def rekey(r):
        r["trial_key"] = old

    part = _edit_row(replay_store, row["trial_key"], rekey)
    # A part of that revision names none (parts record their revisions since this one).
    t = pq.read_table(part)
    doc = dataset.read_provenance(t.schema) or {}
    doc.pop("revisions", None)
    pq.write_table(t.replace_schema_metadata(dataset.provenance(doc)), part)
    for table in ("forces",):
        f = replay_store / table
        for p in f.glob("part-*.parquet"):
            t = pq.read_table(p)
            keys = [old if k == row["trial_key"] else k for k in
                    t["trial_key"].cast(pa.string()).to_pylist()]
            col = pa.array(keys, pa.string()).dictionary_encode()
            pq.write_table(t.set_column(0, "trial_key", col.cast(t.schema.field(0).type)), p)
    status = trial_app.run(_cfg(f"store.path={replay_store}", f"trial.key={old}",
                                "trial.picture=null"))
    out = capsys.readouterr().out
    assert status == trial_app.DIFFERS
    assert "not a replay of the stored trial" in out and "controller revision 1" in out
    assert "its records are the same" in out


def test_every_earlier_controller_revision_s_key_is_recognised():
    """A row stored by any earlier controller revision (before parts named theirs) is
    recognised as that revision's, not taken for a damaged row."""
    from campaign.identity import CONTROLLER_REVISION
    from campaign.replay import StoredTrial, check_key

    row = {"trial_index": 3, "layout_seed": 77, "goal_index": 0, "controller": "naive",
           "controller_kind": "naive", "world_params": "{}", "task_params": "{}",
           "controller_params": '{"speed":0.05}', "testbed_revision": 2}
    empty = pa.table({})
    for rev in range(1, CONTROLLER_REVISION):
        stored = StoredTrial(row | {"trial_key": older_row_key(row, rev)}, {}, empty, empty,
                             empty)
        assert f"controller revision {rev} " in str(check_key(stored))
    assert check_key(StoredTrial(row | {"trial_key": row_key(row)}, {}, empty, empty,
                                 empty)) is None
    with pytest.raises(DatasetError, match="does not hash to its key"):
        check_key(StoredTrial(row | {"trial_key": "0" * 32}, {}, empty, empty, empty))


def test_error_rows_are_named_not_skipped_silently(replay_store, tmp_path, monkeypatch,
                                                   capsys):
    monkeypatch.chdir(tmp_path)
    err_key = next(r["trial_key"] for r in dataset.read_trials(replay_store).to_pylist()
                   if r["outcome"] == "error")
    with pytest.raises(ConfigError, match="is an error row") as err:
        trial_app.run(_cfg(f"store.path={replay_store}", f"trial.key={err_key}"))
    assert "retry_errors" in str(err.value)
    assert trial_app.run(_cfg(f"store.path={replay_store}", "trial.key=all")) == 0
    captured = capsys.readouterr()
    assert "1 error row(s)" in captured.err and err_key in captured.err
    assert "2 of 2 stored trials" in captured.out
