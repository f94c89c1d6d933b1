"""Structured configs of ``clutter-tune`` (``conf/tune.yaml``), registered with Hydra.

Every knob of the tuner is typed here (the nodes it shares with the campaign through
:class:`campaign.config.ExperimentConf`), so a typo or a wrong type fails when Hydra composes
the config, naming the key. Values Hydra's types cannot check (ranges, budgets, the
training set) are checked by :func:`check_tune` and the search space by
:class:`campaign.tune.space.SearchSpace`, both raising
:class:`~clutterbench.errors.ConfigError` naming the key before any trial runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from campaign.config import (
    ExperimentConf,
    check_executor,
    check_folder_name,
    register_group_schemas,
)
from campaign.tune.schedule import OriginalSchedule
from clutterbench.errors import ConfigError

#: The annealers ``anneal.method`` selects.
ANNEAL_METHODS = ("dual_annealing", "original")

__all__ = ["ANNEAL_METHODS", "ParamRange", "EnvGroup", "TrainingConf", "ValidationConf",
           "CostConf", "AnnealConf", "OutputConf", "TuneRunConf", "TuneConfig",
           "register_tune_configs", "check_tune"]


@dataclass
class ParamRange:
    """One searched parameter: its range [lo, hi], its scale and its starting value.

    ``log``: search log(value) uniformly instead of value (needs lo > 0).
    ``x0``: starting value; ``null`` takes the base controller's value.
    """

    lo: float = MISSING
    hi: float = MISSING
    log: bool = False
    x0: float | None = None


@dataclass
class EnvGroup:
    """``environments`` training layouts with ``n_objects`` obstacles each.

    ``n_objects``: the planar world's obstacle count for these layouts; ``null`` (and
    always in a 3-D world, whose obstacles ``world.space`` sets) keeps the world's own.
    """

    environments: int = MISSING
    n_objects: int | None = None

    def count(self) -> int:
        """``n_objects``, once the tuner has filled it (``campaign.tune.app.resolve_groups``)."""
        if self.n_objects is None:
            raise ValueError("an environment group's n_objects is unresolved")
        return self.n_objects


@dataclass
class TrainingConf:
    """The environments every cost evaluation runs (paper §6: 5 × 20 + 10 × 80 objects,
    at 5 N and 15 N: 30 trials).

    ``seed``: training seed; layouts are hashed in the ``tune/`` namespace, so they never
    coincide with an evaluation campaign's layouts (``layout/`` namespace).
    ``also_used_at``: further force thresholds the tuned parameters are meant for (the
    evaluation's 25 N); Δt_impact = a + b·f_thr must stay positive over the whole search box
    at these and at the training thresholds.
    """

    seed: int = 0
    groups: list[EnvGroup] = field(default_factory=lambda: [
        EnvGroup(environments=5, n_objects=20), EnvGroup(environments=10, n_objects=80)])
    thresholds: list[float] = field(default_factory=lambda: [5.0, 15.0])
    also_used_at: list[float] = field(default_factory=lambda: [25.0])


@dataclass
class ValidationConf:
    """The held-out environments that pick the tuned point (not the training cost alone).

    After the annealing, the ``candidates`` evaluations of lowest training cost, the
    Pareto front and the start x0 are each run on these environments (layouts hashed in
    the ``tune/`` namespace with ``seed``, which must differ from ``training.seed``; no
    evaluation campaign's layout), at ``thresholds`` (the evaluation's 25 N included);
    the lowest validation cost is the tuned point. ``candidates: 0`` skips the validation
    and takes the lowest training cost.
    """

    seed: int = 1
    groups: list[EnvGroup] = field(default_factory=lambda: [
        EnvGroup(environments=5, n_objects=20), EnvGroup(environments=10, n_objects=80)])
    thresholds: list[float] = field(default_factory=lambda: [5.0, 15.0, 25.0])
    candidates: int = 5


@dataclass
class CostConf:
    """Per-trial cost (docs/design.md §3): ``time``·duration [1/s] + ``force_sample``·#(samples ≥
    f_thr) + ``max_force``·max(0, f_max − f_thr) [1/N] + ``failure`` if the goal was not
    reached. A trial that raised counts as a failure lasting the whole timeout."""

    time: float = 10.0
    force_sample: float = 0.1
    max_force: float = 100.0
    failure: float = 25000.0


@dataclass
class AnnealConf:
    """The annealer over the unit cube: ``method`` ``dual_annealing`` (scipy, local search
    off) or ``original`` (the lab's schedule, :mod:`campaign.tune.schedule`).

    ``seed``: annealer seed; with the same seed a rerun proposes the same points.
    ``maxfun``: dual_annealing's evaluation budget (calls of the cost; replayed ones count).
    ``initial_temp``, ``visit``, ``accept``, ``restart_temp_ratio``: dual_annealing's.
    ``energy_scale``: the annealer minimises cost / energy_scale; ``null`` uses the cost of
    the starting point, which makes ``initial_temp`` mean the same for any training set.
    ``cycles``, ``moves``, ``p_start``, ``p_end``, ``step``: the original schedule's
    (docs/design.md §3: 15 × 15, acceptance 0.2 → 1e-5, moves of ±20 % of each range); its
    budget is 1 + cycles · moves evaluations.
    """

    method: str = "dual_annealing"
    seed: int = 0
    maxfun: int = 100
    initial_temp: float = 0.15
    visit: float = 2.62
    accept: float = -5.0
    restart_temp_ratio: float = 2e-5
    energy_scale: float | None = None
    cycles: int = 15
    moves: int = 15
    p_start: float = 0.2
    p_end: float = 1e-5
    step: float = 0.2

    def schedule(self) -> OriginalSchedule:
        """The original schedule's constants."""
        return OriginalSchedule(self.cycles, self.moves, self.p_start, self.p_end, self.step)


@dataclass
class OutputConf:
    """Where results go (relative paths are from the directory the command was started in).

    ``path``: evaluation log, Pareto table and picture, copy of the tuned config.
    ``tuned_config``: the tuned controller config to write; ``null`` writes
    ``<path>/conf/controller/<tuned_name>.yaml``, which ``clutter-campaign
    --config-dir=<path>/conf controller=<tuned_name>`` selects (never into the package:
    a run's output is not the package's input). ``success_tolerance``: the Pareto front compares
    evaluations whose success count is within this many trials of the best.
    """

    path: str = "results/tune/${tune.name}"
    tuned_config: str | None = None
    tuned_name: str = "dynamic_mpc_tuned"
    success_tolerance: int = 2


@dataclass
class TuneRunConf:
    """``name``: label of the tuning run and default output folder name.
    ``progress``: print one line per evaluation."""

    name: str = "default"
    progress: bool = True


@dataclass
class TuneConfig(ExperimentConf):
    """``clutter-tune``'s config: the nodes it shares with the campaign (``executor``,
    ``world``, ``task``, the base ``controller``) and the tuner's own."""

    tune: TuneRunConf = field(default_factory=TuneRunConf)
    space: dict[str, ParamRange | None] = field(default_factory=dict)  # null: not searched
    training: TrainingConf = field(default_factory=TrainingConf)
    validation: ValidationConf = field(default_factory=ValidationConf)
    cost: CostConf = field(default_factory=CostConf)
    anneal: AnnealConf = field(default_factory=AnnealConf)
    output: OutputConf = field(default_factory=OutputConf)


def register_tune_configs() -> None:
    """Register the schemas; ``conf/tune.yaml`` lists ``tune_schema`` first."""
    cs = ConfigStore.instance()
    cs.store(name="tune_schema", node=TuneConfig)
    register_group_schemas(cs)


def _finite(key: str, value: float, lo: float = -math.inf, *, strict: bool = False) -> None:
    bad = not math.isfinite(value) or (value <= lo if strict else value < lo)
    if bad:
        raise ConfigError(key, value, f"must be a finite number {'>' if strict else '≥'} {lo}")


def _check_groups(key: str, groups: list[EnvGroup]) -> None:
    """A non-empty list of groups, each of ≥ 0 objects and ≥ 1 environment."""
    if not groups:
        raise ConfigError(key, [], "needs at least one group of environments")
    for i, g in enumerate(groups):
        if g.n_objects is not None and g.n_objects < 0:
            raise ConfigError(f"{key}.{i}.n_objects", g.n_objects, "must be ≥ 0")
        if g.environments < 1:
            raise ConfigError(f"{key}.{i}.environments", g.environments, "must be at least 1")


def _check_thresholds(key: str, values: list[float], max_force: float) -> None:
    """Positive finite force thresholds below the task's force limit."""
    for f in values:
        _finite(key, f, 0.0, strict=True)
        if f >= max_force:
            raise ConfigError(key, f, f"must be below task.max_force={max_force}")


def check_tune(cfg: TuneConfig) -> None:
    """Values Hydra's types cannot check; raises ConfigError naming the key."""
    check_folder_name("tune.name", cfg.tune.name)
    _check_groups("training.groups", cfg.training.groups)
    if not cfg.training.thresholds:
        raise ConfigError("training.thresholds", [], "needs at least one force threshold")
    for key in ("thresholds", "also_used_at"):
        _check_thresholds(f"training.{key}", getattr(cfg.training, key), cfg.task.max_force)
    v = cfg.validation
    if v.candidates < 0:
        raise ConfigError("validation.candidates", v.candidates, "must be ≥ 0 (0: no validation)")
    if v.candidates:
        if v.seed == cfg.training.seed:
            raise ConfigError("validation.seed", v.seed,
                              f"must differ from training.seed={cfg.training.seed}: the "
                              "validation environments would be the training ones")
        _check_groups("validation.groups", v.groups)
        if not v.thresholds:
            raise ConfigError("validation.thresholds", [], "needs at least one force threshold")
        _check_thresholds("validation.thresholds", v.thresholds, cfg.task.max_force)
    for key in ("time", "force_sample", "max_force", "failure"):
        _finite(f"cost.{key}", getattr(cfg.cost, key), 0.0)
    a = cfg.anneal
    if a.method not in ANNEAL_METHODS:
        raise ConfigError("anneal.method", a.method, f"one of {', '.join(ANNEAL_METHODS)}")
    a.schedule().check()
    if a.maxfun < 1:
        raise ConfigError("anneal.maxfun", a.maxfun, "must be at least 1")
    _finite("anneal.initial_temp", a.initial_temp, 0.01)  # dual_annealing's own range
    if not 1.0 < a.visit <= 3.0:
        raise ConfigError("anneal.visit", a.visit, "must be in (1, 3]")
    if not -1e4 < a.accept <= -5.0:
        raise ConfigError("anneal.accept", a.accept, "must be in (-1e4, -5]")
    if not 0.0 < a.restart_temp_ratio < 1.0:
        raise ConfigError("anneal.restart_temp_ratio", a.restart_temp_ratio,
                          "must be in (0, 1)")
    if a.energy_scale is not None:
        _finite("anneal.energy_scale", a.energy_scale, 0.0, strict=True)
    if cfg.output.success_tolerance < 0:
        raise ConfigError("output.success_tolerance", cfg.output.success_tolerance,
                          "must be ≥ 0")
    if not cfg.output.tuned_name or "/" in cfg.output.tuned_name:
        raise ConfigError("output.tuned_name", cfg.output.tuned_name,
                          "must be a config name (no '/')")
    check_executor(cfg.executor)
    if (cfg.controller.kind or cfg.controller.name) != "dynamic_mpc":
        raise ConfigError("controller", cfg.controller.name,
                          "the tuner tunes dynamic MPC: use controller=dynamic_mpc (or a "
                          "config of kind dynamic_mpc) as the base")
