"""Analysis of a results dataset: the paper's Table 1, tests, speed-ups and figures.

Reads only the dataset (``docs/dataset.md``) with pyarrow; never imports the testbed, the
controllers or the campaign runner, and never unpickles anything.

    python -m analysis store.path=results/default          # or: clutter-report ...

    from analysis import ReportOptions, build_report
    result = build_report("results/default", ReportOptions())
    result.table1                                           # tidy Table 1 (pandas)

Modules: ``options`` (what a report computes; also the app's schema), ``load`` (read and
validate), ``cells`` (settings × controllers), ``forces`` (percentiles, trial bootstrap,
exceedance), ``matched`` (times on matched trials),
``stats`` (Wilson, z-test, Wilcoxon), ``table1``, ``comparisons``, ``prediction`` (§5),
``tables`` (Markdown/LaTeX/CSV writers), ``figures``, ``report``, ``synthetic`` (datasets
with known answers for tests and benchmarks).
"""

from .load import Dataset, load_dataset
from .options import ReportOptions
from .report import ReportResult, build_report

__all__ = ["Dataset", "load_dataset", "ReportOptions", "ReportResult", "build_report"]
