"""The one entry wrapper (clutterbench/entry.py) every console command ends through."""

from __future__ import annotations

import pytest

from clutterbench.entry import REFUSED, exit_on_error, refuse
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
