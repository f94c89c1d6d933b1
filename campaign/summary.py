"""The end-of-run summary: the campaign's report, with Table 1 and the solver failures per
cell (every cell whose solver failed on more than 1 % of ticks named, with the kinds)
printed to the terminal.

The analysis package does the statistics (``analysis.build_report``); this only calls it
once all jobs of a run are done, so the bare ``clutter-campaign`` ends with Table 1.
"""

from __future__ import annotations

from pathlib import Path

from analysis import ReportOptions, build_report

__all__ = ["print_summary"]

#: Fewer bootstrap replicates than a paper report: this runs after every campaign.
_SUMMARY_RESAMPLES = 200


def print_summary(store_path: str | Path) -> Path:
    """Write ``<store_path>/report`` and print its Table 1; returns the report folder."""
    result = build_report(store_path, ReportOptions(n_resamples=_SUMMARY_RESAMPLES))
    print(f"\nTable 1 of {store_path}\n")
    print((result.out / "table1.md").read_text())
    failures = result.out / "solver_failures.md"
    if failures.exists():  # the cells whose solver failed on > 1 % of ticks, and every cell's
        print(f"Solver failures and sustained forces\n\n{failures.read_text()}")
    print(f"Full report (significance tests, speed-ups, figures): {result.out / 'report.md'}")
    return result.out
