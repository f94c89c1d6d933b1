"""Every trial names the numerical environment that ran it, and the report says when a store
mixes several (the trials of two environments need not agree bit for bit)."""

from __future__ import annotations

import json
from importlib.metadata import version

import numpy as np
import pyarrow.parquet as pq
import scipy
from synthetic_dataset import tiny_frames
from test_dataset import _record, _spec

from analysis.environments import environments_of
from analysis.report import build_report
from analysis.synthetic import write_dataset
from campaign.worker import trial_row
from clutterbench.environment import BIT_PACKAGES, environment_json, numeric_environment


def test_environment_names_the_builds_as_the_packages_report_them():
    env = numeric_environment()
    assert set(BIT_PACKAGES) <= set(env)
    # Each from its own module, not from the metadata the environment reads.
    assert env["numpy"] == np.__version__ and env["scipy"] == scipy.__version__
    import numba
    import pybullet  # noqa: F401  (its version is only in the metadata)
    assert env["numba"] == numba.__version__
    assert env["pybullet"] == version("pybullet")
    # The BLAS numpy calls and the one numba's kernels call (scipy's), each with its kernel.
    assert env["blas"], "no BLAS library found loaded"
    assert all(len(lib.split()) == 4 for lib in env["blas"]), env["blas"]
    config = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
    # numpy's own build record names the OpenBLAS it was linked with.
    assert any(f" {config['version']} " in lib for lib in env["blas"]), (config, env["blas"])


def test_every_trial_row_carries_the_environment_as_canonical_json():
    for row in (trial_row(_spec(), _record(), None, 9.0), trial_row(_spec(), None, "Boom", 9.0)):
        assert row["environment"] == environment_json()
        assert json.loads(row["environment"]) == numeric_environment()
    assert environment_json() == json.dumps(json.loads(environment_json()), sort_keys=True,
                                            separators=(",", ":"))


def _env(**change: object) -> str:
    return json.dumps(numeric_environment() | change, sort_keys=True)


def test_report_names_one_environment(tmp_path):
    trials, forces = tiny_frames()
    write_dataset(tmp_path, trials.assign(environment=_env()), forces)
    result = build_report(tmp_path)
    md = (result.out / "report.md").read_text()
    assert f"Numerical environment (all {len(trials)} trials): numpy {np.__version__}" in md
    assert "Warning" not in md and result.environments.warning() is None


def test_report_warns_when_a_store_mixes_environments(tmp_path):
    trials, forces = tiny_frames()
    envs = np.where(np.arange(len(trials)) % 4 == 0, _env(numpy="9.9.9"), _env())
    write_dataset(tmp_path, trials.assign(environment=envs), forces)
    result = build_report(tmp_path)
    md = (result.out / "report.md").read_text()
    assert "**Warning: 2 numerical environments**" in md
    # Only what differs is named, with each environment's count.
    n_new = int((np.arange(len(trials)) % 4 == 0).sum())
    assert f"  - {n_new:,} trials: numpy 9.9.9" in md
    assert f"  - {len(trials) - n_new:,} trials: numpy {np.__version__}" in md
    assert "differ in numpy:" in md and "scipy" not in md.split("differ in")[1].split("\n")[0]
    assert "2 numerical environments" in str(result.environments.warning())


def test_parts_written_before_the_column_read_as_not_recorded(tmp_path):
    trials, forces = tiny_frames()
    write_dataset(tmp_path, trials.assign(environment=_env()), forces, n_parts=2)
    first = sorted((tmp_path / "trials").glob("part-*.parquet"))[0]
    pq.write_table(pq.read_table(first).drop_columns(["environment"]), first)
    result = build_report(tmp_path)
    md = (result.out / "report.md").read_text()
    assert "**Warning: 2 numerical environments**" in md
    assert "trials: (not recorded)" in md
    counts = result.environments.counts
    assert sum(counts.values()) == len(trials) and "(not recorded)" in counts


def test_no_column_at_all_is_one_unrecorded_environment():
    trials, _ = tiny_frames()
    envs = environments_of(trials.drop(columns=["environment"], errors="ignore"))
    assert envs.counts == {"(not recorded)": len(trials)} and not envs.mixed
    assert "not recorded" in envs.lines()[0]
