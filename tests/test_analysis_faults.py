"""The report on a damaged or inconsistent store: lost forces, repeated trials, damaged
pages, an interrupted report."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from synthetic_dataset import tiny_frames

from analysis import ReportOptions, build_report
from analysis.cells import build_cells
from analysis.load import load_dataset, read_grouped_forces
from analysis.synthetic import write_dataset
from clutterbench import dataset
from clutterbench.errors import DatasetError


def _forces(root: Path):
    ds = load_dataset(root)
    cells = build_cells(ds.trials, ds.setting_columns)
    return ds, read_grouped_forces(ds, np.where(cells.valid, cells.trial_cell, -1),
                                   cells.n_cells)


def test_lost_forces_part_is_refused_naming_the_trial_and_the_file(tmp_path):
    trials, forces = tiny_frames()
    root = write_dataset(tmp_path / "ds", trials, forces, n_parts=2)
    lost = sorted((root / "forces").glob("part-*.parquet"))[1]
    lost.unlink()
    with pytest.raises(DatasetError, match="lacks its forces part") as err:
        _forces(root)
    msg = str(err.value)
    assert lost.name in msg and "rerun the campaign" in msg
    gone = set(pq.read_table(root / "trials" / lost.name)["trial_key"].to_pylist())
    assert any(k in msg for k in gone)  # names one of the trials whose samples are gone
    # Those trials count as not stored: the resume's reader does not see them.
    assert not gone & set(dataset.read_trials(root, ["trial_key"])["trial_key"].to_pylist())


def test_truncated_forces_of_one_trial_are_refused(tmp_path):
    trials, forces = tiny_frames()
    key = next(k for k, v in forces.items() if len(v) > 1)
    root = write_dataset(tmp_path / "ds", trials, forces)
    f = next((root / "forces").glob("part-*.parquet"))
    t = pq.read_table(f)
    rows = np.flatnonzero(np.asarray(t["trial_key"].to_pylist(), object) == key)
    keep = np.ones(t.num_rows, bool)
    keep[rows[-1]] = False  # one sample of that trial lost
    pq.write_table(t.filter(pa.array(keep)), f)
    with pytest.raises(DatasetError, match=key):
        _forces(root)


def test_exact_repeats_of_a_trial_are_counted_once_and_reported(tmp_path):
    trials, forces = tiny_frames()
    root = write_dataset(tmp_path / "ds", trials, forces)
    ref_ds, ref = _forces(root)
    # A second writer stored the same (deterministic) trials again, with other wall times.
    for table in ("trials", "forces"):
        src = next((root / table).glob("part-*.parquet"))
        t = pq.read_table(src)
        if table == "trials":
            t = t.set_column(t.schema.get_field_index("wall_time"), "wall_time",
                             pa.array(np.full(t.num_rows, 99.0)))
        pq.write_table(t, root / table / "part-second-writer-00001.parquet")
    ds, got = _forces(root)
    assert len(ds.trials) == len(ref_ds.trials)
    assert len(ds.duplicates) == len(ref_ds.trials)
    for a, b in zip(ref.force, got.force, strict=True):
        np.testing.assert_array_equal(np.sort(a), np.sort(b))  # samples not doubled
    rep = build_report(root, ReportOptions(figures=False))
    assert "repeated row(s)" in (rep.out / "report.md").read_text()


def test_repeats_that_differ_are_refused_naming_the_columns(tmp_path):
    trials, forces = tiny_frames()
    root = write_dataset(tmp_path / "ds", trials, forces)
    src = next((root / "trials").glob("part-*.parquet"))
    t = pq.read_table(src)
    t = t.set_column(t.schema.get_field_index("outcome"), "outcome",
                     pa.array(["error"] * t.num_rows))
    pq.write_table(t, root / "trials" / "part-other-00001.parquet")
    # A second writer writes its batch whole: the forces twin too.
    fsrc = root / "forces" / src.name
    pq.write_table(pq.read_table(fsrc), root / "forces" / "part-other-00001.parquet")
    with pytest.raises(DatasetError, match="duplicated trial_key.*different.*outcome"):
        load_dataset(root)


def _flip_inside(f: Path, needle: bytes) -> None:
    data = bytearray(f.read_bytes())
    at = data.find(needle)
    assert at > 0
    data[at] ^= 0x01
    f.write_bytes(bytes(data))


def test_damaged_page_is_caught_by_its_checksum_and_the_part_named(tmp_path):
    trials, forces = tiny_frames()
    root = write_dataset(tmp_path / "ds", trials, forces)
    f = next((root / "trials").glob("part-*.parquet"))
    # Uncompressed, so that a flipped bit changes a stored value rather than the encoding.
    pq.write_table(pq.read_table(f), f, compression="none", write_page_checksum=True)
    _flip_inside(f, trials.loc[3, "trial_key"].encode())
    unchecked = pq.read_table(f)["trial_key"].to_pylist()
    assert trials.loc[3, "trial_key"] not in unchecked  # without checksums: silently wrong
    with pytest.raises(DatasetError, match="damaged") as err:
        load_dataset(root)
    assert f.name in str(err.value) and "out of the store" in str(err.value)


def test_store_writes_page_checksums_and_verifies_them(tmp_path):
    row_keys = [f"k{i:030d}" for i in range(50)]
    table = pa.table({"trial_key": row_keys, "x": np.arange(50.0)})
    dest = tmp_path / "ds" / "trials" / "part-h-1-abcdef-00001.parquet"
    dataset.write_parquet(table, dest)
    chunk = pq.ParquetFile(dest).metadata.row_group(0).column(0)
    start = chunk.dictionary_page_offset or chunk.data_page_offset
    data = bytearray(dest.read_bytes())
    data[start + chunk.total_compressed_size - 3] ^= 0x01  # in the last page's body
    dest.write_bytes(bytes(data))
    with pytest.raises(OSError, match="(?i)checksum"):
        pq.read_table(dest, page_checksum_verification=True)
    with pytest.raises(DatasetError, match=dest.name):
        dataset.read_part(dest)


def test_report_is_replaced_whole(tmp_path):
    trials, forces = tiny_frames()
    root = write_dataset(tmp_path / "ds", trials, forces)
    out = root / "report"
    out.mkdir()
    (out / "stale-from-an-older-report.csv").write_text("old")
    (out / "report.md").write_text("# an older report, written before the marker")
    build_report(root, ReportOptions(figures=False))
    assert not (out / "stale-from-an-older-report.csv").exists()
    assert (out / "report.md").exists() and (out / "table1.csv").exists()
    assert [p.name for p in root.iterdir() if p.name.startswith(".")] == []


def test_interrupted_report_leaves_the_old_one_untouched(tmp_path, monkeypatch):
    trials, forces = tiny_frames()
    root = write_dataset(tmp_path / "ds", trials, forces)
    build_report(root, ReportOptions(figures=False))
    before = {p.name: p.read_bytes() for p in (root / "report").iterdir()}
    import analysis.report as report

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "_report_md", boom)  # stop after some files are written
    with pytest.raises(KeyboardInterrupt):
        build_report(root, ReportOptions(figures=False))
    assert {p.name: p.read_bytes() for p in (root / "report").iterdir()} == before
    assert [p.name for p in root.iterdir() if p.name.startswith(".")] == []


def _with_schema_version(part: Path, version) -> None:
    t = pq.read_table(part)
    doc = dataset.read_provenance(t.schema) or {}
    meta = dataset.provenance({**doc, "schema_version": version})
    pq.write_table(t.replace_schema_metadata(meta), part, write_page_checksum=True)


@pytest.mark.parametrize("table", ["trials", "forces"])
def test_a_part_of_a_newer_schema_version_is_refused_naming_it_and_the_version(tmp_path,
                                                                               table):
    from campaign.store import ResultStore

    trials, forces = tiny_frames()
    root = write_dataset(tmp_path / "ds", trials, forces, n_parts=2)
    newer = sorted((root / table).glob("part-*.parquet"))[1]
    _with_schema_version(newer, dataset.SCHEMA_VERSION + 98)
    with pytest.raises(DatasetError) as err:
        _forces(root)  # the report
    msg = str(err.value)
    assert str(newer) in msg and f"schema version {dataset.SCHEMA_VERSION + 98}" in msg
    assert f"newer than this code's {dataset.SCHEMA_VERSION}" in msg
    if table == "trials":  # a resuming campaign reads the trials table: refused too
        with pytest.raises(DatasetError, match=newer.name):
            ResultStore(root).stored_outcomes()


def test_parts_of_older_schema_versions_read_as_today(tmp_path):
    trials, forces = tiny_frames()
    root = write_dataset(tmp_path / "ds", trials, forces, n_parts=2)
    ref_ds, ref = _forces(root)
    for part in sorted((root / "trials").glob("part-*.parquet")):
        _with_schema_version(part, 0)
    part = sorted((root / "forces").glob("part-*.parquet"))[0]
    _with_schema_version(part, "1")  # not a number: a note, never a refusal
    got_ds, got = _forces(root)
    assert got_ds.trials.equals(ref_ds.trials)
    assert len(got.force) == len(ref.force)
    for a, b in zip(got.force, ref.force, strict=True):
        np.testing.assert_array_equal(a, b)


def _two_solvers(root: Path, **extra) -> Path:
    """A store holding two solvers' trials under one controller name (and a second
    controller beside them): trial 0 of "dyn" twice, its parameters differing in solver."""
    params = ['{"alpha": 1.0, "solver": "daqp"}', '{"alpha": 1.0, "solver": "piqp"}',
              '{"alpha": 2.0}']
    return write_dataset(root, {
        "controller": ["dyn", "dyn", "qs"], "trial_index": [0, 0, 0],
        "outcome": ["success"] * 3, "trial_key": ["k-daqp", "k-piqp", "k-qs"],
        "controller_params": params, **extra})


def test_two_configurations_under_one_controller_name_are_refused_naming_what_differs(
        tmp_path):
    root = _two_solvers(tmp_path / "ds")
    with pytest.raises(DatasetError) as err:
        build_report(root, ReportOptions(figures=False))
    msg = str(err.value)
    assert "controller 'dyn' has several trials with trial_index=0" in msg
    assert 'controller_params.solver ("daqp" / "piqp")' in msg
    assert "alpha" not in msg and "trial_key" not in msg.split("differ in")[1]
    assert "controller.name=<name>" in msg
    # A controller's own parameters are no setting: every controller would be alone in one.
    assert "report.setting_columns" not in msg
    assert not (root / "report").exists()


def test_a_clash_in_a_plain_column_names_it_as_a_setting_column(tmp_path):
    root = _two_solvers(tmp_path / "ds", campaign=["a", "b", "a"])
    narrow = ("n_objects", "movable", "f_threshold")
    with pytest.raises(DatasetError) as err:
        build_report(root, ReportOptions(figures=False, setting_columns=narrow))
    msg = str(err.value)
    assert "campaign (a / b)" in msg
    assert "report.setting_columns=[n_objects,movable,f_threshold,campaign]" in msg
    # The suggested columns report it.
    build_report(root, ReportOptions(figures=False, setting_columns=(*narrow, "campaign")))


def test_the_backstop_of_matched_times_names_what_differs_in_the_columns_it_has(tmp_path):
    from analysis.matched import matched_success_times
    from analysis.synthetic import complete_trials

    trials = complete_trials({"controller": ["dyn", "dyn"], "trial_index": [0, 0],
                              "outcome": ["success"] * 2, "trial_key": ["a", "b"],
                              "task_params": ['{"timeout": 10}', '{"timeout": 20}']})
    cells = build_cells(trials, ("n_objects", "movable", "f_threshold"))
    with pytest.raises(DatasetError, match=r"task_params.timeout \(10 / 20\)"):
        matched_success_times(trials, cells)


def test_a_setting_column_the_store_lacks_is_refused_naming_the_columns(tmp_path):
    from clutterbench.errors import ConfigError

    trials, forces = tiny_frames()
    root = write_dataset(tmp_path / "ds", trials, forces)
    with pytest.raises(ConfigError) as err:
        build_report(root, ReportOptions(figures=False,
                                         setting_columns=("n_objects", "solver")))
    assert err.value.key == "report.setting_columns"
    msg = str(err.value)
    assert "'solver' is not a column of" in msg and "controller_params" in msg
    assert "several trials" not in msg and not (root / "report").exists()
