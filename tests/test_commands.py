"""The command lines the project prints: pasted into a shell, Hydra reads back the values
they were made from (clutterbench/commands.py)."""

from __future__ import annotations

import shlex

import pytest
from hydra.core.override_parser.overrides_parser import OverridesParser

from clutterbench.commands import command_line, hydra_override

VALUES = ["results/default", "/data/my store", "/data/a,b", "a=b", "it's", "back\\slash",
          "ends\\", "q\\'x", "[x]", " lead", "null", "true", "1.5", "0123", 'a"b', "(x)",
          "x#y", "x;y", "$HOME", "é/ü", ""]


@pytest.mark.parametrize("value", VALUES)
def test_a_printed_command_gives_hydra_back_its_values(value):
    cmd = command_line("clutter-trial", {"store.path": value, "trial.key": "0123abc"})
    prog, *args = shlex.split(cmd)
    assert prog == "clutter-trial" and len(args) == 2
    parser = OverridesParser.create()
    got = [parser.parse_override(a) for a in args]
    assert [(o.key_or_group, o.value()) for o in got] == [("store.path", value),
                                                          ("trial.key", "0123abc")]


def test_plain_values_are_left_as_they_are():
    assert hydra_override("store.path", "results/default") == "store.path=results/default"
    assert command_line("clutter-feasibility", {"store.path": "results/paper"}) == (
        "clutter-feasibility store.path=results/paper")
    assert command_line("x", {"store.path": "/a b"}) == "x 'store.path=/a b'"
