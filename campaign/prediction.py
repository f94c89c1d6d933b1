"""The paper's §5 experiment (``clutter-prediction``): how well dynamic MPC's linear model
predicts the arm.

Random start configurations × random goals, each reached once in free space and once among
one set of fixed objects (the paper: 10 × 5, 20 objects). Each reach is an ordinary trial
(:func:`worlds.planar.trial.run_trial`: its ending rules, with the timeout set to ``max_ticks``)
from the start configuration; the objects come from the clutter sampler
(:func:`worlds.planar.clutter.sample_obstacles`, clear of every start pose and every goal). At
every ``every``-th control tick the controller solves as usual; then the *whole* planned
sequence of equilibrium angles is played open loop over the horizon, the actual joint
angles are recorded beside the predicted ones, and the state is restored before only the
first step is applied (§5.1). The rows go into the store's ``prediction`` table
(``docs/dataset.md``), where ``clutter-report`` finds them::

    clutter-prediction store.path=results/paper prediction.every=10
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

import hydra
import numpy as np
import pandas as pd
from hydra.core.config_store import ConfigStore
from hydra.utils import to_absolute_path
from omegaconf import MISSING, DictConfig, OmegaConf
from tqdm.auto import tqdm

from campaign.store import ResultStore
from clutterbench import dataset
from clutterbench.dataset import PredictionRow
from clutterbench.entry import exit_on_error, refuse_old_flags, run_hydra_app
from clutterbench.errors import ConfigError, PlacementError
from clutterbench.keys import check_known_keys
from clutterbench.params import check_fields, param
from controllers.base import Command, Observation
from controllers.dynamic_mpc import DynamicMPC
from controllers.registry import make_controller
from worlds.params import TaskParams, WorldParams
from worlds.planar.arm import PlanarArm
from worlds.planar.clutter import Layout, sample_goal, sample_obstacles, segment_distances
from worlds.planar.scene import Scene
from worlds.planar.trial import run_trial
from worlds.registry import require

__all__ = ["PredictionSetup", "sample_starts", "sample_setup", "predict_one",
           "run_experiment", "summarise", "main"]

SETTINGS = ("free", "contact")


@dataclass
class PredictionSetup:
    """The experiment's parameters (stored in the part's provenance metadata).

    Attributes:
        n_starts, n_goals: random start configurations and goals (paper: 10 and 5).
        n_objects: fixed objects of the ``contact`` setting (paper: 20).
        seed: seed of the starts, goals and objects.
        every: check the prediction every n-th control tick.
        max_ticks: length of a reach at most [control ticks].
        f_threshold: dynamic MPC's force threshold [N].
    """

    n_starts: int = param(10, lo=1, kind=int)
    n_goals: int = param(5, lo=1, kind=int)
    n_objects: int = param(20, lo=0, kind=int)
    seed: int = 0
    every: int = param(5, lo=1, kind=int)
    max_ticks: int = param(800, lo=1, kind=int)
    f_threshold: float = 5.0

    def check(self) -> None:
        """Raise ConfigError naming the first bad value (:mod:`clutterbench.params`)."""
        check_fields(self, "prediction")


def sample_starts(rng: np.random.Generator, world: WorldParams, arm: PlanarArm,
                  n_starts: int) -> np.ndarray:
    """Start configurations uniform within the joint limits whose forearm does not fold
    back through the upper arm or torso, shape (n_starts, m) [rad].

    Raises:
        PlacementError: when ``world.max_placement_draws`` draws did not yield them.
    """
    starts: list[np.ndarray] = []
    draws = 0
    while len(starts) < n_starts:
        if draws >= world.max_placement_draws:
            raise PlacementError("world.arm.q_max_deg", list(world.arm.q_max_deg), draws,
                                 f"found only {len(starts)} unfolded start configurations "
                                 "within the joint limits")
        draws += 1
        q = rng.uniform(arm.q_min, arm.q_max)
        P = arm.joint_positions(q)
        if segment_distances(P[-1][None], P[:2], P[1:3]).min() > 2 * arm.radius:
            starts.append(q)
    return np.array(starts).reshape(n_starts, arm.m)


def sample_setup(rng: np.random.Generator, world: WorldParams, arm: PlanarArm,
                 n_starts: int, n_goals: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start configurations (n_starts, m) [rad], goals (n_goals, 2) [m] and one set of
    obstacle centres (n_objects, 2) [m] clear of every start pose and every goal."""
    starts = sample_starts(rng, world, arm, n_starts)
    goals = np.array([sample_goal(rng, world) for _ in range(n_goals)]).reshape(n_goals, 2)
    centers = sample_obstacles(rng, world, arm, goals, starts)
    return starts, goals, centers


def predict_one(world: WorldParams, task: TaskParams, arm: PlanarArm, layout: Layout,
                q_start: np.ndarray, controller: DynamicMPC, *, every: int,
                setting: str, start: int, goal: int) -> list[PredictionRow]:
    """One reach (a trial from ``q_start``) with an open-loop check of the prediction every
    ``every``-th tick: one row per check, horizon step and joint; ``setting``, ``start``
    and ``goal`` label the rows."""
    rows: list[PredictionRow] = []

    def check(tick: int, obs: Observation, cmd: Command, scene: Scene) -> None:
        if tick % every or not cmd.solved:
            return
        pred = controller.last_prediction
        if pred is None:
            return
        actual = scene.look_ahead(pred.q_eq, world.substeps)  # (H, m) [rad]
        for k in range(len(pred.q)):
            for j in range(arm.m):
                predicted = float(pred.q[k, j] - obs.q[j])
                moved = float(actual[k, j] - obs.q[j])
                rows.append(PredictionRow(
                    setting=setting, start=start, goal=goal, tick=tick,
                    contacts=len(obs.contacts), horizon_step=k + 1, joint=j,
                    predicted_change=predicted, actual_change=moved,
                    error=abs(predicted - moved)))

    run_trial(world, task, layout, controller, arm=arm, q_start=q_start, probe=check)
    return rows


def _existing(store: Path) -> list[Path]:
    return dataset.list_parts(store, dataset.PREDICTION)


def check_store(store: Path) -> None:
    """Refuse, before any reach, a ``store.path`` that cannot take the table: missing, a
    file, not a campaign's store (no ``trials/``: the report reads the table beside a
    campaign's trials) or not writable.

    Raises:
        ConfigError: naming ``store.path`` and what is wrong with it.
    """
    if not store.exists():
        raise ConfigError("store.path", str(store), "no such folder; pass a campaign's store "
                          "(it holds trials/)")
    if not store.is_dir():
        raise ConfigError("store.path", str(store), "is a file, not a folder; pass a "
                          "campaign's store (it holds trials/)")
    if not (store / dataset.TRIALS).is_dir():
        raise ConfigError("store.path", str(store), f"holds no {dataset.TRIALS}/: not a "
                          "campaign's store, whose report would read the table beside its "
                          "trials")
    ResultStore(store).check_writable()


def run_experiment(store: str | Path, setup: PredictionSetup | None = None, *,
                   replace: bool = False, progress: bool = True) -> pd.DataFrame:
    """Run both settings and write the prediction table into the store; returns it.

    Raises:
        ConfigError: ``store.path`` when it is no campaign's writable store
            (:func:`check_store`) or already holds a prediction table and ``replace`` is
            off (two experiments' rows would be pooled by the report), or a bad setup.
    """
    setup = setup or PredictionSetup()
    setup.check()
    store = Path(store)
    check_store(store)
    old = _existing(store)
    if old and not replace:
        raise ConfigError("store.path", str(store), f"already holds a prediction table "
                          f"({', '.join(p.name for p in old)}); pass replace=true to replace "
                          "it")
    world = WorldParams(n_objects=setup.n_objects)
    arm = require(world, PROG).validate(world)
    task = TaskParams(f_threshold=setup.f_threshold,
                      timeout=setup.max_ticks * world.control_dt)
    task.validate()
    starts, goals, centers = sample_setup(np.random.default_rng(setup.seed), world, arm,
                                          setup.n_starts, setup.n_goals)
    runs = [(s, g, setting) for setting in SETTINGS
            for s in range(setup.n_starts) for g in range(setup.n_goals)]
    rows: list[PredictionRow] = []
    for s, g, setting in tqdm(runs, desc="prediction accuracy", unit="reach",
                              disable=not progress):
        obst = centers if setting == "contact" else np.zeros((0, 2))
        layout = Layout(centers=obst, radius=world.obstacle_radius, goal=goals[g])
        ctrl = make_controller("dynamic_mpc", None, arm, task.f_threshold, world.control_dt)
        if not isinstance(ctrl, DynamicMPC):  # only it exposes its prediction
            raise TypeError(f"the registry's dynamic_mpc is a {type(ctrl).__name__}")
        rows += predict_one(world, task, arm, layout, starts[s], ctrl, every=setup.every,
                            setting=setting, start=s, goal=g)
    writer = dataset.PartWriter(store, {"config": {"experiment": "prediction",
                                                   **asdict(setup)}})
    part = writer.write(dataset.PREDICTION, rows)
    for p in old:  # replaced only once the new table is in place
        p.unlink(missing_ok=True)
    return dataset.read_part(part).to_pandas()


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


@dataclass
class _PredictionStore:
    path: str = MISSING  # the store.path to write into


@dataclass
class PredictionAppConfig:
    """``clutter-prediction``'s config (``conf/prediction.yaml``)."""

    store: _PredictionStore = field(default_factory=_PredictionStore)
    prediction: PredictionSetup = field(default_factory=PredictionSetup)
    replace: bool = False  # replace the store's prediction table if it has one


PROG = "clutter-prediction"

#: The flags of the command before it took Hydra overrides, and what replaced each.
OLD_FLAGS = {"--store": "store.path=DIR", "--starts": "prediction.n_starts=N",
             "--goals": "prediction.n_goals=N", "--objects": "prediction.n_objects=N",
             "--seed": "prediction.seed=S", "--every": "prediction.every=N",
             "--max-ticks": "prediction.max_ticks=N", "--replace": "replace=true"}

ConfigStore.instance().store(name="prediction_schema", node=PredictionAppConfig)


@hydra.main(version_base="1.3", config_path="pkg://conf", config_name="prediction")
def _app(cfg: DictConfig) -> None:
    with exit_on_error(PROG):
        check_known_keys(cfg)
        if OmegaConf.is_missing(cfg.store, "path"):
            raise ConfigError("store.path", "???", "required: clutter-prediction "
                              "store.path=<the store to write into>")
        setup: PredictionSetup = OmegaConf.to_object(cfg.prediction)  # type: ignore
        store = Path(to_absolute_path(str(cfg.store.path)))
        table = run_experiment(store, setup, replace=bool(cfg.replace))
    print(summarise(table).to_string(index=False, float_format=lambda x: f"{x:.5f}"))
    print(f"{PROG}: {len(table)} rows in {store / dataset.PREDICTION}")


def main() -> None:
    """Console-script entry point (``clutter-prediction``)."""
    refuse_old_flags(PROG, sys.argv[1:], OLD_FLAGS,
                     "clutter-prediction store.path=results/paper prediction.every=10")
    run_hydra_app(PROG, _app)


if __name__ == "__main__":
    main()
