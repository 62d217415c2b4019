"""Latent analysis: probes on planted signals and shuffled labels, projections, adjacencies."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from drinklib.analysis.latent import (
    PHASES,
    adjacency_change,
    adjacency_summary,
    classification_probe,
    describe_adjacencies,
    phase_of_frames,
    project,
    ridge_probe,
    trial_embeddings,
    untrained_adjacencies,
    window_embeddings,
)
from drinklib.learn.run import TrainConfig, load_run
from drinklib.learn.train import train
from drinklib.prep.dataset import save_dataset, toy_dataset
from drinklib.viz.analysis_plots import adjacency_figure, latent_figure

torch.set_num_threads(1)


def _planted(rng, n_groups=8, per_group=20, dim=30):
    """SYNTHETIC embeddings: a known linear target and a class-dependent mean shift."""
    n = n_groups * per_group
    groups = np.repeat(np.arange(n_groups), per_group)
    x = rng.normal(size=(n, dim))
    w = rng.normal(size=(dim, 3))
    y = x @ w + rng.normal(scale=0.3, size=(n, 3))
    centres = rng.normal(scale=2.0, size=(n_groups, dim))
    x_class = x + centres[groups]
    return x, y, groups, x_class


def test_ridge_probe_recovers_planted_linear_signal(rng):
    x, y, groups, _ = _planted(rng)
    res = ridge_probe(x, y, groups=groups, rng=rng, name="planted")
    assert res.metric == "r2" and res.chance == 0.0
    assert res.score > 0.9
    assert res.fold_scores.shape == (5,) and np.all(res.fold_scores > 0.8)
    # Permuting the target destroys the relation: out-of-fold R^2 at or below zero.
    assert res.shuffled_score < 0.05
    assert res.cv.startswith("GroupKFold")


def test_ridge_probe_on_unrelated_target_is_not_above_zero(rng):
    x, _, groups, _ = _planted(rng)
    noise = rng.normal(size=(len(x), 2))
    res = ridge_probe(x, noise, groups=groups, rng=rng)
    assert res.score < 0.05


def test_classification_probe_planted_and_shuffled(rng):
    _, _, groups, x_class = _planted(rng)
    labels = np.array([f"P{g}" for g in groups])
    res = classification_probe(x_class, labels, rng=rng, name="participant")
    assert res.chance == pytest.approx(1 / 8)
    assert res.chance_proportional == pytest.approx(1 / 8)
    assert res.score > 0.9
    assert abs(res.shuffled_score - res.chance) < 0.1
    assert res.cv.startswith("StratifiedKFold")
    row = res.as_row()
    assert row["n"] == len(labels) and row["shuffled"] == res.shuffled_score


def test_classification_probe_without_signal_is_near_chance(rng):
    x = rng.normal(size=(160, 30))
    labels = np.repeat(np.arange(8), 20)
    res = classification_probe(x, labels, rng=rng)
    assert abs(res.score - 1 / 8) < 0.1


def test_unbalanced_classes_report_both_chance_levels(rng):
    labels = np.r_[np.zeros(60), np.ones(20), np.full(20, 2)]
    res = classification_probe(rng.normal(size=(100, 5)), labels, rng=rng)
    assert res.chance == pytest.approx(0.6)
    assert res.chance_proportional == pytest.approx(0.36 + 0.04 + 0.04)


def test_classification_probe_needs_two_classes(rng):
    with pytest.raises(ValueError, match="at least 2 classes"):
        classification_probe(rng.normal(size=(10, 3)), np.zeros(10), rng=rng)


def test_projection_shapes_and_seeding(rng):
    x, _, groups, x_class = _planted(rng, n_groups=4, per_group=10)
    coords, info = project(x_class, "pca", rng)
    assert coords.shape == (40, 2)
    assert np.all(np.diff(info["explained_variance_ratio"]) <= 0)
    a, _ = project(x_class, "tsne", np.random.default_rng(3))
    b, _ = project(x_class, "tsne", np.random.default_rng(3))
    np.testing.assert_allclose(a, b)
    with pytest.raises(ValueError, match="pca"):
        project(x, "umap", rng)


def test_latent_figure_one_dropdown_entry_per_colouring(rng):
    coords = rng.normal(size=(12, 2))
    fig = latent_figure(
        coords,
        {"participant": np.repeat(["A", "B", "C"], 4), "bottle x (m)": rng.normal(size=12)},
        title="SYNTHETIC test",
    )
    assert len(fig.data) == 4
    buttons = fig.layout.updatemenus[0].buttons
    assert [b.label for b in buttons] == ["participant", "bottle x (m)"]
    assert buttons[1].args[0]["visible"] == [False, False, False, True]
    assert "SYNTHETIC" in fig.layout.title.text


def test_phases_split_at_the_mouth_frame():
    phases = phase_of_frames(np.array([0, 29, 30, 89, 90, 149, 150, 179]), 89.0)
    assert phases.tolist() == [
        "reach",
        "reach",
        "to mouth",
        "to mouth",
        "back to table",
        "back to table",
        "return",
        "return",
    ]


def _planted_adjacency(t=30, v=4, rng=None):
    spatial = 0.01 * rng.normal(size=(t, v, v))
    spatial[:, 1, 2] = 1.0  # elbow -> wrist dominates
    spatial[10] *= 5.0  # frame 10 carries the most spatial weight
    temporal = 0.01 * rng.normal(size=(v, t, t))
    temporal += np.eye(t)[None] * 1.0
    temporal[:, :, :] += np.eye(t, k=1)[None] * 0.5  # output q reads input q - 1
    temporal[3] *= 2.0  # the hand has the largest temporal weights
    return [{"spatial": spatial, "temporal": temporal}]


def test_adjacency_summary_reads_planted_structure(rng):
    summary = adjacency_summary(_planted_adjacency(rng=rng))
    s = summary[0]
    assert s["top_pairs"][0][:2] == ("elbow", "wrist")
    assert s["top_frames"][0] == 10
    assert s["dominant_lag"] == 0
    assert s["local_share"] > 0.8  # uniform weights would give about 0.16
    assert s["lag_profile"][list(s["lags"]).index(1)] > s["lag_profile"][list(s["lags"]).index(-1)]
    lines = describe_adjacencies(summary)
    assert "elbow->wrist" in lines[0] and "lag +0" in lines[0] and "hand" in lines[0]
    fig = adjacency_figure(summary, title="planted")
    assert len(fig.data) == 2 and np.asarray(fig.data[0].z).shape == (4, 4)


def test_adjacency_summary_rejects_mismatched_shapes(rng):
    adj = [{"spatial": np.zeros((30, 4, 4)), "temporal": np.zeros((4, 20, 20))}]
    with pytest.raises(ValueError, match="layer 0"):
        adjacency_summary(adj)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    ds = toy_dataset(np.random.default_rng(5), n_participants=3, trials_per_participant=4)
    data = save_dataset(tmp_path_factory.mktemp("data") / "toy_synthetic.npz", **ds.arrays())
    cfg = TrainConfig(
        epochs=2,
        batch_size=8,
        holdout_participants=("TOY003",),
        model_config={"channels": (3, 8, 4, 8, 3), "decoder_layers": 2},
    )
    run = load_run(train(cfg, data, tmp_path_factory.mktemp("run") / "r", progress=False))
    return run, ds


def test_embeddings_of_a_trained_run(tiny_run):
    run, ds = tiny_run
    z = trial_embeddings(run, ds.joints)
    assert z.shape == (len(ds), 3 * 30 * 4)
    np.testing.assert_allclose(z, run.embed(ds.joints[:, :30]))
    w = window_embeddings(run, ds.joints, stride=30, return_joints=ds.return_joints)
    # 180 frames, windows starting at 0, 30, ..., 150: 6 per trial.
    assert w.latent.shape == (6 * len(ds), 360)
    assert w.start[:6].tolist() == [0, 30, 60, 90, 120, 150]
    np.testing.assert_allclose(w.latent[0], z[0], atol=1e-6)
    assert set(w.phase) == set(PHASES)
    assert w.phase[5] == "return" and w.phase[0] == "reach"
    summary = adjacency_summary(run.adjacencies())
    assert len(summary) == 4 and summary[0]["spatial_mean_abs"].shape == (4, 4)


def test_untrained_reference_is_seeded_and_compared(tiny_run):
    run, _ = tiny_run
    state = torch.random.get_rng_state()
    a = untrained_adjacencies(run, seed=1)
    b = untrained_adjacencies(run, seed=1)
    assert torch.equal(state, torch.random.get_rng_state())
    np.testing.assert_array_equal(a[0]["spatial"], b[0]["spatial"])
    trained = adjacency_summary(run.adjacencies())
    reference = adjacency_summary(a)
    lines = describe_adjacencies(trained, reference=reference)
    ratio = trained[0]["spatial_mean"] / reference[0]["spatial_mean"]
    assert f"mean |A| {ratio:.2f}" in lines[0]
    # Against itself every ratio is exactly 1.
    assert "mean |A| 1.00, mean |B| 1.00" in describe_adjacencies(reference, reference=reference)[0]


def test_adjacency_change_against_the_runs_own_initialisation(tiny_run):
    run, _ = tiny_run
    initial = untrained_adjacencies(run)
    same = adjacency_change(initial, initial)
    assert same[0]["spatial_corr"] == pytest.approx(1.0)
    assert same[0]["temporal_rel_change"] == pytest.approx(0.0)
    change = adjacency_change(run.adjacencies(), initial)
    # Two epochs move the weights a little: strongly correlated with, but not equal to, the init.
    assert all(0.5 < c["spatial_corr"] < 1.0 and c["spatial_rel_change"] > 1e-4 for c in change)
    other = adjacency_change(run.adjacencies(), untrained_adjacencies(run, seed=12345))
    assert abs(other[0]["spatial_corr"]) < 0.5
