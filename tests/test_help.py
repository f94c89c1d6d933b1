"""Every command's ``--help`` shows its primary config file with the file's comments (what
each key means), beside the composed config, which Hydra prints without them."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from clutterbench.entry import config_text

CONF = Path(__file__).resolve().parents[1] / "conf"

#: (module, its primary config).
APPS = [("campaign", "config.yaml"), ("analysis", "report.yaml"),
        ("campaign.tune", "tune.yaml"), ("campaign.feasibility", "feasibility.yaml"),
        ("campaign.prediction", "prediction.yaml"), ("campaign.trial_app", "trial.yaml")]


def _comments(name: str) -> list[str]:
    """The comment lines and commented lines of conf/<name> before its hydra node."""
    lines = []
    for line in (CONF / name).read_text(encoding="utf-8").splitlines():
        if line.startswith("hydra:"):
            break
        if "#" in line and not line.lstrip().startswith("- "):
            lines.append(line)
    return lines


def test_config_text_stops_at_hydras_node_and_escapes_dollars():
    text = config_text("config.yaml")
    assert "hydra:" not in text and "template:" not in text
    assert text.startswith("#")
    assert "$" not in text.replace("$$", "")  # every $ doubled for string.Template


@pytest.mark.parametrize(("module", "name"), APPS, ids=[m for m, _ in APPS])
def test_help_shows_the_config_files_comments(tmp_path: Path, module: str, name: str):
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    res = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True,
                         text=True, timeout=120, cwd=tmp_path, env=env)
    assert res.returncode == 0, res.stderr
    comments = _comments(name)
    assert comments, name  # every primary config says what its keys are
    missing = [c for c in comments if c not in res.stdout]
    assert not missing, missing
    assert f"== conf/{name}, with its comments ==" in res.stdout
    assert "== Config, composed" in res.stdout  # the composed config is still there
    assert not list(tmp_path.iterdir())  # --help writes nothing
