"""Parameter dataclass helpers shared by the controllers: declared ranges and checks.

A controller's parameters are a dataclass whose fields are declared with :func:`param`
(default, accepted range, kind); its ``__post_init__`` calls :func:`check_fields`, which
coerces the values and raises :class:`clutterbench.errors.ConfigError` naming
``controller.params.<field>`` for a wrong type or an out-of-range value.
"""

from __future__ import annotations

import math
from dataclasses import field, fields
from typing import Any

import numpy as np

from clutterbench.errors import ConfigError

__all__ = ["PREFIX", "param", "check_fields", "gains"]

#: Dotted prefix of controller parameters in the configuration (conf/controller/*.yaml).
PREFIX = "controller.params"


def param(default: Any, lo: float = -math.inf, hi: float = math.inf, *, lo_open: bool = False,
          kind: type = float) -> Any:
    """A dataclass field with its accepted range [lo, hi] (or (lo, hi] when ``lo_open``)
    and kind (float, int, or list of floats), read by :func:`check_fields`."""
    meta = {"lo": lo, "hi": hi, "lo_open": lo_open, "kind": kind}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=meta)
    return field(default=default, metadata=meta)


def _number(key: str, value: Any, kind: type) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.number):
        raise ConfigError(key, value, f"must be a number ({kind.__name__})")
    if kind is int and float(value) != int(value):
        raise ConfigError(key, value, "must be an integer")
    if not math.isfinite(float(value)):
        raise ConfigError(key, value, "must be finite")
    return int(value) if kind is int else float(value)


def check_fields(params: Any, prefix: str = PREFIX) -> None:
    """Coerce and range-check every field declared with :func:`param`, in place.

    Raises:
        ConfigError: naming ``<prefix>.<field>`` for a wrong type or an out-of-range value.
    """
    for f in fields(params):
        if "kind" not in f.metadata:
            continue
        meta, key, value = f.metadata, f"{prefix}.{f.name}", getattr(params, f.name)
        if meta["kind"] is list:
            if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
                raise ConfigError(key, value, "must be a list of numbers, one per joint")
            value = [_number(key, v, float) for v in value]
        else:
            value = _number(key, value, meta["kind"])
        for v in value if isinstance(value, list) else [value]:
            low_bad = v <= meta["lo"] if meta["lo_open"] else v < meta["lo"]
            if low_bad or v > meta["hi"]:
                op = ">" if meta["lo_open"] else "≥"
                raise ConfigError(key, value, f"must be {op} {meta['lo']} and ≤ {meta['hi']}")
        setattr(params, f.name, value)


def gains(params: Any, m: int, prefix: str = PREFIX) -> tuple[np.ndarray, np.ndarray]:
    """K_p = diag(params.Kp) [N·m/rad] and K_d = diag(params.Kd) [N·m·s/rad], (m, m)."""
    for name in ("Kp", "Kd"):
        if len(getattr(params, name)) != m:
            raise ConfigError(f"{prefix}.{name}", getattr(params, name),
                              f"needs {m} entries, one per joint of the arm")
    return np.diag(np.asarray(params.Kp, float)), np.diag(np.asarray(params.Kd, float))
