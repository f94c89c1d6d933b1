"""Structured configs of the campaign app, registered with Hydra's ConfigStore.

:class:`ExperimentConf` holds the nodes every app that runs trials shares (``executor``,
``world``, ``task``, ``controller``); the campaign's :class:`Config` and the tuner's
:class:`campaign.tune.config.TuneConfig` extend it, and :func:`check_executor` and
:func:`check_folder_name` are the checks they share.

The ``world`` and ``task`` nodes are the testbed's own dataclasses
(:class:`worlds.params.WorldParams`, :class:`worlds.params.TaskParams`), so a typo or a
wrong type in any knob fails when Hydra composes the config, naming the key.

Controller parameters have one home, each controller's parameter dataclass
(:data:`controllers.registry.CONTROLLERS`): :func:`register_controller_schemas` stores its
fields and defaults as the ``controller`` group's ``<kind>_schema``, which every
``conf/controller/*.yaml`` lists first, so the YAML holds only what differs from the
dataclass's defaults (and the ``${world.arm.Kp}`` links) and the composed
``controller.params`` holds every field. Types and ranges are checked by the dataclass
itself (:func:`clutterbench.params.check_fields`, when
:func:`controllers.registry.make_params` builds it) before any trial runs.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from clutterbench.errors import ConfigError
from clutterbench.keys import check_known_keys
from controllers.registry import SCHEMAS
from worlds.params import TaskParams, WorldParams
from worlds.registry import WORLD_KINDS

__all__ = ["CampaignConf", "StoreConf", "ExecutorConf", "ControllerConf", "FaultConf",
           "ExperimentConf", "Config", "register_configs", "register_group_schemas",
           "register_arm_schemas", "register_controller_schemas", "check_campaign",
           "check_controller_selected", "check_executor", "check_folder_name",
           "check_known_keys"]


@dataclass
class FaultConf:
    """Deliberate faults, to test that a campaign survives them (leave empty otherwise).

    ``raise_at``: trial indices whose trial raises an exception (recorded as an error row).
    ``kill_at``: trial indices whose worker process kills itself with SIGKILL, every attempt.
    """

    raise_at: list[int] = field(default_factory=list)
    kill_at: list[int] = field(default_factory=list)


@dataclass
class CampaignConf:
    """What to run.

    ``name``: label stored with every trial and default dataset folder name.
    ``seed``: campaign seed; layouts derive from (seed, n_objects, trial index).
    ``n_trials``: trials per cell. ``first_trial``: index of the first of them.
    ``retry_errors``: run again the trials whose stored row is an error.
    ``progress``: show a progress bar.
    """

    name: str = "default"
    seed: int = 0
    n_trials: int = 4
    first_trial: int = 0
    retry_errors: bool = False
    progress: bool = True
    faults: FaultConf = field(default_factory=FaultConf)


@dataclass
class StoreConf:
    """Where results go: ``path`` (relative paths are from the directory the command was
    started in); a batch is written every ``flush_every`` trials or ``flush_seconds``;
    ``trajectories`` also keeps every trial's per-tick state (the ``trajectories`` table,
    docs/dataset.md: about 115 bytes per control tick, 0.47 GB per 1 000 trials of the
    default campaign)."""

    path: str = "results/${campaign.name}"
    flush_every: int = 10
    flush_seconds: float = 10.0
    trajectories: bool = False


@dataclass
class ExecutorConf:
    """How trials are executed.

    ``kind``: ``local`` (joblib's process pool) or ``dask`` (dask.distributed).
    ``n_jobs``: worker processes for ``local``, and for a local Dask cluster; -1 = all cores.
    ``address``: Dask scheduler address (``tcp://host:8786``); empty starts a local cluster.
    """

    kind: str = "local"
    n_jobs: int = 2
    address: str | None = None


@dataclass
class ControllerConf:
    """A controller: ``name`` labels it in the dataset; ``kind`` picks the implementation
    (defaults to ``name``); ``params`` its parameters.

    A ``conf/controller/*.yaml`` lists its kind's ``<kind>_schema`` first
    (:func:`register_controller_schemas`), which gives ``params`` every field of the
    controller's parameter dataclass with its default; without it (a config written
    before), ``params`` is a free dict of overrides. Either way
    :func:`controllers.registry.make_params` checks them (:meth:`param_values` gives them
    as a dict).
    """

    name: str = MISSING
    kind: str | None = None
    params: dict[str, Any] = field(default_factory=dict)

    def param_values(self) -> dict[str, Any]:
        """``params`` as a dict: the fields of the schema instance that
        ``OmegaConf.to_object`` made of a schema node, or the free dict's items."""
        p = self.params
        if dataclasses.is_dataclass(p) and not isinstance(p, type):
            return {f.name: getattr(p, f.name) for f in dataclasses.fields(p)}
        return dict(p or {})


@dataclass
class ExperimentConf:
    """The nodes of every app that runs trials: how they are executed, the world and task
    they run in, and the controller."""

    executor: ExecutorConf = field(default_factory=ExecutorConf)
    world: WorldParams = field(default_factory=WorldParams.schema)
    task: TaskParams = field(default_factory=TaskParams)
    controller: ControllerConf = field(default_factory=ControllerConf)


@dataclass
class Config(ExperimentConf):
    """``clutter-campaign``'s config (``conf/config.yaml``): the shared nodes, what to run
    and where the results go."""

    campaign: CampaignConf = field(default_factory=CampaignConf)
    store: StoreConf = field(default_factory=StoreConf)


def register_configs() -> None:
    """Register the schemas; ``conf/config.yaml`` lists ``clutterbench_schema`` first."""
    cs = ConfigStore.instance()
    cs.store(name="clutterbench_schema", node=Config)
    register_group_schemas(cs)


def register_group_schemas(cs: ConfigStore) -> None:
    """The schemas of the ``arm`` and ``controller`` groups, which every app that runs
    trials shares (:func:`register_arm_schemas`, :func:`register_controller_schemas`)."""
    register_arm_schemas(cs)
    register_controller_schemas(cs)


def register_arm_schemas(cs: ConfigStore) -> None:
    """The arm schemas, one per world kind (:data:`worlds.registry.WORLD_KINDS`), as
    ``schema/arm/<kind>`` at ``world.arm``: each ``conf/arm/*.yaml`` lists its kind's first
    (``defaults: [/schema/arm/spatial, _self_]``) and names its ``kind``, so every arm is
    type-checked as it is composed. They live in a group of their own so that the ``arm``
    group offers arms only (``arm=<TAB>``, and the options a wrong name is told)."""
    for name, kind in WORLD_KINDS.items():
        cs.store(group="schema/arm", name=name, node=kind.schema, package="world.arm")


def register_controller_schemas(cs: ConfigStore) -> None:
    """The ``controller`` group's schemas, one per controller kind: ``<kind>_schema`` is the
    schema made from the kind's parameter dataclass (:data:`controllers.registry.SCHEMAS`:
    its fields and defaults) at ``controller.params``. Each ``conf/controller/*.yaml`` lists
    its kind's first (``defaults: [dynamic_mpc_schema, _self_]``), so its ``params`` hold
    only what differs from the dataclass's defaults, while the composed config (``--cfg
    job``, ``--help``) shows every parameter with its value. A key the dataclass does not
    have is refused as the config is composed (in a YAML) or by :func:`check_known_keys`
    (``+controller.params.<key>``); values are the dataclass's own check."""
    for kind, schema in SCHEMAS.items():
        cs.store(group="controller", name=f"{kind}_schema", node=schema,
                 package="controller.params")


def check_controller_selected(cfg: Any) -> None:
    """Refuse a config whose ``controller`` names no controller config: ``controller.name``
    unset, as when a ``<kind>_schema`` of the group (which only gives ``params``) is chosen
    as ``controller=dynamic_mpc_schema``.

    Raises:
        ConfigError: ``controller.name``.
    """
    node = cfg.controller if isinstance(cfg, DictConfig) else None
    if isinstance(node, DictConfig) and OmegaConf.is_missing(node, "name"):
        raise ConfigError("controller.name", "???", "not set: choose a controller config, "
                          "e.g. controller=dynamic_mpc (a <kind>_schema is only the parameter "
                          "schema the configs are composed over)")


def check_folder_name(key: str, name: str) -> None:
    """A name used as one folder of a path (``results/<name>``); raises ConfigError naming
    ``key`` for an empty name, '.' or '..' (``results/..`` would be the current folder) or a
    name holding a path separator."""
    if not name or name in (".", "..") or any(c in name for c in "/\\\0"):
        raise ConfigError(key, name, "must be a non-empty folder name (no '/', not '.' or '..')")


def check_executor(executor: ExecutorConf) -> None:
    """Values of ``executor.*`` Hydra's types cannot check; raises ConfigError naming the key."""
    if executor.kind not in ("local", "dask"):
        raise ConfigError("executor.kind", executor.kind, "choose 'local' or 'dask'")
    if executor.n_jobs == 0 or executor.n_jobs < -1:
        raise ConfigError("executor.n_jobs", executor.n_jobs, "must be ≥ 1, or -1 for all")


def check_campaign(campaign: CampaignConf, store: StoreConf, executor: ExecutorConf) -> None:
    """Values Hydra's types cannot check; raises ConfigError naming the key."""
    if campaign.n_trials < 1:
        raise ConfigError("campaign.n_trials", campaign.n_trials, "must be at least 1")
    if campaign.first_trial < 0:
        raise ConfigError("campaign.first_trial", campaign.first_trial, "must be ≥ 0")
    check_folder_name("campaign.name", campaign.name)
    if store.flush_every < 1:
        raise ConfigError("store.flush_every", store.flush_every, "must be at least 1")
    if not (math.isfinite(store.flush_seconds) and store.flush_seconds >= 0):
        raise ConfigError("store.flush_seconds", store.flush_seconds,
                          "must be a finite number of seconds ≥ 0")
    check_executor(executor)
