"""What a report computes: one options type for the library, the statistics and the app.

:class:`ReportOptions` is at once the argument of :func:`analysis.report.build_report`, what
Table 1 and the comparisons read their statistics settings from, and the typed Hydra schema
of ``report.*`` in ``conf/report.yaml`` (``python -m analysis``), so a knob is declared, given
its default and checked in one place.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from clutterbench.errors import ConfigError
from clutterbench.params import check_fields, param

from .schema import DEFAULT_SETTING_COLUMNS
from .style import ORDER

__all__ = ["ReportOptions"]


@dataclass
class ReportOptions:
    """What the report computes and where it goes.

    Not frozen: Hydra sets each ``report.*`` override on the schema node. Lists given by
    Hydra become tuples; every value is checked when the options are made.

    Attributes:
        out: report folder; None means ``<store.path>/report``.
        figures: write the PNG figures.
        confidence: level of every interval (Wilson and bootstrap), in (0, 1).
        alpha: significance level of the tests, in (0, 1).
        n_resamples: bootstrap replicates (0 disables the bootstrap intervals).
        seed: base seed of the bootstrap; each cell derives its own from its label.
        percentiles: force percentiles to report, in (0, 100) (the paper: 99 and 99.9).
        setting_columns: trial columns that define a setting.
        controllers: controllers to list first, in this order (the rest follow sorted).
        only: report only these controllers' trials (empty: every controller), so that the
            times on shared successes are over them alone.
        exceedance_points: points of each Fig. 12 curve (at least 2).
        testbed_revision: report only this testbed revision; None requires one revision.
        safety_threshold: force counted in Table 2 as exceeding safety (paper §7: 15 N) [N].

    Raises:
        ConfigError: naming the ``report.<field>`` key of the first bad value.
    """

    out: Path | None = None
    figures: bool = True
    confidence: float = param(0.95, lo=0.0, hi=1.0, lo_open=True, hi_open=True)
    alpha: float = param(0.05, lo=0.0, hi=1.0, lo_open=True, hi_open=True)
    n_resamples: int = param(1000, lo=0, kind=int)
    seed: int = param(0, lo=0, kind=int)
    percentiles: tuple[float, ...] = (99.0, 99.9)
    setting_columns: tuple[str, ...] = DEFAULT_SETTING_COLUMNS
    controllers: tuple[str, ...] = ORDER
    only: tuple[str, ...] = ()
    exceedance_points: int = param(1000, lo=2, kind=int)  # a curve needs two points
    testbed_revision: int | None = param(None, lo=0, kind=int)
    safety_threshold: float = param(15.0, lo=0.0, lo_open=True)

    def __post_init__(self) -> None:
        if self.out is not None:
            self.out = Path(self.out)
        self.percentiles = tuple(float(q) for q in self.percentiles)
        self.setting_columns = tuple(str(c) for c in self.setting_columns)
        self.controllers = tuple(str(c) for c in self.controllers)
        self.only = tuple(str(c) for c in self.only)
        check_fields(self, "report")
        if not self.percentiles or any(not 0.0 < q < 100.0 for q in self.percentiles):
            raise ConfigError("report.percentiles", list(self.percentiles),
                              "expected values in (0, 100)")

    def folder(self, store: str | Path) -> Path:
        """Where the report of the store at ``store`` goes: ``out``, else
        ``<store>/report``."""
        return Path(self.out) if self.out is not None else Path(store) / "report"

    def check_folder(self, store: str | Path) -> None:
        """Refuse, before anything is read, a report folder that cannot be written: the
        report is written beside it (in its parent, created if missing) and moved into
        place, so that parent, or the nearest folder above it that exists, must be
        writable (a read-only store's default ``<store>/report`` is not).

        Raises:
            ConfigError: naming ``report.out``, the folder that is not writable, and
                ``report.out=<a writable folder>``.
        """
        final = self.folder(store)
        probe = final.parent
        while not probe.exists() and probe != probe.parent:
            probe = probe.parent
        if probe.is_dir() and not os.access(probe, os.W_OK | os.X_OK):
            where = "" if self.out is not None else " (the default, inside the store)"
            raise ConfigError("report.out", str(final),
                              f"{probe} is not writable{where}, so the report cannot be "
                              "written there (a read-only store?); pass "
                              "report.out=<a writable folder>")
