"""What a spatial trial's tick costs, beside a planar one's.

    python benchmarks/bench_spatial.py [--ticks 400] [--repeats 5] [--controller naive]
    python benchmarks/bench_spatial.py --preset foliage --repeats 20   # the §7 campaign's
    python benchmarks/bench_spatial.py --preset foliage --repeats 40 --solvers daqp piqp
    python benchmarks/bench_spatial.py --preset foliage --arm iiwa   # any 3-D arm
    python benchmarks/bench_spatial.py --preset foliage --arm iiwa \
        --tuned results/tune/iiwa/dynamic_mpc_tuned.yaml             # and its tuned config

With ``--preset foliage`` it runs ``--repeats`` trials of ``+preset=foliage`` (its world,
task and ``dynamic_mpc_darci``; ``--controller`` another of the preset's) and prints the
controller step's median and 99th percentile by the number of taxels in contact at the
tick: what a step costs in that campaign.

On the 7-DoF arm (``arm=darci``) in its default 3-D world (6 trunks, 50 leaves) and on the
planar arm at 80 objects, one core, in one run, it prints medians over ``--repeats`` of:

- physics: one control tick's physics steps with the arm's impedance loop (10 steps of
  1 ms; the spatial loop also computes Ĝ(q) by Pinocchio and the leaves' spring torques);
- skin: one reading of the contacts into taxels (contact points queried and assigned);
- model: the spatial arm's quantities a controller asks for each tick (M, C, J_ee, and
  five point Jacobians), computed by Pinocchio;
- controller: ``--controller``'s step, as the trial measures it (from real trials);
- the real-time factor of whole trials (simulated / wall time).

The arm is driven into the clutter (the goal's trial) so that the skin has contacts.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from flags import add_solvers
from harness import bench_spec, run_bench_trial
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf

from campaign.config import register_configs
from campaign.identity import layout_seed
from controllers.registry import compile_kernels
from worlds.params import TaskParams, WorldParams
from worlds.spatial.skin import Skin3D


def _world(arm: str) -> WorldParams:
    register_configs()
    with initialize_config_module(config_module="conf", version_base="1.3"):
        cfg = compose("config", overrides=[f"arm={arm}"])
    world = OmegaConf.to_object(cfg.world)
    assert isinstance(world, WorldParams)
    return world


def _preset(name: str, controller: str, overrides: tuple[str, ...] = (),
            tuned: str | None = None) -> tuple[WorldParams, TaskParams, dict]:
    """A preset's world, task and controller parameters, as the campaign composes them
    (with ``overrides``, e.g. ``controller.params.solver=piqp``); ``tuned``: a controller
    config written by clutter-tune whose parameters replace the controller's (its
    ``${world.arm.*}`` references resolved against the preset's world)."""
    register_configs()
    with initialize_config_module(config_module="conf", version_base="1.3"):
        cfg = compose("config", overrides=[f"+preset={name}", f"controller={controller}",
                                           *overrides])
    if tuned is not None:
        cfg.controller.params = OmegaConf.load(tuned).params
    world, task = OmegaConf.to_object(cfg.world), OmegaConf.to_object(cfg.task)
    assert isinstance(world, WorldParams) and isinstance(task, TaskParams)
    params = OmegaConf.to_container(cfg.controller.params, resolve=True)
    assert isinstance(params, dict)
    return world, task, {"kind": cfg.controller.get("kind") or cfg.controller.name,
                         "params": params}


def steps_by_contacts(preset: str, controller: str, trials: int,
                      overrides: tuple[str, ...] = (), tuned: str | None = None) -> None:
    """Step times of ``trials`` trials of ``preset`` (trials 0, 1, ... of its cell, campaign
    seed 0, as the campaign builds them), binned by contacts at the tick; ``tuned``: a
    tuned config's parameters in place of ``controller``'s."""
    world, task, ctrl_conf = _preset(preset, controller, overrides, tuned)
    if tuned is not None:
        controller = f"{controller} with {tuned}'s parameters"
    compile_kernels(world.validate())
    bins = ((0, 0), (1, 2), (3, 5), (6, 10), (11, 10**6))
    times: dict[tuple[int, int], list[float]] = {b: [] for b in bins}
    wall = sim = 0.0
    for i in range(trials):
        rec = run_bench_trial(bench_spec(world, task, controller, i, kind=ctrl_conf["kind"],
                                         params=ctrl_conf["params"], log=True))
        assert rec.log is not None
        wall, sim = wall + rec.wall_time, sim + rec.duration
        for t, c in zip(rec.step_times, rec.log.contacts, strict=False):
            n = len(c)
            times[next(b for b in bins if b[0] <= n <= b[1])].append(t)
    print(f"+preset={preset}, {controller} {' '.join(overrides)}: {trials} trials, "
          f"{sim:.0f} s simulated in "
          f"{wall:.0f} s ({sim / wall:.1f}x real time)")
    print("  contacts | ticks | step median [ms] | p99 [ms]")
    for (lo, hi), ts in times.items():
        if ts:
            label = f"{lo}" if lo == hi else f"{lo}-{hi}" if hi < 10**6 else f"{lo}+"
            print(f"  {label:>8} | {len(ts):5d} | {1e3 * np.median(ts):16.3f} | "
                  f"{1e3 * np.percentile(ts, 99):8.3f}")


def _median_us(f, n: int) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return 1e6 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ticks", type=int, default=400, help="ticks timed per figure")
    ap.add_argument("--repeats", type=int, default=5, help="trials for the real-time factor")
    ap.add_argument("--controller", default=None,
                    help="naive by default; with --preset, dynamic_mpc_darci")
    ap.add_argument("--preset", default=None, help="time a 3-D preset's trials (foliage)")
    ap.add_argument("--arm", default="darci",
                    help="the arm (conf/arm/NAME.yaml of a 3-D kind: darci, iiwa, panda)")
    ap.add_argument("--tuned", metavar="YAML", nargs="*", default=[],
                    help="with --preset: also time each config clutter-tune wrote "
                         "(results/tune/NAME/dynamic_mpc_tuned.yaml), in the same run")
    add_solvers(ap, "with --preset: time the controller on each QP solver, one run")
    args = ap.parse_args()
    if args.preset:
        for tuned in [None, *args.tuned]:
            for solver in args.solvers or [None]:
                steps_by_contacts(args.preset, args.controller or "dynamic_mpc_darci",
                                  args.repeats, (f"arm={args.arm}",) + (
                                      () if solver is None else
                                      (f"controller.params.solver={solver}",)), tuned)
        return
    args.controller = args.controller or "naive"

    world = _world(args.arm)
    arm = world.validate()
    # Layout 1 of a campaign of seed 0, built as its trial builds it: the arm at its start.
    layout = world.kind.layout(world, arm, layout_seed(0, world.obstacle_count, 1), 0)
    scene = world.kind.build(world, arm, layout).scene
    q0 = arm.params.q0
    phys = _median_us(lambda: scene.step(q0, world.substeps), args.ticks)
    skin = Skin3D.build(arm, world.taxel_spacing, world.noise_threshold)
    q, _ = scene.state()
    pos, rot = arm.link_frames(q)
    contacts = scene.contact_forces()
    skin_us = _median_us(lambda: skin.measure_at(*arm.link_frames(q), *scene.contact_forces()),
                         args.ticks)
    pts = np.array([pos[4] + rot[4] @ (arm.segments[4] * f) for f in (0.2, 0.4, 0.6, 0.8, 1)])
    links = np.full(5, 4)
    model_us = _median_us(lambda: (arm.mass_and_coriolis(q, np.zeros(arm.m)),
                                   arm.jacobian_ee(q), arm.point_jacobians(q, links, pts)),
                          args.ticks)

    task = TaskParams(timeout=20.0, success_radius=0.04, f_threshold=5.0, max_force=100.0)
    compile_kernels(arm)
    rtf, steps = [], []
    for i in range(args.repeats):
        # Unset modelled gains are the arm's own (controllers.params.model_gain).
        rec = run_bench_trial(bench_spec(world, task, args.controller, i))
        rtf.append(rec.duration / rec.wall_time)
        steps.append(np.median(rec.step_times) * 1e6 if rec.n_steps else float("nan"))

    planar = WorldParams(n_objects=80)
    parm = planar.validate()
    pscene = planar.kind.build(planar, parm, planar.kind.layout(
        planar, parm, layout_seed(0, planar.obstacle_count, 0), 0)).scene
    pphys = _median_us(lambda: pscene.step(planar.arm.q0, planar.substeps), args.ticks)

    print(f"spatial arm darci ({arm.m} joints, {len(skin)} taxels, "
          f"{len(layout.trunks)} trunks, {len(layout.anchors)} leaves; "
          f"{len(contacts[0])} contact points at the start pose)")
    print(f"  physics + impedance loop per tick ({world.substeps} steps): {phys:8.1f} µs")
    print(f"  skin reading per tick:                          {skin_us:8.1f} µs")
    print(f"  model (M, C, J_ee, 5 point Jacobians):          {model_us:8.1f} µs")
    print(f"  {args.controller} step, median over trials:             "
          f"{statistics.median(steps):8.1f} µs")
    print(f"  whole trials' real-time factor, median of {args.repeats}:    "
          f"{statistics.median(rtf):8.1f}x")
    print(f"planar arm, 80 objects: physics + impedance loop per tick: {pphys:8.1f} µs "
          f"(spatial / planar: {phys / pphys:.2f})")


if __name__ == "__main__":
    main()
