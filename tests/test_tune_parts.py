"""The tuner's parts without simulation: cost, search space, seeds, Pareto front, config."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from hydra import compose, initialize_config_module

from campaign.identity import layout_seed, training_seed
from campaign.tune.app import run
from campaign.tune.config import CostConf, EnvGroup, ParamRange, TrainingConf
from campaign.tune.cost import summarise, trial_cost
from campaign.tune.objective import training_trials
from campaign.tune.report import markdown, pareto_mask, pareto_table
from campaign.tune.space import SearchSpace
from clutterbench.errors import ConfigError
from controllers.dynamic_mpc import DynamicMPCParams


def _cfg(*overrides: str):
    with initialize_config_module("conf", version_base="1.3"):
        return compose("tune", overrides=list(overrides))


def _space(cfg) -> SearchSpace:
    return SearchSpace(cfg.space, dict(cfg.controller.params),
                       [*cfg.training.thresholds, *cfg.training.also_used_at])


# ---------------------------------------------------------------- cost
def test_trial_cost_matches_hand_computation():
    w = CostConf()  # 10·T + 0.1·#(f ≥ f_thr) + 100·max(0, f_max − f_thr) + 25000·failed
    ok = {"outcome": "success", "success": True, "duration": 12.5, "max_force": 7.0}
    c = trial_cost(ok, np.array([1.0, 4.9, 5.0, 6.0, 7.0], np.float32), 5.0, 30.0, w)
    assert c.n_over == 3  # 5.0, 6.0, 7.0: "≥ f_thr" counts the sample at the threshold
    assert c.total == pytest.approx(125.0 + 0.3 + 200.0)
    timeout = {"outcome": "timeout", "success": False, "duration": 30.0, "max_force": 16.0}
    c2 = trial_cost(timeout, np.array([14.0, 16.0], np.float32), 15.0, 30.0, w)
    assert c2.total == pytest.approx(300.0 + 0.1 + 100.0 + 25000.0)
    # A trial that raised: no duration, no forces; a failure lasting the whole timeout.
    err = {"outcome": "error", "success": False, "duration": math.nan, "max_force": math.nan}
    c3 = trial_cost(err, np.zeros(0, np.float32), 5.0, 30.0, w)
    assert c3.total == pytest.approx(300.0 + 25000.0) and c3.error
    s = summarise([c, c2, c3])
    assert s["cost_time"] == pytest.approx(125.0 + 300.0 + 300.0)
    assert s["cost_force_samples"] == pytest.approx(0.4)
    assert s["cost_max_force"] == pytest.approx(300.0)
    assert s["cost_failure"] == 50000.0
    assert s["cost_total"] == pytest.approx(c.total + c2.total + c3.total)
    assert (s["n_trials"], s["n_success"], s["n_errors"]) == (3, 1, 1)
    assert s["mean_time_to_complete"] == 12.5
    assert s["force_cost"] == pytest.approx((0.4 + 300.0) / 3)
    # The weights are the configuration's.
    half = trial_cost(ok, np.array([6.0], np.float32), 5.0, 30.0,
                      CostConf(time=1.0, force_sample=1.0, max_force=0.0, failure=0.0))
    assert half.total == pytest.approx(12.5 + 1.0)


# ---------------------------------------------------------------- search space
def test_default_space_is_the_nine_parameters_and_round_trips():
    cfg = _cfg()
    space = _space(cfg)
    assert space.names == ["alpha", "beta", "zeta", "mu", "waypoint", "dq_max", "df_rate",
                           "impact_dt_a", "impact_dt_b"]
    defaults = DynamicMPCParams()
    # x0 is the base controller's value, and maps back to itself exactly.
    assert space.values(space.x0_unit()) == {n: getattr(defaults, n) for n in space.names}
    rng = np.random.default_rng(1)
    for u in rng.uniform(0, 1, (50, len(space.names))):
        vals = space.values(u)
        for d in space.dims:
            assert d.lo <= vals[d.name] <= d.hi
        DynamicMPCParams(**vals)  # the controller accepts every point of the box
    mu = next(d for d in space.dims if d.name == "mu")
    assert mu.log and mu.value(0.5) == pytest.approx(math.sqrt(0.1 * 100.0))  # geometric
    # Δt_impact stays positive over the box at every threshold it will be used at.
    a, b = (next(d for d in space.dims if d.name == n) for n in ("impact_dt_a", "impact_dt_b"))
    for f in (5.0, 15.0, 25.0):
        assert a.lo + b.lo * f > 0


@pytest.mark.parametrize(
    ("name", "rng", "key"),
    [
        ("alpha", {"lo": 1.0, "hi": 350.0, "x0": 400.0}, "space.alpha.x0"),
        ("alpha", {"lo": 1.0, "hi": 350.0, "x0": None}, None),  # x0 from the base: fine
        ("mu", {"lo": 100.0, "hi": 100.0}, "space.mu.lo"),  # lo >= hi
        ("mu", {"lo": 200.0, "hi": 100.0, "x0": 150.0}, "space.mu.lo"),
        ("zeta", {"lo": 0.0, "hi": 1.0, "log": True}, "space.zeta.lo"),  # log needs lo > 0
        ("mu", {"lo": 0.0, "hi": 100.0}, "space.mu.lo"),  # the controller needs μ > 0
        ("alpha", {"lo": 1.0, "hi": float("inf")}, "space.alpha.hi"),
        ("alpah", {"lo": 1.0, "hi": 350.0}, "space.alpah"),  # typo of a parameter name
        ("H_u", {"lo": 1.0, "hi": 5.0}, "space.H_u"),  # not a real-valued parameter
        ("impact_dt_b", {"lo": -0.05, "hi": 0.04}, "space.impact_dt_b.lo"),  # Δt < 0 at 25 N
    ],
)
def test_bad_range_is_rejected_naming_the_key(name, rng, key):
    base = {"alpha": 239.0, "mu": 15.0, "zeta": 0.743, "impact_dt_b": -0.025}
    ranges = {name: ParamRange(**rng), "impact_dt_a": ParamRange(lo=0.7, hi=2.5)}
    if key is None:
        SearchSpace(ranges, base, [5.0, 25.0])
        return
    with pytest.raises(ConfigError) as err:
        SearchSpace(ranges, base, [5.0, 25.0])
    assert err.value.key == key


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("anneal.maxfun=0", "anneal.maxfun"),
        ("space.alpha.x0=1000", "space.alpha.x0"),
        ("space.dq_max.lo=1000", "space.dq_max.lo"),
        ("training.thresholds=[]", "training.thresholds"),
        ("training.thresholds=[5,150]", "training.thresholds"),
        ("training.groups=[{n_objects: 20, environments: 0}]", "training.groups.0.environments"),
        ("cost.failure=-1", "cost.failure"),
        ("controller=naive", "controller"),
        ("executor.n_jobs=0", "executor.n_jobs"),
        ("tune.name=..", "tune.name"),  # results/tune/.. would be results/tune's parent
        ("world.obstacle_radius=-1", "world.obstacle_radius"),
    ],
)
def test_bad_config_fails_before_anything_runs(tmp_path, override, key):
    cfg = _cfg(override, f"output.path={tmp_path / 'out'}")
    with pytest.raises(ConfigError) as err:
        run(cfg)
    assert err.value.key == key
    assert not (tmp_path / "out").exists()


def test_cli_reports_a_bad_range_and_exits_2(tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "campaign.tune", "space.alpha.lo=400",
         f"output.path={tmp_path / 'out'}"],
        capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert "clutter-tune: error: space.alpha.lo=400.0" in res.stderr
    assert not (tmp_path / "out" / "evaluations").exists()  # only Hydra's own folder


# ---------------------------------------------------------------- training set
def test_training_set_is_the_papers_and_deterministic():
    trials = training_trials(TrainingConf())
    assert len(trials) == 30
    assert sum(t.n_objects == 20 for t in trials) == 10  # 5 environments × 2 thresholds
    assert sum(t.n_objects == 80 for t in trials) == 20
    assert {t.f_threshold for t in trials} == {5.0, 15.0}
    assert len({t.layout_seed for t in trials}) == 15  # one layout per environment
    assert trials == training_trials(TrainingConf())
    other = training_trials(TrainingConf(seed=1, groups=[
        EnvGroup(environments=5, n_objects=20), EnvGroup(environments=10, n_objects=80)]))
    assert not {t.layout_seed for t in trials} & {t.layout_seed for t in other}


def test_training_seeds_are_disjoint_from_evaluation_layouts():
    tune = {training_seed(s, n, e) for s in range(4) for n in (0, 20, 80) for e in range(300)}
    layout = {layout_seed(s, n, i) for s in range(10) for n in (0, 20, 80)
              for i in range(1500)}
    assert len(tune) == 4 * 3 * 300 and len(layout) == 10 * 3 * 1500
    assert not tune & layout
    assert all(0 <= s < 2**63 for s in tune)  # fits the store's int64 layout_seed column


# ---------------------------------------------------------------- Pareto front
def test_pareto_front_among_comparable_success():
    import pandas as pd

    evals = pd.DataFrame({
        "eval_index": [0, 1, 2, 3, 4, 5],
        "n_success": [10, 10, 9, 10, 5, 0],
        "n_trials": [12] * 6,
        "mean_time_to_complete": [10.0, 8.0, 5.0, 12.0, 1.0, np.nan],
        "force_cost": [5.0, 6.0, 1.0, 4.0, 0.0, 0.0],
        "cost_total": [1.0] * 6,
        "alpha": [1.0] * 6,
    })
    assert list(pareto_mask([1, 2, 3, 2], [3, 2, 1, 3])) == [True, True, True, False]
    front = pareto_table(evals, ["alpha"], tolerance=1)
    # 4 (5 successes) and 5 (none) are not comparable; among 0-3, eval 2 is both the
    # fastest and the gentlest, so it alone is on the front.
    assert list(front["eval_index"]) == [2]
    front0 = pareto_table(evals, ["alpha"], tolerance=0)  # 0, 1, 3: each trades time/force
    assert list(front0["eval_index"]) == [1, 0, 3]
    assert "| eval_index |" in markdown(front0)


def test_training_curves_of_two_runs(tmp_path, capsys):
    """campaign.tune.curves: the lowest cost so far per run, and a refused empty folder."""
    import pandas as pd

    from campaign.tune import curves

    costs = {"a": [9.0, 7.0, 8.0, 3.0], "b": [9.0, 9.5, 2.0]}
    for name, cs in costs.items():
        folder = tmp_path / name / "evaluations"
        folder.mkdir(parents=True)
        for i, c in enumerate(cs):
            pd.DataFrame({"eval_index": [i], "cost_total": [c], "n_success": [i],
                          "n_trials": [30], "setting_key": ["k"]}).to_parquet(
                folder / f"eval-{i:06d}.parquet")
    out = tmp_path / "curves.png"
    curves.main([str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(out)])
    assert out.stat().st_size > 0
    table = curves.summary({n: curves.read_log(tmp_path / n) for n in costs})
    assert table["lowest_cost"].tolist() == [3.0, 2.0]
    assert table["lowest_at"].tolist() == [3, 2] and table["evaluations"].tolist() == [4, 3]
    assert "lowest_cost" in capsys.readouterr().out
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit) as err:
        curves.main([str(tmp_path / "empty"), "--out", str(out)])
    assert err.value.code == 2
