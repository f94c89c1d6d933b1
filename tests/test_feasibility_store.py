"""The feasibility reference stored beside a campaign's trials and shown by the report."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hydra import compose, initialize_config_module
from synthetic_dataset import tiny_frames

from analysis.report import ReportOptions, build_report
from analysis.synthetic import write_dataset
from campaign.cell import plan_cell
from campaign.config import register_configs
from campaign.feasibility import answer_store
from campaign.store import ResultStore
from campaign.worker import trial_row
from clutterbench import dataset
from clutterbench.errors import ConfigError
from worlds.planar.clutter import grid_goals, make_layout
from worlds.planar.feasibility import check_feasibility_goals


def _store_of_unrun_trials(tmp_path: Path) -> tuple[Path, list]:
    """A store holding the rows of a planned 80-object grid-goal cell (16 trials = 2
    layouts), as error rows: their identity columns are those of real trials."""
    register_configs()
    with initialize_config_module(config_module="conf", version_base="1.3"):
        cfg = compose("config", overrides=["+preset=paper", "controller=naive",
                                           "world.n_objects=80", "campaign.n_trials=16"])
    store = tmp_path / "store"
    plan = plan_cell(cfg, store)
    rows = [trial_row(s, None, "not run", 0.0) for s in plan.specs]
    ResultStore(store).write_batch(rows, [np.zeros(0, np.float32)] * len(rows))
    return store, plan.specs


def test_answers_match_a_direct_search_of_each_trials_layout(tmp_path):
    store, specs = _store_of_unrun_trials(tmp_path)
    n, layouts, _ = answer_store(store, n_jobs=1, progress=False)
    assert (n, layouts) == (16, 2)  # one search per layout answers its eight goals
    table = dataset.read_parts(store, dataset.FEASIBILITY).to_pandas().set_index("trial_key")
    world = specs[0].world
    arm = world.validate()
    for seed in sorted({s.layout_seed for s in specs}):
        lay = make_layout(world, arm, seed, 0)
        direct = check_feasibility_goals(arm, world.arm.q0, lay.centers, lay.radius,
                                         grid_goals(world), 0.015, with_path=False)
        for s in specs:
            if s.layout_seed == seed:
                assert table.at[s.key, "feasible"] == direct[s.goal_index].feasible
    # A rerun answers nothing new and leaves the table as it was.
    assert answer_store(store, n_jobs=1, progress=False) == (0, 0, 0)
    assert len(dataset.list_parts(store, dataset.FEASIBILITY)) == 1


def test_report_shows_feasible_share_and_avoidable_failures(tmp_path):
    trials, forces = tiny_frames()
    root = write_dataset(tmp_path / "ds", trials, forces)
    # Setting "20 objects, 5 N": trials 0 and 1 feasible, 2 and 3 not (same answer for both
    # controllers, as they are the same problems); other settings have no answer.
    sub = trials[trials["n_objects"] == 20]
    feasible = sub["trial_index"].isin([0, 1]).to_numpy()
    t = pa.table({"trial_key": sub["trial_key"].tolist(), "feasible": feasible,
                  "method": ["grid"] * len(sub), "resolution_deg": [1.5] * len(sub),
                  "seconds": [0.5] * len(sub)})
    (root / "feasibility").mkdir()
    pq.write_table(t, root / "feasibility" / "part-x-00001.parquet")
    res = build_report(root, ReportOptions(out=tmp_path / "rep", figures=False))
    frame = pd.read_csv(res.out / "feasibility.csv").set_index(["setting", "controller"])
    dyn, qs = frame.loc[("20 objects, 5 N", "dyn")], frame.loc[("20 objects, 5 N", "qs")]
    # dyn: trial 3 is an error (left out); valid 0, 1, 2 answered; 0, 1 feasible, both won.
    assert (dyn.n_known, dyn.n_feasible, dyn.success_feasible) == (3, 2, 1.0)
    assert dyn.n_success_infeasible == 1  # trial 2 succeeded on an infeasible problem
    # qs: 0 success, 1 force_limit on feasible problems; 2, 3 successes on infeasible ones.
    assert (qs.n_known, qs.n_feasible, qs.success_feasible) == (4, 2, 0.5)
    assert (qs.fail_force_limit, qs.fail_stuck, qs.fail_timeout) == (1, 0, 0)
    assert qs.n_success_infeasible == 2
    unanswered = frame.loc[("80 objects, 5 N", "dyn")]
    assert unanswered.n_known == 0 and np.isnan(unanswered.feasible_share)
    md = (res.out / "report.md").read_text()
    assert "Which failures were avoidable" in md and "grid at 1.5°" in md
    # The trials without an answer are counted, and the command that answers them named.
    missing = int((frame["n_valid"] - frame["n_known"]).sum())
    assert missing > 0
    assert f"{missing:,} of the {int(frame['n_valid'].sum()):,} valid trials have no " \
        "feasibility answer" in md
    assert f"clutter-feasibility store.path={root}" in md


def test_bad_resolution_is_refused_before_any_work(tmp_path):
    with pytest.raises(ConfigError, match="feasibility.resolution_deg"):
        answer_store(tmp_path, resolution_deg=0.0)


def test_a_store_without_trials_is_refused_naming_store_path_not_the_old_flag(tmp_path):
    import subprocess
    import sys

    res = subprocess.run([sys.executable, "-m", "campaign.feasibility",
                          f"store.path={tmp_path}"], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 2, res.stderr
    assert "no trials to answer" in res.stderr and "store.path=" in res.stderr
    assert "--store" not in res.stderr
    assert not (tmp_path / dataset.FEASIBILITY).exists()


def test_answers_are_written_per_batch_so_a_kill_keeps_the_finished_layouts(tmp_path,
                                                                           monkeypatch):
    import campaign.feasibility as feas

    store, _ = _store_of_unrun_trials(tmp_path)
    real = feas.solve_layout
    calls = []

    def killed_on_the_second(problem, resolution_deg):
        calls.append(problem.layout_seed)
        if len(calls) == 2:
            raise KeyboardInterrupt  # what SIGINT does; SIGKILL keeps the same parts
        return real(problem, resolution_deg)

    monkeypatch.setattr(feas, "solve_layout", killed_on_the_second)
    with pytest.raises(KeyboardInterrupt):
        answer_store(store, n_jobs=1, progress=False, batch_layouts=1)
    kept = dataset.read_parts(store, dataset.FEASIBILITY)
    assert kept is not None and kept.num_rows == 8  # the first layout's eight goals
    assert sorted(p.name for p in (store / ".claims").iterdir()) == [".lock"]  # released
    monkeypatch.setattr(feas, "solve_layout", real)
    n, layouts, busy = answer_store(store, n_jobs=1, progress=False, batch_layouts=1)
    assert (n, layouts, busy) == (8, 1, 0)  # only the rest
    table = dataset.read_parts(store, dataset.FEASIBILITY)
    assert table.num_rows == 16 and len(set(table["trial_key"].to_pylist())) == 16


def test_a_layout_being_answered_by_another_run_is_skipped(tmp_path):
    import subprocess
    import sys

    from campaign.feasibility import _problems, layout_claim
    from campaign.markers import owner_tag

    store, _ = _store_of_unrun_trials(tmp_path)
    problems, _ = _problems(store)
    other = layout_claim(problems[0])
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (store / ".claims").mkdir(exist_ok=True)
        (store / ".claims" / other).write_text(owner_tag(sleeper.pid))
        n, layouts, busy = answer_store(store, n_jobs=1, progress=False)
        assert (n, layouts, busy) == (8, 1, 1)
        answered = set(dataset.read_parts(store, dataset.FEASIBILITY)["trial_key"].to_pylist())
        assert answered.isdisjoint(problems[0].keys)
        assert (store / ".claims" / other).read_text() == owner_tag(sleeper.pid)
    finally:
        sleeper.kill()
        sleeper.wait()
    assert answer_store(store, n_jobs=1, progress=False) == (8, 1, 0)  # its owner gone


def test_clutter_feasibility_workers_watch_their_parent(tmp_path, monkeypatch):
    import campaign.feasibility as feas
    from campaign.markers import owner_tag

    store, _ = _store_of_unrun_trials(tmp_path)
    seen = []
    monkeypatch.setattr(feas, "watch_parent", seen.append)
    answer_store(store, n_jobs=1, progress=False)
    assert seen == [owner_tag(), owner_tag()]  # each layout's worker watches this process
