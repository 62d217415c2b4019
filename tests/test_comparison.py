"""Comparison of methods: human-space baselines, drink paths, hysteresis, discriminator, metrics
table, Fig. 3 writer."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest
import torch
from drinklib.analysis.comparison import (
    DISCRIMINATOR_FEATURES,
    close_return,
    discriminate,
    discriminate_methods,
    hysteresis_test,
    metrics_long,
    rollout_discontinuity,
    summary_table,
    wide_table,
)
from drinklib.analysis.drink_paths import DrinkPath, human_space_paths, robot_space_paths
from drinklib.analysis.human_baselines import (
    arm_angles,
    arm_fk,
    arm_ik,
    joint_space_drink,
    straight_line_drink,
)
from drinklib.analysis.metrics import hysteresis_area
from drinklib.prep.dataset import toy_dataset
from drinklib.viz.analysis_plots import fig3_figure
from drinklib.viz.plots import write_figure

torch.set_num_threads(1)


def test_discriminator_same_distribution_is_chance(rng):
    a = rng.normal(size=(150, 6))
    b = rng.normal(size=(150, 6))
    res = discriminate(a, b, rng=rng, method="same")
    assert abs(res.accuracy - 0.5) < 0.08
    assert res.ci_low < 0.5 + 0.08 and res.ci_high > 0.5 - 0.08
    assert res.fold_accuracies.shape == (5, 5)


def test_discriminator_different_distributions_is_perfect(rng):
    a = rng.normal(size=(100, 6))
    b = rng.normal(size=(100, 6)) + np.array([4.0, 0, 0, 0, 0, 0])
    for kind in ("logistic", "forest"):
        res = discriminate(a, b, rng=rng, classifier=kind, n_repeats=2)
        assert res.accuracy > 0.97
        assert res.ci_high <= 1.0


def test_discriminator_groups_and_missing_values(rng):
    a = rng.normal(size=(60, 3))
    b = rng.normal(size=(60, 3)) + 3.0
    a[0, 1] = np.nan
    b[5, 2] = np.inf
    groups = np.repeat(np.arange(6), 10)
    res = discriminate(a, b, rng=rng, human_groups=groups, other_groups=groups, n_repeats=1)
    assert res.accuracy > 0.95


def test_straight_line_hits_keys_with_trapezoid_timing():
    keys = np.array([[0.0, 0, 0], [0.1, 0, 0.3], [0.02, 0, 0]])
    p = straight_line_drink(keys, [0, 40, 120], 121)
    np.testing.assert_allclose(p[[0, 40, 120]], keys, atol=1e-12)
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1)
    assert speed[0] < 0.1 * speed[20] and speed[39] < 0.1 * speed[20]
    # Constant speed in the cruise phase: trapezoid, not minimum jerk.
    np.testing.assert_allclose(speed[12:28], speed[20], rtol=1e-9)
    with pytest.raises(ValueError, match="key frames"):
        straight_line_drink(keys, [0, 40, 100], 121)


def test_arm_kinematics_round_trip(rng):
    shoulder = np.zeros(3)
    elbow = np.array([0.05, -0.1, -0.25])
    hand = np.array([0.3, -0.05, -0.2])
    q = arm_angles(shoulder, elbow, hand)
    e2, h2 = arm_fk(q, shoulder, np.linalg.norm(elbow), np.linalg.norm(hand - elbow))
    np.testing.assert_allclose(e2, elbow, atol=1e-12)
    np.testing.assert_allclose(h2, hand, atol=1e-12)
    target = np.array([0.25, 0.05, 0.05])
    e = arm_ik(shoulder, target, elbow, 0.3, 0.33)
    assert np.linalg.norm(e - shoulder) == pytest.approx(0.3)
    assert np.linalg.norm(target - e) == pytest.approx(0.33)


def _arm_keys():
    """Three key poses of a 0.30 m / 0.33 m arm (reachable by construction)."""
    q = np.array([[1.9, -0.9, 0.3, 1.2], [1.7, 0.6, -0.4, 2.2], [1.95, -0.8, 0.2, 1.1]])
    shoulder = np.zeros((3, 3))
    elbow, hand = arm_fk(q, shoulder, 0.30, 0.33)
    return np.stack([shoulder, elbow, (elbow + hand) / 2, hand], axis=1)


def test_joint_space_drink_passes_keys_and_is_curved():
    kj = _arm_keys()
    hand, elbow = joint_space_drink(kj, [0, 51, 120], 121)
    np.testing.assert_allclose(hand[[0, 51, 120]], kj[:, 3], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(elbow, axis=1), 0.30, atol=1e-9)
    chord = kj[1, 3] - kj[0, 3]
    mid = hand[25] - kj[0, 3]
    off_line = np.linalg.norm(np.cross(mid, chord)) / np.linalg.norm(chord)
    assert off_line > 0.01


def test_arm_ik_out_of_reach_straightens_the_arm():
    e = arm_ik(np.zeros(3), np.array([1.0, 0, 0]), np.array([0.1, 0, -0.2]), 0.3, 0.33)
    np.testing.assert_allclose(e, [0.3, 0, 0], atol=1e-4)


def test_close_return_removes_endpoint_gap():
    out = np.linspace([0, 0, 0], [0.1, 0, 0.3], 50)
    back = np.linspace([0.1, 0, 0.3], [0.03, 0, 0], 50)[1:]
    p = np.r_[out, back]
    assert hysteresis_area(p[:50], p[49:]) > 1e-3
    closed = close_return(p, 49)
    assert hysteresis_area(closed[:50], closed[49:]) < 1e-12
    np.testing.assert_allclose(closed[-1], p[0], atol=1e-12)
    # A semicircle out and the diameter back keeps its area pi r^2 / 2.
    r = 0.1
    a = np.linspace(0, np.pi, 200)
    semi = np.stack([r - r * np.cos(a), np.zeros_like(a), r * np.sin(a)], axis=1)
    line = np.linspace(semi[-1], semi[0], 200)[1:]
    loop = np.r_[semi, line]
    c = close_return(loop, 199)
    assert hysteresis_area(c[:200], c[199:]) == pytest.approx(math.pi * r**2 / 2, rel=0.02)


@pytest.fixture(scope="module")
def toy_long():
    ds = toy_dataset(np.random.default_rng(1), n_participants=3, trials_per_participant=4)
    # A stand-in 'GNN': each demonstration smoothly shifted by a 2 mm-scale offset (same shape).
    shift = np.random.default_rng(2).normal(scale=0.002, size=(len(ds), 1, 1, 3))
    ramp = np.sin(np.linspace(0, np.pi, 120)) ** 2
    generated = ds.joints[:, 30:].astype(float) + shift * ramp[None, :, None, None]
    paths = human_space_paths(ds, generated, smooth_cutoff_hz=2.0)
    return ds, metrics_long(paths)


def test_table_has_every_metric_for_every_method(toy_long):
    ds, long = toy_long
    methods = ["human (synthetic)", "GNN", "GNN (low-passed)", "joint-space IK", "task-space line"]
    assert pd.unique(long["method"]).tolist() == methods
    summary = summary_table(long)
    metrics = set(summary.index.get_level_values(1))
    for key in (
        "sparc",
        "ldlj",
        "curvature_median_1_m",
        "straightness_outbound",
        "hysteresis_area_m2",
        "hysteresis_closed_m2",
        "frechet_closed_m",
        "min_jerk_r2",
    ):
        assert key in metrics
    for method in methods:
        part = summary.loc[method]
        assert set(part.index) == metrics
        # The toy hand returns exactly to the grasp point: whole-path straightness is inf.
        finite = part.drop(index="straightness")
        assert (finite["n"] == len(ds)).all()
        assert np.isfinite(finite["median"]).all()
    # The straight line retraces its way: no hysteresis once the endpoint gap is closed.
    assert summary.loc[("task-space line", "hysteresis_closed_m2"), "median"] < 1e-12
    assert summary.loc[("task-space line", "curvature_median_1_m"), "median"] < 1e-6
    assert summary.loc[("human (synthetic)", "hysteresis_closed_m2"), "median"] > 1e-3
    wide = wide_table(summary)
    assert list(wide.columns) == methods and "[" in wide.loc["sparc", "GNN"]


def test_hysteresis_test_and_discriminators(toy_long, rng):
    _, long = toy_long
    h = hysteresis_test(long, "task-space line", "human (synthetic)")
    assert h["median"] < 1e-12 and h["share_above"] == 0.0 and h["n"] == 12
    results = discriminate_methods(long, "human (synthetic)", rng=rng, n_repeats=2, n_splits=3)
    acc = {r.method: r.accuracy for r in results}
    assert set(acc) == {"GNN", "GNN (low-passed)", "joint-space IK", "task-space line"}
    assert acc["task-space line"] > 0.9
    # Smoothly shifted copies of the demonstrations keep their shape: not separable.
    assert acc["GNN"] < 0.75
    assert results[0].features == DISCRIMINATOR_FEATURES


def test_robot_space_paths_one_trial():
    ds = toy_dataset(np.random.default_rng(1), n_participants=1, trials_per_participant=1)
    generated = ds.joints[:, 30:].astype(float)
    paths = robot_space_paths(ds, generated, [0], max_iter=3)
    assert [p.method for p in paths] == [
        "human (robot)",
        "GNN (robot)",
        "joint-space IK (robot)",
        "task-space line (robot)",
    ]
    assert all(p.positions.shape == (121, 3) and isinstance(p, DrinkPath) for p in paths)
    # GNN == human here, so their retargeted tool paths agree.
    np.testing.assert_allclose(paths[0].positions, paths[1].positions, atol=1e-6)
    long = metrics_long(paths)
    assert np.isfinite(long["sparc"]).all()


def test_rollout_discontinuity_finds_planted_jumps():
    steps = np.full((2, 120, 3), 0.001 / np.sqrt(3))
    steps[:, [0, 30, 60, 90]] *= 20.0
    paths = np.concatenate([np.zeros((2, 1, 3)), np.cumsum(steps, axis=1)], axis=1)
    d = rollout_discontinuity(paths)
    assert d["within_step_mm"] == pytest.approx(1.0)
    assert d["boundary_step_mm"] == pytest.approx(20.0)
    with pytest.raises(ValueError, match="1 \\+ k"):
        rollout_discontinuity(paths[:, :100])


def test_fig3_writer_produces_png_and_html(tmp_path, chromium_path):
    t = np.linspace(0, 1, 50)
    gnn = np.stack([t, 0.1 * np.sin(np.pi * t), t**2], axis=1)
    ik = np.stack([t, np.zeros_like(t), t], axis=1)
    fig = fig3_figure(
        gnn,
        ik,
        markers={"bottle": gnn[0]},
        frame="robot base frame",
        title="test paths (SYNTHETIC)",
    )
    assert [d.name for d in fig.data] == ["GNN", "joint-space IK (trapezoid)", "bottle"]
    png, html = write_figure(fig, tmp_path / "figs", "fig3")
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    text = html.read_text(encoding="utf-8")
    assert "plotly" in text.lower() and "joint-space IK (trapezoid)" in text


def test_html_figures_share_one_offline_plotly_bundle(tmp_path):
    fig = fig3_figure(
        np.eye(3),
        np.eye(3)[::-1],
        markers={},
        frame="robot base frame",
        title="two tiny paths (SYNTHETIC)",
    )
    _, first = write_figure(fig, tmp_path, "a", png=False)
    _, second = write_figure(fig, tmp_path, "b", png=False)
    bundle = tmp_path / "plotly.min.js"
    assert bundle.stat().st_size > 1_000_000
    for html in (first, second):
        text = html.read_text(encoding="utf-8")
        assert 'src="plotly.min.js"' in text and len(text) < 200_000


def test_dtw_to_the_nearest_human_of_another_participant():
    ds = toy_dataset(np.random.default_rng(4), n_participants=3, trials_per_participant=3)
    human = [p for p in human_space_paths(ds, human_label="human") if p.method == "human"]
    copies = [dataclasses.replace(p, method="copy") for p in human]
    shifted = [
        dataclasses.replace(p, method="shifted", positions=p.positions + [0.05, 0, 0])
        for p in human
    ]
    long = metrics_long(human + copies + shifted, reference_method="human")
    dtw = {
        m: long[long["method"] == m]["dtw_nearest_reference_m"].to_numpy()
        for m in ("human", "copy", "shifted")
    }
    assert (dtw["human"] > 0).all()  # never matched with itself or its own participant
    np.testing.assert_allclose(dtw["copy"], dtw["human"])
    assert (dtw["shifted"] > dtw["human"]).mean() > 0.5
    assert "dtw_nearest_reference_m" not in metrics_long(human).columns
