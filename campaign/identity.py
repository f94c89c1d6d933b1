"""Seeds and keys derived by hashing, so they never depend on run order or worker count.

- :func:`layout_seed` depends on the campaign seed, the clutter density and the trial index
  only: trial i is the same environment in every controller and threshold cell.
- :func:`trial_key` hashes the trial's full identity (world, task, controller and its
  parameters, index, seed): a changed parameter is a new trial, never a silent mix.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Any

# Bumped (in the dataset's schema) whenever the meaning of a stored trial changes; part of
# every key.
from clutterbench.dataset import SCHEMA_VERSION

__all__ = ["layout_seed", "canonical_json", "trial_key", "SCHEMA_VERSION"]


def _hash(text: str, nbytes: int = 16) -> bytes:
    return hashlib.blake2b(text.encode(), digest_size=nbytes).digest()


def layout_seed(campaign_seed: int, n_objects: int, trial_index: int) -> int:
    """A 63-bit seed for the obstacle layout and goal of one trial."""
    digest = _hash(f"layout/{campaign_seed}/{n_objects}/{trial_index}", 8)
    return int.from_bytes(digest, "big") >> 1


def canonical_json(obj: Any) -> str:
    """Deterministic JSON of dataclasses, dicts, lists and numbers (sorted keys)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        obj = dataclasses.asdict(obj)
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=float)


def trial_key(identity: dict[str, Any]) -> str:
    """32 hex characters naming a trial: hash of its canonical identity."""
    return _hash(canonical_json({"schema": SCHEMA_VERSION, **identity})).hex()
