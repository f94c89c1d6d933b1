"""The tuner on a 3-D arm (``clutter-tune arm=iiwa +preset=tune_foliage``): it tunes in the
world a foliage campaign runs, and the config it writes fits whatever arm it is run with."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
import yaml
from campaign_helpers import run_app, stored
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf

from campaign.config import register_configs
from campaign.tune.app import run
from campaign.tune.config import register_tune_configs
from clutterbench.errors import ConfigError

NAME = "dynamic_mpc_tuned_3d_pytest"  # a name no user's tuned config has


def _compose(app: str, *overrides: str):
    (register_tune_configs if app == "tune" else register_configs)()
    with initialize_config_module(config_module="conf", version_base="1.3"):
        return compose(app, overrides=list(overrides))


def test_the_tune_preset_tunes_in_the_world_of_a_foliage_campaign():
    """+preset=tune_foliage restates +preset=foliage's world and task (the tuner's config
    has no campaign node to include it whole): a drift between the two would tune one
    world and evaluate in another."""
    for arm in ("darci", "iiwa"):
        tune = _compose("tune", f"arm={arm}", "+preset=tune_foliage")
        camp = _compose("config", f"arm={arm}", "+preset=foliage", "controller=dynamic_mpc_darci")
        tw, cw = OmegaConf.to_object(tune.world), OmegaConf.to_object(camp.world)
        assert tw.identity() == cw.identity()
        t_task, c_task = (dataclasses.asdict(OmegaConf.to_object(c.task)) for c in (tune, camp))
        t_task.pop("f_threshold"), c_task.pop("f_threshold")  # the tuner's are training's
        assert t_task == c_task
        # The base is the campaign's dynamic_mpc_darci, τ_max the arm's.
        assert (OmegaConf.to_container(tune.controller, resolve=True)
                == OmegaConf.to_container(camp.controller, resolve=True))
    assert list(tune.training.thresholds) == [camp.task.f_threshold]


def test_a_3d_group_naming_an_obstacle_count_is_refused(tmp_path):
    cfg = _compose("tune", "arm=iiwa", "+preset=tune_foliage", f"output.path={tmp_path}/o",
                   "training.groups=[{environments: 2, n_objects: 30}]")
    with pytest.raises(ConfigError) as err:
        run(cfg, command="pytest")
    assert err.value.key == "training.groups.0.n_objects" and err.value.value == 30
    assert "78 bodies" in str(err.value)
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_a_tuned_iiwa_config_runs_on_the_panda_with_the_pandas_limits(tmp_path):
    """A tiny run on the iiwa (2 evaluations of one 3 s foliage trial, one candidate
    validated); the config it writes keeps τ_max a reference to the arm, so a Panda
    campaign runs it at the Panda's limits, and every other parameter is the chosen
    evaluation's."""
    out = tmp_path / "out"
    conf_dir = tmp_path / "confdir"
    tuned = conf_dir / "controller" / f"{NAME}.yaml"
    cfg = _compose("tune", "arm=iiwa", "+preset=tune_foliage", f"output.path={out}",
                   f"output.tuned_config={tuned}", f"output.tuned_name={NAME}",
                   "anneal.maxfun=2", "training.groups=[{environments: 1}]",
                   "validation.groups=[{environments: 1}]", "validation.candidates=1",
                   "task.timeout=3", "executor.n_jobs=1", "tune.progress=false")
    rep = run(cfg, command="pytest tiny 3-D tuning run")
    assert rep.evaluations == 2 and rep.validation is not None
    assert int(rep.chosen["n_trials"]) == 1 and int(rep.chosen["n_errors"]) == 0
    text = yaml.safe_load(tuned.read_text())
    assert text["params"]["tau_max"] == "${world.arm.tau_max}"
    assert "2 evaluations" in tuned.read_text() and "1 × 78 bodies" in tuned.read_text()

    store = tmp_path / "ds"
    run_app(store, f"--config-dir={conf_dir}", "+preset=foliage", "arm=panda",
            f"controller={NAME}", "campaign.n_trials=1", "task.timeout=2",
            "campaign.progress=false", "executor.n_jobs=1")
    trials, _ = stored(store)
    assert list(trials["controller"]) == [NAME] and trials["outcome"].iloc[0] != "error"
    params = json.loads(trials["controller_params"].iloc[0])
    panda = yaml.safe_load((Path(__file__).parents[1] / "conf" / "arm" / "panda.yaml")
                           .read_text())
    assert params["tau_max"] == panda["tau_max"]
    chosen = json.loads(rep.chosen["params_json"])
    for name in ("alpha", "beta", "zeta", "mu", "waypoint", "df_rate", "impact_dt_a",
                 "impulse_weight", "grav_k_i"):
        assert params[name] == chosen[name], name
