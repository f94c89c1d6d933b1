"""The results dataset: the one owner of its format (``docs/dataset.md``).

A dataset is a directory of tables (``trials``, ``forces`` and the optional ``truth``,
``trajectories``, ``feasibility`` and ``prediction``), each a folder of Parquet part
files. :mod:`.schema`
declares the tables' columns (as row dataclasses), the outcome values and the provenance
metadata; :mod:`.parts` names, lists, reads and atomically writes the part files, and keeps
the rule that a forces (or truth) part counts only beside its trials twin. Every writer (the
campaign's store, clutter-feasibility, clutter-prediction, the synthetic test datasets) and every
reader (the campaign's resume, the report) goes through this package.

    from clutterbench.dataset import PartWriter, TrialRow, read_trials
    PartWriter("results/x", {"config": cfg}).write_batch([row], [forces])
"""

from .parts import (
    PART_RE,
    SAMPLE_TABLES,
    TMP_RE,
    PartWriter,
    atomic_path,
    check_version,
    committed_forces,
    committed_samples,
    first_of_each,
    forces_table,
    incomplete_trial_parts,
    iter_part_batches,
    list_parts,
    read_forces,
    read_part,
    read_part_schema,
    read_parts,
    read_trajectories,
    read_trials,
    read_truth,
    trajectories_table,
    trial_parts,
    truth_table,
    twins_of,
    write_parquet,
    write_part,
    write_text,
)
from .schema import (
    ENVIRONMENT_COLUMN,
    FEASIBILITY,
    FEASIBILITY_SCHEMA,
    FORCES,
    FORCES_SCHEMA,
    FORCES_VERSION,
    META_KEY,
    PREDICTION,
    PREDICTION_SCHEMA,
    REVISION_COLUMN,
    SCHEMA_VERSION,
    STATUSES_COLUMN,
    TRAJECTORIES,
    TRAJECTORIES_SCHEMA,
    TRIALS,
    TRIALS_SCHEMA,
    TRUTH,
    TRUTH_SCHEMA,
    UNVERSIONED_REVISION,
    FeasibilityRow,
    Outcome,
    PredictionRow,
    TrialRow,
    dataset_provenance,
    declared_twins,
    provenance,
    read_provenance,
    row_schema,
    source_revision,
    with_twins,
)

__all__ = [
    "SCHEMA_VERSION", "FORCES_VERSION", "META_KEY", "TRIALS", "FORCES", "TRUTH",
    "TRAJECTORIES", "TRAJECTORIES_SCHEMA", "FEASIBILITY", "PREDICTION",
    "Outcome", "TrialRow", "FeasibilityRow", "PredictionRow", "TRIALS_SCHEMA",
    "FORCES_SCHEMA", "TRUTH_SCHEMA", "FEASIBILITY_SCHEMA", "PREDICTION_SCHEMA", "REVISION_COLUMN",
    "UNVERSIONED_REVISION", "ENVIRONMENT_COLUMN", "STATUSES_COLUMN", "row_schema", "provenance",
    "dataset_provenance",
    "read_provenance", "source_revision",
    "PART_RE", "TMP_RE", "SAMPLE_TABLES", "list_parts", "trial_parts",
    "incomplete_trial_parts", "twins_of", "declared_twins", "with_twins", "committed_forces",
    "committed_samples", "read_truth", "truth_table", "read_trajectories",
    "trajectories_table", "check_version", "read_part",
    "read_part_schema",
    "iter_part_batches", "read_parts", "read_trials", "first_of_each", "read_forces",
    "atomic_path",
    "write_parquet", "write_text", "forces_table", "write_part", "PartWriter",
]
