"""One idiom for checked parameters: a dataclass field declares its range and kind.

A parameter dataclass declares its fields with :func:`param` (default, accepted range,
kind) and calls :func:`check_fields` from its ``__post_init__``. The check coerces each
value to its kind (an ``int`` 3 given for a float becomes 3.0) and raises
:class:`~clutterbench.errors.ConfigError` naming ``<prefix>.<field>``, the value and the
accepted range. Controllers (``controller.params``), the report's options (``report``)
and the tuner's schedule (``anneal``) use it, so every command refuses a bad value in the
same words.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import field, fields
from typing import Any

import numpy as np

from clutterbench.errors import ConfigError

__all__ = ["check_fields", "param"]


def param(default: Any, lo: float = -math.inf, hi: float = math.inf, *, lo_open: bool = False,
          hi_open: bool = False, kind: type = float, choices: tuple[str, ...] = ()) -> Any:
    """A dataclass field with its accepted range, [lo, hi] or open at either end
    (``lo_open``, ``hi_open``), and its kind (float, int, list of floats, or str, one of
    ``choices``), read by :func:`check_fields`. A default of None makes the field optional:
    None passes."""
    meta = {"lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open, "kind": kind,
            "choices": choices}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=meta)
    return field(default=default, metadata=meta)


def _number(key: str, value: Any, kind: type) -> float:
    # bool is an int to Python, not to a reader of the config; numpy's numbers are fine
    if isinstance(value, bool) or not isinstance(value, int | float | np.number):
        raise ConfigError(key, value, f"must be a number ({kind.__name__})")
    if kind is int and float(value) != int(value):
        raise ConfigError(key, value, "must be an integer")
    if not math.isfinite(float(value)):
        raise ConfigError(key, value, "must be finite")
    return int(value) if kind is int else float(value)


def _range(meta: Mapping[str, Any]) -> str:
    """The accepted range in words: 'must be > 0', 'must be ≥ 0 and < 1'."""
    parts = []
    if meta["lo"] > -math.inf:
        parts.append(f"{'>' if meta['lo_open'] else '≥'} {meta['lo']:g}")
    if meta["hi"] < math.inf:
        parts.append(f"{'<' if meta['hi_open'] else '≤'} {meta['hi']:g}")
    return "must be " + " and ".join(parts)


def check_fields(params: Any, prefix: str, coerce: bool = True) -> None:
    """Coerce and range-check every field declared with :func:`param`, in place.

    With ``coerce=False`` the values are checked and left as they are: for parameters that
    are part of a trial's identity as given (the world, the task), where turning a 1 into
    1.0 would change the key of a trial built in code.

    Raises:
        ConfigError: naming ``<prefix>.<field>`` for a wrong type or an out-of-range value.
    """
    for f in fields(params):
        if "kind" not in f.metadata:
            continue
        meta, key, value = f.metadata, f"{prefix}.{f.name}", getattr(params, f.name)
        if value is None and f.default is None:
            continue
        if meta["kind"] is str:
            if value not in meta["choices"]:
                raise ConfigError(key, value, "must be one of " + ", ".join(meta["choices"]))
            continue
        if meta["kind"] is list:
            if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
                raise ConfigError(key, value, "must be a list of numbers, one per joint")
            value = [_number(key, v, float) for v in value]
        else:
            value = _number(key, value, meta["kind"])
        for v in value if isinstance(value, list) else [value]:
            low_bad = v <= meta["lo"] if meta["lo_open"] else v < meta["lo"]
            high_bad = v >= meta["hi"] if meta["hi_open"] else v > meta["hi"]
            if low_bad or high_bad:
                raise ConfigError(key, value, _range(meta))
        if coerce:
            setattr(params, f.name, value)
