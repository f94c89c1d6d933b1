"""The tuner end to end on a tiny budget: log, resume without repeats, outputs, and a tuned
config that the campaign app accepts. Simulations are counted (benchopt style)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest
import yaml
from campaign_helpers import run_app, stored
from conftest import controller_conf
from hydra import compose, initialize_config_module

import campaign.tune.objective
from campaign.tune.app import TuneResult, run
from campaign.tune.cost import TERMS
from clutterbench.errors import ConfigError
from controllers.dynamic_mpc import DynamicMPCParams
from controllers.registry import make_params

pytestmark = pytest.mark.slow

#: 3 evaluations × 2 short trials (one 20-object environment at 5 N and 15 N), in process.
TINY = ["training.groups=[{n_objects: 20, environments: 1}]", "training.thresholds=[5.0,15.0]",
        "task.timeout=2", "executor.n_jobs=1", "tune.progress=false",
        "validation.groups=[{n_objects: 20, environments: 1}]", "validation.thresholds=[25.0]",
        "validation.candidates=1", "output.tuned_name=dynamic_mpc_tuned_pytest"]
#: Not dynamic_mpc_tuned: a name of its own, so that no tuned config of a user's run (on
#: Hydra's search path) could be the one loaded.
NAME = "dynamic_mpc_tuned_pytest"


class Tuner:
    """Runs the tuner in this process, counting the trials it simulates."""

    def __init__(self, root: Path) -> None:
        self.out = root / "out"
        self.conf_dir = root / "confdir"
        self.tuned = self.conf_dir / "controller" / f"{NAME}.yaml"
        self.sims = 0   # training trials simulated
        self.vsims = 0  # validation trials simulated
        self.parents: set[str] = set()  # the owner tags the trials' workers watch

    def __call__(self, *overrides: str) -> dict:
        real = campaign.tune.objective.execute

        def counting(specs, on_result, inflight):
            for spec in specs:
                self.parents.add(spec.parent)
                if spec.campaign.endswith("/validation"):
                    self.vsims += 1
                else:
                    self.sims += 1
            return real(specs, on_result, inflight)

        with initialize_config_module("conf", version_base="1.3"):
            cfg = compose("tune", overrides=[*TINY, f"output.path={self.out}",
                                             f"output.tuned_config={self.tuned}", *overrides])
        before, vbefore = self.sims, self.vsims
        with pytest.MonkeyPatch.context() as mp:  # the trials an evaluation sends out
            mp.setattr(campaign.tune.objective, "execute", counting)
            result = run(cfg, command="pytest tiny tuning run")
        assert isinstance(result, TuneResult)
        return vars(result) | {"sims": self.sims - before, "vsims": self.vsims - vbefore}


@pytest.fixture(scope="module")
def tuned(tmp_path_factory) -> tuple[Tuner, dict]:
    tuner = Tuner(tmp_path_factory.mktemp("tune"))
    return tuner, tuner("anneal.maxfun=3")


def test_every_evaluation_is_logged(tuned):
    tuner, rep = tuned
    assert rep["sims"] == 6 and rep["simulated"] == 3 and rep["calls"] == 3
    files = sorted((tuner.out / "evaluations").glob("eval-*.parquet"))
    assert [f.name for f in files] == [f"eval-{i:06d}.parquet" for i in range(3)]
    log = pd.read_parquet(tuner.out / "evaluations")
    assert list(log["eval_index"]) == [0, 1, 2] and log["eval_key"].is_unique
    names = ["alpha", "beta", "zeta", "mu", "waypoint", "dq_max", "df_rate", "impact_dt_a",
             "impact_dt_b"]
    assert set(names) <= set(log.columns)
    start = DynamicMPCParams()
    assert all(log.loc[0, n] == getattr(start, n) for n in names)  # x0 first, exactly
    for _, r in log.iterrows():
        trials = json.loads(r["trials_json"])
        assert len(trials) == len(r["outcomes"]) == r["n_trials"] == 2
        assert {t["f_threshold"] for t in trials} == {5.0, 15.0}
        assert sum(t["cost"] for t in trials) == pytest.approx(r["cost_total"])
        assert sum(r[f"cost_{t}"] for t in TERMS) == pytest.approx(r["cost_total"])
        assert r["n_success"] == sum(o == "success" for o in r["outcomes"])
        assert r["wall_time"] > 0
    meta = json.loads(pq.read_schema(files[0]).metadata[b"clutterbench"])
    assert meta["kind"] == "tuning-log" and meta["config"]["anneal"]["maxfun"] == 3
    assert not list((tuner.out / "evaluations").glob(".tmp-*"))


def test_outputs_pareto_and_a_complete_tuned_config(tuned):
    tuner, rep = tuned
    for name in ("pareto.csv", "pareto.md", "pareto.png", f"{NAME}.yaml"):
        assert (tuner.out / name).stat().st_size > 0
    text = tuner.tuned.read_text()
    assert text == (tuner.out / f"{NAME}.yaml").read_text()
    header = [ln for ln in text.splitlines() if ln.startswith("#")]
    assert any("command: pytest tiny tuning run" in ln for ln in header)
    assert any("anneal.maxfun=3" in ln for ln in header)
    assert any("training set: 1 × 20 objects" in ln and "2 trials" in ln for ln in header)
    assert any(ln.startswith("# best: evaluation") for ln in header)
    doc = yaml.safe_load(text)
    assert doc["name"] == NAME and doc["kind"] == "dynamic_mpc"
    fields = [f.name for f in dataclasses.fields(DynamicMPCParams)]
    assert list(doc["params"]) == fields  # every parameter, in the dataclass's order
    # The modelled gains are the arm's, as in conf/controller/dynamic_mpc.yaml.
    assert doc["params"]["Kp"] == "${world.arm.Kp}" and doc["params"]["Kd"] == "${world.arm.Kd}"
    make_params("dynamic_mpc", controller_conf(tuner.tuned)["params"])
    best, chosen = rep["best"], rep["chosen"]  # the tuned point: chosen by validation
    assert doc["params"]["alpha"] == chosen["alpha"] and doc["params"]["mu"] == chosen["mu"]
    log = pd.read_parquet(tuner.out / "evaluations")
    assert best["cost_total"] == log["cost_total"].min()


def test_resume_repeats_no_evaluation_and_extends_the_budget(tuned):
    tuner, rep = tuned
    again = tuner("anneal.maxfun=3")  # same command: everything from the log
    assert again["sims"] == 0 and again["replayed"] == 3 and again["simulated"] == 0
    assert again["vsims"] == 0  # the validation is replayed from its log too
    assert again["best"]["eval_key"] == rep["best"]["eval_key"]
    # A kill during evaluation 2 would have left its temporary file and no part: the rerun
    # runs that evaluation only, then one more for the larger budget.
    last = tuner.out / "evaluations" / "eval-000002.parquet"
    key2 = pd.read_parquet(last)["eval_key"].iloc[0]
    last.rename(last.with_name(".tmp-eval-000002.parquet"))
    more = tuner("anneal.maxfun=4")
    assert more["sims"] == 4 and more["simulated"] == 2 and more["replayed"] == 2
    log = pd.read_parquet(tuner.out / "evaluations")
    assert list(log["eval_index"]) == [0, 1, 2, 3]
    assert log.loc[2, "eval_key"] == key2  # the same point was proposed again
    assert not list((tuner.out / "evaluations").glob(".tmp-*"))


def test_a_lost_evaluation_run_again_keeps_its_index(tuned):
    tuner, _ = tuned
    evals = tuner.out / "evaluations"
    before = pd.read_parquet(evals)
    lost = evals / "eval-000001.parquet"  # damaged, then moved out as the error says
    lost.unlink()
    again = tuner("anneal.maxfun=4")
    assert again["simulated"] == 1 and again["replayed"] == 3
    log = pd.read_parquet(evals)
    assert list(log["eval_index"]) == [0, 1, 2, 3]  # not appended as evaluation 4
    pd.testing.assert_series_equal(log["eval_key"], before["eval_key"])


def test_the_tuners_workers_watch_it(tuned):
    from campaign.markers import owner_tag

    tuner, _ = tuned
    assert tuner.parents == {owner_tag()}  # so they exit soon after it is killed


def test_a_different_training_setting_is_refused(tuned):
    tuner, _ = tuned
    with pytest.raises(ConfigError) as err:
        tuner("anneal.maxfun=3", "cost.failure=1000")
    assert err.value.key == "output.path"


def test_campaign_accepts_the_tuned_config(tuned, tmp_path):
    tuner, _ = tuned
    store = tmp_path / "ds"
    run_app(store, f"--config-dir={tuner.conf_dir}", f"controller={NAME}",
            "campaign.n_trials=1", "task.timeout=2", "world.n_objects=20",
            "task.f_threshold=5", "campaign.progress=false", "executor.n_jobs=1")
    trials, _ = stored(store)
    assert list(trials["controller"]) == [NAME]
    assert list(trials["controller_kind"]) == ["dynamic_mpc"]
    assert trials["outcome"].iloc[0] != "error"
    params = json.loads(trials["controller_params"].iloc[0])
    # The stored identity leaves out parameters that are None (options off).
    conf = controller_conf(tuner.tuned)["params"]
    assert params == {k: v for k, v in conf.items() if v is not None}
    assert any(v is None for v in conf.values())  # the tuned config names the options
    assert params["Kp"] == [30.0, 20.0, 15.0]  # the arm's (world.arm.Kp), resolved


def test_the_original_schedule_runs_its_budget_and_resumes_without_repeats(tmp_path):
    """anneal.method=original with 2 cycles × 1 move: 1 + 2 = 3 evaluations of 2 trials;
    the same command again simulates nothing; the tuned config's header names the method."""
    tuner = Tuner(tmp_path)
    args = ("anneal.method=original", "anneal.cycles=2", "anneal.moves=1", "anneal.seed=4")
    rep = tuner(*args)
    assert rep["calls"] == 3 and rep["evaluations"] == rep["simulated"] <= 3
    assert rep["sims"] == 2 * rep["simulated"]
    again = tuner(*args)
    assert again["sims"] == 0 and again["simulated"] == 0 and again["replayed"] == 3
    assert again["best"]["eval_key"] == rep["best"]["eval_key"]
    header = tuner.tuned.read_text()
    assert "anneal.method=original" in header and "2 cycles × 1 moves" in header


def test_an_unknown_anneal_method_is_refused_before_any_work(tmp_path):
    tuner = Tuner(tmp_path)
    with pytest.raises(ConfigError) as err:
        tuner("anneal.method=genetic")
    assert err.value.key == "anneal.method" and tuner.sims == 0
    with pytest.raises(ConfigError) as err:
        tuner("anneal.method=original", "anneal.p_end=0.5")
    assert err.value.key == "anneal.p_end"


def test_the_validation_picks_the_tuned_point_on_other_layouts(tuned):
    """Candidates (lowest training cost, Pareto front, x0) ran on the validation trials:
    one 20-object layout of the "tune/1/" seeds at 25 N; the lowest validation cost is the
    tuned config, and the header says so."""
    tuner, rep = tuned
    table = pd.read_csv(tuner.out / "validation.csv")
    assert len(table) == len(rep["validation"]) == rep["vsims"]  # one trial per candidate
    assert table["eval_index"].is_unique and table["x0"].sum() == 1
    assert table["chosen"].sum() == 1
    chosen = table.loc[table["chosen"]].iloc[0]
    assert chosen["val_cost"] == table["val_cost"].min()
    vlog = pd.read_parquet(tuner.out / "validation" / "evaluations")
    assert len(vlog) == len(table)
    trials = [json.loads(t) for t in vlog["trials_json"]]
    assert all(len(t) == 1 and t[0]["f_threshold"] == 25.0 for t in trials)
    train = pd.read_parquet(tuner.out / "evaluations")
    train_seeds = {t["layout_seed"] for r in train["trials_json"] for t in json.loads(r)}
    assert train_seeds.isdisjoint(t[0]["layout_seed"] for t in trials)
    doc = yaml.safe_load(tuner.tuned.read_text())
    picked = train.loc[train["eval_index"] == chosen["eval_index"]].iloc[0]
    assert doc["params"]["alpha"] == picked["alpha"] and doc["params"]["mu"] == picked["mu"]
    assert f"# chosen: evaluation {int(chosen['eval_index'])}" in tuner.tuned.read_text()
    # The header's searched values are the chosen point's, not the lowest training cost's.
    line = next(ln for ln in tuner.tuned.read_text().splitlines() if ln.startswith("#   mu:"))
    assert line.split("→")[1].split(",")[0].strip() == f"{picked['mu']:g}"
    assert len(pd.read_parquet(tuner.out / "evaluations.parquet")) == len(train)


def test_the_tuned_config_goes_under_the_output_folder_by_default(tmp_path):
    """Without output.tuned_config nothing is written into the package: the config lands in
    <output>/conf/controller/, which --config-dir puts on the campaign's search path."""
    import conf as conf_package

    package = Path(conf_package.__file__).parent / "controller" / f"{NAME}.yaml"
    tuner = Tuner(tmp_path)
    with initialize_config_module("conf", version_base="1.3"):
        cfg = compose("tune", overrides=[*TINY, f"output.path={tuner.out}", "anneal.maxfun=1",
                                         "validation.candidates=0"])
    rep = run(cfg, command="pytest default destination")
    assert rep.tuned_config == tuner.out / "conf" / "controller" / f"{NAME}.yaml"
    assert rep.tuned_config.is_file() and not package.exists()
    assert rep.validation is None and rep.chosen["eval_key"] == rep.best["eval_key"]


def test_a_validation_on_the_training_layouts_is_refused(tmp_path):
    tuner = Tuner(tmp_path)
    with pytest.raises(ConfigError) as err:
        tuner("anneal.maxfun=1", "validation.seed=0")
    assert err.value.key == "validation.seed" and tuner.sims == 0
