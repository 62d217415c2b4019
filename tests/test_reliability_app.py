"""The sliders app turns every robot-side refusal into a REFUSED verdict, never an exception
(issue 12): a bottle out of the UR5e's reach, a mouth below the table. Data: SYNTHETIC toy
dataset, a small landmarks run."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from drinklib.app.bottle_app import BottleApp
from drinklib.app.bottle_view import robot_figure, speed_figure
from drinklib.errors import SafetyError
from drinklib.learn.landmark_train import LandmarkConfig, train_landmarks
from drinklib.prep.dataset import save_dataset, toy_dataset

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("run")
    ds = toy_dataset(np.random.default_rng(0), 3, 4)
    data = save_dataset(tmp / "toy_synthetic.npz", **ds.arrays())
    return BottleApp(train_landmarks(LandmarkConfig(epochs=20), data, tmp / "run"))


def _assert_refused_cleanly(app, state, reason, tmp_path):
    robot = state.robot
    assert not robot.safe and robot.retarget is None and robot.safety is None
    assert robot.verdict.startswith("REFUSED: ") and reason in robot.verdict, robot.verdict
    assert "\n" not in robot.verdict
    readouts = state.readouts()
    assert readouts["safety verdict"] == robot.verdict and "robot duration" not in readouts
    # The view still draws (a placeholder path titled with the verdict) and nothing is exported.
    assert "REFUSED" in robot_figure(app, state).layout.title.text
    assert len(speed_figure(state).data) == 2
    with pytest.raises(SafetyError, match=reason):
        app.export(state, tmp_path / "export")
    assert not (tmp_path / "export").exists() or not any((tmp_path / "export").iterdir())


def test_bottle_far_out_of_reach_is_a_refused_verdict(app, tmp_path):
    far = (2.0, 2.0)  # desk frame, m: about 2.5 m from the base, the UR5e reaches 0.85 m
    state = app.update(far, robot=True)
    _assert_refused_cleanly(app, state, "out of reach", tmp_path)
    # with_robot on a state computed without the robot gives the same verdict
    later = app.with_robot(app.update(far, robot=False))
    assert later.robot.verdict == state.robot.verdict


def test_mouth_below_the_table_is_a_refused_verdict(app, tmp_path):
    mouth = np.array(app.scene.mouth_xyz, float)
    mouth[2] = app.scene.table_height - 0.2
    state = app.update((0.0, 0.0), mouth, robot=True)
    _assert_refused_cleanly(app, state, "mouth", tmp_path)


def test_a_reachable_bottle_is_still_retargeted(app):
    state = app.update((0.0, 0.0), robot=True)
    assert state.robot.retarget is not None
    assert state.robot.verdict.split(":")[0] in ("SAFE", "REFUSED")
    assert state.robot.links.shape == (len(state.robot.retarget.trajectory.t), 8, 3)
