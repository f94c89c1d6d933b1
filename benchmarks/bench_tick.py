"""Where a control tick's time goes, and how close real trials run to the physics limit.

    python benchmarks/bench_tick.py [--trials 8] [--objects 80] [--f-threshold 5]
                                    [--paper-estimate 8] [--solvers daqp piqp]

Runs real dynamic-MPC and quasistatic-MPC trials (``+preset=paper`` rules, every obstacle
present) in this process, one core, and prints, in one run:

- the end-to-end real-time factor of each controller's trials (simulated / wall time,
  set-up included), median over trials;
- the physics-only real-time factor: the same trials' equilibrium-angle sequences replayed
  open loop through the scene, timing ``stepSimulation`` alone (the testbed's own limit:
  what a trial would cost with free control, skin and impedance loop); and their ratio;
- where each tick's time goes: physics (``stepSimulation``), the impedance loop (joint
  state reads and torque writes around each physics step), the skin (contact points and
  taxel assignment), the controller's build and solve (as it reports them), controller
  glue (the rest of its step) and the trial loop's own bookkeeping;
- with ``--paper-estimate K``: K trials of each of the paper's 8 cells, whose mean wall
  time per cell extrapolates the 9 600-trial campaign on 2 workers and on 100.

Instrumentation wraps the PyBullet module used by the scene with timers (~0.1 µs a call),
so the breakdown's total is a little above an uninstrumented trial's; the real-time
factors are measured without it. Run on otherwise idle cores. Trials are built as a
campaign builds them (``benchmarks/harness.py``), in a campaign of seed 4242.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from collections import defaultdict
from typing import Any

import numpy as np
import pybullet
from flags import add_f_threshold, add_solvers
from harness import PAPER_TASK, PAPER_WORLD, bench_spec, run_bench_trial

import worlds.planar.scene as scene_module
from campaign.worker import TrialSpec, build_trial, run_built_trial
from controllers.registry import compile_kernels
from worlds.params import TaskParams, WorldParams
from worlds.planar.scene import Scene
from worlds.planar.taxels import TaxelSkin


class _TimedPybullet:
    """The pybullet module with ``stepSimulation`` timed into ``totals["physics"]`` [s]."""

    def __init__(self, totals: dict[str, float]) -> None:
        self._totals = totals

    def __getattr__(self, name: str) -> Any:
        fn = getattr(pybullet, name)
        if name != "stepSimulation":
            return fn
        totals = self._totals

        def timed(*a: Any, **k: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                totals["physics"] += time.perf_counter() - t0

        return timed


def _timed(fn: Any, totals: dict[str, float], key: str) -> Any:
    def wrapper(*a: Any, **k: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            totals[key] += time.perf_counter() - t0

    return wrapper


def _spec(controller: str, n_objects: int, threshold: float, i: int,
          params: dict | None = None, seed: int = 4242) -> TrialSpec:
    """Trial ``i`` of the paper-rules cell, in a campaign of seed ``seed``, with its log."""
    world = WorldParams(n_objects=int(n_objects), **PAPER_WORLD)
    task = TaskParams(f_threshold=threshold, **PAPER_TASK)
    task.validate()
    return bench_spec(world, task, controller, i, seed=seed, params=params, log=True)


def end_to_end(controller: str, n_objects: int, threshold: float, i: int,
               params: dict | None = None):
    """One uninstrumented trial; its record (with the q_eq log for the replay)."""
    return run_bench_trial(_spec(controller, n_objects, threshold, i, params))


def physics_only(n_objects: int, threshold: float, i: int, q_eq_log: np.ndarray) -> float:
    """Seconds of ``stepSimulation`` alone while replaying a trial's q_eq sequence."""
    spec = _spec("naive", n_objects, threshold, i)
    world = spec.world
    arm, layout, _ = build_trial(spec)
    scene = Scene.build(world, arm, layout)
    scene.reset_arm(world.arm.q0)
    cid, arm_id, joints = scene.cid, scene.arm_id, scene.joints
    Kp, Kd = scene.Kp, scene.Kd
    spent = 0.0
    s = pybullet.getJointStates(arm_id, joints, physicsClientId=cid)
    for q_eq in q_eq_log:
        for _ in range(world.substeps):
            tau = [kp * (e - sj[0]) - kd * sj[1]
                   for e, kp, kd, sj in zip(q_eq, Kp, Kd, s, strict=True)]
            pybullet.setJointMotorControlArray(arm_id, joints, pybullet.TORQUE_CONTROL,
                                               forces=tau, physicsClientId=cid)
            t0 = time.perf_counter()
            pybullet.stepSimulation(physicsClientId=cid)
            spent += time.perf_counter() - t0
            s = pybullet.getJointStates(arm_id, joints, physicsClientId=cid)
    return spent


def breakdown(controller: str, n_objects: int, threshold: float, i: int,
              params: dict | None = None) -> dict[str, float]:
    """One instrumented trial: seconds per part of the tick, and its simulated time."""
    spec = dataclasses.replace(_spec(controller, n_objects, threshold, i, params),
                               trajectories=False)
    arm, layout, ctrl = build_trial(spec)
    totals: dict[str, float] = defaultdict(float)
    originals = (TaxelSkin.measure_at, Scene.contact_forces, Scene.step)
    # The scene's step is physics plus the impedance loop around it (state reads, torques).
    scene_module.p = _TimedPybullet(totals)  # type: ignore[assignment]
    TaxelSkin.measure_at = _timed(originals[0], totals, "skin")  # type: ignore[method-assign]
    Scene.contact_forces = _timed(originals[1], totals, "skin")  # type: ignore[method-assign]
    Scene.step = _timed(originals[2], totals, "scene step")  # type: ignore[method-assign]
    try:
        t0 = time.perf_counter()
        rec = run_built_trial(spec, arm, layout, ctrl)
        wall = time.perf_counter() - t0
    finally:
        scene_module.p = pybullet
        TaxelSkin.measure_at = originals[0]  # type: ignore[method-assign]
        Scene.contact_forces, Scene.step = originals[1], originals[2]  # type: ignore
    step = float(rec.step_times.sum())
    build, solve = float(rec.build_times.sum()), float(rec.solve_times.sum())
    out = {"physics": totals["physics"], "impedance": totals["scene step"] - totals["physics"],
           "skin": totals["skin"]}
    out |= {"controller build": build, "controller solve": solve,
            "controller glue": step - build - solve}
    out["trial loop"] = wall - sum(out.values())
    out["wall"], out["simulated"], out["ticks"] = wall, rec.duration, rec.n_steps
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=8, help="trials per controller")
    ap.add_argument("--objects", type=int, default=80)
    add_f_threshold(ap)
    ap.add_argument("--paper-estimate", type=int, default=0, metavar="K",
                    help="also time K trials of each paper cell and extrapolate")
    add_solvers(ap, "run each controller on each of these QP solvers "
                "(controllers/solvers.py), one after the other in this run; "
                "default: the controllers' own", default=[None])
    args = ap.parse_args()
    compile_kernels(WorldParams().validate())
    end_to_end("dynamic_mpc", 0, args.f_threshold, 0)  # warm caches and imports

    print(f"{args.objects} objects, {args.f_threshold:g} N, paper rules, "
          f"{args.trials} trials per controller, one core")
    parts_all: dict[str, dict[str, float]] = {}
    runs = [(c, s) for c in ("dynamic_mpc", "quasistatic_mpc_paper") for s in args.solvers]
    for controller, solver in runs:
        params = {} if solver is None else {"solver": solver}
        label = controller if solver is None else f"{controller}@{solver}"
        rtf, rtf_phys, parts = [], [], defaultdict(float)
        outcomes: dict[str, int] = defaultdict(int)
        for i in range(args.trials):
            rec = end_to_end(controller, args.objects, args.f_threshold, i, params)
            outcomes[rec.outcome] += 1
            rtf.append(rec.duration / rec.wall_time)
            # The q_eq held after tick k: the observed one plus the applied change.
            phys = physics_only(args.objects, args.f_threshold, i, rec.log.q_eq + rec.log.dq_eq)
            rtf_phys.append(rec.duration / phys)
            for k, v in breakdown(controller, args.objects, args.f_threshold, i, params).items():
                parts[k] += v
        e2e, lim = statistics.median(rtf), statistics.median(rtf_phys)
        print(f"\n{label}: outcomes {dict(outcomes)}, "
              f"{parts['simulated']:.0f} s simulated")
        print(f"  end-to-end real-time factor {e2e:6.1f}x (median; "
              f"range {min(rtf):.1f}-{max(rtf):.1f})")
        print(f"  physics-only real-time factor {lim:6.1f}x; end-to-end / physics-only "
              f"= {e2e / lim:.2f}")
        ticks = parts["ticks"]
        print(f"  per 10 ms tick ({ticks:.0f} ticks, instrumented):")
        for k in ("physics", "impedance", "skin", "controller build", "controller solve",
                  "controller glue", "trial loop"):
            print(f"    {k:17s} {1e6 * parts[k] / ticks:7.1f} µs "
                  f"({100 * parts[k] / parts['wall']:4.1f} %)")
        parts_all[label] = dict(parts)

    if args.paper_estimate:
        print(f"\npaper campaign estimate from {args.paper_estimate} trials per cell "
              "(1 200 per cell, 8 cells):")
        total = 0.0
        for controller in ("dynamic_mpc", "quasistatic_mpc_paper"):
            for n in (20, 80):
                for f in (5.0, 25.0):
                    walls = [end_to_end(controller, n, f, 1000 + i).wall_time
                             for i in range(args.paper_estimate)]
                    mean = statistics.fmean(walls)
                    total += 1200 * mean
                    print(f"  {controller:16s} {n:2d} obj {f:4.0f} N: {mean:5.2f} s per trial")
        print(f"  one core: {total / 3600:.2f} h; 2 workers (ideal): {total / 7200:.2f} h; "
              f"100 workers (ideal): {total / 100 / 60:.1f} min")


if __name__ == "__main__":
    main()
