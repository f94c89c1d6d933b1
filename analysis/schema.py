"""The columns the report reads from a results dataset (``docs/dataset.md``).

Only these columns are read (Parquet is columnar, so the rest of a file is never decoded).
A missing table or column raises :class:`clutterbench.errors.DatasetError` naming it.
"""

from __future__ import annotations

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
    "METADATA_KEY",
    "REVISION_COLUMN",
    "UNVERSIONED_REVISION",
]

TRIALS_DIR = "trials"
FORCES_DIR = "forces"
PREDICTION_DIR = "prediction"
FEASIBILITY_DIR = "feasibility"

#: Schema-metadata key of the JSON document (schema version, package version, config).
METADATA_KEY = b"clutterbench"

#: Trial column naming the testbed revision that ran the trial (worlds/revision.py).
REVISION_COLUMN = "testbed_revision"

#: Revision of trials stored before the column existed: the 16-obstacle testbed.
UNVERSIONED_REVISION = 1

#: ``outcome`` of a trial that raised: excluded from every rate, counted and reported.
ERROR_OUTCOME = "error"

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

#: Setting columns every dataset has (docs/dataset.md); a missing one is an error.
REQUIRED_SETTING_COLUMNS: tuple[str, ...] = ("n_objects", "movable", "f_threshold")

#: Columns that define a setting (a cell is a setting and a controller), in label order.
#: Columns of this list that a dataset lacks are skipped, unless they are required.
DEFAULT_SETTING_COLUMNS: tuple[str, ...] = ("campaign", "n_objects", "movable", "f_threshold")

FORCE_COLUMNS: tuple[str, ...] = ("trial_key", "force")

#: The optional feasibility table (``clutter-feasibility``): one row per answered trial.
FEASIBILITY_COLUMNS: tuple[str, ...] = ("trial_key", "feasible", "method", "resolution_deg")

PREDICTION_COLUMNS: tuple[str, ...] = (
    "setting", "horizon_step", "joint", "actual_change", "error",
)
