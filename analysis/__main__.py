"""``clutter-report`` / ``python -m analysis``: write the report of a results dataset.

    python -m analysis store.path=results/default
    python -m analysis store.path=results/default report.out=paper/report report.n_resamples=2000

A Hydra app (``conf/report.yaml``); every ``report.*`` key can be overridden on the command
line. Exits with status 2 and a one-line message when the dataset is missing or malformed.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import hydra
from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from clutterbench.errors import ClutterbenchError, ConfigError, DatasetError

from .report import ReportOptions, build_report
from .table1 import StatOptions

__all__ = ["main", "options_from_config", "ReportAppConfig", "register_configs"]


@dataclass
class StoreConfig:
    """Where the dataset is: ``path``, the directory holding trials/ and forces/."""

    path: str = MISSING


@dataclass
class ReportConfig:
    """Typed schema of ``report.*`` (see conf/report.yaml for the meaning of each key)."""

    out: str | None = None
    figures: bool = True
    confidence: float = 0.95
    alpha: float = 0.05
    n_resamples: int = 1000
    seed: int = 0
    percentiles: list[float] = field(default_factory=lambda: [99.0, 99.9])
    setting_columns: list[str] = field(
        default_factory=lambda: ["campaign", "n_objects", "movable", "f_threshold"]
    )
    controllers: list[str] = field(default_factory=list)
    exceedance_points: int = 1000
    testbed_revision: int | None = None


@dataclass
class ReportAppConfig:
    store: StoreConfig = field(default_factory=StoreConfig)
    report: ReportConfig = field(default_factory=ReportConfig)


def register_configs() -> None:
    """Register the schema under ``report_schema`` so a wrong type fails at start-up."""
    ConfigStore.instance().store(name="report_schema", node=ReportAppConfig)


def _positive_int(cfg: DictConfig, key: str) -> int:
    value = OmegaConf.select(cfg, key)
    if not isinstance(value, int) or isinstance(value, bool) or value < 0:
        raise ConfigError(key, value, "expected a non-negative integer")
    return value


def options_from_config(cfg: DictConfig) -> tuple[Path, ReportOptions]:
    """The dataset path and report options of a ``conf/report.yaml`` configuration."""
    if OmegaConf.is_missing(cfg.store, "path"):
        raise ConfigError("store.path", "???", "required: python -m analysis store.path=<dir>")
    r = cfg.report
    conf = float(r.confidence)
    if not 0.0 < conf < 1.0:
        raise ConfigError("report.confidence", r.confidence, "expected a level in (0, 1)")
    alpha = float(r.alpha)
    if not 0.0 < alpha < 1.0:
        raise ConfigError("report.alpha", r.alpha, "expected a level in (0, 1)")
    qs = tuple(float(q) for q in r.percentiles)
    if not qs or any(not 0.0 < q < 100.0 for q in qs):
        raise ConfigError("report.percentiles", list(r.percentiles), "expected values in (0, 100)")
    stats = StatOptions(qs, conf, alpha, _positive_int(cfg, "report.n_resamples"),
                        _positive_int(cfg, "report.seed"))
    options = ReportOptions(
        out=Path(r.out) if r.out is not None else None,
        stats=stats,
        setting_columns=tuple(str(c) for c in r.setting_columns),
        controllers=tuple(str(c) for c in (r.controllers or ())),
        figures=bool(r.figures),
        exceedance_points=max(2, _positive_int(cfg, "report.exceedance_points")),
        testbed_revision=(None if r.testbed_revision is None
                          else _positive_int(cfg, "report.testbed_revision")),
    )
    return Path(str(cfg.store.path)), options


register_configs()


@hydra.main(version_base="1.3", config_path="pkg://conf", config_name="report")
def _app(cfg: DictConfig) -> None:
    try:
        store, options = options_from_config(cfg)
        result = build_report(store, options)
    except DatasetError as exc:
        print(f"clutter-report: dataset error: {exc}", file=sys.stderr)
        sys.exit(2)
    except ClutterbenchError as exc:
        print(f"clutter-report: {exc}", file=sys.stderr)
        sys.exit(2)
    stages = ", ".join(f"{k} {v:.1f} s" for k, v in result.seconds.items())
    print(f"report: {result.out / 'report.md'} ({len(result.files)} files; {stages})")


def main() -> None:
    """Console-script entry point (``clutter-report``)."""
    _app()


if __name__ == "__main__":
    main()
