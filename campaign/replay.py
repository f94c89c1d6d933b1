"""Replaying a stored trial: its spec rebuilt from its row, and the replay compared with
what the store holds, sample for sample.

A trial's row holds everything it ran (``world_params``, ``task_params``,
``controller_params`` as canonical JSON, its layout seed and goal index), so the spec
rebuilt from it is the one its campaign ran: every world rule and knob, the paper preset's
included, whatever the command line says. The replay must then equal the stored trial bit
for bit: its outcome, duration, ticks, every force sample (force, tick, link, taxel, place)
and, where stored, every tick of its trajectory and of its ground truth. When it does not,
:func:`why_different` names what differs between the process that stored the trial and
this one (testbed revision, trial identity, package builds, code revision).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc

from campaign.identity import (
    CONTROLLER_REVISION,
    SCHEMA_VERSION,
    TESTBED_REVISION,
    identity_json,
    older_row_key,
    row_key,
    trial_key,
)
from campaign.worker import TrialResult, TrialSpec
from clutterbench import dataset
from clutterbench.environment import environment_json
from clutterbench.errors import ConfigError, DatasetError
from controllers.registry import make_params
from worlds.params import TaskParams, WorldParams

__all__ = ["StoredTrial", "stored_trials", "spec_from_row", "check_key", "compare",
           "why_different",
           "check_replayable", "ROW_FIELDS"]

#: The trial-row fields a replay must repeat exactly (wall-clock times excluded).
ROW_FIELDS = ("outcome", "duration", "time_to_complete", "n_steps", "n_force_samples",
              "solver_failures", "max_force", "max_force_truth", "path_length",
              "final_distance")


@dataclass
class StoredTrial:
    """One stored trial: its row, the provenance of the part holding it, and its samples
    (forces, ground truth and trajectory tables, each only this trial's rows)."""

    row: dict[str, Any]
    provenance: dict[str, Any]
    forces: pa.Table
    truth: pa.Table
    trajectories: pa.Table


def stored_trials(root: str | Path, key: str | None = None, *, with_errors: bool = False
                  ) -> list[StoredTrial]:
    """The stored trials of ``key`` (one), or every stored trial (``key`` None), error rows
    only ``with_errors``: each trial's first row under the dataset's duplicate rule.

    Raises:
        ConfigError: naming ``store.path`` (no dataset there) or ``trial.key`` (not stored).
        DatasetError: a damaged part.
    """
    root = Path(root)
    check_replayable(root)
    rows: list[tuple[dict[str, Any], dict[str, Any]]] = []
    for part in dataset.trial_parts(root):
        table = dataset.read_part(part)
        if key is not None:
            table = table.filter(pc.equal(table["trial_key"], key))
        prov = (dataset.read_provenance(table.schema) or {}) | {"_part": str(part)}
        rows.extend((r, prov) for r in table.to_pylist())
    keep = dataset.first_of_each([r["trial_key"] for r, _ in rows])
    rows = [rp for rp, k in zip(rows, keep, strict=True) if k]
    if key is not None and not rows:
        raise ConfigError("trial.key", key, f"is not a trial stored in {root}")
    if key is None and not with_errors:
        rows = [(r, p) for r, p in rows if r["outcome"] != dataset.Outcome.ERROR]
    keys = [r["trial_key"] for r, _ in rows]
    forces = dataset.read_forces(root, keys)
    truth = dataset.read_truth(root, keys)
    trajectories = dataset.read_trajectories(root, keys)

    def of(table: pa.Table, k: str) -> pa.Table:
        return table.filter(pc.equal(table["trial_key"].cast(pa.string()), k))

    return [StoredTrial(r, p, of(forces, r["trial_key"]), of(truth, r["trial_key"]),
                        of(trajectories, r["trial_key"])) for r, p in rows]


def _where(stored: StoredTrial) -> str:
    part = stored.provenance.get("_part")
    return f"{part}: " if part else ""


def check_key(stored: StoredTrial) -> str | None:
    """Recompute the stored row's key from the row (:func:`campaign.identity.row_key`).

    Returns None when it is the row's ``trial_key`` (an intact row of this code's
    revisions: a replay may call itself bit for bit), or the reason it cannot be, for a
    row another revision stored (its key is that revision's).

    Raises:
        DatasetError: the row does not hash to its key under any revision: it was edited
            or damaged (naming the part, the key and what the row hashes to).
    """
    row = stored.row
    key = row["trial_key"]
    mine = row_key(row)
    if mine == key:
        return None
    revs = stored.provenance.get("revisions") or {}
    theirs = {"schema": revs.get("schema", stored.provenance.get("schema_version")),
              "testbed": row.get("testbed_revision"), "controller": revs.get("controller")}
    ours = {"schema": SCHEMA_VERSION, "testbed": TESTBED_REVISION,
            "controller": CONTROLLER_REVISION}
    other = [f"{k} {theirs[k]} (this code: {ours[k]})" for k in ours
             if theirs[k] is not None and theirs[k] != ours[k]]
    older = next((r for r in range(1, CONTROLLER_REVISION) if older_row_key(row, r) == key),
                 None)
    if older is not None and theirs["controller"] is None:
        other.append(f"controller revision {older} (this code: {CONTROLLER_REVISION})")
    if other:
        return ("the row was stored by another revision (" + "; ".join(other) + "): its "
                "key is that revision's, and this replay is a trial of this code's")
    raise DatasetError(
        f"{_where(stored)}the row of trial {key} does not hash to its key (its fields hash "
        f"to {mine}): it was edited or damaged, and no replay can stand for it. Move that "
        "part and its twins out of the store and rerun the campaign to run the trial again")


def spec_from_row(row: dict[str, Any], *, trajectories: bool = True) -> TrialSpec:
    """The spec a stored row was run from: its world, task and controller as the row
    stores them (not as today's config files say), its layout seed, goal and index, and
    the key this code gives it.

    Raises:
        DatasetError: a field that is not the JSON of its kind (a damaged row).
    """
    try:
        world_doc, task_doc, params_doc = (json.loads(row[c]) for c in (
            "world_params", "task_params", "controller_params"))
    except (TypeError, ValueError) as err:
        raise DatasetError(f"the row of trial {row.get('trial_key')}: a parameters field "
                           f"is not JSON ({err}): a damaged row") from err
    world = WorldParams.from_identity(world_doc)
    task = TaskParams(**task_doc)
    kind = row["controller_kind"]
    params = dataclasses.asdict(make_params(kind, params_doc))
    ident = identity_json(world, task, params)
    key = trial_key({"trial_index": row["trial_index"], "layout_seed": row["layout_seed"],
                     "goal_index": row["goal_index"], "controller": row["controller"],
                     "controller_kind": kind, **ident})
    return TrialSpec(key=key, campaign=row["campaign"], trial_index=row["trial_index"],
                     layout_seed=row["layout_seed"], goal_index=row["goal_index"],
                     world=world, task=task, controller=row["controller"],
                     controller_kind=kind, controller_params=params, identity_json=ident,
                     trajectories=trajectories)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def _first_difference(name: str, stored: pa.Table, replayed: pa.Table,
                      skip: tuple[str, ...] = ()) -> str | None:
    """The first difference of two tables of one trial's samples, column by column (a
    column null throughout the stored table, written before it existed, is not
    compared)."""
    if stored.num_rows != replayed.num_rows:
        return f"{name}: {stored.num_rows} rows stored, {replayed.num_rows} replayed"
    for col in stored.column_names:
        if col == "trial_key" or col in skip:
            continue
        s = stored[col]
        if s.null_count == len(s) and len(s):
            continue
        r = replayed[col]
        a, b = s.to_pylist(), r.to_pylist()
        if a != b:
            i = next(i for i, (x, y) in enumerate(zip(a, b, strict=True)) if x != y)
            tick = (f" (tick {stored['tick'][i].as_py()})"
                    if "tick" in stored.column_names and col != "tick" else "")
            return f"{name}: row {i}{tick}, {col}: stored {a[i]!r}, replayed {b[i]!r}"
    return None


def compare(stored: StoredTrial, result: TrialResult) -> list[str]:
    """What a replay did differently from the stored trial: one line per differing
    row field, and the first difference of each samples table; empty when the replay is
    the stored trial bit for bit."""
    out = [f"{f}: stored {stored.row[f]!r}, replayed {result.row[f]!r}"
           for f in ROW_FIELDS if not _same(stored.row[f], result.row[f])]
    key = [stored.row["trial_key"]]
    forces = dataset.forces_table(key, [result.forces])
    truth = dataset.truth_table(key, [result.truth])
    diffs = [_first_difference("forces", stored.forces, forces),
             _first_difference("truth", stored.truth, truth)]
    if stored.trajectories.num_rows:
        if result.trajectory is None:
            diffs.append("trajectories: stored, but the replay kept none")
        else:
            traj = dataset.trajectories_table(key, [result.trajectory[0]],
                                              [result.trajectory[1]])
            # step_time is wall clock: no two runs share it.
            diffs.append(_first_difference("trajectories", stored.trajectories, traj,
                                           skip=("step_time",)))
    return out + [d for d in diffs if d]


def why_different(stored: StoredTrial, spec: TrialSpec) -> list[str]:
    """What differs between the process that stored the trial and this one, each a line
    (empty: nothing this code can see, which points at the simulator or a bug)."""
    row, reasons = stored.row, []
    if row["testbed_revision"] != TESTBED_REVISION:
        reasons.append(f"the trial ran on testbed revision {row['testbed_revision']}, this "
                       f"code is revision {TESTBED_REVISION} (docs/design.md, testbed "
                       "revisions)")
    if spec.key != row["trial_key"]:
        reasons.append("its identity, rebuilt from the row by this code, hashes to another "
                       f"key ({spec.key}): the schema version or the world's fields changed")
    env_then = row.get(dataset.ENVIRONMENT_COLUMN)
    env_now = environment_json()
    if env_then is None:
        reasons.append("the row does not record its numerical environment (stored before "
                       "the environment column existed)")
    elif env_then != env_now:
        then, now = json.loads(env_then), json.loads(env_now)
        changed = [f"{k} {then.get(k)!r} → {now.get(k)!r}" for k in sorted(set(then) | set(now))
                   if then.get(k) != now.get(k)]
        reasons.append("another numerical environment: " + "; ".join(changed))
    src_then = stored.provenance.get("source")
    src_now = dataset.source_revision()
    if src_then != src_now:
        reasons.append(f"another code revision: stored by {src_then!r}, replayed by "
                       f"{src_now!r}")
    return reasons


def check_replayable(root: Path) -> None:
    """Refuse a store that holds no trials at all, before any work (ConfigError naming
    ``store.path``)."""
    if not root.exists():
        raise ConfigError("store.path", str(root), "does not exist")
    if not root.is_dir():
        raise ConfigError("store.path", str(root), "is a file, not a dataset directory")
    if not (root / dataset.TRIALS).is_dir():
        raise ConfigError("store.path", str(root), "holds no trials/ folder: is it a "
                          "dataset (clutter-campaign's store.path)?")
