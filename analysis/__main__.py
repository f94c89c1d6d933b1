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

from clutterbench.entry import exit_on_error, run_hydra_app
from clutterbench.errors import ConfigError
from clutterbench.keys import check_known_keys

from .options import ReportOptions
from .report import build_report

__all__ = ["main", "options_from_config", "ReportAppConfig", "register_configs"]


@dataclass
class StoreConfig:
    """Where the dataset is: ``path``, the directory holding trials/ and forces/."""

    path: str = MISSING


@dataclass
class ReportAppConfig:
    """``report.*`` is typed by the library's own :class:`~analysis.options.ReportOptions`
    (see conf/report.yaml for the meaning of each key)."""

    store: StoreConfig = field(default_factory=StoreConfig)
    report: ReportOptions = field(default_factory=ReportOptions)


def register_configs() -> None:
    """Register the schema under ``report_schema`` so a wrong type fails at start-up."""
    ConfigStore.instance().store(name="report_schema", node=ReportAppConfig)


def options_from_config(cfg: DictConfig) -> tuple[Path, ReportOptions]:
    """The dataset path and report options of a ``conf/report.yaml`` configuration.

    Raises:
        ConfigError: an unknown key (naming the nearest), ``store.path`` missing, or the
            first bad ``report.*`` value.
    """
    check_known_keys(cfg)  # `+report.alpah=...` would otherwise be ignored
    if OmegaConf.is_missing(cfg.store, "path"):
        raise ConfigError("store.path", "???", "required: python -m analysis store.path=<dir>")
    options: ReportOptions = OmegaConf.to_object(cfg.report)  # type: ignore[assignment]
    return Path(str(cfg.store.path)), options


register_configs()


@hydra.main(version_base="1.3", config_path="pkg://conf", config_name="report")
def _app(cfg: DictConfig) -> None:
    store_path = "?" if OmegaConf.is_missing(cfg.store, "path") else cfg.store.path
    out = cfg.report.get("out") or f"{store_path}/report"
    with exit_on_error("clutter-report", where=out,
                       kept="the previous report, if any, is intact (the new one was being "
                       "written beside it and is removed); the store was not changed"):
        store, options = options_from_config(cfg)
        if store.is_dir():  # else build_report says what is wrong with the store
            options.check_folder(store)
        result = build_report(store, options)
    stages = ", ".join(f"{k} {v:.1f} s" for k, v in result.seconds.items())
    print(f"report: {result.out / 'report.md'} ({len(result.files)} files; {stages})")
    warning = result.environments.warning()
    if warning:
        print(f"clutter-report: warning: {warning}", file=sys.stderr)


def main() -> None:
    """Console-script entry point (``clutter-report``)."""
    run_hydra_app("clutter-report", _app)


if __name__ == "__main__":
    main()
