"""Parameter dataclass helpers shared by the controllers: declared ranges and checks.

A controller's parameters are a dataclass whose fields are declared with :func:`param`
(default, accepted range, kind); its ``__post_init__`` calls :func:`check_fields`, which
coerces the values and raises :class:`clutterbench.errors.ConfigError` naming
``controller.params.<field>`` for a wrong type or an out-of-range value.

The gains of the arm's joint impedance controller (Eq. 1), K_p and K_d, belong to the arm,
not to a controller: a controller that models them (the fields named in
:data:`MODEL_GAINS`) leaves them unset (None) and takes the arm's own (:func:`model_gain`);
when they are given, as the configurations do for the trial keys (``${world.arm.Kp}``),
they must equal the arm's, or the controller is refused. A model of another arm than the
simulated one would make every prediction wrong without any error.
"""

from __future__ import annotations

import math
from dataclasses import field, fields
from typing import Any

import numpy as np

from clutterbench.errors import ConfigError
from controllers.base import ArmModel

__all__ = ["MODEL_GAINS", "PREFIX", "param", "check_fields", "gains", "model_gain"]

#: Dotted prefix of controller parameters in the configuration (conf/controller/*.yaml).
PREFIX = "controller.params"

#: Parameter fields that model the arm's joint impedance gains (Eq. 1), named as the arm's
#: own (:class:`controllers.base.ArmModel`, ``world.arm`` in the configuration).
MODEL_GAINS = ("Kp", "Kd")


def param(default: Any, lo: float = -math.inf, hi: float = math.inf, *, lo_open: bool = False,
          kind: type = float) -> Any:
    """A dataclass field with its accepted range [lo, hi] (or (lo, hi] when ``lo_open``)
    and kind (float, int, or list of floats), read by :func:`check_fields`. A default of
    None makes the field optional: None passes the checks."""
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
        if value is None and f.default is None:
            continue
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


def model_gain(params: Any, arm: ArmModel, name: str, prefix: str = PREFIX) -> np.ndarray:
    """The diagonal of the gain ``name`` (one of :data:`MODEL_GAINS`) that the controller
    models, (m,): the arm's own when ``params.<name>`` is None, else the given one, which
    must then equal the arm's.

    Raises:
        ConfigError: ``<prefix>.<name>`` when the given gain has not one entry per joint,
            differs from the arm's (both values named), or is unset on an arm without one.
    """
    key, given, own = f"{prefix}.{name}", getattr(params, name), getattr(arm, name)
    if given is None:
        if own is None:
            raise ConfigError(key, None, f"not set, and the arm model carries no {name}: "
                              "give the gains its joint impedance controller runs with")
        return np.asarray(own, dtype=float)
    value = np.asarray(given, dtype=float).reshape(-1)
    if value.size != arm.m:
        raise ConfigError(key, list(given), f"needs {arm.m} entries, one per joint of the arm")
    if own is not None and not np.array_equal(value, np.asarray(own, dtype=float)):
        raise ConfigError(
            key, value.tolist(),
            f"differs from the arm's world.arm.{name}={np.asarray(own).tolist()}, the gains "
            "its joint impedance controller runs with (Eq. 1), so the model would predict "
            f"another arm; leave {key} to the arm (conf/controller/*.yaml take it from "
            f"${{world.arm.{name}}}) and set world.arm.{name} instead")
    return value


def gains(params: Any, arm: ArmModel, prefix: str = PREFIX) -> tuple[np.ndarray, np.ndarray]:
    """K_p = diag(Kp) [N·m/rad] and K_d = diag(Kd) [N·m·s/rad], (m, m), of
    :func:`model_gain`."""
    return (np.diag(model_gain(params, arm, "Kp", prefix)),
            np.diag(model_gain(params, arm, "Kd", prefix)))

