"""The tables of a results dataset: their folders, columns and types (``docs/dataset.md``).

Each table's columns are declared once, as the fields of a row dataclass, and its Arrow
schema is derived from them: a writer builds rows of that class, so a column it forgets or
invents fails when the row is built, and adding a column is a change here plus the line of
its writer that fills it. Readers select columns by these names.

Every part file's schema metadata carries one JSON document under :data:`META_KEY`: the
schema version, the package version, the code's git revision and the run's configuration.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa

from clutterbench import __version__
from clutterbench.environment import numeric_environment

__all__ = [
    "SCHEMA_VERSION", "FORCES_VERSION", "META_KEY", "TWINS_FIELD", "with_twins",
    "declared_twins", "TRIALS", "FORCES", "TRUTH",
    "TRAJECTORIES", "FEASIBILITY", "PREDICTION", "TRAJECTORIES_SCHEMA", "Outcome",
    "TrialRow", "FeasibilityRow", "PredictionRow",
    "TRIALS_SCHEMA", "FORCES_SCHEMA", "TRUTH_SCHEMA", "FEASIBILITY_SCHEMA", "PREDICTION_SCHEMA",
    "REVISION_COLUMN", "UNVERSIONED_REVISION", "ENVIRONMENT_COLUMN", "STATUSES_COLUMN",
    "row_schema",
    "provenance", "dataset_provenance", "read_provenance", "source_revision",
]

#: Version of the trials schema and of the trial identity hashed into ``trial_key``
#: (campaign/identity.py): changing it changes every trial key.
SCHEMA_VERSION = 1

#: Version of the forces table's columns, in every part's provenance (``forces_version``):
#: 1 (parts without the key) held ``trial_key`` and ``force`` only; 2 adds each sample's
#: ``tick``, ``link``, ``taxel`` and ``s``. Readers read both (the added columns null in
#: version-1 parts). A table's columns are not a trial's identity, so this is not
#: :data:`SCHEMA_VERSION`: adding them left every stored trial's key as it was.
FORCES_VERSION = 2

#: Schema-metadata key of the provenance document of every part file.
META_KEY = "clutterbench"
#: Provenance field of a trials part naming the samples tables written beside it.
TWINS_FIELD = "twins"

# The tables, each a folder of part files under the dataset directory.
TRIALS = "trials"
FORCES = "forces"
TRUTH = "truth"  # the simulator's force per body and tick, where a world measures it (3-D)
TRAJECTORIES = "trajectories"  # optional (store.trajectories): the arm's state per tick
FEASIBILITY = "feasibility"  # optional: clutter-feasibility's answers
PREDICTION = "prediction"  # optional: the §5 experiment (clutter-prediction)

#: Trial column naming the testbed revision that ran the trial (worlds/revision.py).
REVISION_COLUMN = "testbed_revision"

#: Trial column naming the numerical environment (package builds, BLAS kernel) that ran the
#: trial (clutterbench/environment.py); null in parts written before it existed.
ENVIRONMENT_COLUMN = "environment"

#: Trial column counting the controller's commands by status (the ticks whose problem was not
#: solved as designed, and what the controller did: ``{"elastic:impulse+box": 12}``;
#: controllers/base.py, ``Command.status``); null in parts written before it existed.
STATUSES_COLUMN = "step_statuses"

#: Revision of trials stored before :data:`REVISION_COLUMN` existed: the 16-obstacle testbed.
UNVERSIONED_REVISION = 1


class Outcome:
    """The values of the trials' ``outcome`` column: why a trial ended (paper §6: 2 cm
    success, 100 N failure, 100 s timeout; the original campaign's code also ended a trial
    whose end effector stopped moving)."""

    SUCCESS = "success"
    FORCE_LIMIT = "force_limit"
    TIMEOUT = "timeout"
    STUCK = "stuck"  # the stuck rule (task.stuck_window > 0) ended it
    ERROR = "error"  # the trial raised; set by the campaign runner, never by the testbed


@dataclass(frozen=True)
class TrialRow:
    """One row of the ``trials`` table (meanings and units: docs/dataset.md)."""

    trial_key: str
    campaign: str
    trial_index: int
    layout_seed: int
    goal_index: int
    testbed_revision: int
    world: str  # "planar", or the 3-D arrangement's name (world.space.name)
    n_objects: int
    movable: bool
    f_threshold: float  # [N]
    controller: str
    controller_kind: str
    controller_params: str  # JSON, sorted keys
    world_params: str  # JSON
    task_params: str  # JSON
    outcome: str  # one of Outcome
    success: bool
    duration: float  # [s]; NaN for errors
    time_to_complete: float  # [s]; NaN unless a success
    path_length: float  # [m]
    final_distance: float  # [m]
    max_force: float  # [N]
    max_force_truth: float  # [N] the simulator's largest resultant on the arm; NaN if unmeasured
    n_force_samples: int  # rows of this trial in the forces table
    n_steps: int
    solver_failures: int
    step_time_median: float  # [s]
    step_time_p99: float  # [s]
    step_time_max: float  # [s]
    build_time_median: float  # [s]
    solve_time_median: float  # [s]
    wall_time: float  # [s]
    error: str | None  # the exception, for outcome == "error"
    attempts: int
    version: str  # clutterbench version that ran the trial
    environment: str | None  # JSON: the builds that decide its bits (clutterbench.environment)
    step_statuses: str | None  # JSON {status: ticks} of commands not "solved"; null: unrecorded

    def as_dict(self) -> dict[str, Any]:
        """The row as a plain dict, keys in column order."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class FeasibilityRow:
    """One row of the optional ``feasibility`` table (worlds/planar/feasibility.py)."""

    trial_key: str
    feasible: bool
    method: str
    resolution_deg: float  # grid step on every joint [deg]
    seconds: float  # wall time of the layout's shared search [s]

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class PredictionRow:
    """One row of the optional ``prediction`` table (paper §5): one joint at one horizon
    step of one open-loop check."""

    setting: str  # "free" or "contact"
    start: int  # start-configuration index
    goal: int  # goal index
    tick: int  # control tick at which the prediction was made
    contacts: int  # taxels in contact at that tick
    horizon_step: int  # 1..H
    joint: int
    predicted_change: float  # predicted q[k] − q[0] [rad]
    actual_change: float  # simulated q[k] − q[0] [rad]
    error: float  # |predicted_change − actual_change| [rad]

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


#: Arrow type of each annotation a row field may have.
_ARROW_TYPES: dict[str, pa.DataType] = {
    "str": pa.string(), "str | None": pa.string(), "int": pa.int64(),
    "float": pa.float64(), "bool": pa.bool_(),
}


def row_schema(row_class: type) -> pa.Schema:
    """The Arrow schema of a row dataclass: its fields, in order, with their types."""
    columns = []
    for f in dataclasses.fields(row_class):
        annotation = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
        if annotation not in _ARROW_TYPES:
            raise TypeError(f"{row_class.__name__}.{f.name}: annotation {annotation!r} has no "
                            f"Arrow type; use one of {sorted(_ARROW_TYPES)}")
        columns.append((f.name, _ARROW_TYPES[annotation]))
    return pa.schema(columns)


TRIALS_SCHEMA = row_schema(TrialRow)
FEASIBILITY_SCHEMA = row_schema(FeasibilityRow)
PREDICTION_SCHEMA = row_schema(PredictionRow)

#: One row per contact-force sample (worlds.record.ForceSamples): the trial's key
#: (dictionary-encoded: a part holds a few hundred keys for millions of samples), one
#: taxel's force at one tick [N], that tick (time = tick · control_dt), the link carrying
#: the taxel, the taxel's index in its skin and its distance along the link from the
#: link's joint [m] (the last four null in parts of :data:`FORCES_VERSION` 1).
FORCES_SCHEMA = pa.schema([("trial_key", pa.dictionary(pa.int32(), pa.string())),
                           ("force", pa.float32()),
                           ("tick", pa.int32()),
                           ("link", pa.int16()),
                           ("taxel", pa.int32()),
                           ("s", pa.float32())])

#: One row per control tick of a trial run with ``store.trajectories=true``
#: (worlds.record.StepLog): the tick, its time [s], the joint angles q, rates q̇ and
#: equilibrium angles q_eq (before the tick's command) as lists of m values [rad], [rad/s],
#: the hand's position (d values) [m], its distance to the goal [m], how many taxels read a
#: contact, the controller's step time [s] (wall clock: the one column a replay cannot
#: repeat) and whether its solver succeeded.
_F64_LIST = pa.list_(pa.float64())
TRAJECTORIES_SCHEMA = pa.schema([("trial_key", pa.dictionary(pa.int32(), pa.string())),
                                 ("tick", pa.int32()),
                                 ("t", pa.float64()),
                                 ("q", _F64_LIST),
                                 ("qdot", _F64_LIST),
                                 ("q_eq", _F64_LIST),
                                 ("x_ee", _F64_LIST),
                                 ("goal_distance", pa.float64()),
                                 ("contacts", pa.int16()),
                                 ("step_time", pa.float64()),
                                 ("solved", pa.bool_())])


#: One row per ground-truth sample (worlds.record.TruthSamples): the trial's key, the control
#: tick, the body pressing on the arm (``post0``, ``leaf12``, ``trunk3``, ``ground``; both
#: dictionary-encoded), the magnitude of its resultant force on the arm [N], how many
#: taxels it pressed above the noise threshold and the largest of their readings [N].
TRUTH_SCHEMA = pa.schema([("trial_key", pa.dictionary(pa.int32(), pa.string())),
                          ("tick", pa.int32()),
                          ("body", pa.dictionary(pa.int32(), pa.string())),
                          ("force", pa.float32()),
                          ("taxels", pa.int16()),
                          ("taxel_max", pa.float32())])


def source_revision() -> str | None:
    """The git commit of the running code (with ``-dirty`` for local edits), if known.

    Trial keys do not include it (a code change does not invalidate stored trials), so the
    files record it: a reader can tell which code produced which part.
    """
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "-C", str(here), "describe", "--always", "--dirty"],
                             capture_output=True, text=True, timeout=5, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def provenance(doc: dict[str, Any]) -> dict[str, str]:
    """Schema metadata carrying ``doc`` (with the package ``version`` unless it names one)
    under :data:`META_KEY`, as JSON with sorted keys."""
    return {META_KEY: json.dumps({"version": __version__} | doc, sort_keys=True, default=str)}


def dataset_provenance(config: dict[str, Any] | None = None) -> dict[str, str]:
    """The schema metadata of a dataset part: the schema version, the package version, the
    code's git revision (``source``), the writing process's numerical environment
    (``environment``; each trial row names its worker's) and the run's description (e.g.
    ``config``)."""
    return provenance({"schema_version": SCHEMA_VERSION, "forces_version": FORCES_VERSION,
                       "source": source_revision(),
                       "environment": numeric_environment(), **(config or {})})


def with_twins(metadata: dict[str, str], twins: list[str]) -> dict[str, str]:
    """A trials part's schema metadata: ``metadata`` (a part's provenance) naming, under
    ``twins``, the samples tables written for its batch (:func:`declared_twins`)."""
    doc = json.loads(metadata.get(META_KEY, "{}"))
    return {**metadata, META_KEY: json.dumps(doc | {TWINS_FIELD: sorted(twins)},
                                             sort_keys=True, default=str)}


def declared_twins(schema: pa.Schema) -> tuple[str, ...] | None:
    """The samples tables a trials part's batch was written with (its twins, each a part of
    the same name that must exist for the part's trials to count), or None for a part
    written before parts declared them."""
    doc = read_provenance(schema) or {}
    twins = doc.get(TWINS_FIELD)
    if not isinstance(twins, list) or not all(isinstance(t, str) for t in twins):
        return None
    return tuple(twins)


def read_provenance(schema: pa.Schema) -> dict[str, Any] | None:
    """The provenance document of a part's schema, or None when it has none (or an
    unreadable one: it is a note, and must not stop a reader)."""
    raw = (schema.metadata or {}).get(META_KEY.encode())
    if raw is None:
        return None
    try:
        doc = json.loads(raw)
    except ValueError:
        return None
    return doc if isinstance(doc, dict) else None
