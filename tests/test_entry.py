"""The one entry wrapper (clutterbench/entry.py) every console command ends through."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from clutterbench.entry import (
    REFUSED,
    exit_on_error,
    hydra_message,
    refuse,
    run_hydra_app,
)
from clutterbench.errors import ConfigError, DatasetError, PlacementError


def test_config_error_is_one_line_and_status_2(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc, exit_on_error("clutter-x"):
        raise ConfigError("task.f_threshold", -1.0, "must be positive [N]")
    assert exc.value.code == REFUSED == 2
    err = capsys.readouterr().err
    assert err == "clutter-x: error: task.f_threshold=-1.0: must be positive [N]\n"


def test_dataset_error_is_named_as_such(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc, exit_on_error("clutter-x", code=3):
        raise DatasetError("results/x: no such dataset directory")
    assert exc.value.code == 3
    assert capsys.readouterr().err == (
        "clutter-x: dataset error: results/x: no such dataset directory\n")


def test_every_project_error_is_caught(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit), exit_on_error("clutter-x"):
        raise PlacementError("world.n_objects", 500, 1000, "no room")
    assert "world.n_objects=500" in capsys.readouterr().err


def test_other_exceptions_keep_their_traceback() -> None:
    with pytest.raises(ZeroDivisionError), exit_on_error("clutter-x"):
        _ = 1 / 0


def test_refuse_appends_the_context(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        refuse("clutter-campaign", ConfigError("k", 1, "bad"), 2, context=" (in cell c)")
    assert exc.value.code == 2
    assert capsys.readouterr().err == "clutter-campaign: error: k=1: bad (in cell c)\n"


# ---------------------------------------------------------------- Hydra's refusals, one line
def _lines(stderr: str) -> list[str]:
    """stderr's lines but PyBullet's banner, printed by the library when imported."""
    return [ln for ln in stderr.splitlines() if not ln.startswith("pybullet build time")]


BAD_COMMAND_LINES = [
    # (module, prog, arguments, what the line must say)
    ("campaign", "clutter-campaign", ["campaign.n_trials=abc"], "campaign.n_trials=abc"),
    # A key no schema declares, with or without "+": the project's message, with the
    # nearest key or the node's keys (clutterbench.entry.unknown_key_message).
    ("campaign", "clutter-campaign", ["campaign.nosuch=1"],
     "campaign.nosuch=1: is not a key of the configuration; campaign has name, seed"),
    ("campaign", "clutter-campaign", ["controller=nosuch"], "Could not find 'controller/nosuch'"),
    ("campaign.tune", "clutter-tune", ["anneal.maxfun=abc"], "anneal.maxfun=abc"),
    ("campaign.tune", "clutter-tune", ["tune.nme=tx"],
     "tune.nme='tx': is not a key of the configuration; did you mean tune.name?"),
    ("analysis", "clutter-report", ["report.nosuch=1", "store.path=x"],
     "report.nosuch=1: is not a key of the configuration"),
    ("analysis", "clutter-report", ["store.path=résultats"], "cannot parse the override"),
    ("campaign.feasibility", "clutter-feasibility", ["--store", "x"], "store.path=DIR"),
    ("campaign.feasibility", "clutter-feasibility", ["feasibility.resolution=1"],
     "feasibility.resolution=1: is not a key of the configuration; did you mean "
     "feasibility.resolution_deg?"),
    ("campaign.prediction", "clutter-prediction", ["store.path=x", "prediction.n_starts=abc"],
     "prediction.n_starts=abc"),
    ("campaign.prediction", "clutter-prediction", ["--every", "3"], "prediction.every=N"),
    ("campaign.trial_app", "clutter-trial", ["--objects", "many"], "world.n_objects=N"),
    ("campaign.trial_app", "clutter-trial", ["arm=nosuch"], "Could not find 'arm/nosuch'"),
    ("campaign.trial_app", "clutter-trial", ["trial.nosuch=1"],
     "trial.nosuch=1: is not a key of the configuration"),
]


@pytest.mark.parametrize(("module", "prog", "args", "says"), BAD_COMMAND_LINES,
                         ids=[f"{m}-{a[0]}" for m, _, a, _ in BAD_COMMAND_LINES])
def test_every_command_refuses_a_bad_command_line_with_one_line_and_status_2(
        tmp_path, module, prog, args, says):
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    res = subprocess.run([sys.executable, "-m", module, *args], capture_output=True,
                         text=True, timeout=120, cwd=tmp_path, env=env)
    assert res.returncode == REFUSED, res.stderr
    lines = _lines(res.stderr)
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith(f"{prog}: error: ") and says in lines[0], lines[0]
    assert "Traceback" not in res.stderr and "HYDRA_FULL_ERROR" not in res.stderr
    assert not list(tmp_path.iterdir())  # nothing written, not even Hydra's folder


def test_a_store_path_too_long_for_the_file_system_is_one_line(tmp_path):
    long = str(tmp_path / ("a/" * 2100))
    res = subprocess.run([sys.executable, "-m", "campaign", f"store.path={long}"],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert res.returncode == REFUSED, res.stderr
    lines = _lines(res.stderr)
    assert len(lines) == 1 and "File name too long" in lines[0], res.stderr
    assert lines[0].startswith("clutter-campaign: error: store.path=")
    assert len(lines[0]) < 1000  # the path is shortened, not printed whole


def test_run_hydra_app_restores_the_environment_and_lets_other_errors_pass(monkeypatch):
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    # run_hydra_app reads the command line as a Hydra app's (bare words are refused):
    # give it one, not pytest's own arguments.
    monkeypatch.setattr(sys, "argv", ["clutter-x", "a=1"])
    with pytest.raises(ZeroDivisionError):
        run_hydra_app("clutter-x", lambda: 1 / 0)
    assert "HYDRA_FULL_ERROR" not in os.environ
    assert run_hydra_app("clutter-x", lambda: 7) == 7


def test_hydra_message_keeps_what_matters_on_one_line():
    from hydra.errors import ConfigCompositionException
    from omegaconf.errors import ConfigKeyError

    cause = ConfigKeyError("Key 'nme' not in 'TuneRunConf'\n    full_key: tune.nme\n"
                           "    object_type=TuneRunConf")
    err = ConfigCompositionException("Could not override 'tune.nme'.\n"
                                     "To append to your config use +tune.nme=tx")
    err.__cause__ = cause
    assert hydra_message(err) == ("Could not override 'tune.nme'. To append to your config "
                                  "use +tune.nme=tx; Key 'nme' not in 'TuneRunConf'")


def test_a_bare_word_is_refused_but_a_flags_value_is_not(monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["clutter-x", "--config-dir", "some/dir", "-m", "a=1"])
    assert run_hydra_app("clutter-x", lambda: 7) == 7
    monkeypatch.setattr(sys, "argv", ["clutter-x", "a=1", "results/x"])
    with pytest.raises(SystemExit) as exc:
        run_hydra_app("clutter-x", lambda: 7)
    assert exc.value.code == 2
    assert capsys.readouterr().err == (
        "clutter-x: error: 'results/x' is not an override: settings are key=value (see "
        "clutter-x --help); did you mean store.path=results/x?\n")
