"""The re-baseline's equivalence check (analysis/equivalence.py) on hand-built stores whose
answer is known: identical stores, a harmless reshuffle, a real change."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from analysis.equivalence import check_equivalence, equivalence_markdown
from analysis.load import load_dataset
from analysis.synthetic import write_dataset

CELLS = [(c, n, f) for c in ("dyn", "qs") for n in (20, 80) for f in (5.0, 25.0)]
T = 150


def _trial(rng: np.random.Generator, controller: str, f: float, p: float) -> tuple:
    ok = rng.random() < p
    samples = (0.5 + f * rng.lognormal(0.0, 0.3, rng.integers(1, 40))).astype(np.float32)
    duration = float(rng.gamma(9.0, 1.0 + (controller == "qs")))
    return ("success" if ok else "stuck"), (duration if ok else 60.0), samples


def campaign(root: Path, seed: int, success: dict | None = None, redraw: float = 0.0,
             base: int = 0) -> Path:
    """T trials per cell; trial i is layout i, drawn with seed ``base``. ``redraw``: the
    share of trials whose outcome, time and forces are drawn afresh (from the same
    distributions) with ``seed``, the others kept: a chaotic but harmless change.
    ``success`` overrides a cell's success probability in the fresh draws (a real change,
    with ``redraw``)."""
    rows, forces = [], {}
    for j, (c, n, f) in enumerate(CELLS):
        kept_rng, fresh = np.random.default_rng([base, j]), np.random.default_rng([seed, j])
        p = 0.8 if n == 20 else 0.3
        for i in range(T):
            pick = fresh.random() < redraw
            kept = _trial(kept_rng, c, f, p)
            new = _trial(fresh, c, f, (success or {}).get((c, n, f), p))
            outcome, duration, samples = new if pick else kept
            k = f"{c}-{n}-{f:g}-{i}"
            forces[k] = samples
            rows.append({"trial_key": k, "controller": c, "n_objects": n, "f_threshold": f,
                         "trial_index": i, "layout_seed": 1000 + i, "outcome": outcome,
                         "duration": duration})
    return write_dataset(root, pd.DataFrame(rows), forces)


def run(tmp_path: Path, new: dict, floor: dict | None = None, base: int = 0, **kwargs):
    old = load_dataset(campaign(tmp_path / "old", base, base=base))
    stores = [old, load_dataset(campaign(tmp_path / "new", base=base, **new)),
              load_dataset(campaign(tmp_path / "floor", base=base,
                                    **(floor or {"seed": base})))]
    return check_equivalence(*stores, **{"n_resamples": 1000, "seed": 1, **kwargs})


def test_identical_stores_pass_with_every_change_zero(tmp_path: Path) -> None:
    eq = run(tmp_path, {"seed": 0})
    assert eq.passed and eq.floor_passed
    assert all(c.change == 0.0 for c in eq.changes + eq.floor_changes)
    agreement = [c for c in eq.changes if c.statistic == "agreement"]
    assert len(agreement) == len(CELLS) and all(c.new == c.old == 1.0 for c in agreement)
    # 8 cells x (success, p99, p99.9, max, time, agreement) + pooled agreement: 49 tests
    assert eq.per_test_level == pytest.approx(1 - 0.05 / 49)
    assert (eq.pooled.n, eq.pooled.changed_new, eq.pooled.p_value) == (8 * T, 0, 1.0)
    assert "**Verdict: equivalent**" in equivalence_markdown(eq, ("a", "b", "c"))


def test_a_harmless_reshuffle_passes_table1_and_a_noisier_one_fails_agreement(
        tmp_path: Path) -> None:
    """new redraws 60 % of trials, the floor 20 %, from the same distributions: Table 1's
    criterion passes (familywise 95 %: at least 8 of 10 campaigns), but new agrees with old
    less often than the floor does, which the agreement criterion refuses (at least 8 of
    10); with the roles swapped the agreement criterion passes."""
    table1_pass = agreement_fail = swapped_pass = pooled_fail = 0
    for b in range(10):
        eq = run(tmp_path / f"{b}", {"seed": 100 + b, "redraw": 0.6},
                 {"seed": 200 + b, "redraw": 0.2}, base=b)
        table1 = [c for c in eq.changes if c.statistic != "agreement"]
        assert any(c.change != 0.0 for c in table1)
        table1_pass += all(c.passed for c in table1)
        agreement_fail += any(not c.passed for c in eq.changes if c.statistic == "agreement")
        pooled_fail += not eq.pooled.passed
        assert eq.pooled.changed_new > eq.pooled.changed_floor
        sw = run(tmp_path / f"{b}s", {"seed": 200 + b, "redraw": 0.2},
                 {"seed": 100 + b, "redraw": 0.6}, base=b)
        swapped_pass += (all(c.passed for c in sw.changes if c.statistic == "agreement")
                         and sw.pooled.passed)
    assert table1_pass >= 8 and agreement_fail >= 8 and swapped_pass >= 8, (
        table1_pass, agreement_fail, swapped_pass)
    assert pooled_fail >= 9, pooled_fail  # pooled over 8 cells: more power than any one


def test_a_real_change_of_the_success_rate_fails(tmp_path: Path) -> None:
    eq = run(tmp_path, {"seed": 5, "redraw": 0.5, "success": {("dyn", 20, 5.0): 0.45}},
             {"seed": 6, "redraw": 0.2})
    bad = [c for c in eq.changes if not c.passed]
    assert ("dyn", 20, 5.0, "success_rate") in {(c.controller, c.n_objects, c.f_threshold,
                                                 c.statistic) for c in bad}
    assert "not equivalent" in equivalence_markdown(eq, ("a", "b", "c"))


def test_the_success_interval_has_the_paired_normal_width(tmp_path: Path) -> None:
    """One trial per layout: the paired bootstrap of a difference of means has standard
    error sd(d)/√T with d_i = s_new,i − s_old,i, so the interval is ≈ ±z·sd(d)/√T around
    the change (closed form; within 20 % at 4000 replicates and a per-test level of 99 %)."""
    eq = run(tmp_path, {"seed": 5, "redraw": 0.5}, level=0.5, n_resamples=4000)
    old = load_dataset(tmp_path / "old").trials
    new = load_dataset(tmp_path / "new").trials
    for c in [c for c in eq.changes if c.statistic == "success_rate"][:4]:
        pick = [(t.controller == c.controller) & (t.n_objects == c.n_objects)
                & (t.f_threshold == c.f_threshold) for t in (old, new)]
        a, b = (t[m].sort_values("trial_index")["success"].to_numpy(float)
                for t, m in zip((old, new), pick, strict=True))
        se = np.std(b - a, ddof=0) / np.sqrt(T)
        if se == 0:
            continue
        z = stats.norm.ppf(1 - (1 - eq.per_test_level) / 2)
        assert (c.high - c.low) / 2 == pytest.approx(z * se, rel=0.2)


def test_an_error_row_drops_that_trial_from_every_cell_of_its_setting(tmp_path: Path) -> None:
    """A trial that errored in one store and one controller is left out of every store and
    every controller of its setting (the cells must hold the same trials), and nowhere else."""
    stores = [load_dataset(campaign(tmp_path / name, 0)) for name in ("old", "new", "floor")]
    t = stores[1].trials
    hit = ((t.controller == "qs") & (t.n_objects == 20) & (t.f_threshold == 5.0)
           & (t.trial_index == 7))
    stores[1].trials.loc[hit, "outcome"] = "error"
    eq = check_equivalence(*stores, n_resamples=200, seed=1)
    n = eq.n_trials
    assert n[("dyn", 20, 5.0)] == n[("qs", 20, 5.0)] == T - 1
    assert all(v == T for k, v in n.items() if k[1:] != (20, 5.0))
    assert eq.passed and eq.pooled.n == 8 * T - 2
