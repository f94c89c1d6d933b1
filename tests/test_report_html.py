"""report.html: one self-contained page holding every figure of report.md, its tables with
anchors, and the commands that replay each cell's worst trials."""

from __future__ import annotations

import base64
import html
import io
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pandas as pd
import pytest
from PIL import Image

from analysis.report import ReportOptions, build_report
from analysis.synthetic import synthetic_campaign


class _Page(HTMLParser):
    """Every tag's attributes, by tag, and the text of each table cell."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: dict[str, list[dict[str, str | None]]] = {}
        self.cells: list[str] = []
        self._in_cell = False

    def handle_starttag(self, tag, attrs):
        self.tags.setdefault(tag, []).append(dict(attrs))
        if tag in ("td", "th"):
            self._in_cell = True
            self.cells.append("")

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self._in_cell = False

    def handle_data(self, data):
        if self._in_cell:
            self.cells[-1] += data


def test_the_html_report_embeds_every_figure_and_lists_the_worst_trials(tmp_path: Path):
    store = synthetic_campaign(tmp_path / "store", trials_per_cell=40, mean_samples=50,
                               error_rate=0.05)
    res = build_report(store, ReportOptions(n_resamples=50))
    md = (res.out / "report.md").read_text()
    page = _Page()
    page.feed((res.out / "report.html").read_text())
    # Every figure of report.md, embedded as a PNG that opens.
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", md)
    images = page.tags.get("img", [])
    assert len(figures) >= 3 and len(images) == len(figures)
    for img in images:
        src = img["src"] or ""
        assert src.startswith("data:image/png;base64,")
        with Image.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1]))) as im:
            assert im.format == "PNG" and im.size[0] > 300
    # Nothing fetched from elsewhere: no external script, style or image.
    for tag in ("script", "link", "img"):
        for attrs in page.tags.get(tag, []):
            assert not str(attrs.get("src") or attrs.get("href") or "").startswith("http")
    # Headings are anchors, and the table of contents links to them.
    ids = {a["id"] for a in page.tags.get("h2", []) if a.get("id")}
    assert {"table-1", "trials-worth-a-look"} <= ids
    assert {"#table-1", "#trials-worth-a-look"} <= {a.get("href") for a in page.tags["a"]}
    # Per cell, its worst trials: an error row first where the cell has one.
    trials = pd.read_parquet(store / "trials")
    cmd = [c for c in page.cells if c.startswith("clutter-trial store.path=")]
    assert len(cmd) == 3 * trials.groupby(["n_objects", "f_threshold", "controller"]).ngroups
    listed = {k for c in cmd for k in re.findall(r"trial\.key=([0-9a-f]+)", c)}
    for _, cell in trials.groupby(["n_objects", "f_threshold", "controller"]):
        errors = set(cell.loc[cell["outcome"] == "error", "trial_key"])
        failures = set(cell.loc[~cell["success"] & (cell["outcome"] != "error"), "trial_key"])
        assert len(errors & listed) == min(3, len(errors))
        assert len(failures & listed) == min(3 - len(errors & listed), len(failures))
    assert trials["outcome"].eq("error").sum() > 0  # the check above meant something
    assert "<th" in (res.out / "report.html").read_text()


_BROWSER = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which(
    "google-chrome")


# .ci/run installs Debian's chromium where it is missing and sets CLUTTERBENCH_BROWSER=1, so
# that in CI a missing browser fails this test instead of skipping it.
@pytest.mark.skipif(_BROWSER is None and not os.environ.get("CLUTTERBENCH_BROWSER"),
                    reason="no headless browser on this machine (Debian: apt-get install "
                           "chromium)")
def test_a_browser_opens_the_page_and_decodes_every_figure(tmp_path: Path):
    assert _BROWSER is not None, "CLUTTERBENCH_BROWSER=1 but no chromium on the PATH"
    store = synthetic_campaign(tmp_path / "store", trials_per_cell=20, mean_samples=30)
    res = build_report(store, ReportOptions(n_resamples=20))
    n_figures = len(re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", (res.out / "report.md")
                               .read_text()))
    # No background traffic (this machine's network is closed: refused connections by the
    # dozen otherwise), and a profile of its own.
    out = subprocess.run([_BROWSER, "--headless", "--no-sandbox", "--disable-gpu",
                          "--disable-background-networking", "--disable-component-update",
                          "--disable-sync", "--no-first-run", "--disable-quic",
                          f"--user-data-dir={tmp_path / 'profile'}",
                          "--virtual-time-budget=10000", "--dump-dom",
                          (res.out / "report.html").as_uri()],
                         capture_output=True, text=True, timeout=120)
    dom = out.stdout
    assert f'data-figures="{n_figures}"' in dom, (out.stderr[-2000:], dom[:500])
    assert n_figures >= 3


def test_strings_from_the_store_are_text_in_the_html_not_markup(tmp_path: Path):
    from synthetic_dataset import tiny_frames

    from analysis.synthetic import write_dataset

    trials, forces = tiny_frames()
    name = "<script>alert(1)</script><b>x</b>"
    trials["campaign"] = name
    trials["controller"] = trials["controller"].replace({"dyn": "<i>dyn</i>"})
    root = write_dataset(tmp_path / "ds", trials, forces)
    res = build_report(root, ReportOptions(figures=False, n_resamples=0))
    text = (res.out / "report.html").read_text()
    page = _Page()
    page.feed(text)
    assert len(page.tags["script"]) == 1  # the report's own sorting script, no other
    assert "b" not in page.tags and "i" not in page.tags
    assert html.escape(name, quote=False) in text and "&lt;i&gt;dyn&lt;/i&gt;" in text
    assert "<i>dyn</i>" in "".join(page.cells)  # shown as text in the tables
    assert name in (res.out / "report.md").read_text()  # the Markdown keeps the name as is


def test_replay_commands_are_quoted_so_a_store_path_with_a_space_pastes(tmp_path: Path):
    import shlex

    from synthetic_dataset import tiny_frames

    from analysis.synthetic import write_dataset

    trials, forces = tiny_frames()
    root = write_dataset(tmp_path / "my store, 2nd", trials, forces)
    res = build_report(root, ReportOptions(figures=False, n_resamples=0))
    md = (res.out / "report.md").read_text()
    commands = re.findall(r"`(clutter-trial [^`]*)`", md)
    assert len(commands) == 14  # up to three per cell: 3 + 3 in the first setting, 2 + 2 + 2 + 2
    for cmd in commands:
        args = shlex.split(cmd)
        assert args[0] == "clutter-trial" and len(args) == 5
        # The shell's word, as Hydra reads it (a comma unquoted would be a sweep).
        assert args[1] == f'store.path="{root}"'
        assert args[2].startswith("trial.key=") and args[2][10:] in set(trials["trial_key"])
