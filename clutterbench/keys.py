"""Strict configuration keys: refuse a key no schema declares, naming the nearest one.

Shared by every Hydra app (campaign, tuner, report), so one rule and one message hold
everywhere.
"""

from __future__ import annotations

import dataclasses
import difflib
from typing import Any

from omegaconf import DictConfig, OmegaConf

from clutterbench.errors import ConfigError

__all__ = ["check_known_keys", "nearest_hint"]


def nearest_hint(key: str, declared: list[str], prefix: str = "") -> str:
    """``; did you mean <prefix><nearest>?``, or the declared keys when none is near."""
    same_letters = [d for d in declared if d.lower() == key.lower()]  # H_U for H_u
    near = same_letters or difflib.get_close_matches(key, declared, n=1)
    return (f"; did you mean {prefix}{near[0]}?" if near else
            f"; {prefix.rstrip('.') or 'the configuration'} has {', '.join(declared)}")


def check_known_keys(node: Any, prefix: str = "") -> None:
    """Refuse a key that no schema declares, naming it and the nearest declared one.

    Hydra's ``+key=value`` adds a key even to a structured config (and its own refusal of a
    plain ``key=value`` suggests exactly that), so a typo such as ``+campaign.n_trail=2``
    would otherwise run with the default silently. A controller's ``params`` have a schema
    when its YAML lists one (``<kind>_schema``, made from its parameter dataclass) and are
    walked then; nodes without a schema (a free ``params`` dict, which
    :func:`controllers.registry.make_params` checks) are not, nor Hydra's own ``hydra`` node.

    Raises:
        ConfigError: ``<prefix>.<key>`` of the first unknown key.
    """
    if not isinstance(node, DictConfig):
        return
    keys = [str(k) for k in node.keys() if not (prefix == "" and str(k) == "hydra")]
    schema = OmegaConf.get_type(node)
    if schema is not None and dataclasses.is_dataclass(schema):
        declared = [f.name for f in dataclasses.fields(schema)]
        for key in keys:
            if key in declared:
                continue
            hint = nearest_hint(key, declared, prefix)
            child = node[key]
            value = "{…}" if isinstance(child, DictConfig) else child
            raise ConfigError(f"{prefix}{key}", value, "is not a key of the configuration"
                              + hint)
    for key in keys:
        # The node itself, unresolved: a leaf's interpolation or ??? is not this check's.
        child = node._get_node(key)
        if isinstance(child, DictConfig):
            check_known_keys(child, f"{prefix}{key}.")
