"""``python -m analysis`` run as a subprocess: one run that writes every file, one that
fails on purpose."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from synthetic_dataset import DYN, QS, samples, write_tiny

from analysis.synthetic import synthetic_prediction
from clutterbench.errors import ConfigError

REPO = Path(__file__).resolve().parents[1]


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    # This checkout first on the path: from another folder, ``-m analysis`` would run
    # whatever copy is installed (an editable install of another worktree, say).
    path = os.pathsep.join([str(REPO), *filter(None, [os.environ.get("PYTHONPATH")])])
    return subprocess.run([sys.executable, "-m", "analysis", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": path})


@pytest.mark.slow
def test_cli_writes_the_whole_report(tmp_path: Path) -> None:
    root = write_tiny(tmp_path / "ds", prediction=synthetic_prediction(n_predictions=20))
    out = tmp_path / "rep"
    proc = _run([f"store.path={root}", f"report.out={out}", "report.n_resamples=100"],
                tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "report:" in proc.stdout
    for name in ("report.md", "table1.md", "table1.csv", "table1.tex", "significance.md",
                 "significance.csv", "significance.tex", "speedup.md", "speedup.csv",
                 "speedup.tex", "fig12_exceedance.png", "fig12_exceedance.csv",
                 "success_rate.png", "time_to_complete.png", "prediction_accuracy.png",
                 "prediction_accuracy.csv"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    md = (out / "table1.md").read_text()
    block = md.split("**20 objects, 5 N**")[1].split("**80 objects")[0]
    assert "100.0 %" in block and "(3/3)" in block and "75.0 %" in block and "(3/4)" in block
    assert f"{np.percentile(samples(20, 5.0, DYN), 99):.1f}" in block
    assert f"{np.percentile(samples(20, 5.0, QS), 99.9):.1f}" in block
    assert "12.00" in block and "25.00" in block and "(n=2)" in block
    assert f"{25 / 12:.2f}" in (out / "speedup.md").read_text()
    report = (out / "report.md").read_text()
    assert "![" in report and "fig12_exceedance.png" in report and "Prediction accuracy" in report
    assert not (tmp_path / "outputs").exists()  # Hydra writes no run folder


def test_cli_fails_clearly_on_a_nonexistent_store(tmp_path: Path) -> None:
    proc = _run([f"store.path={tmp_path / 'missing'}"], tmp_path)
    assert proc.returncode == 2
    assert "dataset error" in proc.stderr and "no such dataset directory" in proc.stderr
    assert str(tmp_path / "missing") in proc.stderr
    assert "Traceback" not in proc.stderr


def test_cli_requires_store_path(tmp_path: Path) -> None:
    proc = _run([], tmp_path)
    assert proc.returncode == 2
    assert "store.path" in proc.stderr and "required" in proc.stderr


def test_cli_refuses_a_bad_report_option_naming_the_key(tmp_path: Path) -> None:
    root = write_tiny(tmp_path / "ds")
    proc = _run([f"store.path={root}", "report.confidence=1.5"], tmp_path)
    assert proc.returncode == 2
    assert "clutter-report: error: report.confidence=1.5" in proc.stderr
    assert "Traceback" not in proc.stderr and not (root / "report").exists()


def test_cli_refuses_a_setting_column_the_store_lacks(tmp_path: Path) -> None:
    root = write_tiny(tmp_path / "ds")
    proc = _run([f"store.path={root}", "report.setting_columns=[n_objects,solver]"], tmp_path)
    assert proc.returncode == 2, proc.stderr
    line = proc.stderr.strip()
    assert "\n" not in line and line.startswith("clutter-report: error: report.setting_columns=")
    assert "'solver' is not a column of" in line and "f_threshold" in line
    assert "Traceback" not in proc.stderr and not (root / "report").exists()


def _read_only(monkeypatch: pytest.MonkeyPatch, folder: Path) -> None:
    """Make ``folder`` and everything in it look read-only to os.access: the tests may run
    as root, whom permission bits do not stop, where a read-only mount would (access(2)
    answers EROFS there, for root too)."""
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: (not mode & os.W_OK and real(p, mode))
                        if str(p).startswith(str(folder)) else real(p, mode))


def test_a_read_only_stores_report_is_refused_before_reading_naming_report_out(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    import analysis.__main__ as app
    import analysis.report

    root = write_tiny(tmp_path / "ro")
    _read_only(monkeypatch, root)

    def no_read(*args, **kwargs):
        raise AssertionError("the store was read before its report folder was checked")

    monkeypatch.setattr(analysis.report, "load_dataset", no_read)
    monkeypatch.setattr(sys, "argv", ["clutter-report", f"store.path={root}"])
    with pytest.raises(SystemExit) as done:
        app.main()
    assert done.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith(f"clutter-report: error: report.out='{root}/report'")
    assert f"{root} is not writable" in err and "report.out=<a writable folder>" in err
    assert not (root / "report").exists()


def test_a_read_only_store_reports_into_a_writable_report_out(tmp_path: Path,
                                                               monkeypatch: pytest.MonkeyPatch
                                                               ) -> None:
    from analysis.report import check_out

    root = write_tiny(tmp_path / "ro")
    _read_only(monkeypatch, root)
    check_out(root, tmp_path / "elsewhere" / "report")  # creatable
    (tmp_path / "shared").mkdir()
    _read_only(monkeypatch, tmp_path / "shared")
    with pytest.raises(ConfigError, match="report.out") as err:
        check_out(root, tmp_path / "shared" / "sub" / "report")
    # The nearest folder that exists is named.
    assert f"{tmp_path / 'shared'} is not writable" in str(err.value)


def test_report_keys_are_the_options_fields() -> None:
    """conf/report.yaml's report.* is ReportOptions: every key of one is a field of the
    other, so the app, the library and the statistics read one declaration."""
    import dataclasses

    import yaml

    from analysis import ReportOptions

    doc = yaml.safe_load((REPO / "conf" / "report.yaml").read_text())["report"]
    assert set(doc) == {f.name for f in dataclasses.fields(ReportOptions)}
    # One controller order for clutter-report and the end-of-campaign report.
    assert tuple(doc["controllers"]) == ReportOptions().controllers


@pytest.mark.parametrize(("field", "value"), [
    ("confidence", 1.0), ("alpha", float("nan")), ("percentiles", (99.0, 100.0)),
    ("percentiles", ()), ("n_resamples", -1), ("seed", True), ("exceedance_points", 1),
    ("testbed_revision", -2),
])
def test_bad_options_are_refused_naming_the_key(field: str, value: object) -> None:
    from analysis import ReportOptions
    from clutterbench.errors import ConfigError

    with pytest.raises(ConfigError) as err:
        ReportOptions(**{field: value})  # type: ignore[arg-type]
    assert err.value.key == f"report.{field}"


def test_a_report_key_no_schema_declares_is_refused_naming_the_nearest(tmp_path: Path) -> None:
    """``+report.alpah=0.1`` (Hydra's own advice for a typo) must not be ignored."""
    root = write_tiny(tmp_path / "ds")
    proc = _run([f"store.path={root}", "+report.alpah=0.1"], tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "report.alpah=0.1: is not a key of the configuration; did you mean report.alpha?" \
        in proc.stderr
    assert not (root / "report").exists()


def test_a_bare_word_and_a_file_are_refused_saying_what_was_meant(tmp_path: Path) -> None:
    proc = _run(["results/x"], tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "'results/x' is not an override" in proc.stderr
    assert "did you mean store.path=results/x?" in proc.stderr
    (tmp_path / "afile").write_text("not a store")
    proc = _run([f"store.path={tmp_path / 'afile'}"], tmp_path)
    assert proc.returncode == 2 and "a file, not a dataset directory" in proc.stderr
