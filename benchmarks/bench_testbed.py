"""Testbed speed: physics steps per second at 0, 20 and 80 obstacles, and the real-time
factor of full trials with the naive baseline controller.

    python benchmarks/bench_testbed.py [--repeats 5] [--trials 10]

Physics steps/s is measured with the arm swinging under impedance control through the
clutter of a layout (the real per-step cost: joint state, torque, collision, solve), median
over repeats; the obstacles counted are the simulator's own (its collision shapes), and the
share of steps with the arm in contact shows that the swing really meets the clutter.
The real-time factor is simulated time over wall time of whole trials
(set-up, skin, controller and recording included), median over trials. Run it on an
otherwise idle core; figures from a busy machine are lower.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pybullet as p
from harness import bench_spec, run_bench_trial

from worlds.params import TaskParams, WorldParams
from worlds.planar.clutter import make_layout
from worlds.planar.scene import Scene, obstacle_shape_count


def physics_steps_per_second(n_objects: int, repeats: int, steps: int = 5000
                             ) -> tuple[float, int, float]:
    """Median physics steps/s, the obstacles the simulator holds, and the share of 10 ms
    ticks that ended with the arm touching an obstacle."""
    world = WorldParams(n_objects=n_objects)
    arm = world.validate()
    rates, touching = [], []
    shapes = 0
    for r in range(repeats):
        layout = make_layout(world, arm, 100 + r)
        scene = Scene.build(world, arm, layout)
        shapes = obstacle_shape_count(scene.cid, scene.obstacle_ids)
        scene.reset_arm(world.arm.q0)
        # Swing toward the goal side and back so the arm sweeps through the clutter.
        swing = [world.arm.q0 + np.array([0.9, -0.6, -1.2]), world.arm.q0]
        ticks = steps // 10
        t0 = time.perf_counter()
        contact = 0
        for k in range(ticks):
            scene.step(swing[(k // 150) % 2], 10)
            contact += bool(p.getContactPoints(bodyA=scene.arm_id, physicsClientId=scene.cid))
        rates.append(ticks * 10 / (time.perf_counter() - t0))
        touching.append(contact / ticks)
    return statistics.median(rates), shapes, statistics.median(touching)


def real_time_factor(n_objects: int, trials: int) -> tuple[float, float, dict[str, int]]:
    """Trials of the naive controller on layout seeds 0, 1, ..., as a campaign builds them."""
    world, task = WorldParams(n_objects=n_objects), TaskParams()
    rtf, sps, outcomes = [], [], {}
    for seed in range(trials):
        rec = run_bench_trial(bench_spec(world, task, "naive", seed, layout_seed=seed))
        rtf.append(rec.duration / rec.wall_time)
        sps.append(rec.physics_steps / rec.wall_time)
        outcomes[rec.outcome] = outcomes.get(rec.outcome, 0) + 1
    return statistics.median(rtf), statistics.median(sps), outcomes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--trials", type=int, default=10)
    args = ap.parse_args()
    print("physics steps per second (impedance control + collision, 1 ms steps), median:")
    per_step = {}
    for n in (0, 20, 80):
        rate, shapes, touching = physics_steps_per_second(n, args.repeats)
        per_step[n] = 1e6 / rate
        print(f"  {n:3d} obstacles ({shapes:3d} in the simulator): {rate:9.0f} steps/s, "
              f"{per_step[n]:5.1f} µs/step, arm in contact {100 * touching:4.1f} % of ticks")
    print(f"  80-obstacle step / obstacle-free step: {per_step[80] / per_step[0]:.2f}")
    print(f"\nfull trials with the naive controller, median over {args.trials} trials:")
    for n in (0, 20, 80):
        rtf, sps, outcomes = real_time_factor(n, args.trials)
        print(f"  {n:3d} obstacles: real-time factor {rtf:5.1f}x, "
              f"{sps:7.0f} physics steps/s overall, outcomes {outcomes}")


if __name__ == "__main__":
    main()
