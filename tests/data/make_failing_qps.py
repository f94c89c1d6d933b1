"""Write failing_qps.npz: dynamic-MPC ticks whose QP (Eqs. 26-35, the default parameters)
DAQP reported infeasible, captured from real trials (issue 39).

    python tests/data/make_failing_qps.py [--out tests/data/failing_qps.npz]

Runs each trial of :data:`TRIALS` (the default world, ``controller=dynamic_mpc``, as
``clutter-trial`` runs them), solves at every tick the QP that :meth:`DynamicMPC.build`
makes of the observation as :meth:`DynamicMPC.step` first does, and keeps up to
:data:`PER_TRIAL` of the failing ones, evenly spread over the first 400: the observation
(q, q̇, q_eq, x_ee, goal, contacts) and its QP (P, c, A, lo, hi, H, b, w, u_max). The
tests rebuild the QP from the observation and check it is the stored one before using
either. The stored file was made while the controller still held q_eq on a failed solve
(the trial as controller revision 2 ran it; later code steers it elsewhere after its first
failure, so rerunning this script gives other ticks).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_module

from campaign.config import register_configs
from campaign.trial_app import _spec_from_config
from campaign.worker import build_trial, run_built_trial
from controllers.qp import solve_hinge_qp

#: (overrides, trial index) of each trial captured: trial 6 of issue 39 holds 84.9 N.
TRIALS = ((("world.n_objects=80", "task.f_threshold=5", "controller=dynamic_mpc",
            "campaign.seed=4711"), 6),)
PER_TRIAL = 6
FIELDS = ("P", "c", "A", "lo", "hi", "H", "b", "w", "u_max")


def capture(overrides: tuple[str, ...], index: int, stop_after: int) -> list[dict]:
    """Run one trial; the first ``stop_after`` ticks whose hard QP fails, as dicts."""
    with initialize_config_module(config_module="conf", version_base="1.3"):
        cfg = compose("config", overrides=list(overrides))
    spec = _spec_from_config(cfg, index)
    arm, layout, ctrl = build_trial(spec)
    found: list[dict] = []

    def probe(k, obs, cmd, scene) -> None:
        b = ctrl.build(obs)
        if solve_hinge_qp(b.qp, True, ctrl.solver).solved or len(found) >= stop_after:
            return
        c = obs.contacts
        found.append({"tick": k, "q": obs.q, "qdot": obs.qdot, "q_eq": obs.q_eq,
                      "x_ee": obs.x_ee, "goal": obs.goal, "link": c.link, "point": c.point,
                      "normal": c.normal, "force": c.force,
                      "f_threshold": spec.task.f_threshold,
                      **{f: getattr(b.qp, f) for f in FIELDS}})

    run_built_trial(spec, arm, layout, ctrl, probe=probe)
    return found


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).with_name("failing_qps.npz")))
    args = ap.parse_args()
    register_configs()
    out: dict[str, np.ndarray] = {}
    n = 0
    for overrides, index in TRIALS:
        caps = capture(overrides, index, stop_after=400)
        pick = np.unique(np.linspace(0, len(caps) - 1, PER_TRIAL).round().astype(int))
        for i in pick:
            for key, value in caps[i].items():
                out[f"{n}/{key}"] = np.asarray(value)
            n += 1
        print(f"{' '.join(overrides)} trial.index={index}: {len(caps)} failing ticks seen, "
              f"kept {pick.size}")
    np.savez_compressed(args.out, n=np.array(n), **out)
    print(f"{n} QPs -> {args.out}")


if __name__ == "__main__":
    main()
