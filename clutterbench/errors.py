"""One exception base class for the whole project, and its few subclasses.

Each exception carries the data needed to investigate (the bad key and its value, a solver
status) and its message says what to do next.
"""

from __future__ import annotations

from typing import Any

__all__ = ["ClutterbenchError", "ConfigError", "PlacementError", "DatasetError", "SceneError"]


class ClutterbenchError(Exception):
    """Base class of every error raised on purpose by clutterbench."""


class ConfigError(ClutterbenchError, ValueError):
    """A configuration value is invalid.

    Attributes:
        key: dotted name of the offending value, e.g. ``world.obstacle_radius``.
        value: the value that was given.
        reason: what is wrong with it, and what would be accepted.
    """

    def __init__(self, key: str, value: Any, reason: str) -> None:
        self.key = key
        self.value = value
        self.reason = reason
        super().__init__(f"{key}={value!r}: {reason}")


class PlacementError(ClutterbenchError, RuntimeError):
    """Clutter or a goal could not be placed within the attempt budget.

    Attributes:
        key: the parameter most likely to blame (e.g. ``world.n_objects``).
        value: its value.
        attempts: how many random draws were made before giving up.
    """

    def __init__(self, key: str, value: Any, attempts: int, reason: str) -> None:
        self.key = key
        self.value = value
        self.attempts = attempts
        super().__init__(f"{key}={value!r}: {reason} (gave up after {attempts} draws)")


class DatasetError(ClutterbenchError):
    """A results dataset is missing, unreadable or inconsistent with the schema."""


class SceneError(ClutterbenchError, RuntimeError):
    """The simulator did not build the world it was asked for (e.g. dropped obstacles)."""
