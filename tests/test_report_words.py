"""What the report's text calls things: a 3-D world by what it holds, counts in the right
number, and every ``n/a`` of the §7-§8 sections with its reason."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
from report_stores import planar_store, spatial_store

import analysis.figures as figures
from analysis.labels import direction_label, plural, world_label
from analysis.report import ReportOptions, build_report

#: A count of one with its noun in the plural.
_ONE_MANY = re.compile(r"(?<![\d.,])1 (objects|trials|samples|bodies|posts|thresholds)\b")


def test_plural_and_world_labels():
    assert plural(1, "trial") == "1 trial"
    assert plural(0, "trial") == "0 trials"
    assert plural(12_000, "sample") == "12,000 samples"
    assert plural(2, "body") == "2 bodies"
    assert plural(70, "leaf", "leaves") == "70 leaves"
    assert world_label("foliage", {"kind": "foliage", "n_trunks": 8, "n_leaves": 70}) == (
        "foliage (8 trunks, 70 leaves)")
    assert world_label("post_left_to_right", {"kind": "posts", "posts": [[0.5, 0.0]]}) == (
        "post left to right (1 post)")
    assert world_label("other", {"kind": "new"}) == "other"
    assert direction_label("post_right_to_left") == "right to left"
    assert direction_label("pooled") == "both directions, pooled"


def test_a_foliage_store_is_labelled_by_its_trunks_and_leaves(tmp_path: Path):
    store = spatial_store(tmp_path / "foliage", "foliage")
    res = build_report(store, ReportOptions(n_resamples=20))
    md = (res.out / "report.md").read_text()
    assert "foliage (8 trunks, 70 leaves), 5 N" in md
    assert "78 objects" not in md
    assert not _ONE_MANY.search(md), _ONE_MANY.search(md)


def test_a_planar_store_says_one_object(tmp_path: Path):
    store = planar_store(tmp_path / "planar")
    md = (build_report(store, ReportOptions(n_resamples=20)).out / "report.md").read_text()
    assert "1 object, 5 N" in md and "10 objects, 5 N" in md
    assert not _ONE_MANY.search(md), _ONE_MANY.search(md)


def test_every_n_a_of_fig18_says_why(tmp_path: Path):
    """Right to left at 15 N touches nothing: its statistics are n/a for want of contact,
    and its correlation has two thresholds only."""
    store = spatial_store(tmp_path / "post", "post")
    res = build_report(store, ReportOptions(n_resamples=20))
    md = (res.out / "report.md").read_text()
    section = md[md.index("## Fig. 18"):]
    section = section[:section.index("\n## ", 1)]
    assert section.count("n/a") > 0
    assert section.count("n/a") == section.count("n/a: ")
    assert "n/a: 2 thresholds with samples; r needs 3" in section
    assert "n/a: the post was not touched" in section and "n/a: no contact" in section
    corr = pd.read_csv(res.out / "fig18_correlation.csv")
    assert (corr["r_p99"].isna() == corr["why"].notna()).all()


def test_an_empty_fig12_panel_says_there_was_no_contact(tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch):
    drawn: list[list[str]] = []

    def keep_texts(fig: Any, path: Path, *args: Any, **kwargs: Any) -> Path:
        drawn.append([t.get_text() for ax in fig.axes for t in ax.texts])
        return Path(path)

    monkeypatch.setattr(figures, "save_figure", keep_texts)
    settings = pd.DataFrame({"label": ["touched, 5 N", "untouched, 5 N"],
                             "f_threshold": [5.0, 5.0]})
    curves = pd.DataFrame({"setting": "touched, 5 N", "controller": "dynamic_mpc",
                           "force": [0.0, 1.0, 2.0], "percent_above": [100.0, 50.0, 10.0]})
    table1 = pd.DataFrame({"setting": ["touched, 5 N", "untouched, 5 N"],
                           "controller": "dynamic_mpc", "n_valid": [4, 3],
                           "n_force_samples": [30, 0]})
    figures.plot_exceedance(curves, settings, ["dynamic_mpc"], tmp_path / "f.png", table1)
    (texts,) = drawn
    assert texts == ["no contact: not one force sample\nin 3 trials"]


def test_the_distance_plot_labels_centimetres_as_plain_numbers(tmp_path: Path,
                                                               monkeypatch: pytest.MonkeyPatch):
    """From 40 cm to 3 cm (about one decade): labels such as 5, 10, 20, never 4×10^0."""
    from report_stores import trial_tables

    import analysis.trial_plots as trial_plots

    labels: dict[str, list[str]] = {}

    def keep_ticks(fig: Any, path: Path, *args: Any, **kwargs: Any) -> Path:
        fig.canvas.draw()
        ax = fig.axes[0]
        labels[Path(path).name] = [t.get_text() for t in (*ax.get_yticklabels(),
                                                           *ax.get_yticklabels(minor=True))
                                   if t.get_text()]
        return Path(path)

    monkeypatch.setattr(trial_plots, "save_figure", keep_ticks)
    traj, forces = trial_tables()
    trial_plots.save_trial_plots(tmp_path, traj, forces, control_dt=0.04, f_threshold=5.0,
                                 success_radius=0.04, title="t")
    shown = labels["distance.png"]
    assert {"5", "10", "20"} <= set(shown), shown
    assert all(re.fullmatch(r"[\d.]+", s) for s in shown), shown


def test_every_trial_worth_a_look_has_its_animation_command_3d_too(tmp_path):
    """3-D trials animate now (clutter-trial trial.out): the report's commands say so."""
    store = spatial_store(tmp_path / "foliage", "foliage")
    build_report(store, ReportOptions(out=str(tmp_path / "report")))
    text = (tmp_path / "report" / "report.md").read_text()
    section = text[text.index("## Trials worth a look"):]
    commands = re.findall(r"`(clutter-trial [^`]*)`", section)
    assert commands and all("trial.out=" in c and ".mp4" in c for c in commands)
