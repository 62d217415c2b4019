"""Baselines: exact behaviour on constructed data, fitted on training trials only."""

from __future__ import annotations

import numpy as np
import pytest

from drinklib.learn.baselines import (DMPBaseline, HoldLastPose, NearestNeighbour, ProMPBaseline,
                                fit_baselines, mouth_frames)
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
    query = toy.joints[1:2, :30] + shift          # a training reach, moved
    out = nn.predict(query)
    np.testing.assert_allclose(out[0], toy.joints[1, 30:] + shift, atol=1e-6)
    assert nn.neighbours(query)[0] == 0


def test_promp_recovers_low_rank_family():
    # trajectories = mean + a * mode: conditioning on the first 30 frames identifies a
    t = np.linspace(0, 1, 150)
    mean = np.stack([np.sin(np.pi * t), t**2, np.cos(t)], 1)[:, None, :] * [[1], [0.5], [0.3],
                                                                          [0.2]]
    mode = np.stack([t, np.sin(2 * np.pi * t), t**3], 1)[:, None, :] * 0.1
    a = np.random.default_rng(0).normal(size=40)
    demos = mean[None] + a[:, None, None, None] * mode[None]
    p = ProMPBaseline(obs_std_m=1e-3).fit(demos[:30])
    pred = p.predict(demos[30:, :30])
    hold = HoldLastPose().predict(demos[30:, :30])
    assert _mpjpe_mm(pred, demos[30:, 30:]) < 5.0
    assert _mpjpe_mm(pred, demos[30:, 30:]) < 0.1 * _mpjpe_mm(hold, demos[30:, 30:])


def test_dmp_goes_to_demo_mouth_and_back_to_grasp(toy):
    mf = mouth_frames(toy.events)
    assert (mf == 59).all()        # toy events: mouth half-way between grasp and release
    dmp = DMPBaseline().fit(toy.joints[1:], mouth_frame=mf[1:])
    reach = toy.joints[:1, :30]
    out = dmp.predict(reach)
    k = dmp.nn_.neighbours(reach)[0]
    demo_mouth = toy.joints[1 + k, 30 + 59]
    assert np.linalg.norm(out[0, 59] - demo_mouth, axis=-1).max() < 0.02
    assert np.linalg.norm(out[0, -1] - reach[0, -1], axis=-1).max() < 0.02
    with pytest.raises(ValueError, match="mouth_frame"):
        DMPBaseline().fit(toy.joints)


def test_baselines_on_unseen_participant_beat_hold(toy):
    train = toy.participant != "TOY003"
    fitted = fit_baselines(toy.joints[train], toy.events[train])
    assert set(fitted) == {"hold-last-pose", "nearest-neighbour", "promp", "dmp"}
    true = toy.joints[~train, 30:]
    errs = {n: _mpjpe_mm(b.predict(toy.joints[~train, :30]), true) for n, b in fitted.items()}
    for name in ("nearest-neighbour", "promp", "dmp"):
        assert errs[name] < 0.5 * errs["hold-last-pose"], errs


def test_bad_shapes_rejected(toy):
    with pytest.raises(ValueError, match=r"reach shape \(2, 29, 4, 3\)"):
        HoldLastPose().predict(np.zeros((2, 29, 4, 3)))
    with pytest.raises(ValueError, match="train_joints shape"):
        NearestNeighbour().fit(np.zeros((2, 120, 4, 3)))
