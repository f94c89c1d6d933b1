"""The one-trial demo runs as a console command, prints its outcome and writes a picture."""

from __future__ import annotations

import subprocess
import sys

import pytest
from PIL import Image


@pytest.mark.slow
def test_clutter_trial_prints_outcome_and_writes_png(tmp_path):
    out = tmp_path / "trial.png"
    res = subprocess.run([sys.executable, "-m", "campaign.demo", "--objects", "20", "--seed", "1",
                          "--controller", "naive", "--out", str(out)],
                         capture_output=True, text=True, timeout=120, check=True)
    assert "naive | 20 objects | seed 1 | force_limit" in res.stdout
    with Image.open(out) as im:
        assert im.size[0] > 400 and im.size[1] > 400


def test_demo_rejects_unknown_controller(tmp_path):
    res = subprocess.run([sys.executable, "-m", "campaign.demo", "--controller", "nope",
                          "--out", str(tmp_path / "x.png")], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode != 0 and "nope" in res.stderr
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("bad", ["seed", "out_under_file", "out_folder"])
def test_demo_refuses_bad_arguments_before_the_trial(tmp_path, bad):
    regular = tmp_path / "file"
    regular.write_text("x")
    args = {"seed": ["--seed", "-1", "--out", str(tmp_path / "x.png")],
            "out_under_file": ["--out", str(regular / "x.png")],
            "out_folder": ["--out", str(tmp_path)]}[bad]
    res = subprocess.run([sys.executable, "-m", "campaign.demo", *args], capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    assert ("--seed" if bad == "seed" else "--out") in res.stderr
    assert "Traceback" not in res.stderr and res.stdout == ""  # no trial was run
