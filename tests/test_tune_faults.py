"""The tuner's faults: one run per name at a time, damaged evaluation files
named with what to do."""

from __future__ import annotations

import os
import subprocess
import sys

import pyarrow.parquet as pq
import pytest

from campaign.tune.cost import TERMS
from campaign.tune.log import EvaluationLog, TuneBusyError, log_schema, run_lock
from clutterbench import dataset
from clutterbench.entry import BUSY
from clutterbench.errors import DatasetError

HOLD = ("import fcntl, sys, time; fh = open(sys.argv[1], 'a+'); "
        "fcntl.flock(fh, fcntl.LOCK_EX); fh.write('pid %d on elsewhere' % __import__('os')"
        ".getpid()); fh.flush(); print('held', flush=True); time.sleep(60)")


@pytest.fixture
def held(tmp_path):
    out = tmp_path / "tune" / "x"
    out.mkdir(parents=True)
    p = subprocess.Popen([sys.executable, "-c", HOLD, str(out / ".lock")],
                         stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "held"
    yield out, p
    p.kill()
    p.wait()


def test_a_second_tuner_of_the_same_name_is_refused_naming_the_first(held):
    out, holder = held
    with pytest.raises(TuneBusyError) as err, run_lock(out, "x"):
        pass
    msg = str(err.value)
    assert f"pid {holder.pid}" in msg and str(out) in msg and "tune.name='x'" in msg
    holder.kill()
    holder.wait()
    with run_lock(out, "x"):  # its holder gone, the lock is free
        assert (out / ".lock").read_text() == f"pid {os.getpid()} on {os.uname().nodename}"


def test_clutter_tune_refuses_with_status_4_and_one_line(held, tmp_path):
    out, holder = held
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    res = subprocess.run([sys.executable, "-m", "campaign.tune", f"output.path={out}",
                          "tune.progress=false"], capture_output=True, text=True,
                         timeout=120, env=env, cwd=tmp_path)
    assert res.returncode == BUSY == 4, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if not ln.startswith("pybullet build")]
    assert len(lines) == 1 and lines[0].startswith("clutter-tune: error: tune.name=")
    assert f"pid {holder.pid}" in lines[0]
    assert not (out / "evaluations").exists()  # nothing ran


def _log_with_one_evaluation(root):
    names = ["alpha"]
    log = EvaluationLog(root, "S", names)
    rec = {"eval_index": 0, "eval_key": "k" * 32, "setting_key": "S", "alpha": 0.5,
           "unit": [0.5], "params_json": "{}", **{f"cost_{t}": 1.0 for t in TERMS},
           "cost_total": 7.0, "n_trials": 2, "n_success": 1, "n_errors": 0,
           "mean_time_to_complete": 1.0, "mean_duration": 1.0, "force_cost": 0.0,
           "outcomes": ["success", "timeout"], "trials_json": "x" * 400,
           "wall_time": 1.0, "finished_at": "now"}
    return log.write(rec), names


def test_a_damaged_evaluation_file_is_named_with_what_to_do(tmp_path):
    f, names = _log_with_one_evaluation(tmp_path / "out")
    t = pq.read_table(f)
    pq.write_table(t, f, compression="none", write_page_checksum=True)
    data = bytearray(f.read_bytes())
    at = data.find(b"x" * 400)
    data[at + 200] ^= 0x01  # a flipped bit inside trials_json
    f.write_bytes(bytes(data))
    assert "x" * 400 not in pq.read_table(f)["trials_json"][0].as_py()  # silently wrong
    with pytest.raises(DatasetError) as err:
        EvaluationLog(tmp_path / "out", "S", names)
    msg = str(err.value)
    assert str(f) in msg and "damaged" in msg and "Move it out of" in msg
    assert "under the same index" in msg


def test_a_truncated_evaluation_file_is_named_with_what_to_do(tmp_path):
    f, names = _log_with_one_evaluation(tmp_path / "out")
    f.write_bytes(f.read_bytes()[:-30])
    with pytest.raises(DatasetError, match="Move it out of"):
        EvaluationLog(tmp_path / "out", "S", names)


def test_an_evaluation_file_of_a_newer_schema_is_refused(tmp_path):
    f, names = _log_with_one_evaluation(tmp_path / "out")
    t = pq.read_table(f)
    doc = dataset.read_provenance(t.schema) or {}
    meta = dataset.provenance({**doc, "schema_version": dataset.SCHEMA_VERSION + 1})
    pq.write_table(t.replace_schema_metadata(meta), f)
    with pytest.raises(DatasetError, match="newer than this code"):
        EvaluationLog(tmp_path / "out", "S", names)
    assert log_schema(names).names[0] == "eval_index"
