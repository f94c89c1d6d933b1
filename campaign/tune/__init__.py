"""Simulated-annealing tuner of dynamic MPC (``clutter-tune``, ``python -m campaign.tune``).

- :mod:`campaign.tune.config`: the structured configs of ``conf/tune.yaml``.
- :mod:`campaign.tune.space`: the searched parameters, ranges and scales, unit cube mapping.
- :mod:`campaign.tune.cost`: the per-trial cost and its sums over an evaluation.
- :mod:`campaign.tune.objective`: training set (seeds in the ``tune/`` namespace) and the
  memoised cost function.
- :mod:`campaign.tune.log`: the Parquet evaluation log (one atomic file per evaluation).
- :mod:`campaign.tune.report`: Pareto front (CSV, Markdown, PNG) and the tuned config.
- :mod:`campaign.tune.app`: the Hydra app.
"""

from campaign.tune.app import main, run

__all__ = ["main", "run"]
