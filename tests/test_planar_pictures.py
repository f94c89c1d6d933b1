"""What the planar trial picture and animation tell (issue 40, item 3): the ending in every
frame, a legend entry for everything drawn, the time label clear of the obstacles, and
``trial.rate=auto`` skipping still stretches while the label keeps the simulated time."""

from __future__ import annotations

import re
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.transforms import Bbox
from PIL import Image

from controllers.naive import NaiveController
from worlds.params import TaskParams, WorldParams
from worlds.planar.animation import (
    STILL_FORCE,
    STILL_MOST,
    STILL_MOVE,
    Frame,
    FrameRecorder,
    _figure,
    save_animation,
    still_speedup,
)
from worlds.planar.clutter import make_layout
from worlds.planar.picture import trial_picture_figure
from worlds.planar.taxels import TaxelSkin
from worlds.planar.trial import run_trial


def _run(seed: int, timeout: float) -> tuple[Any, ...]:
    """A naive reach into 20 objects, its log kept and a frame every 4 ticks (×1 at 25 fps)."""
    world, task = WorldParams(n_objects=20), TaskParams(timeout=timeout)
    arm = world.validate()
    layout = make_layout(world, arm, seed)
    frames = FrameRecorder(np.asarray(arm.link_lengths, float), every=4)
    rec = run_trial(world, task, layout, NaiveController(arm, task.f_threshold,
                                                         world.control_dt),
                    arm=arm, log=True, probe=frames)
    return world, task, arm, layout, rec, frames


@pytest.fixture(scope="module")
def still_trial():
    """Layout seed 6: the arm comes to rest against the clutter and stays there, nearly
    still, until the 20 s timeout."""
    return _run(6, 20.0)


@pytest.fixture(scope="module")
def peak_trial():
    """Layout seed 3 stopped at 8 s: its largest force (7.4 s) is not at its end."""
    return _run(3, 8.0)


def _animation(trial, rate: float | None):
    _, task, _, layout, rec, frames = trial
    return _figure(frames, goal=np.asarray(layout.goal), success_radius=task.success_radius,
                   obstacle_radius=layout.radius, f_threshold=task.f_threshold,
                   outcome=rec.outcome, duration=rec.duration, title="naive | trial",
                   rate=rate)


def _texts(fig) -> list[str]:
    return [t.get_text() for t in fig.findobj(plt.Text) if t.get_visible()]


@pytest.mark.parametrize("rate", [1.0, None])
def test_the_first_frame_already_says_how_the_trial_ended(still_trial, rate):
    fig, draw = _animation(still_trial, rate)
    try:
        draw(0)
        fig.canvas.draw()
        assert still_trial[4].outcome == "timeout"
        assert any("timeout after 20.00 s" in t for t in _texts(fig)), _texts(fig)
        assert draw.clock.get_text().startswith("t =   0.00 s")
    finally:
        plt.close(fig)


def test_the_time_label_lies_outside_the_scene_and_inside_the_canvas(still_trial):
    fig, draw = _animation(still_trial, None)
    try:
        fig.canvas.draw()  # lays it out, as save_animation does before its first frame
        renderer = fig.canvas.get_renderer()
        scene = fig.axes[0]
        canvas = Bbox.from_bounds(0, 0, *fig.canvas.get_width_height())
        r = still_trial[3].radius
        discs = [Bbox(scene.transData.transform([c - r, c + r]))
                 for c in draw.obstacles.get_offsets()]
        for i in (0, draw.n - 1):
            draw(i)
            box = draw.clock.get_window_extent(renderer)
            assert not box.overlaps(scene.get_window_extent(renderer))
            assert canvas.containsx(box.x0) and canvas.containsx(box.x1)
            assert canvas.containsy(box.y0) and canvas.containsy(box.y1)
            assert discs and not any(box.overlaps(d) for d in discs)
        # The legend too lies outside both axes, whole.
        legend = fig.legends[0].get_window_extent(renderer)
        assert not any(legend.overlaps(a.get_window_extent(renderer)) for a in fig.axes)
        assert canvas.containsy(legend.y0) and canvas.containsx(legend.x1)
        labels = [t.get_text() for t in fig.legends[0].get_texts()]
        assert [x.split(" (")[0] for x in labels] == ["goal", "arm", "obstacle", "taxel force",
                                                      "f_thr 5 N"]
    finally:
        plt.close(fig)


def _label_times(fig, draw) -> tuple[list[float], list[str]]:
    times, texts = [], []
    for i in range(draw.n):
        draw(i)
        text = draw.clock.get_text()
        times.append(float(re.match(r"t = +([0-9.]+) s", text).group(1)))
        texts.append(text)
    return times, texts


def test_rate_auto_skips_the_still_stretch_and_keeps_the_simulated_time(still_trial,
                                                                       tmp_path):
    frames = still_trial[5].frames
    fig1, draw1 = _animation(still_trial, 1.0)
    fig, draw = _animation(still_trial, None)
    try:
        assert draw1.n == len(frames) == 500  # 20 s at 25 fps
        assert draw.n < 0.75 * draw1.n
        times, texts = _label_times(fig, draw)
        assert np.all(np.diff(times) > 0)
        assert times[0] == 0.0 and times[-1] == pytest.approx(frames[-1].t, abs=0.006)
        # The reach at ×1; the creep against the clutter after 12 s sped up.
        speedups = [int(re.search(r"×(\d+)", t).group(1)) for t in texts]
        assert sum(x == 1 for x in speedups) > 50 and "auto: ×1)" in texts[10]
        late = [x for x, t in zip(speedups, times, strict=True) if 12 < t < 18]
        assert min(late) >= 4 and all(", still" in t for t in texts if "×1)" not in t)
    finally:
        plt.close(fig)
        plt.close(fig1)
    _, task, _, layout, rec, rec_frames = still_trial
    out = save_animation(tmp_path / "auto.gif", rec_frames, goal=np.asarray(layout.goal),
                         success_radius=task.success_radius, obstacle_radius=layout.radius,
                         f_threshold=task.f_threshold, outcome=rec.outcome,
                         duration=rec.duration, rate=None, fps=25)
    with Image.open(out) as gif:
        assert gif.n_frames == draw.n


def _frame(t: float, x: float = 0.0, force: float | None = None) -> Frame:
    arm = np.array([[0.0, 0.0], [0.3 + x, 0.0]])
    c = 0 if force is None else 1
    return Frame(t, arm, np.zeros((2, 2)), np.zeros((c, 2)), np.zeros((c, 2)),
                 np.full(c, 0.0 if force is None else force))


def test_still_speedup_keeps_every_change_and_at_most_still_most_apart():
    # 5 moving frames, 60 still ones, a sub-tolerance creep, then a force change alone.
    frames = [_frame(0.04 * i, x=0.01 * i) for i in range(5)]
    frames += [_frame(0.04 * (5 + i), x=0.04) for i in range(60)]
    frames += [_frame(2.64, x=0.04 + 0.5 * STILL_MOVE)]  # within the tolerance: skipped
    frames += [_frame(2.68, x=0.04, force=1.0), _frame(2.72, x=0.04, force=1.0 + STILL_FORCE / 2),
               _frame(2.76, x=0.04, force=1.0 + 2 * STILL_FORCE)]
    kept = still_speedup(frames)
    index = [i for i, _ in kept]
    assert index[:5] == [0, 1, 2, 3, 4]  # moving: every frame, at ×1
    assert all(s == 1 for _, s in kept[:5])
    assert np.all(np.diff(index) <= STILL_MOST) and index[-1] == len(frames) - 1
    assert [i - j for (i, _), (j, _) in zip(kept[1:], kept[:-1], strict=True)] == \
        [s for _, s in kept[1:]]  # each speed-up is the frames it stands for
    assert 65 not in index  # the creep
    assert 66 in index  # a contact appears
    assert 67 not in index and 68 in index  # a force change below, then beyond 0.5 N
    assert len(kept) < len(frames) / 3


def test_the_picture_legend_names_every_kind_of_mark(peak_trial):
    world, task, arm, layout, rec, _ = peak_trial
    fig = trial_picture_figure(arm, layout, rec, q0=world.arm.q0,
                               skin=TaxelSkin.build(arm, world.taxel_spacing),
                               title="naive | trial", success_radius=task.success_radius)
    try:
        ax = fig.axes[0]
        legend = ax.get_legend()
        labels = [t.get_text() for t in legend.get_texts()]
        peak = next(x for x in labels if x.startswith("largest force (t = 7."))
        for wanted in ("start", "end", peak, "end-effector path", "obstacle (",
                       "taxels (orange outline)", "taxel forces (1 cm per N)",
                       "goal, 2 cm success radius"):
            assert any(x.startswith(wanted) for x in labels), (wanted, labels)
        # The orange outline's entry is drawn in the outline's colour.
        i = next(i for i, x in enumerate(labels) if x.startswith("taxels"))
        assert legend.legend_handles[i].get_color() == "tab:orange"
        # Every labelled line of the axes is in the legend; only the goal's centre mark
        # (explained by the goal's entry) has none.
        unlabelled = [ln for ln in ax.lines if ln.get_label().startswith("_")]
        assert [ln.get_marker() for ln in unlabelled] == ["+"]
        fig.tight_layout()  # as save_figure lays it out
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        box = legend.get_window_extent(renderer)
        assert not box.overlaps(ax.get_window_extent(renderer))  # beneath the scene
        assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1  # and not cut
        assert fig.bbox.y0 <= box.y0 and box.y1 <= fig.bbox.y1
        assert "timeout after 8.00 s" in ax.get_title()
    finally:
        plt.close(fig)
