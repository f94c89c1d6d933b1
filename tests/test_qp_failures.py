"""The report's solver-failure section and the sustained-force rule (issue 39), on
hand-built stores whose answers are counted by hand, and on a part of the schema before the
``step_statuses`` column."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa

from analysis import ReportOptions, build_report
from analysis.cells import build_cells
from analysis.load import load_dataset
from analysis.qp_failures import failure_table, force_runs, longest_run
from analysis.synthetic import _META, complete_trials, write_dataset
from campaign.summary import print_summary
from clutterbench import dataset
from worlds.record import ForceSamples


def samples(ticks: list[int], forces: list[float], taxels: list[int] | None = None
            ) -> ForceSamples:
    n = len(ticks)
    return ForceSamples(np.asarray(forces, np.float32), np.asarray(ticks, np.int32),
                        np.zeros(n, np.int16),
                        np.asarray(taxels if taxels is not None else [0] * n, np.int32),
                        np.zeros(n, np.float32))


def brute_run(ticks_forces: list[tuple[int, float]], limit: float) -> int:
    """The longest run of consecutive ticks with some force above ``limit``, by a loop."""
    hot = sorted({t for t, f in ticks_forces if f > limit})
    best = run = 0
    for i, t in enumerate(hot):
        run = run + 1 if i and t == hot[i - 1] + 1 else 1
        best = max(best, run)
    return best


# Trial 0 (5 N, limit 15 N): ticks 10-13 above, 20-23 above on two taxels in turn, 50 just
# below; trial 1: 150 ticks in a row at 16 N of 200 (2 s at 100 Hz): 1.5 s.
T0 = ([10, 11, 12, 13, 20, 21, 22, 22, 23, 50, 51],
      [16, 17, 18, 19, 16, 16, 1, 17, 16, 14.9, 15.0], [0, 0, 0, 0, 0, 0, 0, 1, 1, 0, 0])
T1 = (list(range(150)), [16.0] * 150, None)


def store(root: Path) -> Path:
    trials = complete_trials({
        "controller": ["dyn", "dyn", "qs"], "outcome": ["timeout", "success", "success"],
        "f_threshold": [5.0, 5.0, 25.0], "n_objects": [80, 80, 20],
        "trial_index": [0, 1, 0], "n_steps": [100, 200, 1000],
        "duration": [1.0, 2.0, 10.0], "solver_failures": [1, 0, 5],
        dataset.STATUSES_COLUMN: [json.dumps({"elastic:impulse+box": 3,
                                              "fallback:impulse+box": 1}), "{}", None],
    })
    keys = list(trials["trial_key"])
    return write_dataset(root, trials, {keys[0]: samples(*T0), keys[1]: samples(*T1),
                                        keys[2]: samples([5], [80.0])})


def test_longest_run_against_a_loop() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        t = rng.integers(0, 40, rng.integers(0, 30))
        assert longest_run(t) == brute_run([(int(x), 1.0) for x in t], 0.0)


def test_counts_shares_kinds_and_runs_by_hand(tmp_path: Path) -> None:
    ds = load_dataset(store(tmp_path / "ds"))
    cells = build_cells(ds.trials, ds.setting_columns)
    runs = force_runs(ds.path, ds.trials)
    assert runs is not None
    by_key = dict(zip(ds.trials["trial_key"], runs, strict=True))
    keys = list(ds.trials.sort_values(["controller", "trial_index"])["trial_key"])
    t0 = list(zip(T0[0], T0[1], strict=True))
    assert by_key[keys[0]] == brute_run(t0, 15.0) * 0.01 == 0.04
    assert by_key[keys[1]] == 1.5
    assert by_key[keys[2]] == 0.01  # 80 N > 75 N at one tick of 0.01 s
    table = failure_table(ds.trials, cells, runs).set_index("controller")
    dyn, qs = table.loc["dyn"], table.loc["qs"]
    assert (dyn["ticks"], dyn["failed_ticks"], dyn["unsolved_ticks"]) == (300, 4, 1)
    assert dyn["failed_share"] == 4 / 300 and dyn["trials_with_failures"] == 1
    assert dyn["kinds"] == "elastic:impulse+box 3; fallback:impulse+box 1"
    assert (dyn["longest_hold_s"], dyn["trials_holding"]) == (1.5, 1)
    # A row without the kinds counts its solver failures, as unrecorded.
    assert (qs["failed_ticks"], qs["kinds"], qs["trials_holding"]) == (5, "unrecorded 5", 0)


def test_the_report_names_only_the_cells_above_one_percent(tmp_path: Path) -> None:
    root = store(tmp_path / "ds")
    out = build_report(root, ReportOptions(n_resamples=20, figures=False)).out
    text = (out / "report.md").read_text()
    assert "## Solver failures and sustained forces" in text
    named = (out / "solver_failures.md").read_text().split("| cell")[0]
    assert "80 objects, 5 N — dyn**: 1.33 %" in named and "qs" not in named
    assert (out / "solver_failures.csv").exists() and (out / "sustained_forces.csv").exists()


def test_the_campaign_summary_prints_the_cells_after_table_1(tmp_path: Path, capsys) -> None:
    print_summary(store(tmp_path / "ds"))
    out = capsys.readouterr().out
    assert out.index("Table 1") < out.index("Solver failures and sustained forces")
    assert "**80 objects, 5 N — dyn**: 1.33 % of ticks (4 of 300, in 1 of 2 trials): " \
        "elastic:impulse+box 3; fallback:impulse+box 1" in out


def test_a_part_written_before_the_column_still_reads(tmp_path: Path) -> None:
    root = store(tmp_path / "ds")
    old = complete_trials({"controller": ["qs"], "outcome": ["success"], "trial_index": [7],
                           "solver_failures": [2], "n_steps": [100]})
    table = pa.Table.from_pandas(old, schema=dataset.TRIALS_SCHEMA, preserve_index=False)
    table = table.drop_columns([dataset.STATUSES_COLUMN])
    dataset.write_part(root, dataset.TRIALS, "part-old-00000.parquet", table, _META)
    dataset.write_part(root, dataset.FORCES, "part-old-00000.parquet",
                       dataset.forces_table([], []), _META)
    ds = load_dataset(root)
    row = ds.trials.set_index("trial_index").loc[7]
    assert row[dataset.STATUSES_COLUMN] is None or np.isnan(row[dataset.STATUSES_COLUMN])
    table = failure_table(ds.trials, build_cells(ds.trials, ds.setting_columns), None)
    qs = table[table["controller"] == "qs"]
    assert "unrecorded 2" in set(qs["kinds"].str.split("; ").explode())
