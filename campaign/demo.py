"""``clutter-trial`` (also ``python -m campaign.demo``): run one trial, print its outcome,
write a picture.

The smallest end-to-end check of an installation::

    clutter-trial --objects 20 --seed 3 --controller naive --out trial.png

An app, so it lives here with the others: it composes a testbed world (``worlds/``) with a
controller from the registry (``controllers/``), which the testbed itself never imports.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from clutterbench.entry import CommandParser, exit_on_error
from clutterbench.errors import ConfigError
from controllers.registry import make_controller
from worlds.clutter import make_layout
from worlds.params import TaskParams, WorldParams
from worlds.picture import save_trial_picture
from worlds.taxels import TaxelSkin
from worlds.trial import run_trial


def _check_args(args: argparse.Namespace) -> None:
    """What would otherwise fail after the whole trial, or deep inside numpy."""
    if not 0 <= args.seed < 2**63:
        raise ConfigError("--seed", args.seed, "must be a whole number in [0, 2**63)")
    out = Path(args.out)
    folder = out.parent if str(out.parent) else Path(".")
    probe = folder
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError("--out", args.out, f"{probe} is a file, not a folder")
    if out.is_dir():
        raise ConfigError("--out", args.out, "is a folder; give a .png file name")
    if not os.access(probe, os.W_OK):
        raise ConfigError("--out", args.out, f"{probe} is not writable")


def _world(arm: str, n_objects: int) -> WorldParams:
    """The world of ``arm`` (an option of the ``arm`` config group), composed and checked
    as the campaign composes it."""
    from hydra import compose, initialize_config_module
    from hydra.errors import HydraException
    from omegaconf import OmegaConf

    from campaign.config import register_configs

    register_configs()
    try:
        with initialize_config_module(config_module="conf", version_base="1.3"):
            cfg = compose("config", overrides=[f"arm={arm}", f"world.n_objects={n_objects}"])
    except HydraException as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ConfigError("--arm", arm, f"not an arm of conf/arm ({first})") from None
    world = OmegaConf.to_object(cfg.world)
    assert isinstance(world, WorldParams)
    return world


def _spatial(args: argparse.Namespace, world: WorldParams, task: TaskParams) -> int:
    """One trial of a spatial arm in its 3-D world, and its two projections."""
    from worlds.foliage import make_space_layout
    from worlds.picture3d import save_spatial_picture
    from worlds.spatial_scene import SpatialScene
    from worlds.spatial_trial import run_spatial_trial

    task = TaskParams(f_threshold=args.threshold, success_radius=0.04, timeout=20.0)
    with exit_on_error("clutter-trial"):
        _check_args(args)
        arm = world.validate_spatial()
        task.validate()
        layout = make_space_layout(world.space, arm, args.seed)
        controller = make_controller(args.controller, {}, arm, task.f_threshold,
                                     world.control_dt)
    scene = SpatialScene.build_world(world, arm, layout)
    rec = run_spatial_trial(world, task, layout, controller, arm=arm, log=True, scene=scene)
    print(f"{args.controller} | {args.arm} | {world.obstacle_count} trunks and leaves | seed "
          f"{args.seed} | {rec.outcome} in {rec.duration:.2f} s | max force {rec.max_force:.1f} N"
          f" (ground truth {rec.max_force_truth:.1f} N) | {rec.force_samples.size} force "
          f"samples | real-time factor {rec.duration / rec.wall_time:.1f}×")
    # The picture asks the scene's client what it holds at the trial's end.
    out = save_spatial_picture(args.out, scene.cid, scene.arm_id, arm, layout.goal, rec,
                               task.success_radius,
                               title=f"{args.controller} | {args.arm} | seed {args.seed} | "
                                     f"f_thr {args.threshold:g} N")
    print(f"picture: {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = CommandParser(
        prog="clutter-trial",
        description="Run one trial, print its outcome and write a picture of it: the planar "
                    "arm among --objects obstacles, or a spatial arm (--arm darci) in its 3-D "
                    "world. Example: clutter-trial --objects 20 --seed 3 --controller naive "
                    "--out trial.png")
    ap.add_argument("--objects", type=int, default=20, help="number of obstacles")
    ap.add_argument("--seed", type=int, default=0, help="layout and goal seed")
    ap.add_argument("--threshold", type=float, default=5.0, help="force threshold [N]")
    ap.add_argument("--controller", default="naive", help="controller name")
    ap.add_argument("--out", default="trial.png", help="PNG to write")
    ap.add_argument("--arm", default="planar3",
                    help="arm (conf/arm/NAME.yaml): planar3, or a spatial arm (darci) in its "
                         "3-D world, reaching under the paper's §7.3 rules (4 cm, 20 s; "
                         "--objects is then unused)")
    args = ap.parse_args(argv)

    task = TaskParams(f_threshold=args.threshold)
    with exit_on_error("clutter-trial"):
        world = _world(args.arm, args.objects)
    if world.spatial:
        return _spatial(args, world, task)
    with exit_on_error("clutter-trial"):
        _check_args(args)
        arm = world.validate()
        task.validate()
        layout = make_layout(world, arm, args.seed)
        controller = make_controller(args.controller, {}, arm, task.f_threshold,
                                     world.control_dt)
    rec = run_trial(world, task, layout, controller, arm=arm, log=True)
    print(
        f"{args.controller} | {args.objects} objects | seed {args.seed} | "
        f"{rec.outcome} in {rec.duration:.2f} s | max force {rec.max_force:.1f} N | "
        f"{rec.force_samples.size} force samples | {rec.solver_failures} solver failures | "
        f"real-time factor {rec.duration / rec.wall_time:.0f}×"
    )
    out = save_trial_picture(args.out, arm, layout, rec, q0=world.arm.q0,
                             skin=TaxelSkin.build(arm, world.taxel_spacing))
    print(f"picture: {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
