"""``clutter-trial`` (also ``python -m campaign.trial_app``): one trial, looked at closely.

A Hydra app with the campaign's nodes (``world.*``, ``task.*``, ``controller=``, ``arm=``,
``space=``, ``+preset=``), so any cell of any campaign can be run again and pictured::

    clutter-trial world.n_objects=80 task.f_threshold=5 trial.index=3 trial.out=t.mp4
    clutter-trial store.path=results/default trial.key=<trial_key> trial.plots=plots/
    clutter-trial store.path=results/default trial.key=all     # replay every stored trial

``trial.index=I`` is trial I of the cell the overrides describe, exactly as the campaign
runs it (same layout, goal and key); ``trial.key=KEY`` rebuilds a stored trial from its
row, whatever the command line says. Either way, when the trial is stored in
``store.path`` the replay is compared with it, sample for sample (:mod:`campaign.replay`):
the command says whether it is the stored trial bit for bit and, if not, what differs.
Outputs: a picture (``trial.picture``, by default ``trial-<key8>.png``), an animation
(``trial.out``, GIF or MP4, planar and 3-D, headless), plots against time
(``trial.plots``), PyBullet's viewer (``trial.gui``).

Exit status: 0 done (a replay equal to its stored trial), 1 a replay that differs from
its stored trial, 2 refused before any work (a bad value, named).
"""

from __future__ import annotations

import dataclasses
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import hydra
import numpy as np
from hydra.core.config_store import ConfigStore
from hydra.utils import to_absolute_path
from omegaconf import DictConfig, OmegaConf
from tqdm.auto import tqdm

from campaign.cell import trial_spec
from campaign.config import (
    CampaignConf,
    ControllerConf,
    ExperimentConf,
    StoreConf,
    check_controller_selected,
    check_executor,
    register_group_schemas,
)
from campaign.execute import backend, execute
from campaign.kernels import compile_first
from campaign.replay import (
    StoredTrial,
    check_key,
    check_replayable,
    compare,
    spec_from_row,
    stored_trials,
    why_different,
)
from campaign.worker import TrialResult, TrialSpec, build_trial, trial_row
from clutterbench import dataset
from clutterbench.entry import exit_on_error, refuse_old_flags, run_hydra_app
from clutterbench.errors import ConfigError
from clutterbench.keys import check_known_keys
from controllers.registry import make_controller, make_params
from worlds.params import TaskParams, WorldParams
from worlds.record import Outcome, TrialRecord
from worlds.registry import require
from worlds.trial import BuiltTrial, run_built

__all__ = ["TrialConf", "TrialAppConfig", "main", "run", "OLD_FLAGS"]

PROG = "clutter-trial"

#: The command's flags before it was a Hydra app, and what replaced each.
OLD_FLAGS = {"--objects": "world.n_objects=N", "--seed": "trial.index=I",
             "--threshold": "task.f_threshold=F", "--controller": "controller=NAME",
             "--out": "trial.picture=FILE.png", "--arm": "arm=NAME"}

#: Exit status of a replay that differs from its stored trial.
DIFFERS = 1


@dataclass
class TrialConf:
    """What to run and what to make of it (``conf/trial.yaml`` says each key's meaning)."""

    index: int = 0
    key: str | None = None
    picture: str | None = "auto"
    out: str | None = None
    plots: str | None = None
    # A positive number, or "auto" (OmegaConf has no float-or-string: checked by _rate).
    rate: Any = 1.0
    fps: int = 25
    gui: bool = False


@dataclass
class TrialStoreConf(StoreConf):
    """The dataset a trial is replayed from or checked against; none by default."""

    path: str | None = None  # type: ignore[assignment]


@dataclass
class TrialAppConfig(ExperimentConf):
    """``clutter-trial``'s config: the campaign's world, task, controller and executor, the
    campaign seed that names the trial, an optional store and the trial's options."""

    campaign: CampaignConf = field(default_factory=CampaignConf)
    store: TrialStoreConf = field(default_factory=TrialStoreConf)
    trial: TrialConf = field(default_factory=TrialConf)


def register_configs() -> None:
    cs = ConfigStore.instance()
    cs.store(name="trial_schema", node=TrialAppConfig)
    register_group_schemas(cs)


def _writable_file(key: str, value: str, suffixes: tuple[str, ...]) -> Path:
    """``value`` as a file this process can write, with one of ``suffixes``; ConfigError
    naming ``key`` otherwise."""
    out = Path(to_absolute_path(value))
    if out.suffix.lower() not in suffixes:
        raise ConfigError(key, value, f"must end in {' or '.join(suffixes)}")
    if out.is_dir():
        raise ConfigError(key, value, f"is a folder; give a {suffixes[0]} file name")
    _writable_folder(key, value, out.parent)
    return out


def _writable_folder(key: str, value: str, folder: Path) -> None:
    probe = folder
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError(key, value, f"{probe} is a file, not a folder")
    if not os.access(probe, os.W_OK):
        raise ConfigError(key, value, f"{probe} is not writable")


@dataclass
class _Outputs:
    picture: Path | None
    out: Path | None
    plots: Path | None
    rate: float | None  # trial.rate; None: auto (the animation's still stretches sped up)


#: ``trial.picture``'s default: a file per trial, named by its key (:func:`picture_name`).
AUTO = "auto"


def picture_name(key: str) -> str:
    """The default picture's file name of the trial ``key``: ``trial-<first 8 of key>.png``
    (replays of several trials into one folder keep each one's picture)."""
    return f"trial-{key[:8]}.png"


def check_options(opts: TrialConf, world: WorldParams, key: str) -> _Outputs:
    """Every ``trial.*`` value of the trial ``key``, before any work; ConfigError naming
    the first bad one (an animation of a kind that has none refused by the registry)."""
    if opts.index < 0:
        raise ConfigError("trial.index", opts.index, "must be ≥ 0")
    rate = _rate(opts.rate)
    if not 1 <= opts.fps <= 120:
        raise ConfigError("trial.fps", opts.fps, "must be between 1 and 120")
    picture = None
    if opts.picture is not None:
        name = picture_name(key) if opts.picture == AUTO else opts.picture
        picture = _writable_file("trial.picture", name, (".png",))
    out = None
    if opts.out is not None:
        require(world, "clutter-trial trial.out", key="trial.out", value=opts.out,
                hint="every trial has its picture (trial.picture) and its plots "
                "(trial.plots)")
        out = _writable_file("trial.out", opts.out, (".mp4", ".gif"))
        if rate is None:
            require(world, "clutter-trial trial.rate=auto", key="trial.rate", value=AUTO,
                    hint="give a number of simulated seconds per second, e.g. trial.rate=4")
    plots = None
    if opts.plots is not None:
        plots = Path(to_absolute_path(opts.plots))
        if plots.exists() and not plots.is_dir():
            raise ConfigError("trial.plots", opts.plots, "is a file; give a folder")
        _writable_folder("trial.plots", opts.plots, plots)
    if opts.gui and sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigError("trial.gui", True, "needs a display, and DISPLAY is not set (on a "
                          "headless machine, animate it instead, planar or 3-D: "
                          "trial.out=trial.mp4)")
    return _Outputs(picture, out, plots, rate)


def _rate(value: Any) -> float | None:
    """``trial.rate`` as a number of simulated seconds per second, or None for ``auto``;
    ConfigError for anything else."""
    if value == AUTO:
        return None
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if value > 0 and np.isfinite(value):
            return float(value)
    raise ConfigError("trial.rate", value, "must be a positive number of simulated seconds "
                      "per second, or auto (still stretches of the animation sped up)")


def _spec_from_config(cfg: DictConfig, index: int) -> TrialSpec:
    """Trial ``index`` of the cell the configuration describes, as the campaign plans it
    (:func:`campaign.cell.plan_cell`'s checks included)."""
    world: WorldParams = OmegaConf.to_object(cfg.world)  # type: ignore[assignment]
    task: TaskParams = OmegaConf.to_object(cfg.task)  # type: ignore[assignment]
    ctrl: ControllerConf = OmegaConf.to_object(cfg.controller)  # type: ignore[assignment]
    campaign: CampaignConf = OmegaConf.to_object(cfg.campaign)  # type: ignore[assignment]
    arm = world.validate()
    task.validate()
    kind = ctrl.kind or ctrl.name
    params = dataclasses.asdict(make_params(kind, ctrl.param_values()))
    make_controller(kind, params, arm, task.f_threshold, world.control_dt)
    return trial_spec(campaign, world, task, ctrl.name, kind, params, index,
                      trajectories=True)


@dataclass
class _Ran:
    """A trial run here: its record, arm model and layout, the built world it ran in (its
    scene still in the client) and its recorded frames (None unless animated)."""

    rec: TrialRecord
    arm: Any
    layout: Any
    built: BuiltTrial
    frames: Any = None


def _run_one(spec: TrialSpec, opts: TrialConf, outputs: _Outputs) -> _Ran:
    """Run the spec's trial in this process (its per-tick log kept; frames, pace and the
    viewer as asked)."""
    from worlds.bullet import connect_gui
    from worlds.trial import Pacer

    kind = spec.world.kind
    arm, layout, controller = build_trial(spec)
    world = spec.world
    if opts.gui:
        connect_gui()
    probes: list[Any] = []
    frames = None
    if outputs.out is not None:
        # auto: kept at ×1; the animation then skips frames of its still stretches.
        every = max(1, round((outputs.rate or 1.0) / (opts.fps * world.control_dt)))
        frames = kind.animation(world, arm, every)
        probes.append(frames)
    if opts.gui:
        probes.append(Pacer(outputs.rate or 1.0))  # auto: the live view at ×1

    def probe(k: int, obs: Any, cmd: Any, scene: Any) -> None:
        for pr in probes:
            pr(k, obs, cmd, scene)

    wall0 = time.perf_counter()
    built = kind.build(world, arm, layout)
    rec = run_built(built, world, spec.task, controller, log=True,
                    probe=probe if probes else None, wall0=wall0)
    return _Ran(rec, arm, layout, built, frames)


def _result(spec: TrialSpec, rec: TrialRecord) -> TrialResult:
    return TrialResult(trial_row(spec, rec, None, rec.wall_time), rec.forces,
                       rec.truth if len(rec.truth) else None,
                       None if rec.log is None else (rec.log, rec.step_times))


def _describe(spec: TrialSpec, rec: TrialRecord) -> str:
    place = spec.world.kind.place(spec.world)
    truth = (f" (ground truth {rec.max_force_truth:.1f} N)"
             if not np.isnan(rec.max_force_truth) else "")
    statuses = "".join(f", {v} {k}" for k, v in sorted(rec.step_statuses.items()))
    return (f"{spec.controller} | {place} | {spec.task.f_threshold:g} N | trial "
            f"{spec.trial_index} (layout seed {spec.layout_seed}, goal {spec.goal_index}) | "
            f"{rec.outcome} in {rec.duration:.2f} s, {rec.final_distance * 100:.1f} cm from the "
            f"goal | max force {rec.max_force:.1f} N{truth} | "
            f"{rec.force_samples.size} force samples | {rec.solver_failures} solver failures"
            f"{statuses} | real-time factor {rec.duration / max(rec.wall_time, 1e-9):.1f}×")


def _verdict(stored: StoredTrial, spec: TrialSpec, result: TrialResult) -> tuple[bool, str]:
    """Whether the replay is the stored trial bit for bit, and the lines that say so: only
    of a row whose key was recomputed from the row (:func:`campaign.replay.check_key`) and
    is the key of the trial replayed."""
    diffs = compare(stored, result)
    key = stored.row["trial_key"]
    other = check_key(stored)
    if other is None and spec.key != key:
        other = (f"its identity, rebuilt from the row by this code, hashes to another key "
                 f"({spec.key}): the code that reads rows changed")
    if other is not None:
        what = ("its records are the same" if not diffs
                else "and it differs: " + "; ".join(diffs[:3]))
        return False, (f"replay: not a replay of the stored trial {key} bit for bit: {other}"
                       f"; {what}")
    if not diffs:
        what = (f"outcome, duration, {result.row['n_steps']} ticks, "
                f"{result.row['n_force_samples']} force samples")
        if stored.trajectories.num_rows:
            what += f", {stored.trajectories.num_rows} trajectory ticks"
        if stored.truth.num_rows:
            what += f", {stored.truth.num_rows} ground-truth samples"
        return True, f"replay: bit for bit the stored trial {key} ({what})"
    reasons = why_different(stored, spec) or [
        "nothing this code can see differs (same testbed, identity, builds and code): a "
        "bug, please report it with this trial"]
    lines = [f"replay: DIFFERS from the stored trial {key}:"]
    lines += [f"  {d}" for d in diffs[:8]]
    lines += ["  why it may differ:"] + [f"    {r}" for r in reasons]
    return False, "\n".join(lines)


def _replay_all(root: Path, cfg: DictConfig) -> int:
    """Replay every stored trial (not the error rows, which stored no samples: they are
    counted and named) on the configured executor; print how many are bit for bit their
    stored selves, and the first that are not. A row that does not hash to its key is
    refused before any trial runs."""
    everything = stored_trials(root, with_errors=True)
    errors = [s for s in everything if s.row["outcome"] == Outcome.ERROR]
    stored = [s for s in everything if s.row["outcome"] != Outcome.ERROR]
    if errors:
        print(f"{PROG}: note: {len(errors)} error row(s) of {root} not replayed (they hold "
              "the exception, no samples to compare; campaign.retry_errors=true reruns "
              f"them): {', '.join(s.row['trial_key'] for s in errors[:3])}"
              f"{', ...' if len(errors) > 3 else ''}", file=sys.stderr)
    if not stored:
        raise ConfigError("store.path", str(root), "holds no trials to replay"
                          + (f" ({len(errors)} error rows only)" if errors else ""))
    executor = OmegaConf.to_object(cfg.executor)
    check_executor(executor)  # type: ignore[arg-type]
    for s in stored:
        check_key(s)  # a damaged row refuses the whole command before any work
    specs = {}
    by_key = {}
    for s in stored:
        spec = spec_from_row(s.row, trajectories=bool(s.trajectories.num_rows))
        # Results come back under the key this code gives the row.
        specs[spec.key] = spec
        by_key[spec.key] = s
    bad: list[str] = []
    bar = tqdm(total=len(specs), desc=f"replaying {root.name}", unit="trial")

    def on_result(res: TrialResult) -> None:
        key = res.row["trial_key"]
        ok, text = _verdict(by_key[key], specs[key], res)
        if not ok:
            bad.append(text)
        bar.set_postfix(differ=len(bad), refresh=False)
        bar.update(1)

    with tempfile.TemporaryDirectory() as inflight, backend(executor):  # type: ignore[arg-type]
        execute(list(specs.values()), on_result, Path(inflight))
    bar.close()
    same = len(specs) - len(bad)
    print(f"{same} of {len(specs)} stored trials of {root} replayed bit for bit")
    for text in bad[:5]:
        print(text)
    if len(bad) > 5:
        print(f"... and {len(bad) - 5} more that differ")
    return 0 if not bad else DIFFERS


def run(cfg: DictConfig) -> int:
    """The app: check everything, run (or replay) the trial, compare, draw; its status."""
    check_known_keys(cfg)
    check_controller_selected(cfg)
    opts: TrialConf = OmegaConf.to_object(cfg.trial)  # type: ignore[assignment]
    root = Path(to_absolute_path(cfg.store.path)) if cfg.store.path else None
    if root is not None:
        check_replayable(root)
    if opts.key == "all":
        if root is None:
            raise ConfigError("trial.key", "all", "needs the store: store.path=DIR")
        return _replay_all(root, cfg)
    stored: StoredTrial | None = None
    if opts.key is not None:
        if root is None:
            raise ConfigError("trial.key", opts.key, "needs the store that holds it: "
                              "store.path=DIR")
        stored = stored_trials(root, opts.key)[0]
        if stored.row["outcome"] == Outcome.ERROR:
            error = (stored.row.get("error") or "").strip().splitlines()
            raise ConfigError("trial.key", opts.key, "is an error row: the stored trial "
                              f"raised ({error[-1] if error else 'no message'}) and stored "
                              "no samples to replay against; campaign.retry_errors=true "
                              "runs it again into the store")
        check_key(stored)  # an edited or damaged row is refused (DatasetError)
        spec = spec_from_row(stored.row)
    else:
        spec = _spec_from_config(cfg, opts.index)
        if root is not None:
            try:
                stored = stored_trials(root, spec.key)[0]
            except ConfigError:
                print(f"{PROG}: note: trial {spec.trial_index} of this cell ({spec.key}) is "
                      f"not stored in {root}; running it without a comparison",
                      file=sys.stderr)
    outputs = check_options(opts, spec.world, spec.key)
    compile_first(spec.world.validate(), PROG)
    ran = _run_one(spec, opts, outputs)
    rec, arm, layout = ran.rec, ran.arm, ran.layout
    print(_describe(spec, rec), flush=True)
    status = 0
    result = _result(spec, rec)
    if stored is not None:
        ok, text = _verdict(stored, spec, result)
        print(text, flush=True)
        status = 0 if ok else DIFFERS
    kind = spec.world.kind
    title = (f"{spec.controller} | {spec.world.obstacle_count} {kind.noun} | "
             f"{spec.task.f_threshold:g} N | trial {spec.trial_index}")
    if outputs.picture is not None:
        kind.picture(outputs.picture, ran.built, rec, world=spec.world, task=spec.task,
                     arm=arm, layout=layout, title=title, layout_seed=spec.layout_seed)
        print(f"picture: {outputs.picture}")
    if outputs.out is not None:
        rate = outputs.rate
        fps = (rate or 1.0) / (ran.frames.every * spec.world.control_dt)
        kind.save_animation(outputs.out, ran.frames, layout=layout, rec=rec, task=spec.task,
                            title=title, rate=rate, fps=fps)
        pace = f"×{rate:g} real time" if rate is not None else "auto: still stretches faster"
        print(f"animation: {outputs.out} ({len(ran.frames.frames)} frames recorded, at "
              f"{fps:g} fps, {pace})")
    if outputs.plots is not None:
        from analysis.trial_plots import save_trial_plots

        key = [spec.key]
        assert result.trajectory is not None
        traj = dataset.trajectories_table(key, [result.trajectory[0]], [result.trajectory[1]])
        paths = save_trial_plots(outputs.plots, traj, dataset.forces_table(key, [rec.forces]),
                                 control_dt=spec.world.control_dt,
                                 f_threshold=spec.task.f_threshold,
                                 success_radius=spec.task.success_radius, title=title)
        print(f"plots: {', '.join(str(p) for p in paths)}")
    return status


register_configs()


@hydra.main(version_base="1.3", config_path="pkg://conf", config_name="trial")
def _app(cfg: DictConfig) -> None:
    with exit_on_error(PROG):
        status = run(cfg)
    if status:
        sys.exit(status)


def main() -> None:
    """Console entry point (``clutter-trial``)."""
    refuse_old_flags(PROG, sys.argv[1:], OLD_FLAGS, "clutter-trial world.n_objects=20 "
                     "trial.index=3 controller=naive trial.picture=trial.png")
    run_hydra_app(PROG, _app)


if __name__ == "__main__":
    main()
