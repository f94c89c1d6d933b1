"""Checks of number-valued parameters that the worlds' schemas share; each raises
:class:`clutterbench.errors.ConfigError` naming the key."""

from __future__ import annotations

import math

from clutterbench.errors import ConfigError

__all__ = ["is_number", "finite_list", "pair", "positive"]


def is_number(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def finite_list(key: str, value: list[float]) -> None:
    """Every entry a finite number: NaN or infinity would pass every later comparison and
    make trials that run as ordinary (but meaningless) timeouts."""
    if isinstance(value, str) or not all(is_number(v) for v in value):
        raise ConfigError(key, list(value) if not isinstance(value, str) else value,
                          "needs finite numbers (no nan or inf)")


def pair(key: str, value: list[float]) -> tuple[float, float]:
    finite_list(key, value)
    if len(value) != 2 or not value[0] < value[1]:
        raise ConfigError(key, list(value), "needs two increasing finite numbers [low, high]")
    return float(value[0]), float(value[1])


def positive(key: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ConfigError(key, value, "must be a positive number")
