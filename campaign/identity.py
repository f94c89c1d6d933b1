"""Every seed, hash and key of a trial, made here and only here, so none depends on run
order or worker count and none forgets the testbed.

- :func:`layout_seed` depends on the campaign seed, the clutter density and the layout
  index only: layout i is the same environment in every controller and threshold cell.
  :func:`training_seed` is the same in the tuner's own namespace (``tune/``), so training
  environments are never an evaluation campaign's trials.
- :func:`identity_json` is the canonical JSON of what a trial runs (world, task, controller
  parameters), stored with the trial and hashed into its key.
- :func:`trial_key` hashes a trial's full identity; every key also holds the dataset
  schema version (:data:`clutterbench.dataset.SCHEMA_VERSION`), the testbed revision
  (:data:`worlds.revision.TESTBED_REVISION`) and the controllers' revision
  (:data:`controllers.revision.CONTROLLER_REVISION`), so a changed parameter, schema,
  testbed or controller arithmetic is a new trial, never a silent mix.
- :func:`tuning_setting_key` and :func:`evaluation_key` do the same for the tuner's
  evaluations (which are many trials each).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Sequence
from typing import Any

from clutterbench.dataset import SCHEMA_VERSION
from controllers.revision import CONTROLLER_REVISION
from worlds.revision import TESTBED_REVISION

__all__ = ["CONTROLLER_REVISION", "SCHEMA_VERSION", "TESTBED_REVISION", "layout_seed",
           "training_seed", "canonical_json", "identity_json", "trial_key", "row_key",
           "older_row_key", "KEY_COLUMNS", "tuning_setting_key",
           "evaluation_key"]


def _hash(text: str, nbytes: int = 16) -> bytes:
    return hashlib.blake2b(text.encode(), digest_size=nbytes).digest()


def _seed(namespace: str, seed: int, n_objects: int, index: int) -> int:
    return int.from_bytes(_hash(f"{namespace}/{seed}/{n_objects}/{index}", 8), "big") >> 1


def layout_seed(campaign_seed: int, n_objects: int, layout_index: int) -> int:
    """A 63-bit seed for the obstacle layout (and uniform goal) of one campaign layout."""
    return _seed("layout", campaign_seed, n_objects, layout_index)


def training_seed(seed: int, n_objects: int, env: int) -> int:
    """A 63-bit layout seed of the tuner's training environment ``env`` at ``n_objects``."""
    return _seed("tune", seed, n_objects, env)


def canonical_json(obj: Any) -> str:
    """Deterministic JSON of dataclasses, dicts, lists and numbers (sorted keys)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        obj = dataclasses.asdict(obj)
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=float)


def identity_json(world: Any, task: Any, controller_params: dict[str, Any]) -> dict[str, str]:
    """The canonical JSON of what a trial runs: ``world`` (as
    :meth:`worlds.params.WorldParams.identity` gives it), ``task`` (a dataclass) and
    ``controller_params``; stored in the trial's row and part of its key.

    Controller parameters that are None are left out: None always means "not set" (an
    option that is off, a gain taken from the arm), so a parameter added later with the
    default None leaves every existing trial key as it was.
    """
    params = {k: v for k, v in controller_params.items() if v is not None}
    return {"world": canonical_json(world.identity()), "task": canonical_json(task),
            "controller_params": canonical_json(params)}


def _versioned(identity: dict[str, Any]) -> dict[str, Any]:
    return {"schema": SCHEMA_VERSION, "testbed_revision": TESTBED_REVISION,
            "controller_revision": CONTROLLER_REVISION, **identity}


def trial_key(identity: dict[str, Any]) -> str:
    """32 hex characters naming a trial: hash of its canonical identity, with the schema
    version, the testbed revision and the controllers' revision."""
    return _hash(canonical_json(_versioned(identity))).hex()


#: The trial-row columns a trial's key is hashed from (beside the versions).
KEY_COLUMNS = ("trial_index", "layout_seed", "goal_index", "controller", "controller_kind",
               "world_params", "task_params", "controller_params")


def _row_identity(row: dict[str, Any]) -> dict[str, Any]:
    ident = {k: row[k] for k in KEY_COLUMNS[:5]}
    return ident | {"world": row["world_params"], "task": row["task_params"],
                    "controller_params": row["controller_params"]}


def row_key(row: dict[str, Any]) -> str:
    """The key this code gives a stored trial row: its stored identity (the row's own
    JSON text, not re-parsed) hashed with this code's versions. Equal to the row's
    ``trial_key`` exactly when the row is intact and of this code's revisions."""
    return trial_key(_row_identity(row))


def older_row_key(row: dict[str, Any], controller_revision: int = 1) -> str:
    """The key a row got from an earlier controller revision, with the row's testbed
    revision: revision 1's had no controller revision in it (schema version and testbed
    revision only); later ones name theirs."""
    ident: dict[str, Any] = {"schema": SCHEMA_VERSION,
                             "testbed_revision": row.get("testbed_revision"),
                             **_row_identity(row)}
    if controller_revision > 1:
        ident["controller_revision"] = controller_revision
    return _hash(canonical_json(ident)).hex()


def tuning_setting_key(world: Any, task: Any, cost: Any, base: dict[str, Any],
                       trials: Sequence[Any]) -> str:
    """Hash of everything that makes two tuning evaluations' costs comparable: the world,
    task, cost weights, base parameters and training trials (dataclasses), with the schema
    version, the testbed revision and the controllers' revision."""
    ident = {"world": world.identity(), "task": dataclasses.asdict(task),
             "cost": dataclasses.asdict(cost), "base": base,
             "trials": [dataclasses.asdict(t) for t in trials]}
    return _hash(canonical_json(_versioned(ident))).hex()


def evaluation_key(setting_key: str, params: dict[str, Any]) -> str:
    """Hash naming one tuning evaluation: its setting and the full controller parameters."""
    return _hash(canonical_json({"setting": setting_key, "params": params})).hex()
