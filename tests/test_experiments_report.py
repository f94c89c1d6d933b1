"""The report's §7-§8 sections (analysis/experiments.py) on a synthetic 3-D store: their
statistics equal numpy's on the same samples, intervals resample whole trials, and each
section appears exactly when the store holds its experiment."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest

from analysis.experiments import (
    cluster_bootstrap,
    fig18,
    fig18_correlation,
    load_spatial,
    table2,
    table3,
)
from analysis.options import ReportOptions
from analysis.report import build_report
from analysis.synthetic import complete_trials
from clutterbench import dataset
from worlds.record import TruthSamples

KINDS = {"foliage": "foliage", "post_left_to_right": "posts", "post_right_to_left": "posts",
         "multicontact_2": "posts"}


def _store(root, rng: np.random.Generator, worlds: dict[str, list[float]], n: int = 6
           ) -> dict[str, tuple[list[np.ndarray], list[np.ndarray]]]:
    """Trials of each world at each threshold, with skin and truth samples; returns per
    trial key its (skin, truth-on-posts) samples."""
    frames, skins, truths, kept = [], [], [], {}
    for world, thresholds in worlds.items():
        for f_thr in thresholds:
            for i in range(n):
                key = f"{world}-{f_thr:g}-{i}".ljust(32, "x")
                skin = rng.gamma(2.0, f_thr / 3, rng.integers(0, 40)).astype(np.float32)
                on_post = rng.gamma(2.0, f_thr / 2.5, rng.integers(1, 40)).astype(np.float32)
                ground = np.full(3, 0.7, np.float32)
                force = np.concatenate([on_post, ground])
                body = np.array(["post0"] * on_post.size + ["ground"] * 3, dtype=object)
                taxels = rng.integers(1, 4, force.size).astype(np.int16)
                top = (force / taxels).astype(np.float32)
                truths.append(TruthSamples(np.arange(force.size, dtype=np.int32), body, force,
                                           taxels, top))
                kept[key + "taxels"] = (taxels[:on_post.size], top[:on_post.size])
                skins.append(skin)
                kept[key] = (skin, on_post)
                frames.append({"trial_key": key, "controller": "dynamic_mpc_darci",
                               "outcome": "success" if i % 3 else "timeout",
                               "world": world, "f_threshold": f_thr, "trial_index": i,
                               "duration": 2.0 + i, "path_length": 0.3 + 0.01 * i,
                               "max_force": float(skin.max()) if skin.size else 0.0,
                               "max_force_truth": float(force.max()),
                               "n_force_samples": skin.size,
                               "world_params": json.dumps({"space": {"kind": KINDS[world],
                                                                     "name": world}})})
    trials = complete_trials(pd.DataFrame(frames))
    name, keys = "part-test-1-abcdef-00001.parquet", list(trials["trial_key"])
    # Samples first, then their trials twin, as the dataset's writer orders them.
    dataset.write_part(root, dataset.FORCES, name, dataset.forces_table(keys, skins), {})
    dataset.write_part(root, dataset.TRUTH, name, dataset.truth_table(keys, truths), {})
    dataset.write_part(root, dataset.TRIALS, name,
                       pa.Table.from_pandas(trials, schema=dataset.TRIALS_SCHEMA,
                                            preserve_index=False), {})
    return kept


def test_fig18_statistics_are_numpys_on_the_post_samples(tmp_path):
    rng = np.random.default_rng(0)
    kept = _store(tmp_path, rng, {"post_left_to_right": [5.0, 10.0, 15.0],
                                  "post_right_to_left": [5.0, 10.0, 15.0]})
    keys = [k for k in kept if not k.endswith("taxels")]
    data = load_spatial(tmp_path, keys)
    stats = fig18(data, ReportOptions(n_resamples=200))
    for _, r in stats.iterrows():
        mine = [k for k in keys if (r["direction"] == "pooled" or k.startswith(r["direction"]))
                and k.split("-")[1] == f"{r['f_threshold']:g}"]
        pooled = np.concatenate([kept[k][1 if r["source"] == "truth" else 0] for k in mine])
        assert r["n_trials"] == len(mine) and r["n_samples"] == pooled.size
        assert r["max"] == pytest.approx(pooled.max())
        assert r["p99"] == pytest.approx(np.percentile(pooled, 99))
        assert r["p50"] == pytest.approx(np.median(pooled))
        assert r["p99_lo"] <= r["p99"] + 1e-9 and r["p99"] <= r["p99_hi"] + 1e-9
    corr = fig18_correlation(stats)
    pooled_truth = stats[(stats.source == "truth") & (stats.direction == "pooled")]
    want = np.corrcoef(pooled_truth["f_threshold"], pooled_truth["p99"])[0, 1]
    got = corr[(corr.source == "truth") & (corr.direction == "pooled")]["r_p99"].iloc[0]
    assert got == pytest.approx(want)


def test_table2_rows_from_the_trials_and_samples(tmp_path):
    rng = np.random.default_rng(1)
    kept = _store(tmp_path, rng, {"foliage": [5.0]}, n=9)
    kept = {k: v for k, v in kept.items() if not k.endswith("taxels")}
    data = load_spatial(tmp_path, list(kept))
    frame = table2(data, ReportOptions(n_resamples=100), safety=15.0)
    col = frame.columns[0]
    assert frame.loc["Success rate", col].endswith("(6/9)")
    skins = [kept[k][0] for k in kept]
    maxima = [s.max() if s.size else 0.0 for s in skins]
    assert frame.loc["Avg. max. of all contact forces [N]", col].startswith(
        f"{np.mean(maxima):.1f}")
    over = np.concatenate(skins)
    assert frame.loc["Avg. of contact forces over f_thresh [N]", col].startswith(
        f"{over[over > 5.0].mean():.1f}")
    n_safe = sum(bool(s.size and s.max() > 15.0) for s in skins)
    assert frame.loc["Exceeded safety threshold (15 N)", col].startswith(
        f"{n_safe} trial{'' if n_safe == 1 else 's'} (")
    assert frame.loc["Avg. time to complete successful trials [s]", col].startswith(
        f"{np.mean([2.0 + i for i in range(9) if i % 3]):.2f}")
    assert frame.loc["Success rate", "paper (DARCI, dynamic MPC)"] == "85.7 % (90/105)"


def test_table3_per_test_from_the_posts_ground_truth(tmp_path):
    rng = np.random.default_rng(2)
    kept = _store(tmp_path, rng, {"multicontact_2": [5.0]})
    keys = [k for k in kept if not k.endswith("taxels")]
    data = load_spatial(tmp_path, keys)
    t3 = table3(data, ReportOptions(n_resamples=50))
    truth = t3[t3.source == "truth"].iloc[0]
    posts = [kept[k][1] for k in keys]
    taxels = np.concatenate([kept[k + "taxels"][0] for k in keys])
    top = np.concatenate([kept[k + "taxels"][1] for k in keys])
    pooled = np.concatenate(posts)
    assert truth["p99"][0] == pytest.approx(np.percentile(pooled, 99))
    assert truth["mean"][0] == pytest.approx(pooled.mean())
    assert truth["mean_max"][0] == pytest.approx(np.mean([p.max() for p in posts]))
    assert truth["max_max"] == pytest.approx(pooled.max())
    assert truth["share_within_2fthr"] == pytest.approx(np.mean(pooled <= 10.0))
    assert truth["paper"] == (15.9, 7.5, 13.8, 25.3)
    above = pooled > 5.0
    assert truth["share_above_fthr"] == pytest.approx(above.mean())
    several = above & (taxels >= 2) & (top <= 5.0)
    assert truth["share_explained"] == pytest.approx(several.sum() / above.sum())


def test_cluster_bootstrap_resamples_trials_not_samples():
    """Two trials of 1 000 identical samples each (0 and 10 N): a bootstrap of samples would
    put the mean within a hair of 5 N; resampling the two trials gives 0, 5 or 10 N."""
    rng = np.random.default_rng(3)
    est, lo, hi = cluster_bootstrap([np.zeros(1000), np.full(1000, 10.0)], np.mean, rng, 400,
                                    0.95)
    assert est == 5.0 and lo == 0.0 and hi == 10.0


def test_the_report_writes_the_sections_its_store_holds(tmp_path):
    rng = np.random.default_rng(4)
    _store(tmp_path, rng, {"post_left_to_right": [5.0, 10.0, 15.0], "multicontact_2": [5.0]})
    res = build_report(tmp_path, ReportOptions(n_resamples=20, figures=True))
    md = (res.out / "report.md").read_text()
    assert "Fig. 18: force tests against one post" in md
    assert "Table 3: multi-contact tests" in md
    assert "Table 2" not in md  # no foliage trials
    for name in ("fig18.csv", "fig18_correlation.csv", "fig18_post_forces.png",
                 "table3.csv"):
        assert (res.out / name).is_file()


def test_every_controller_has_one_colour_and_name_whatever_the_figure():
    from analysis.style import ORDER, STYLES, color, display_name

    assert set(ORDER) == set(STYLES)
    colours = [color(c) for c in ORDER]
    assert len(set(colours)) == len(colours)  # no two known controllers alike
    assert display_name("dynamic_mpc") == "dynamic MPC"
    assert color("my_new_controller") == color("my_new_controller")  # stable
    assert display_name("my_new_controller") == "my_new_controller"
