"""Every figure the report draws, for a small store of each world kind (planar and 3-D), and
a trial's plots: every text drawn lies inside its canvas (no title cut at an edge), and no
legend hides a data point of its axes.

The texts are those matplotlib draws while saving (a wrapper around ``Text.draw`` records
each one's window extent with the renderer that drew it), so tick labels outside the view,
which exist but are never drawn, are not counted.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.lines import Line2D
from matplotlib.text import Text
from report_stores import planar_store, spatial_store, trial_tables

from analysis.report import ReportOptions, build_report
from analysis.trial_plots import PLOT_FILES, save_trial_plots

#: Slack for anti-aliasing [px].
_SLACK = 1.0


@dataclass
class Saved:
    """What one ``savefig`` drew: the file, the texts outside the canvas and the legends
    over data points."""

    name: str
    n_texts: int = 0
    outside: list[str] = field(default_factory=list)
    covering: list[str] = field(default_factory=list)


def _legend_covers(fig: Figure) -> list[str]:
    """Legends inside their axes with a data point of those axes under them."""
    found = []
    for ax in fig.axes:
        legend = ax.get_legend()
        if not isinstance(legend, Legend) or not legend.get_visible():
            continue
        box = legend.get_window_extent()
        for line in ax.get_lines():
            if not isinstance(line, Line2D) or not line.get_visible():
                continue
            xy = np.asarray(line.get_xydata(), float)
            xy = xy[np.isfinite(xy).all(axis=1)]
            if not xy.size:
                continue
            px = line.get_transform().transform(xy)
            inside = ((px[:, 0] > box.x0) & (px[:, 0] < box.x1)
                      & (px[:, 1] > box.y0) & (px[:, 1] < box.y1))
            if inside.any():
                found.append(f"legend of {ax.get_title()!r} over {line.get_label()!r}")
    return found


@pytest.fixture
def saved(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[Saved]]:
    """Records, for every figure saved during the test, the texts drawn outside it."""
    records: list[Saved] = []
    current: list[Saved] = []
    draw, savefig = Text.draw, Figure.savefig

    def recording_draw(self: Text, renderer) -> None:  # type: ignore[no-untyped-def]
        draw(self, renderer)
        if not current or not self.get_visible() or not self.get_text().strip():
            return
        fig = self.get_figure(root=True)
        box, canvas = self.get_window_extent(renderer), fig.bbox
        current[-1].n_texts += 1
        if (box.x0 < -_SLACK or box.y0 < -_SLACK or box.x1 > canvas.width + _SLACK
                or box.y1 > canvas.height + _SLACK):
            where = (f"{self.get_text()!r} at x {box.x0:.0f}..{box.x1:.0f}, y {box.y0:.0f}.."
                     f"{box.y1:.0f} of {canvas.width:.0f}×{canvas.height:.0f} px")
            if where not in current[-1].outside:  # savefig may draw a text twice
                current[-1].outside.append(where)

    def recording_savefig(self: Figure, fname, *args, **kwargs):  # type: ignore[no-untyped-def]
        # An atomic write saves under ".tmp-<name>" first (clutterbench.dataset.atomic_path).
        current.append(Saved(Path(str(fname)).name.removeprefix(".tmp-")))
        try:
            out = savefig(self, fname, *args, **kwargs)
            current[-1].covering = _legend_covers(self)
        finally:
            records.append(current.pop())
        return out

    monkeypatch.setattr(Text, "draw", recording_draw)
    monkeypatch.setattr(Figure, "savefig", recording_savefig)
    yield records


def _check(records: list[Saved], expected: set[str]) -> None:
    names = {r.name for r in records}
    assert expected <= names, f"figures not drawn: {sorted(expected - names)}"
    assert all(r.n_texts > 0 for r in records)  # the recorder saw each figure's texts
    outside = {r.name: r.outside for r in records if r.outside}
    assert not outside, f"texts outside the canvas: {outside}"
    covering = {r.name: r.covering for r in records if r.covering}
    assert not covering, f"legends over data: {covering}"


def test_every_figure_of_a_planar_store_fits_its_canvas(tmp_path: Path, saved: list[Saved]):
    store = planar_store(tmp_path / "planar")
    res = build_report(store, ReportOptions(n_resamples=20, out=str(tmp_path / "report")))
    pngs = {p.name for p in res.out.glob("*.png")}
    assert pngs == {"fig12_exceedance.png", "success_rate.png", "time_to_complete.png",
                    "sweep_n_objects.png", "sweep_f_threshold.png",
                    "prediction_accuracy.png", "feasibility_density.png"}
    _check(saved, pngs)


@pytest.mark.parametrize(("campaign", "figures"), [
    ("foliage", {"fig12_exceedance.png", "success_rate.png", "time_to_complete.png",
                 "fig15_force_histogram.png"}),
    ("post", {"fig12_exceedance.png", "success_rate.png", "time_to_complete.png",
              "sweep_f_threshold.png", "fig18_post_forces.png"}),
])
def test_every_figure_of_a_spatial_store_fits_its_canvas(tmp_path: Path, saved: list[Saved],
                                                         campaign: str, figures: set[str]):
    store = spatial_store(tmp_path / campaign, campaign)
    res = build_report(store, ReportOptions(n_resamples=20, out=str(tmp_path / "report")))
    pngs = {p.name for p in res.out.glob("*.png")}
    assert pngs == figures
    _check(saved, pngs)


@pytest.mark.parametrize("contact", [True, False])
def test_a_trials_plots_fit_their_canvas(tmp_path: Path, saved: list[Saved], contact: bool):
    traj, forces = trial_tables(contact=contact)
    save_trial_plots(tmp_path, traj, forces, control_dt=0.04, f_threshold=5.0,
                     success_radius=0.04,
                     title="dynamic_mpc_darci, foliage (8 trunks, 70 leaves), 5 N, trial 71: "
                           "timeout at 15.0 s, max force 21.0 N")
    _check(saved, set(PLOT_FILES))
