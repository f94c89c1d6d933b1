"""What a worker process does with one trial: build it, run it, turn it into a row.

Runs in joblib or Dask worker processes, so it lives in an importable module and keeps
everything picklable. The PyBullet client is created lazily in the worker itself
(:func:`worlds.bullet.client`). A trial that raises comes back as an error row; a worker
that dies leaves an *in-flight marker* naming its trial, which the parent uses to tell
which trial killed it.
"""

from __future__ import annotations

import json
import os
import signal
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from campaign.markers import abandon_when_gone, in_dask_worker, watch_parent, write_inflight
from clutterbench import __version__
from clutterbench.dataset import Outcome, TrialRow
from clutterbench.environment import environment_json
from controllers.base import Controller
from controllers.registry import make_controller
from worlds.params import TaskParams, WorldParams
from worlds.record import ForceSamples, StepLog, TrialRecord, TruthSamples
from worlds.registry import world_kind
from worlds.revision import TESTBED_REVISION
from worlds.trial import TickProbe, run_built

__all__ = ["TrialSpec", "TrialResult", "run_spec", "trial_row", "error_result", "build_trial",
           "run_built_trial"]


@dataclass(frozen=True)
class TrialSpec:
    """Everything a worker needs to run one trial (picklable)."""

    key: str
    campaign: str
    trial_index: int
    layout_seed: int
    world: WorldParams
    task: TaskParams
    controller: str
    controller_kind: str
    controller_params: dict[str, Any]
    identity_json: dict[str, str]  # canonical JSON of world, task, controller params
    fault: str = ""  # "", "raise" or "kill" (see campaign.config.FaultConf)
    inflight_dir: str = ""  # where to leave the in-flight marker; "" for none
    attempt: int = 1
    goal_index: int = 0  # which grid goal of the layout (world.goal_mode=grid), else 0
    parent: str = ""  # owner tag (campaign.markers.owner_tag) of the campaign process
    trajectories: bool = False  # keep the per-tick log (store.trajectories); not identity
    #: The campaign started the Dask cluster the trial runs on (executor=dask without an
    #: address), so its workers may exit with it; a cluster it joined is the user's.
    owns_cluster: bool = False


@dataclass
class TrialResult:
    """A row of the trials table, the trial's force samples, its ground truth (None where
    the world measures none) and its trajectory (the per-tick log and the controller's step
    times; None unless the spec asked for it)."""

    row: dict[str, Any]
    forces: ForceSamples
    truth: TruthSamples | None = None
    trajectory: tuple[StepLog, np.ndarray] | None = None


def _error_record(wall: float) -> TrialRecord:
    """What a trial that raised measured: nothing (NaN where a quantity is undefined, no
    samples, no steps); its wall time until it raised [s]."""
    nan, none = float("nan"), np.zeros(0)
    return TrialRecord(outcome=Outcome.ERROR, duration=nan, time_to_complete=nan,
                       path_length=nan, final_distance=nan,
                       forces=ForceSamples.empty(), max_force=nan, n_steps=0,
                       solver_failures=0, step_times=none, build_times=none, solve_times=none,
                       wall_time=wall, physics_steps=0)


def trial_row(spec: TrialSpec, rec: TrialRecord | None, error: str | None, wall: float
         ) -> dict[str, Any]:
    """The trials-table row of one trial: of its record, or (``rec`` None) of the error it
    raised after ``wall`` seconds."""
    def q(x: np.ndarray, p: float) -> float:
        return float(np.percentile(x, p)) if x.size else float("nan")

    if rec is None:
        rec = _error_record(wall)
    else:
        error = None
    st = rec.step_times
    return TrialRow(
        trial_key=spec.key,
        campaign=spec.campaign,
        trial_index=spec.trial_index,
        layout_seed=spec.layout_seed,
        goal_index=spec.goal_index,
        testbed_revision=TESTBED_REVISION,
        world=spec.world.name,
        n_objects=spec.world.obstacle_count,
        movable=spec.world.movable,
        f_threshold=float(spec.task.f_threshold),
        controller=spec.controller,
        controller_kind=spec.controller_kind,
        controller_params=spec.identity_json["controller_params"],
        world_params=spec.identity_json["world"],
        task_params=spec.identity_json["task"],
        outcome=rec.outcome,
        success=rec.success,
        duration=rec.duration,
        time_to_complete=rec.time_to_complete,
        path_length=rec.path_length,
        final_distance=rec.final_distance,
        max_force=rec.max_force,
        max_force_truth=rec.max_force_truth,
        n_force_samples=int(rec.force_samples.size),
        n_steps=rec.n_steps,
        solver_failures=rec.solver_failures,
        step_time_median=q(st, 50),
        step_time_p99=q(st, 99),
        step_time_max=float(st.max()) if st.size else float("nan"),
        build_time_median=q(rec.build_times, 50),
        solve_time_median=q(rec.solve_times, 50),
        wall_time=rec.wall_time,
        error=error,
        attempts=spec.attempt,
        version=__version__,
        environment=environment_json(),
        step_statuses=None if error is not None else json.dumps(rec.step_statuses,
                                                                 sort_keys=True),
    ).as_dict()


def error_result(spec: TrialSpec, message: str, wall: float = 0.0) -> TrialResult:
    """The result of a trial that could not run (``message`` says why): an error row and
    no force samples."""
    return TrialResult(trial_row(spec, None, message, wall), ForceSamples.empty())


def build_trial(spec: TrialSpec) -> tuple[Any, Any, Controller]:
    """The arm model, layout and controller of a spec, as its trial runs them: the world's
    kind (:func:`worlds.registry.world_kind`) checks the world into the arm model and makes
    the layout (planar :class:`worlds.planar.clutter.Layout`, 3-D
    :class:`worlds.spatial.layout.SpaceLayout`)."""
    world = spec.world
    kind = world_kind(world)
    arm = kind.validate(world)
    controller = make_controller(spec.controller_kind, spec.controller_params, arm,
                                 spec.task.f_threshold, world.control_dt)
    return arm, kind.layout(world, arm, spec.layout_seed, spec.goal_index), controller


def run_built_trial(spec: TrialSpec, arm: Any, layout: Any, controller: Controller, *,
                    probe: TickProbe | None = None) -> TrialRecord:
    """Build the spec's world from :func:`build_trial`'s arm and layout, as its kind builds
    it, and run ``controller`` in it (the per-tick log kept when the spec asks for it;
    ``probe`` called at every tick, :data:`worlds.trial.TickProbe`)."""
    wall0 = time.perf_counter()
    built = world_kind(spec.world).build(spec.world, arm, layout)
    return run_built(built, spec.world, spec.task, controller, log=spec.trajectories,
                     probe=probe, wall0=wall0)


def _run(spec: TrialSpec, probe: TickProbe | None = None) -> TrialRecord:
    """Build the trial's world, layout and controller and run it."""
    return run_built_trial(spec, *build_trial(spec), probe=probe)


def run_spec(spec: TrialSpec) -> TrialResult:
    """Run one trial; never raises for a trial's own failure.

    Once the campaign that sent it is gone, a worker of the campaign's own pool (loky's, or
    a local Dask cluster it started) exits; a worker of a cluster it joined (the user's,
    which must outlive any campaign) abandons the trial at its next tick instead and lives
    on (:func:`campaign.markers.watch_parent`).
    """
    abandon = in_dask_worker() and not spec.owns_cluster
    gone = watch_parent(spec.parent, exit_process=not abandon)
    marker = write_inflight(Path(spec.inflight_dir), spec.key) if spec.inflight_dir else None
    t0 = time.perf_counter()
    try:
        if spec.fault == "kill":
            os.kill(os.getpid(), signal.SIGKILL)
        if spec.fault == "raise":
            raise RuntimeError(f"injected fault in trial {spec.trial_index}")
        rec = _run(spec, abandon_when_gone(gone) if abandon else None)
        # The trial's wall time includes its own set-up (layout, controller), not just the loop.
        result = TrialResult(trial_row(spec, rec, None, time.perf_counter() - t0),
                             rec.forces, rec.truth if len(rec.truth) else None,
                             None if rec.log is None else (rec.log, rec.step_times))
    except Exception as err:  # a failing trial must not end the campaign
        tb = traceback.format_exc(limit=8)
        result = error_result(spec, f"{type(err).__name__}: {err}\n{tb}",
                              time.perf_counter() - t0)
    if marker is not None:
        marker.unlink(missing_ok=True)
    return result
