"""Reading datasets: clear errors for what is missing, in-flight files skipped, forces
grouped by trial whatever their encoding."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from synthetic_dataset import tiny_frames, write_tiny

from analysis.cells import build_cells
from analysis.load import load_dataset, read_grouped_forces
from analysis.synthetic import write_dataset
from clutterbench import dataset
from clutterbench.errors import DatasetError


def test_missing_directory(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="no such dataset directory"):
        load_dataset(tmp_path / "nope")


def test_missing_trial_column_names_column_and_file(tmp_path: Path) -> None:
    root = write_tiny(tmp_path / "ds", n_parts=1, orphan=False)
    f = next((root / "trials").glob("*.parquet"))
    pq.write_table(pq.read_table(f).drop_columns(["layout_seed"]), f)
    with pytest.raises(DatasetError, match=r"part-synthetic-00000\.parquet.*layout_seed"):
        load_dataset(root)


def test_missing_force_column(tmp_path: Path) -> None:
    root = write_tiny(tmp_path / "ds", n_parts=1, orphan=False)
    f = next((root / "forces").glob("*.parquet"))
    t = pq.read_table(f)
    pq.write_table(t.rename_columns(["f" if n == "force" else n for n in t.column_names]), f)
    with pytest.raises(DatasetError, match="missing column.*force"):
        load_dataset(root)


def test_forces_parts_of_version_1_still_read(tmp_path: Path) -> None:
    """A store written before the forces table gained tick, link, taxel and s (its parts
    hold trial_key and force only) loads as before, its new columns null."""
    root = write_tiny(tmp_path / "ds", n_parts=1, orphan=False)
    f = next((root / "forces").glob("*.parquet"))
    before = pq.read_table(f)
    pq.write_table(before.select(["trial_key", "force"]), f)
    load_dataset(root)  # the report's reader: its columns are version 1's
    back = dataset.read_forces(root)
    assert back.column_names == dataset.FORCES_SCHEMA.names
    assert back["force"].equals(before["force"]) and back["tick"].null_count == back.num_rows


def test_missing_forces_table(tmp_path: Path) -> None:
    root = write_tiny(tmp_path / "ds", n_parts=1, orphan=False)
    for f in (root / "forces").iterdir():
        f.unlink()
    (root / "forces").rmdir()
    with pytest.raises(DatasetError, match="forces/"):
        load_dataset(root)


def test_no_trial_files(tmp_path: Path) -> None:
    (tmp_path / "ds" / "trials").mkdir(parents=True)
    with pytest.raises(DatasetError, match="no trial files"):
        load_dataset(tmp_path / "ds")


def test_duplicated_trial_key(tmp_path: Path) -> None:
    trials, forces = tiny_frames()
    trials.loc[1, "trial_key"] = trials.loc[0, "trial_key"]
    root = write_dataset(tmp_path / "ds", trials, {})
    with pytest.raises(DatasetError, match="duplicated trial_key"):
        load_dataset(root)


def test_in_flight_temporary_files_are_skipped(tmp_path: Path) -> None:
    root = write_tiny(tmp_path / "ds", orphan=False)
    (root / "trials" / ".tmp-part-x-00001.parquet").write_bytes(b"half a file")
    assert len(load_dataset(root).trials) == 16


def test_forces_grouped_by_cell_plain_or_dictionary_keys(tmp_path: Path) -> None:
    trials, forces = tiny_frames()
    root = write_dataset(tmp_path / "ds", trials, forces, n_parts=3)
    # One more file with plain (not dictionary) string keys, for an existing trial.
    key = trials.loc[0, "trial_key"]
    pq.write_table(pa.table({"trial_key": pa.array([key, "orphan"]),
                             "force": pa.array([9.5, 1.0], pa.float32())}),
                   root / "forces" / "part-plain-00000.parquet")
    # Its trials twin (here with no rows) is what makes a forces part count.
    schema = pq.read_schema(next((root / "trials").glob("*.parquet")))
    pq.write_table(schema.empty_table(), root / "trials" / "part-plain-00000.parquet")
    # Trial 0's row counts the extra sample, or the report would refuse the store.
    own = next(p for p in (root / "trials").glob("part-synthetic-*.parquet")
               if key in pq.read_table(p, columns=["trial_key"])["trial_key"].to_pylist())
    t = pq.read_table(own).to_pandas()
    t.loc[t["trial_key"] == key, "n_force_samples"] += 1
    pq.write_table(pa.Table.from_pandas(t, schema=pq.read_schema(own), preserve_index=False),
                   own)
    ds = load_dataset(root)
    cells = build_cells(ds.trials, ds.setting_columns)
    group = np.where(cells.valid, cells.trial_cell, -1)
    got = read_grouped_forces(ds, group, cells.n_cells, batch_size=3)  # many small batches
    assert got.n_orphans == 1 and got.n_excluded == 1  # the error trial's one sample
    for c in range(cells.n_cells):
        rows = np.flatnonzero(group == c)
        want = np.concatenate([forces[ds.trials.at[r, "trial_key"]] for r in rows]
                              + ([np.array([9.5], np.float32)] if 0 in rows else []))
        np.testing.assert_array_equal(np.sort(got.force[c]), np.sort(want))
        assert set(got.trial[c]) <= set(rows)


def test_lone_forces_part_is_ignored(tmp_path: Path) -> None:
    """A forces part without its trials twin (a crash between the writer's two renames)
    must not be counted, even when its trials were stored later by a rerun."""
    trials, forces = tiny_frames()
    root = write_dataset(tmp_path / "ds", trials, forces)
    before = load_dataset(root)
    key = trials.loc[0, "trial_key"]
    pq.write_table(pa.table({"trial_key": pa.array([key] * 3),
                             "force": pa.array([50.0] * 3, pa.float32())}),
                   root / "forces" / "part-crashed-00001.parquet")
    after = load_dataset(root)
    assert after.forces_files == before.forces_files


def test_analysis_reads_the_dataset_only() -> None:
    """analysis/ never imports the testbed, the controllers or the campaign runner; of the
    shared base it imports only the dataset module, the errors, the one way a picture is
    saved (``clutterbench.figures``: matplotlib and an atomic write, nothing of the
    testbed), the one way a parameter is checked (``clutterbench.params``) and the one way
    a command line is printed (``clutterbench.commands``), and its
    command line (``__main__.py``) the entry wrapper every command ends
    through and the strict-keys rule every command's configuration passes."""
    import ast

    forbidden = {"worlds", "controllers", "campaign"}
    allowed_base = {"clutterbench.dataset", "clutterbench.errors", "clutterbench.figures",
                    "clutterbench.params", "clutterbench.commands"}
    for path in (Path(__file__).resolve().parents[1] / "analysis").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or ""]
                if node.module == "clutterbench":  # from clutterbench import dataset
                    names = [f"clutterbench.{a.name}" for a in node.names]
            else:
                continue
            assert not {n.split(".")[0] for n in names} & forbidden, (path.name, names)
            base = {".".join(n.split(".")[:2]) for n in names if n.startswith("clutterbench")}
            cli = ({"clutterbench.entry", "clutterbench.keys"} if path.name == "__main__.py"
                   else set())
            assert base <= allowed_base | cli, (path.name, names)
