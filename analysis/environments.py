"""Which numerical environments ran a dataset's trials (the ``environment`` column).

Trials are bit-for-bit reproducible only within one environment (package builds, BLAS
kernel: docs/dataset.md), so the report lists the environments it pools and warns when
there are several, naming what differs.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import pandas as pd

from .schema import ENVIRONMENT_COLUMN

__all__ = ["Environments", "environments_of", "describe"]

#: The order a description names an environment's entries in (the rest follow, sorted).
_ORDER = ("numpy", "scipy", "numba", "llvmlite", "pybullet", "piqp", "daqp", "pin", "python",
          "machine",
          "blas", "openblas_coretype")
_UNRECORDED = "(not recorded)"


def _parse(text: str) -> dict[str, Any]:
    try:
        doc = json.loads(text)
    except ValueError:
        return {"unreadable": text}
    return doc if isinstance(doc, dict) else {"unreadable": text}


def _value(v: Any) -> str:
    return " + ".join(map(str, v)) if isinstance(v, list) else str(v)


def describe(doc: dict[str, Any], keys: list[str] | None = None) -> str:
    """``numpy 2.4.6, scipy 1.17.1, ..., blas <file version kernel>`` (only ``keys``, if
    given); entries that are null are left out."""
    names = [k for k in _ORDER if k in doc] + sorted(k for k in doc if k not in _ORDER)
    return ", ".join(f"{k} {_value(doc[k])}" for k in names
                     if (keys is None or k in keys) and doc[k] is not None)


@dataclass(frozen=True)
class Environments:
    """The environments of a set of trials.

    Attributes:
        counts: environment JSON → number of trials (most first); trials stored before the
            column existed are counted under ``"(not recorded)"``.
    """

    counts: dict[str, int]

    @property
    def mixed(self) -> bool:
        return len(self.counts) > 1

    def lines(self) -> list[str]:
        """The report's provenance lines (Markdown list items)."""
        if not self.counts:
            return []
        docs = {e: (_parse(e) if e != _UNRECORDED else {}) for e in self.counts}
        if not self.mixed:
            (env, n), = self.counts.items()
            text = describe(docs[env]) if docs[env] else "not recorded (trials stored " \
                "before clutterbench recorded it)"
            return [f"- Numerical environment (all {n:,} trials): {text}"]
        keys = sorted({k for d in docs.values() for k in d})
        differ = [k for k in keys if len({_value(d.get(k)) for d in docs.values()}) > 1]
        out = [f"- **Warning: {len(self.counts)} numerical environments** — trials run on "
               "other builds may differ in their last bits, so equal configurations need "
               "not give equal trials; they differ in " + ", ".join(differ) + ":"]
        for env, n in self.counts.items():
            text = describe(docs[env], differ) if docs[env] else _UNRECORDED
            out.append(f"  - {n:,} trials: {text}")
        return out

    def warning(self) -> str | None:
        """One line for the console when the trials come from several environments."""
        if not self.mixed:
            return None
        return (f"the store's trials were run in {len(self.counts)} numerical environments "
                "(package builds or BLAS kernels); report.md lists them")


def environments_of(trials: pd.DataFrame) -> Environments:
    """The environments of ``trials`` (a frame that may lack the column)."""
    if ENVIRONMENT_COLUMN not in trials:
        return Environments({_UNRECORDED: len(trials)} if len(trials) else {})
    col = trials[ENVIRONMENT_COLUMN].astype(object).where(
        trials[ENVIRONMENT_COLUMN].notna(), _UNRECORDED)
    counts = col.value_counts(sort=True)
    return Environments({str(k): int(v) for k, v in counts.items()})
