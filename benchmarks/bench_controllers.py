"""Time one controller step (model building + QP solve) on random realistic observations.

    python benchmarks/bench_controllers.py                 # 300 steps per cell
    python benchmarks/bench_controllers.py --solves 20000  # long run for the failure rate
    python benchmarks/bench_controllers.py --tuned results/tune/NAME/dynamic_mpc_tuned.yaml
    python benchmarks/bench_controllers.py --solvers daqp piqp   # both solvers, one run
    python benchmarks/bench_controllers.py --arm darci --closed-loop 0  # the 7-DoF arm

With ``--arm darci`` the controllers run on the spatial 7-DoF arm (conf/arm/darci.yaml,
d = 3) with synthetic contacts (no 3-D world yet, so no closed loop), dynamic MPC also
with paper §7.2's settings (``dynamic_mpc_7.2``: H_u = 2, H_y = 3, Δt_d = 40 ms at 25 Hz,
the torque limit of Eq. 36, Eq. 35 in the cost, d_grav).

The contact counts are timed in interleaved rounds (``--rounds``), so that the slow spells
of a shared machine spread over all of them.

Then, unless ``--closed-loop 0``, the same controllers run that many real trials in the
PyBullet testbed (80 objects, campaign seed 0's layouts, 30 s cap) and their step times are
reported by the number of contacts at the tick: what a step costs in a campaign, where
forces sit near the threshold rather than anywhere up to 30 N.

For each controller and contact count (0, 2, 5, 10, 20) it prints the median and 99th
percentile of the step's wall time, the median build and solve parts (wall), the median CPU
time of the step (thread CPU clock: what the step costs on an unshared core, when other jobs
load the machine), and the solver failures by status.

Observations: q uniform inside the joint limits, q̇ within 80 % of dynamic MPC's
impulse bound (Eq. 35), contacts on random links at taxels of the 1 cm skin grid on either
side of the link (normal perpendicular to the link), forces 0.5-30 N, and q_eq balancing the
contact torques (the arm in quasistatic equilibrium plus a little noise).
"""

from __future__ import annotations

import os

# One core, as in a campaign worker: keep BLAS from spreading tiny products over threads.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import collections  # noqa: E402
import pathlib  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from flags import add_f_threshold, add_solvers  # noqa: E402

from controllers.base import ArmModel, Contacts, Observation  # noqa: E402
from controllers.registry import make_controller  # noqa: E402
from worlds.planar.arm import PlanarArm  # noqa: E402
from worlds.planar.params import paper_arm  # noqa: E402
from worlds.spatial.arm import SpatialArm  # noqa: E402

CONTACT_BINS = ((0, 0), (1, 2), (3, 5), (6, 10), (11, 20), (21, 10**6))

CONTACT_COUNTS = (0, 2, 5, 10, 20)


def random_observation(arm: PlanarArm, n: int, impulse_max: float,
                       rng: np.random.Generator) -> Observation:
    """A random but physically plausible observation with n contacts (module docstring)."""
    q = rng.uniform(arm.q_min + 0.05, arm.q_max - 0.05)
    M = arm.mass_matrix(q)
    qdot = np.linalg.solve(2.0 * M, rng.uniform(-0.8, 0.8, arm.m) * impulse_max)
    p = arm.joint_positions(q)
    link = rng.integers(0, arm.m, n)
    seg = p[link + 1] - p[link]
    length = np.linalg.norm(seg, axis=1, keepdims=True)
    along = np.floor(rng.uniform(0, 1, (n, 1)) * length * 100.0) / 100.0  # 1 cm taxel grid
    normal = np.stack([-seg[:, 1], seg[:, 0]], axis=1) / length
    normal *= rng.choice([-1.0, 1.0], (n, 1))
    point = p[link] + along * seg / length + arm.radius * normal
    force = rng.uniform(0.5, 30.0, n)
    J = arm.point_jacobians(q, link, point)
    tau_c0 = -np.einsum("nam,na,n->m", J, normal, force)
    q_eq = q - tau_c0 / arm.Kp + rng.normal(0.0, 0.005, arm.m)
    goal_r, goal_th = rng.uniform(0.5, 0.7), np.deg2rad(rng.uniform(-30.0, 30.0))
    return Observation(t=0.0, q=q, qdot=qdot, q_eq=q_eq, x_ee=arm.fk(q),
                       goal=goal_r * np.array([np.cos(goal_th), np.sin(goal_th)]),
                       contacts=Contacts(link, point, normal, force))


def darci_arm() -> SpatialArm:
    """The 7-DoF arm of conf/arm/darci.yaml."""
    import pathlib

    import yaml

    from worlds.spatial.params import SpatialArmParams

    path = pathlib.Path(__file__).resolve().parents[1] / "conf" / "arm" / "darci.yaml"
    doc = yaml.safe_load(path.read_text())
    doc.pop("defaults")  # Hydra's: the schema it is composed under
    return SpatialArm(SpatialArmParams(**doc))


def random_spatial_observation(arm: SpatialArm, n: int, impulse_max: float,
                               rng: np.random.Generator) -> Observation:
    """As :func:`random_observation` on a spatial arm: q around the start pose, taxels on the
    links' capsules (normal perpendicular to the link axis, any way round it), forces
    0.5-30 N, q_eq balancing them, a goal 5-30 cm away."""
    q0 = np.deg2rad(np.asarray(arm.params.q0_deg, dtype=float))
    q = np.clip(q0 + rng.normal(0.0, 0.3, arm.m), arm.q_min + 0.05, arm.q_max - 0.05)
    qdot = np.linalg.solve(2.0 * arm.mass_matrix(q), rng.uniform(-0.8, 0.8, arm.m) * impulse_max)
    pos, rot = arm.link_frames(q)
    bodies = np.flatnonzero(np.linalg.norm(arm.segments, axis=1) > 1e-9)
    link = rng.choice(bodies, n)
    point, normal = np.empty((n, 3)), np.empty((n, 3))
    for i, j in enumerate(link):
        axis = rot[j] @ arm.segments[j]
        v = rng.normal(size=3)
        v -= (v @ axis) / (axis @ axis) * axis
        normal[i] = v / np.linalg.norm(v)
        point[i] = pos[j] + rng.uniform(0.05, 0.95) * axis + arm.radius * normal[i]
    force = rng.uniform(0.5, 30.0, n)
    J = arm.point_jacobians(q, link, point)
    tau_c0 = -np.einsum("nam,na,n->m", J, normal, force)
    q_eq = q - tau_c0 / arm.Kp + rng.normal(0.0, 0.005, arm.m)
    x_ee = arm.fk(q)
    step = rng.normal(size=3)
    goal = x_ee + rng.uniform(0.05, 0.3) * step / np.linalg.norm(step)
    return Observation(t=0.0, q=q, qdot=qdot, q_eq=q_eq, x_ee=x_ee, goal=goal,
                       contacts=Contacts(link, point, normal, force))


#: Paper §7.2's dynamic MPC on the 7-DoF arm (``--arm darci``), at 25 Hz.
SETTINGS_7_2 = {"H_u": 2, "H_y": 3, "dt_d": 0.04, "tau_max": [30.0, 30.0, 20.0, 20.0, 5.0,
                                                               5.0, 5.0],
                "impulse_weight": 100.0, "grav_k_i": 0.05, "grav_x_th": 0.05}

#: Controllers to time: label → (registry kind, parameters; {} for the defaults).
Setups = dict[str, tuple[str, dict]]


def tuned_params(path: str) -> dict:
    """A controller config's ``params`` (e.g. a tuned dynamic MPC written by clutter-tune),
    without the ``${world.arm.*}`` gain references: the model then takes the arm's."""
    import yaml

    with open(path) as fh:
        doc = yaml.safe_load(fh)
    return {k: v for k, v in doc["params"].items()
            if not (isinstance(v, str) and v.startswith("${"))}


def bench(name: str, solves: int, f_threshold: float, seed: int, rounds: int,
          setup: tuple[str, dict] | None = None, arm: ArmModel | None = None,
          counts: tuple[int, ...] = CONTACT_COUNTS) -> list[dict]:
    """Time ``solves`` steps per contact count on ``arm`` (default: the paper's planar arm).
    The counts are visited in ``rounds`` interleaved passes, so that a slow spell of a
    shared machine does not land on one count only."""
    arm = arm or paper_arm()
    kind, params = setup or (name, {})
    dt = 0.04 if params.get("dt_d") == 0.04 else 0.01
    ctl = make_controller(kind, params, arm, f_threshold, dt)
    dyn = make_controller("dynamic_mpc", {}, arm, f_threshold, 0.01)
    obs = {}
    for n in counts:
        rng = np.random.default_rng([seed, n])
        if isinstance(arm, SpatialArm):
            obs[n] = [random_spatial_observation(arm, n, dyn.impulse_max, rng)
                      for _ in range(solves)]
        else:
            assert isinstance(arm, PlanarArm)
            obs[n] = [random_observation(arm, n, dyn.impulse_max, rng) for _ in range(solves)]
        for o in obs[n][: min(20, solves)]:  # warm caches, lazy imports and the kernels
            ctl.step(o)
    times = {n: np.empty((solves, 4)) for n in counts}  # total, build, solve, cpu
    failures: dict[int, collections.Counter[str]] = {n: collections.Counter()
                                                    for n in counts}
    chunks = np.array_split(np.arange(solves), rounds)
    for chunk in chunks:
        for n in counts:
            for i in chunk:
                c0, t0 = time.thread_time(), time.perf_counter()
                cmd = ctl.step(obs[n][i])
                times[n][i] = (time.perf_counter() - t0, cmd.build_time, cmd.solve_time,
                               time.thread_time() - c0)
                if not cmd.solved:
                    failures[n][cmd.status] += 1
    out = []
    for n in counts:
        t = times[n]
        out.append({"controller": name, "n": n, "median": np.median(t[:, 0]),
                    "p99": np.percentile(t[:, 0], 99), "build": np.median(t[:, 1]),
                    "solve": np.median(t[:, 2]), "cpu": np.median(t[:, 3]),
                    "failures": failures[n], "solves": solves})
    return out


def closed_loop(name: str, trials: int, f_threshold: float, seed: int,
                setup: tuple[str, dict] | None = None) -> list[dict]:
    """Step times of ``trials`` real trials (80 objects), binned by contact count: trials
    0, 1, ... of the cell in a campaign of seed ``seed``, as the campaign builds them."""
    from harness import bench_spec, run_bench_trial

    from worlds.params import TaskParams, WorldParams

    world, task = WorldParams(n_objects=80), TaskParams(f_threshold=f_threshold, timeout=30.0)
    times, counts, failures = [], [], 0
    kind, params = setup or (name, {})
    for i in range(trials):
        rec = run_bench_trial(bench_spec(world, task, name, i, seed=seed, params=params,
                                         kind=kind, log=True))
        assert rec.log is not None
        times.append(rec.step_times)
        counts.append([len(c) for c in rec.log.contacts[: rec.n_steps]])
        failures += rec.solver_failures
    t, n = np.concatenate(times), np.concatenate(counts)
    out = []
    for lo, hi in CONTACT_BINS:
        sel = t[(n >= lo) & (n <= hi)]
        if sel.size:
            label = f"{lo}" if lo == hi else f"{lo}-{hi}" if hi < 10**6 else f">{lo - 1}"
            out.append({"bin": label, "steps": sel.size, "median": np.median(sel),
                        "p99": np.percentile(sel, 99)})
    out.append({"bin": "all", "steps": t.size, "median": np.median(t),
                "p99": np.percentile(t, 99), "failures": failures})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--solves", type=int, default=300, help="steps per cell")
    add_f_threshold(parser)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rounds", type=int, default=10,
                        help="interleaved passes over the contact counts")
    parser.add_argument("--controllers", nargs="+", default=["dynamic_mpc", "quasistatic_mpc"])
    parser.add_argument("--closed-loop", type=int, default=6, metavar="TRIALS",
                        help="real trials per controller for the closed-loop table (0: none)")
    parser.add_argument("--arm", choices=("planar3", "darci"), default="planar3",
                        help="the paper's planar arm, or the 7-DoF spatial arm (synthetic "
                             "contacts only: no closed loop)")
    parser.add_argument("--tuned", metavar="YAML", nargs="*", default=[],
                        help="also time dynamic MPC with each config's parameters "
                             "(labelled by the file's stem)")
    add_solvers(parser, "time every QP controller on each of these solvers "
                "(controllers/solvers.py; labels get @NAME), one after the other in one run")
    args = parser.parse_args()
    setups: Setups = {n: (n, {}) for n in args.controllers}
    arm: ArmModel = paper_arm()
    counts = CONTACT_COUNTS
    if args.arm == "darci":
        arm, counts = darci_arm(), (0, 2, 5, 10)
        args.closed_loop = 0  # no 3-D world to run trials in yet
        if "dynamic_mpc" in setups:
            setups["dynamic_mpc_7.2"] = ("dynamic_mpc", SETTINGS_7_2)
        print(f"arm: darci (m = {arm.m}, d = 3)")
    for path in args.tuned:
        label = pathlib.Path(path).stem
        setups[label] = ("dynamic_mpc", tuned_params(path))
        print(f"{label}: {setups[label][1]}")
    if args.solvers:
        setups = {f"{label}@{s}" if kind != "naive" else label:
                  (kind, params if kind == "naive" else {**params, "solver": s})
                  for label, (kind, params) in setups.items() for s in args.solvers}
    print(f"f_thr = {args.f_threshold} N, {args.solves} steps per cell, times in ms")
    print(f"{'controller':<26} {'contacts':>8} {'median':>8} {'p99':>8} {'build':>8} "
          f"{'solve':>8} {'cpu':>8}  failures")
    for name, setup in setups.items():
        for r in bench(name, args.solves, args.f_threshold, args.seed, args.rounds, setup,
                       arm, counts):
            n = r["n"]
            fails = sum(r["failures"].values())
            detail = ", ".join(f"{k}: {v}" for k, v in sorted(r["failures"].items()))
            print(f"{name:<26} {n:>8} {r['median'] * 1e3:>8.3f} {r['p99'] * 1e3:>8.3f} "
                  f"{r['build'] * 1e3:>8.3f} {r['solve'] * 1e3:>8.3f} {r['cpu'] * 1e3:>8.3f}  "
                  f"{fails}/{r['solves']}" + (f" ({detail})" if detail else ""), flush=True)

    if args.closed_loop <= 0:
        return
    print(f"\nclosed loop: {args.closed_loop} trials per controller, 80 objects, "
          f"f_thr = {args.f_threshold} N; step times by contacts at the tick, in ms")
    print(f"{'controller':<26} {'contacts':>8} {'steps':>7} {'median':>8} {'p99':>8}")
    for name, setup in setups.items():
        for r in closed_loop(name, args.closed_loop, args.f_threshold, args.seed, setup):
            extra = f"  solver failures {r['failures']}" if "failures" in r else ""
            print(f"{name:<26} {r['bin']:>8} {r['steps']:>7} {r['median'] * 1e3:>8.3f} "
                  f"{r['p99'] * 1e3:>8.3f}{extra}", flush=True)


if __name__ == "__main__":
    main()
