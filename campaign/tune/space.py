"""The searched parameters of dynamic MPC, normalised to the unit cube.

A parameter p with range [lo, hi] is searched as u ∈ [0, 1]:

.. math::

    p = lo + u (hi - lo) \\quad\\text{(linear)}, \\qquad
    p = lo \\, (hi / lo)^u \\quad\\text{(log scale)}

so the annealer's moves are the same fraction of every range whatever its units.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from campaign.tune.config import ParamRange
from clutterbench.errors import ClutterbenchError, ConfigError
from controllers.dynamic_mpc import IMPACT_DT_MIN, DynamicMPCParams, impact_dt
from controllers.registry import make_params

__all__ = ["Dimension", "SearchSpace"]

#: Significant digits kept of every searched value.
DIGITS = 6

#: Parameters of the impact-duration line Δt_impact = a + b·f_thr (Eq. 35).
IMPACT_A, IMPACT_B = "impact_dt_a", "impact_dt_b"


@dataclass(frozen=True)
class Dimension:
    """One searched parameter: ``name`` (a field of DynamicMPCParams), range, scale, x0."""

    name: str
    lo: float
    hi: float
    log: bool
    x0: float

    def value(self, u: float) -> float:
        """Parameter value at unit coordinate u ∈ [0, 1] (clipped)."""
        u = min(max(float(u), 0.0), 1.0)
        if self.log:
            return float(self.lo * (self.hi / self.lo) ** u)
        return float(self.lo + u * (self.hi - self.lo))

    def unit(self, value: float) -> float:
        """Unit coordinate of a parameter value inside [lo, hi]."""
        if self.log:
            return math.log(value / self.lo) / math.log(self.hi / self.lo)
        return (value - self.lo) / (self.hi - self.lo)


def _float_fields() -> set[str]:
    return {f.name for f in dataclasses.fields(DynamicMPCParams)
            if f.metadata.get("kind") is float}


class SearchSpace:
    """The searched dimensions, checked against DynamicMPCParams and the thresholds.

    Args:
        ranges: parameter name → its :class:`ParamRange` (``space`` in conf/tune.yaml);
            None leaves the parameter at the base value, unsearched (a preset's way to take
            a parameter of conf/tune.yaml out of the search).
        base: the base controller's parameters; supplies x0 when a range has none, and
            the values of every parameter that is not searched.
        thresholds: every force threshold the parameters will be used at [N]; when an
            impact parameter is searched, Δt_impact must stay above the controller's floor
            over the box.

    Raises:
        ConfigError: ``space.<name>[.lo|.hi|.x0]`` for an unknown parameter, a range that
            is not finite or has lo ≥ hi, a log range with lo ≤ 0, x0 outside [lo, hi],
            a bound the controller rejects, or a box where Δt_impact can reach its floor.
    """

    def __init__(self, ranges: Mapping[str, ParamRange | Mapping[str, Any] | None],
                 base: Mapping[str, Any], thresholds: Sequence[float]) -> None:
        ranges = {k: r for k, r in ranges.items() if r is not None}
        if not ranges:
            raise ConfigError("space", {}, "needs at least one parameter to search")
        known = _float_fields()
        self.base = dataclasses.asdict(make_params("dynamic_mpc", dict(base)))
        dims = []
        for name, r in ranges.items():
            if not isinstance(r, ParamRange):
                r = ParamRange(**dict(r))
            key = f"space.{name}"
            if name not in known:
                raise ConfigError(key, dict(dataclasses.asdict(r)),
                                  f"not a real-valued parameter of dynamic_mpc; known: "
                                  f"{sorted(known)}")
            lo, hi = float(r.lo), float(r.hi)
            for end, v in (("lo", lo), ("hi", hi)):
                if not math.isfinite(v):
                    raise ConfigError(f"{key}.{end}", v, "must be finite")
            if not lo < hi:
                raise ConfigError(f"{key}.lo", lo, f"must be below {key}.hi={hi}")
            if r.log and lo <= 0:
                raise ConfigError(f"{key}.lo", lo, "a log-scale range needs lo > 0")
            x0 = float(self.base[name] if r.x0 is None else r.x0)
            if not lo <= x0 <= hi:
                src = "" if r.x0 is not None else " (the base controller's value)"
                raise ConfigError(f"{key}.x0", x0, f"outside [{lo}, {hi}]{src}")
            for end, v in (("lo", lo), ("hi", hi)):  # the controller must accept both ends
                try:
                    make_params("dynamic_mpc", {**self.base, name: v})
                except ClutterbenchError as err:
                    raise ConfigError(f"{key}.{end}", v,
                                      f"the controller rejects it: {err}") from None
            dims.append(Dimension(name, lo, hi, bool(r.log), x0))
        self.dims: tuple[Dimension, ...] = tuple(dims)
        self._check_impact(thresholds)

    # ------------------------------------------------------------------ checks
    def _range(self, name: str) -> tuple[float, float]:
        for d in self.dims:
            if d.name == name:
                return d.lo, d.hi
        v = float(self.base[name])
        return v, v

    def _check_impact(self, thresholds: Sequence[float]) -> None:
        """Δt_impact = max(a + b·f_thr, Δt_min) (:func:`controllers.dynamic_mpc.impact_dt`):
        a + b·f_thr is affine in (a, b), so for f_thr > 0 its minimum over the box is
        a_lo + b_lo·f_thr, which must stay above the floor Δt_min at every threshold used;
        where the floor binds the controller ignores a and b, and the search would walk a
        flat stretch (or, without the floor, Eq. 35 would forbid all motion)."""
        searched = {d.name for d in self.dims}
        if not searched & {IMPACT_A, IMPACT_B}:
            return
        (a_lo, _), (b_lo, _) = self._range(IMPACT_A), self._range(IMPACT_B)
        for f in thresholds:
            if impact_dt(a_lo, b_lo, f) <= IMPACT_DT_MIN:
                name = IMPACT_B if IMPACT_B in searched else IMPACT_A
                raise ConfigError(f"space.{name}.lo", b_lo if name == IMPACT_B else a_lo,
                                  f"Δt_impact = a + b·f_thr falls to its floor "
                                  f"{IMPACT_DT_MIN:g} s at f_thr = {f:g} N (a ≥ {a_lo}, "
                                  f"b ≥ {b_lo}); raise the lower bound of a or of b")

    # ------------------------------------------------------------------ mapping
    @property
    def names(self) -> list[str]:
        return [d.name for d in self.dims]

    @property
    def bounds(self) -> list[tuple[float, float]]:
        return [(0.0, 1.0)] * len(self.dims)

    def x0_unit(self) -> np.ndarray:
        return np.clip([d.unit(d.x0) for d in self.dims], 0.0, 1.0)

    def values(self, u: Sequence[float] | np.ndarray) -> dict[str, float]:
        """Searched parameter values at unit point u, rounded to :data:`DIGITS` significant
        digits (readable configs; x0 maps back to itself exactly) and kept in range."""
        return {d.name: min(max(float(f"{d.value(x):.{DIGITS}g}"), d.lo), d.hi)
                for d, x in zip(self.dims, u, strict=True)}

    def params(self, values: Mapping[str, float]) -> dict[str, Any]:
        """Every controller parameter: the base with ``values`` substituted (checked)."""
        return dataclasses.asdict(make_params("dynamic_mpc", {**self.base, **values}))

    def describe(self) -> list[dict[str, Any]]:
        return [dataclasses.asdict(d) for d in self.dims]
