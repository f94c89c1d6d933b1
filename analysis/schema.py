"""The columns the report reads from a results dataset: a subset of the dataset's schema
(:mod:`clutterbench.dataset`, ``docs/dataset.md``), which owns the names and types.

Only these columns are read (Parquet is columnar, so the rest of a file is never decoded).
A missing table or column raises :class:`clutterbench.errors.DatasetError` naming it.
"""

from __future__ import annotations

from clutterbench import dataset

__all__ = [
    "TRIALS_DIR",
    "FORCES_DIR",
    "PREDICTION_DIR",
    "FEASIBILITY_DIR",
    "FEASIBILITY_COLUMNS",
    "TRIAL_COLUMNS",
    "FORCE_COLUMNS",
    "PREDICTION_COLUMNS",
    "DEFAULT_SETTING_COLUMNS",
    "REQUIRED_SETTING_COLUMNS",
    "ERROR_OUTCOME",
    "REVISION_COLUMN",
    "ENVIRONMENT_COLUMN",
    "STATUSES_COLUMN",
    "OPTIONAL_TRIAL_COLUMNS",
    "UNVERSIONED_REVISION",
    "SAMPLES_COLUMN",
    "RESULT_COLUMNS",
    "JSON_COLUMNS",
]

TRIALS_DIR = dataset.TRIALS
FORCES_DIR = dataset.FORCES
PREDICTION_DIR = dataset.PREDICTION
FEASIBILITY_DIR = dataset.FEASIBILITY

REVISION_COLUMN = dataset.REVISION_COLUMN

#: The optional trial column naming the numerical environment that ran each trial.
ENVIRONMENT_COLUMN = dataset.ENVIRONMENT_COLUMN
UNVERSIONED_REVISION = dataset.UNVERSIONED_REVISION

#: ``outcome`` of a trial that raised: excluded from every rate, counted and reported.
ERROR_OUTCOME = dataset.Outcome.ERROR

#: Trial columns the report needs besides the setting columns.
TRIAL_COLUMNS: tuple[str, ...] = (
    "trial_key",
    "trial_index",
    "layout_seed",
    "controller",
    "outcome",
    "success",
    "time_to_complete",
    "max_force",
)

#: The optional trial column checked against the forces table (older datasets lack it).
SAMPLES_COLUMN = "n_force_samples"

#: The optional column counting each trial's commands by status (``{"elastic:impulse+box":
#: 12}``; null in parts written before it existed).
STATUSES_COLUMN = dataset.STATUSES_COLUMN

#: Trial columns read where a part has them (null in the rows of parts that lack them): the
#: numerical environment, and what the solver-failure section reads.
OPTIONAL_TRIAL_COLUMNS: tuple[str, ...] = (ENVIRONMENT_COLUMN, STATUSES_COLUMN,
                                           "solver_failures", "n_steps", "duration")

#: Setting columns every dataset has (docs/dataset.md); a missing one is an error.
REQUIRED_SETTING_COLUMNS: tuple[str, ...] = ("n_objects", "movable", "f_threshold")

#: Columns that define a setting (a cell is a setting and a controller), in label order.
#: Columns of this list that a dataset lacks are skipped, unless they are required.
DEFAULT_SETTING_COLUMNS: tuple[str, ...] = ("campaign", "world", "n_objects", "movable",
                                            "f_threshold")

#: Trial columns that say what happened in a trial (the rest say what ran): two runs of one
#: configuration differ in these, so they never tell two configurations apart.
RESULT_COLUMNS: tuple[str, ...] = (
    "trial_key", "outcome", "success", "duration", "time_to_complete", "path_length",
    "final_distance", "max_force", "max_force_truth", "n_force_samples", "n_steps",
    "solver_failures", "step_time_median", "step_time_p99", "step_time_max",
    "build_time_median", "solve_time_median", "wall_time", "error", "attempts",
)

#: Trial columns holding a JSON document (docs/dataset.md): a difference between two trials
#: is named by the key inside, e.g. ``controller_params.solver``.
JSON_COLUMNS: tuple[str, ...] = ("controller_params", "world_params", "task_params",
                                 "environment")

FORCE_COLUMNS: tuple[str, ...] = ("trial_key", "force")

#: The optional feasibility table (``clutter-feasibility``): one row per answered trial.
FEASIBILITY_COLUMNS: tuple[str, ...] = ("trial_key", "feasible", "method", "resolution_deg")

#: The optional §5 prediction table (``clutter-prediction``).
PREDICTION_COLUMNS: tuple[str, ...] = (
    "setting", "horizon_step", "joint", "actual_change", "error",
)
