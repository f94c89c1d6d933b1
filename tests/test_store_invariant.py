"""The store's invariant, as a property (issue 37): whatever the interleaving of batches
written, writers killed mid-batch, resumes, parts damaged and then moved out of the store
as their message says, samples parts lost alone or truncated in place, and reports, every
trial a reader sees is complete in every table its batch was written with, or not stored
at all; and resuming always ends with every trial stored whole.

The writes are the store's own (:class:`clutterbench.dataset.PartWriter`, the resume's
:meth:`campaign.store.ResultStore.remove_orphans` and ``stored_outcomes``); the trials are
synthetic, so that hundreds of interleavings run in seconds.
"""

from __future__ import annotations

import re
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.load import load_dataset
from analysis.synthetic import complete_trials
from campaign.store import ResultStore
from clutterbench import dataset
from clutterbench.errors import DatasetError
from worlds.record import ForceSamples, StepLog, TruthSamples

N_TRIALS = 6
KEYS = [f"trial{i:02d}" for i in range(N_TRIALS)]
_NAMED = re.compile(r"(?:trials|forces|truth|trajectories)/part-[^ ,;:]+?\.parquet")


def _row(i: int) -> dict:
    frame = complete_trials({"trial_key": [KEYS[i]], "controller": ["naive"],
                             "outcome": ["success"], "trial_index": [i]})
    frame["n_force_samples"] = i + 1
    frame["n_steps"] = i + 2
    return frame.astype(object).where(frame.notna(), None).to_dict("records")[0]


def _forces(i: int) -> ForceSamples:
    n = i + 1
    return ForceSamples(np.arange(n, dtype=np.float32) + 1, np.arange(n, dtype=np.int32),
                        np.ones(n, np.int16), np.full(n, 3, np.int32), np.zeros(n, np.float32))


def _truth(i: int) -> TruthSamples | None:
    if i % 2:  # some trials measure no ground truth (no contact, or a planar world)
        return None
    return TruthSamples(np.array([0, 1], np.int32), np.array(["post0", "ground"]),
                        np.array([3.0, 4.0], np.float32), np.array([1, 0], np.int16),
                        np.array([2.0, 0.0], np.float32))


def _log(i: int) -> tuple[StepLog, np.ndarray]:
    k = i + 2
    z = np.zeros((k, 3))
    return (StepLog(t=np.arange(k) * 0.01, q=z, qdot=z, q_eq=z, x_ee=z, dq_eq=z,
                    contacts=[[] for _ in range(k)], distance=np.ones(k),
                    solved=np.ones(k, bool)), np.zeros(k))


def _stored(root: Path) -> set[str]:
    return set(ResultStore(root).stored_outcomes())


def _write(root: Path, pick: list[int]) -> None:
    """One whole batch of the trials ``pick`` (by a new writer process)."""
    dataset.PartWriter(root).write_batch([_row(i) for i in pick], [_forces(i) for i in pick],
                                         [_truth(i) for i in pick], [_log(i) for i in pick])


def _kill(root: Path, pick: list[int], written: int) -> None:
    """A writer killed mid-batch: the first ``written`` of its samples parts are in place
    (forces, truth, trajectories: the writer's order), its trials part is not, and a
    temporary file is left where it was writing the next one."""
    w = dataset.PartWriter(root)
    name = w._next_name()
    keys = [KEYS[i] for i in pick]
    tables = [(dataset.FORCES, dataset.forces_table(keys, [_forces(i) for i in pick])),
              (dataset.TRUTH, dataset.truth_table(keys, [_truth(i) for i in pick])),
              (dataset.TRAJECTORIES, dataset.trajectories_table(
                  keys, [_log(i)[0] for i in pick], [_log(i)[1] for i in pick]))]
    for table, data in tables[:written]:
        dataset.write_part(root, table, name, data, w.metadata)
    nxt = (tables + [(dataset.TRIALS, None)])[written][0]
    (root / nxt).mkdir(parents=True, exist_ok=True)
    (root / nxt / f".tmp-{name}").write_bytes(b"PAR1 half a file")


def _resume(root: Path) -> None:
    """A campaign run resuming: clean-up (every leftover is old enough here), then one
    batch of what is not stored."""
    ResultStore(root).remove_orphans(min_age=-1.0)
    missing = [i for i, k in enumerate(KEYS) if k not in _stored(root)]
    if missing:
        _write(root, missing[:3])


def _damage_and_move_out(root: Path, choice: int, quarantine: Path) -> None:
    """Truncate one part, read it to get its message, and move out what the message says
    (the part and every twin it names), as a user would."""
    parts = sorted(p for t in (dataset.TRIALS, *dataset.SAMPLE_TABLES)
                   for p in dataset.list_parts(root, t))
    if not parts:
        return
    f = parts[choice % len(parts)]
    f.write_bytes(f.read_bytes()[: max(8, f.stat().st_size // 3)])
    with pytest.raises(DatasetError) as err:
        dataset.read_part(f)
    msg = str(err.value)
    named = [root / m for m in _NAMED.findall(msg.split(": damaged", 1)[1])]
    assert all(t in named for t in dataset.twins_of(f)), msg  # it names every twin
    quarantine.mkdir(exist_ok=True)
    for p in [f, *named]:
        if p.exists():
            shutil.move(p, quarantine / f"{p.parent.name}-{p.name}")


def _samples_parts(root: Path) -> list[Path]:
    return sorted(p for t in dataset.SAMPLE_TABLES for p in dataset.list_parts(root, t))


def _lose(root: Path, choice: int) -> None:
    """One samples part gone alone (moved out without its twins, as an older message
    advised, or lost)."""
    parts = _samples_parts(root)
    if parts:
        parts[choice % len(parts)].unlink()


def _truncate(root: Path, choice: int) -> None:
    """One samples part truncated and left in place (a full disk, a bad copy)."""
    parts = _samples_parts(root)
    if parts:
        f = parts[choice % len(parts)]
        f.write_bytes(f.read_bytes()[: max(8, f.stat().st_size // 2)])


def _check_invariant(root: Path) -> None:
    """Every trial a reader sees is whole: its forces, truth and trajectory as written."""
    if not (root / dataset.TRIALS).is_dir():
        return
    seen = dataset.read_trials(root).to_pylist()
    keys = sorted({r["trial_key"] for r in seen})
    forces = dataset.read_forces(root, keys).to_pandas()
    truth = dataset.read_truth(root, keys).to_pandas()
    traj = dataset.read_trajectories(root, keys).to_pandas()
    for df in (forces, truth, traj):
        df["trial_key"] = df["trial_key"].astype(str)
    for key in keys:
        i = KEYS.index(key)
        copies = sum(r["trial_key"] == key for r in seen)  # a rerun after a lost twin
        got = forces[forces["trial_key"] == key]["force"].to_numpy()
        assert len(got) == copies * (i + 1), key
        t = _truth(i)
        assert (truth["trial_key"] == key).sum() == copies * (0 if t is None else len(t)), key
        assert (traj["trial_key"] == key).sum() == copies * (i + 2), key


_STEP = st.one_of(
    st.tuples(st.just("write"), st.lists(st.integers(0, N_TRIALS - 1), min_size=1,
                                         max_size=3, unique=True)),
    st.tuples(st.just("kill"), st.lists(st.integers(0, N_TRIALS - 1), min_size=1,
                                        max_size=3, unique=True), st.integers(0, 3)),
    st.tuples(st.just("resume")),
    st.tuples(st.just("damage"), st.integers(0, 50)),
    st.tuples(st.just("lose"), st.integers(0, 50)),
    st.tuples(st.just("truncate"), st.integers(0, 50)),
    st.tuples(st.just("report")),
)


@settings(max_examples=40, deadline=None)
@given(st.lists(_STEP, min_size=1, max_size=10))
def test_every_stored_trial_is_whole_or_absent(steps):
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "store"
        quarantine = Path(tmp) / "moved-out"
        for step in steps:
            kind = step[0]
            if kind == "write":
                # A writer stores only what is not stored yet (it claimed it first).
                pick = [i for i in step[1] if KEYS[i] not in _stored(root)]
                if pick:
                    _write(root, pick)
            elif kind == "kill":
                _kill(root, list(step[1]), int(step[2]))
            elif kind == "resume":
                _resume(root)
            elif kind == "damage":
                _damage_and_move_out(root, int(step[1]), quarantine)
            elif kind == "lose":
                _lose(root, int(step[1]))
            elif kind == "truncate":
                _truncate(root, int(step[1]))
            elif kind == "report" and (root / dataset.TRIALS).is_dir():
                try:
                    ds = load_dataset(root)
                except DatasetError as err:  # refusing is allowed; a silent subset is not
                    assert any(s in str(err) for s in (
                        "count as not stored", "no trial files", "missing table directory"))
                else:
                    assert set(ds.trials["trial_key"]) <= _stored(root)
            _check_invariant(root)
        for _ in range(N_TRIALS):  # resuming ends with every trial stored whole
            _resume(root)
        assert _stored(root) == set(KEYS)
        _check_invariant(root)
        ds = load_dataset(root)
        assert sorted(ds.trials["trial_key"]) == KEYS
