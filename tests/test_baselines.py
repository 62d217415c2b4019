"""Baselines: exact behaviour on constructed data, fitted on training trials only."""

from __future__ import annotations

import numpy as np
import pytest
from drinklib.learn.baselines import (
    BodyScaledTemplate,
    DMPBaseline,
    HoldLastPose,
    KNNTemplate,
    MeanTemplate,
    NearestNeighbour,
    ProMPBaseline,
    arm_length,
    fit_baselines,
)
from drinklib.prep.dataset import toy_dataset


@pytest.fixture(scope="module")
def toy():
    return toy_dataset(np.random.default_rng(3), n_participants=3, trials_per_participant=8)


def _mpjpe_mm(a, b):
    return 1000 * np.linalg.norm(a - b, axis=-1).mean()


def test_hold_last_pose(toy):
    reach = toy.joints[:4, :30]
    out = HoldLastPose().fit(toy.joints).predict(reach)
    assert out.shape == (4, 120, 4, 3)
    np.testing.assert_array_equal(out[:, 77], reach[:, -1])


def test_nearest_neighbour_returns_translated_demo(toy):
    nn = NearestNeighbour().fit(toy.joints[1:])
    shift = np.array([0.001, -0.002, 0.0005])
    query = toy.joints[1:2, :30] + shift  # a training reach, moved
    out = nn.predict(query)
    np.testing.assert_allclose(out[0], toy.joints[1, 30:] + shift, atol=1e-6)
    assert nn.neighbours(query)[0] == 0


def test_promp_recovers_low_rank_family():
    # trajectories = mean + a * mode: conditioning on the first 30 frames identifies a
    t = np.linspace(0, 1, 150)
    mean = np.stack([np.sin(np.pi * t), t**2, np.cos(t)], 1)[:, None, :] * [
        [1],
        [0.5],
        [0.3],
        [0.2],
    ]
    mode = np.stack([t, np.sin(2 * np.pi * t), t**3], 1)[:, None, :] * 0.1
    a = np.random.default_rng(0).normal(size=40)
    demos = mean[None] + a[:, None, None, None] * mode[None]
    p = ProMPBaseline(obs_std_m=1e-3).fit(demos[:30])
    pred = p.predict(demos[30:, :30])
    hold = HoldLastPose().predict(demos[30:, :30])
    assert _mpjpe_mm(pred, demos[30:, 30:]) < 5.0
    assert _mpjpe_mm(pred, demos[30:, 30:]) < 0.1 * _mpjpe_mm(hold, demos[30:, 30:])


def test_dmp_goes_to_demo_mouth_and_back_to_grasp(toy):
    dmp = DMPBaseline().fit(toy.joints[1:])
    # toy drinks peak near half-way (their lift is sin^2, a forward bulge moves the top earlier)
    assert (np.abs(dmp.mouth_frame_ - 59) <= 4).all()
    reach = toy.joints[:1, :30]
    out = dmp.predict(reach)
    k = dmp.nn_.neighbours(reach)[0]
    m = dmp.mouth_frame_[k]
    demo_mouth = toy.joints[1 + k, 30 + m]
    assert np.linalg.norm(out[0, m] - demo_mouth, axis=-1).max() < 0.02
    assert np.linalg.norm(out[0, -1] - reach[0, -1], axis=-1).max() < 0.02
    with pytest.raises(ValueError, match="train_joints"):
        DMPBaseline().fit(toy.joints[:, :100])


def test_baselines_on_unseen_participant_beat_hold(toy):
    train = toy.participant != "TOY003"
    fitted = fit_baselines(toy.joints[train])
    assert set(fitted) == {
        "hold-last-pose",
        "mean-template",
        "knn-template",
        "body-scaled-template",
        "nearest-neighbour",
        "promp",
        "dmp",
    }
    true = toy.joints[~train, 30:]
    errs = {n: _mpjpe_mm(b.predict(toy.joints[~train, :30]), true) for n, b in fitted.items()}
    for name in ("nearest-neighbour", "promp", "dmp"):
        assert errs[name] < 0.5 * errs["hold-last-pose"], errs


def test_bad_shapes_rejected(toy):
    with pytest.raises(ValueError, match=r"reach shape \(2, 29, 4, 3\)"):
        HoldLastPose().predict(np.zeros((2, 29, 4, 3)))
    with pytest.raises(ValueError, match="train_joints shape"):
        NearestNeighbour().fit(np.zeros((2, 120, 4, 3)))


def _one_motion(n=12, scale=None):
    """n copies of one drinking motion (the first toy trial), each translated (and scaled)."""
    toy = toy_dataset(np.random.default_rng(4), n_participants=1, trials_per_participant=1)
    base = toy.joints[0].astype(float)
    rng = np.random.default_rng(0)
    shifts = rng.normal(0, 0.05, (n, 1, 1, 3))
    factors = np.ones(n) if scale is None else rng.uniform(1 - scale, 1 + scale, n)
    return (base[None] - base[None, :1, :1]) * factors[:, None, None, None] + shifts


@pytest.mark.parametrize(
    "make",
    [MeanTemplate, lambda: KNNTemplate(k=3), lambda: KNNTemplate(scaled=True), BodyScaledTemplate],
)
def test_templates_reproduce_a_one_motion_dataset_exactly(make):
    demos = _one_motion()
    groups = np.repeat(["A", "B", "C"], 4)
    model = make().fit(demos[:9], groups=groups[:9])
    np.testing.assert_allclose(model.predict(demos[9:, :30]), demos[9:, 30:], atol=1e-12)


def test_body_scaled_template_follows_arm_length_and_mean_does_not():
    demos = _one_motion(scale=0.2)  # one motion, bodies 0.8x to 1.2x
    body = BodyScaledTemplate().fit(demos[:9])
    np.testing.assert_allclose(body.predict(demos[9:, :30]), demos[9:, 30:], atol=1e-12)
    mean_err = _mpjpe_mm(MeanTemplate().fit(demos[:9]).predict(demos[9:, :30]), demos[9:, 30:])
    assert mean_err > 1.0
    np.testing.assert_allclose(arm_length(demos[:1] * 2), 2 * arm_length(demos[:1]))


def test_knn_template_averages_the_k_closest_reaches_and_selects_k_by_participant():
    toy = toy_dataset(np.random.default_rng(3), n_participants=3, trials_per_participant=8)
    j = toy.joints.astype(float)
    knn = KNNTemplate(k=1).fit(j[1:])
    # k = 1 on a training reach: that trial's own drink displacement, added to the grasp pose
    np.testing.assert_allclose(knn.predict(j[1:2, :30]), j[1:2, 30:], atol=1e-12)
    picked = KNNTemplate().fit(j, groups=toy.participant)
    assert picked.k_ in picked.candidates
    assert picked.k_ == min(picked.validation_mm_, key=picked.validation_mm_.get)
    # k = all trials is the mean template
    everything = KNNTemplate(k=len(j)).fit(j)
    np.testing.assert_allclose(
        everything.predict(j[:3, :30]), MeanTemplate().fit(j).predict(j[:3, :30]), atol=1e-12
    )


def test_knn_template_texture_moves_from_the_mean_to_the_nearest_neighbour():
    toy = toy_dataset(np.random.default_rng(4), n_participants=3, trials_per_participant=8)
    j = toy.joints.astype(float)
    knn = KNNTemplate(k=5).fit(j[2:])
    reach = j[:2, :30]
    nearest = KNNTemplate(k=1).fit(j[2:]).predict(reach)
    np.testing.assert_allclose(knn.predict(reach, texture=1.0), nearest, atol=1e-12)
    np.testing.assert_allclose(
        knn.predict(reach, texture=0.5), (knn.predict(reach) + nearest) / 2, atol=1e-12
    )
    assert _mpjpe_mm(knn.predict(reach), nearest) > 1.0  # texture does change the drink
    # the texture of the template the model starts from (DrinkingModel.template): the same rule
    scaled = KNNTemplate(k=5, scaled=True).fit(j[2:])
    np.testing.assert_allclose(
        scaled.predict(reach, texture=1.0),
        KNNTemplate(k=1, scaled=True).fit(j[2:]).predict(reach),
        atol=1e-12,
    )
