"""The paper's §5 experiment: how well dynamic MPC's linear model predicts the arm.

Random start configurations × random goals, each reached once in free space and once among
20 fixed objects. At every ``every``-th control tick the controller solves as usual; then
the simulator's state is saved, the *whole* planned sequence of equilibrium angles is
played open loop over the horizon, the actual joint angles are recorded beside the
predicted ones, and the state is restored before only the first step is applied (§5.1).
Rows go to ``<out>/prediction/`` (schema in ``docs/dataset.md``)::

    python -m campaign.prediction --out results/prediction --starts 10 --goals 5
"""

from __future__ import annotations

import argparse
import uuid
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pybullet as p
from tqdm.auto import tqdm

from campaign.store import ResultStore
from controllers.base import Observation
from controllers.dynamic_mpc import DynamicMPC
from controllers.registry import make_params
from worlds.arm import PlanarArm
from worlds.clutter import Layout, sample_goal, segment_distances
from worlds.params import TaskParams, WorldParams
from worlds.scene import Scene
from worlds.taxels import TaxelSkin

__all__ = ["sample_setup", "predict_one", "run_experiment", "summarise"]


def sample_setup(
    rng: np.random.Generator, world: WorldParams, arm: PlanarArm, n_starts: int, n_goals: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start configurations (n_starts, m), goals (n_goals, 2) and one set of obstacle
    centres (n_objects, 2) clear of every start pose and every goal."""
    starts: list[np.ndarray] = []
    (x0, x1), (y0, y1) = world.region_x, world.region_y
    while len(starts) < n_starts:
        q = rng.uniform(arm.q_min, arm.q_max)
        P = arm.joint_positions(q)
        # Keep poses whose forearm does not fold back through the upper arm or torso.
        if segment_distances(P[-1][None], P[:2], P[1:3]).min() > 2 * arm.radius:
            starts.append(q)
    goals = np.array([sample_goal(rng, world) for _ in range(n_goals)])
    clear = world.obstacle_radius + arm.radius
    segs = [arm.joint_positions(q) for q in starts]
    centers: list[np.ndarray] = []
    while len(centers) < world.n_objects:
        c = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
        if np.min(np.linalg.norm(goals - c, axis=1)) < clear:
            continue
        if min(segment_distances(c[None], P[:-1], P[1:]).min() for P in segs) < clear:
            continue
        if centers and np.min(np.linalg.norm(np.array(centers) - c, axis=1)) < (
                world.spacing_radii * world.obstacle_radius):
            continue
        centers.append(c)
    return np.array(starts), goals, np.array(centers).reshape(-1, 2)


def predict_one(
    world: WorldParams, task: TaskParams, arm: PlanarArm, layout: Layout, q_start: np.ndarray,
    controller: DynamicMPC, *, every: int, max_ticks: int,
) -> list[dict]:
    """One reach with open-loop checks of the prediction; rows of the prediction table."""
    scene = Scene.build(world, arm, layout)
    skin = TaxelSkin.build(arm, world.taxel_spacing, world.noise_threshold)
    scene.reset_arm(q_start)
    controller.reset()
    q, qdot = scene.state()
    q_eq = q_start.copy()
    rows: list[dict] = []
    for tick in range(max_ticks):
        x_ee = arm.fk(q)
        if np.hypot(*(x_ee - layout.goal)) < task.success_radius:
            break
        _, contacts = skin.measure(arm, q, *scene.contact_forces())
        obs = Observation(t=tick * world.control_dt, q=q, qdot=qdot, q_eq=q_eq.copy(),
                          x_ee=x_ee, goal=layout.goal, contacts=contacts)
        cmd = controller.step(obs)
        pred = controller.last_prediction
        if tick % every == 0 and cmd.solved and pred is not None:
            state = p.saveState(physicsClientId=scene.cid)
            for k in range(len(pred.q)):
                qk, _ = scene.step(pred.q_eq[k], world.substeps)
                for j in range(arm.m):
                    rows.append({"tick": tick, "contacts": len(contacts),
                                 "horizon_step": k + 1, "joint": j,
                                 "predicted_change": float(pred.q[k, j] - q[j]),
                                 "actual_change": float(qk[j] - q[j])})
            p.restoreState(state, physicsClientId=scene.cid)
            p.removeState(state, physicsClientId=scene.cid)
        if cmd.solved:
            q_eq = q_eq + cmd.dq_eq
        q, qdot = scene.step(q_eq, world.substeps)
    return rows


def run_experiment(out: Path, *, n_starts: int = 10, n_goals: int = 5, n_objects: int = 20,
                   seed: int = 0, every: int = 5, max_ticks: int = 800,
                   f_threshold: float = 5.0) -> pd.DataFrame:
    """Run both settings and write the prediction table; returns it."""
    world = WorldParams(n_objects=n_objects)
    arm = world.validate()
    task = TaskParams(f_threshold=f_threshold)
    starts, goals, centers = sample_setup(np.random.default_rng(seed), world, arm,
                                          n_starts, n_goals)
    frames = []
    runs = [(s, g, setting) for setting in ("free", "contact")
            for s in range(n_starts) for g in range(n_goals)]
    for s, g, setting in tqdm(runs, desc="prediction accuracy", unit="reach"):
        obst = centers if setting == "contact" else np.zeros((0, 2))
        layout = Layout(centers=obst, radius=world.obstacle_radius, goal=goals[g])
        ctrl = DynamicMPC(arm, task.f_threshold, world.control_dt, make_params("dynamic_mpc"))
        rows = predict_one(world, task, arm, layout, starts[s], ctrl, every=every,
                           max_ticks=max_ticks)
        if rows:
            df = pd.DataFrame(rows)
            df.insert(0, "goal", g)
            df.insert(0, "start", s)
            df.insert(0, "setting", setting)
            frames.append(df)
    table = pd.concat(frames, ignore_index=True)
    table["error"] = (table["predicted_change"] - table["actual_change"]).abs()
    dest = Path(out) / "prediction" / f"part-{uuid.uuid4().hex[:8]}.parquet"
    ResultStore._atomic_write(pa.Table.from_pandas(table, preserve_index=False), dest)
    return table


def summarise(table: pd.DataFrame) -> pd.DataFrame:
    """Per setting and horizon step: median, 25th and 75th percentile of the absolute
    prediction error, and the median absolute actual change [rad] (Figs. 8 and 10)."""
    g = table.assign(actual=table["actual_change"].abs()).groupby(["setting", "horizon_step"])
    return pd.DataFrame({
        "error_median": g["error"].median(),
        "error_p25": g["error"].quantile(0.25),
        "error_p75": g["error"].quantile(0.75),
        "actual_change_median": g["actual"].median(),
        "samples": g["error"].size(),
    }).reset_index()


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="Paper §5: accuracy of the linear prediction.")
    ap.add_argument("--out", default="results/prediction")
    ap.add_argument("--starts", type=int, default=10)
    ap.add_argument("--goals", type=int, default=5)
    ap.add_argument("--objects", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--every", type=int, default=5, help="check every n-th control tick")
    ap.add_argument("--max-ticks", type=int, default=800, help="length of a reach [ticks]")
    args = ap.parse_args(argv)
    table = run_experiment(Path(args.out), n_starts=args.starts, n_goals=args.goals,
                           n_objects=args.objects, seed=args.seed, every=args.every,
                           max_ticks=args.max_ticks)
    print(summarise(table).to_string(index=False, float_format=lambda x: f"{x:.5f}"))


if __name__ == "__main__":
    main()
