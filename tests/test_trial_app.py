"""clutter-trial: one trial of any cell, its picture, animation and plots; a stored trial
replayed and checked bit for bit; every bad value refused before any work."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from campaign_helpers import FAST, run_app
from hydra import compose, initialize_config_module
from PIL import Image

from campaign import trial_app
from clutterbench import dataset
from clutterbench.errors import ConfigError


def _cfg(*overrides: str):
    with initialize_config_module(config_module="conf", version_base="1.3"):
        return compose("trial", overrides=list(overrides))


def _trial(*args: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR", "DISPLAY")}
    return subprocess.run([sys.executable, "-m", "campaign.trial_app", *args],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd, env=env)


@pytest.mark.parametrize(("overrides", "key", "says"), [
    (["trial.out=t.avi"], "trial.out", "must end in .mp4 or .gif"),
    (["trial.picture=t.jpg"], "trial.picture", "must end in .png"),
    (["trial.rate=0"], "trial.rate", "positive"),
    (["trial.rate=fast"], "trial.rate", "or auto"),
    (["trial.rate=true"], "trial.rate", "or auto"),
    (["arm=darci", "trial.out=t.mp4", "trial.rate=auto"], "trial.rate",
     "trial.rate=auto runs on planar arms only"),
    (["trial.fps=0"], "trial.fps", "between 1 and 120"),
    (["trial.index=-1"], "trial.index", "≥ 0"),
    (["trial.gui=true"], "trial.gui", "animate it instead, planar or 3-D: trial.out=trial.mp4"),
    (["trial.key=abc"], "trial.key", "store.path=DIR"),
    (["trial.key=all"], "trial.key", "store.path=DIR"),
    (["arm=darci", "trial.out=t.webm"], "trial.out", "must end in .mp4 or .gif"),
    (["trial.picture=auto.jpg"], "trial.picture", "must end in .png"),
    (["store.path=nowhere"], "store.path", "does not exist"),
])
def test_bad_values_are_refused_naming_the_key_before_any_trial(tmp_path, monkeypatch,
                                                                overrides, key, says):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    cfg = _cfg("controller=naive", *overrides)
    with pytest.raises(ConfigError, match=says) as err:
        trial_app.run(cfg)
    assert err.value.key == key
    assert not list(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize(("value", "rate"), [("auto", None), ("4", 4.0), ("0.5", 0.5)])
def test_trial_rate_is_a_number_or_auto(tmp_path, monkeypatch, value, rate):
    monkeypatch.chdir(tmp_path)
    cfg = _cfg("controller=naive", "trial.out=t.gif", f"trial.rate={value}")
    opts = trial_app.TrialConf(**cfg.trial)
    world = trial_app._spec_from_config(cfg, 0).world
    outputs = trial_app.check_options(opts, world, "0" * 16)
    assert outputs.rate == rate and isinstance(outputs.rate, (float, type(None)))


def test_a_key_the_store_does_not_hold_is_refused(tmp_path):
    (tmp_path / "trials").mkdir()
    cfg = _cfg(f"store.path={tmp_path}", "trial.key=0123")
    with pytest.raises(ConfigError, match="is not a trial stored in"):
        trial_app.run(cfg)


def test_the_old_flags_say_what_replaced_them(tmp_path):
    res = _trial("--objects", "20", cwd=tmp_path)
    assert res.returncode == 2 and "world.n_objects=N" in res.stderr
    assert "Traceback" not in res.stderr and not list(tmp_path.iterdir())


@pytest.mark.slow
def test_one_trial_writes_its_picture_animation_and_plots(tmp_path):
    res = _trial("controller=naive", "world.n_objects=20", "trial.index=1", "task.timeout=6",
                 "trial.out=t.gif", "trial.rate=4", "trial.plots=plots", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "naive | 20 objects | 5 N | trial 1 " in res.stdout
    picture = res.stdout.split("picture: ")[1].split()[0]
    assert Path(picture).name.startswith("trial-") and len(Path(picture).name) == 18
    with Image.open(tmp_path / Path(picture).name) as im:
        assert im.size[0] > 400 and im.size[1] > 400
    # 6 s at ×4 and 25 fps: a frame every 4 ticks of 10 ms, at most 150 of them.
    frames = int(res.stdout.split("(")[-1].split(" frames")[0])
    with Image.open(tmp_path / "t.gif") as gif:
        assert gif.n_frames == frames and 0 < frames <= 150
    for name in trial_app_plot_files():
        with Image.open(tmp_path / "plots" / name) as im:
            assert im.size[0] > 500


@pytest.mark.slow
def test_rate_auto_records_at_x1_and_draws_no_more_frames(tmp_path):
    res = _trial("controller=naive", "world.n_objects=20", "trial.index=1", "task.timeout=6",
                 "trial.out=t.gif", "trial.rate=auto", "trial.picture=null", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "at 25 fps, auto: still stretches faster" in res.stdout
    recorded = int(res.stdout.split("(")[-1].split(" frames")[0])
    with Image.open(tmp_path / "t.gif") as gif:
        drawn = gif.n_frames
    # ×1 at 25 fps: a frame every 4 ticks of 10 ms over at most 6 s.
    assert 0 < drawn <= recorded <= 151


def trial_app_plot_files() -> tuple[str, ...]:
    from analysis.trial_plots import PLOT_FILES

    return PLOT_FILES


@pytest.mark.slow
def test_every_stored_trial_replays_bit_for_bit_and_a_changed_one_is_caught(
        tmp_path, monkeypatch, capsys):
    store = tmp_path / "store"
    run_app(store, *FAST, "world.n_objects=80", "campaign.n_trials=3",
            "store.trajectories=true")
    monkeypatch.chdir(tmp_path)
    assert trial_app.run(_cfg(f"store.path={store}", "trial.key=all")) == 0
    # Change one stored force sample by one float32 step: the replay must see it.
    part = sorted((store / "forces").glob("part-*.parquet"))[0]
    table = pq.read_table(part)
    assert table.num_rows, "the 80-object trials are meant to touch the clutter"
    f = table["force"].to_numpy().copy()
    i = len(f) // 2
    f[i] = np.nextafter(f[i], np.float32(np.inf))
    key = table["trial_key"][i].as_py()
    tick = table["tick"][i].as_py()
    changed = table.set_column(table.schema.get_field_index("force"), "force",
                               pa.array(f, pa.float32()))
    pq.write_table(changed, part)
    status = trial_app.run(_cfg(f"store.path={store}", f"trial.key={key}",
                                "trial.picture=null"))
    out = capsys.readouterr().out
    assert status == trial_app.DIFFERS
    assert f"(tick {tick}), force: stored" in out and "DIFFERS" in out


@pytest.mark.slow
def test_a_cell_s_trial_index_is_the_campaign_s_trial(tmp_path, monkeypatch, capsys):
    """trial.index=I with the cell's overrides finds the campaign's trial I in the store
    (same key) and repeats it bit for bit, its trajectory too."""
    store = tmp_path / "store"
    run_app(store, *FAST, "world.n_objects=80", "campaign.n_trials=2",
            "store.trajectories=true")
    # The stored trajectory of each trial: one row per stepped tick, and per tick as many
    # taxels in contact as the forces table holds samples at that tick.
    trials = dataset.read_trials(store).to_pandas()
    traj = dataset.read_trajectories(store).to_pandas()
    forces = dataset.read_forces(store).to_pandas()
    for key, n_steps in zip(trials["trial_key"], trials["n_steps"], strict=True):
        mine = traj[traj["trial_key"] == key]
        assert list(mine["tick"]) == list(range(n_steps))
        per_tick = forces[(forces["trial_key"] == key) & (forces["tick"] < n_steps)]
        counts = per_tick.groupby("tick").size().reindex(range(n_steps), fill_value=0)
        assert (mine["contacts"].to_numpy() == counts.to_numpy()).all()
    assert traj["contacts"].sum() > 0  # the comparison covered contact
    monkeypatch.chdir(tmp_path)
    cell = [o for o in FAST if not o.startswith("campaign.")] + ["world.n_objects=80"]
    status = trial_app.run(_cfg(*cell, f"store.path={store}", "trial.index=1",
                                "trial.picture=null"))
    out = capsys.readouterr().out
    assert status == 0 and "replay: bit for bit the stored trial" in out
    assert "trajectory ticks" in out
