"""Results of different testbeds never mix: trial keys carry the testbed revision, and the
report refuses to pool revisions unless told which one to report."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hydra import compose, initialize_config_module
from synthetic_dataset import tiny_frames

import campaign.identity as identity_module
from analysis.load import load_dataset, read_grouped_forces
from analysis.report import ReportOptions, build_report
from analysis.synthetic import write_dataset
from campaign.cell import plan_cell
from campaign.config import register_configs
from clutterbench.errors import DatasetError
from worlds.revision import TESTBED_REVISION


def _plan(tmp_path: Path):
    register_configs()
    with initialize_config_module(config_module="conf", version_base="1.3"):
        cfg = compose("config", overrides=["controller=naive", "campaign.n_trials=3"])
    return plan_cell(cfg, tmp_path / "store")


def test_trial_keys_change_with_the_testbed_revision(tmp_path, monkeypatch):
    now = [s.key for s in _plan(tmp_path).specs]
    monkeypatch.setattr(identity_module, "TESTBED_REVISION", TESTBED_REVISION - 1)
    before = [s.key for s in _plan(tmp_path).specs]
    assert not set(now) & set(before)


def _two_revisions(tmp_path: Path) -> Path:
    """The tiny dataset; its 20-object trials stored as revision 1 by a writer that had
    no revision column, the others as the current revision."""
    trials, forces = tiny_frames()
    trials["testbed_revision"] = TESTBED_REVISION
    root = write_dataset(tmp_path / "ds", trials, forces, n_parts=1)
    f = next((root / "trials").glob("*.parquet"))
    t = pq.read_table(f)
    old = t.filter(pq.read_table(f).column("n_objects").to_numpy() == 20)
    new = t.filter(pq.read_table(f).column("n_objects").to_numpy() != 20)
    pq.write_table(old.drop_columns(["testbed_revision"]), f)
    pq.write_table(new, f.with_name("part-new-00000.parquet"))
    # Each batch is whole: its forces beside it.
    fp = root / "forces" / f.name
    samples = pq.read_table(fp)
    mine = np.isin(samples["trial_key"].cast(pa.string()).to_numpy(zero_copy_only=False),
                   new["trial_key"].to_numpy(zero_copy_only=False))
    pq.write_table(samples.filter(pa.array(~mine)), fp)
    pq.write_table(samples.filter(pa.array(mine)), fp.with_name("part-new-00000.parquet"))
    return root


def test_report_refuses_mixed_revisions_and_says_how_to_choose(tmp_path):
    root = _two_revisions(tmp_path)
    with pytest.raises(DatasetError, match=(
            rf"revision 1: 8 trials, revision {TESTBED_REVISION}: 8 trials.*"
            rf"report.testbed_revision={TESTBED_REVISION}")):
        load_dataset(root)


def test_report_keeps_the_chosen_revision_only(tmp_path):
    root = _two_revisions(tmp_path)
    new = load_dataset(root, testbed_revision=TESTBED_REVISION)
    assert set(new.trials["n_objects"]) == {80} and len(new.trials) == 8
    assert new.testbed_revision == TESTBED_REVISION and len(new.other_revision_keys) == 8
    old = load_dataset(root, testbed_revision=1)  # files without the column are revision 1
    assert set(old.trials["n_objects"]) == {20}
    # The other revision's samples are left out, not taken for orphans.
    g = read_grouped_forces(new, np.zeros(len(new.trials), int), 1)
    assert g.n_orphans == 0 and g.n_samples == 6 and g.n_excluded == 15
    res = build_report(root, ReportOptions(out=tmp_path / "rep", figures=False,
                                           testbed_revision=TESTBED_REVISION))
    md = (res.out / "report.md").read_text()
    assert f"Testbed revision: {TESTBED_REVISION} (8 stored trials of other revisions" in md
    with pytest.raises(DatasetError, match="no trials of testbed revision 7"):
        load_dataset(root, testbed_revision=7)
