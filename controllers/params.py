"""What the controllers' parameters share: their prefix and the arm's gains they model.

A controller's parameters are a dataclass whose fields are declared with
:func:`clutterbench.params.param` (default, accepted range, kind); its ``__post_init__``
calls ``check_fields(self, PREFIX)``, which coerces the values and raises
:class:`clutterbench.errors.ConfigError` naming ``controller.params.<field>`` for a wrong
type or an out-of-range value (the project's one parameter idiom, :mod:`clutterbench.params`).

The gains of the arm's joint impedance controller (Eq. 1), K_p and K_d, belong to the arm,
not to a controller: a controller that models them (the fields named in
:data:`MODEL_GAINS`) leaves them unset (None) and takes the arm's own (:func:`model_gain`);
when they are given, as the configurations do for the trial keys (``${world.arm.Kp}``),
they must equal the arm's, or the controller is refused. A model of another arm than the
simulated one would make every prediction wrong without any error.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from clutterbench.errors import ConfigError
from controllers.base import ArmModel

__all__ = ["MODEL_GAINS", "PREFIX", "gains", "model_gain"]

#: Dotted prefix of controller parameters in the configuration (conf/controller/*.yaml).
PREFIX = "controller.params"

#: Parameter fields that model the arm's joint impedance gains (Eq. 1), named as the arm's
#: own (:class:`controllers.base.ArmModel`, ``world.arm`` in the configuration).
MODEL_GAINS = ("Kp", "Kd")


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

