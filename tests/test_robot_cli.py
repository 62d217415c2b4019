"""``drinklib retarget --run``: model rollout from a SYNTHETIC reach -> checked UR5e files."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from drinklib.cli import main
from drinklib.prep.dataset import save_dataset, toy_dataset
from drinklib.robot.scene import Scene
from drinklib.learn.train import TrainConfig, train

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("run")
    ds = toy_dataset(np.random.default_rng(0), 3, 4)
    data = save_dataset(tmp / "toy_synthetic.npz", **ds.arrays())
    # 25 epochs on 12 toy trials: the velocity term (the AR default) would leave this tiny run
    # too rough for the safety check; this test is about the CLI, not the objective.
    train(TrainConfig(epochs=25, patience=25, smooth_velocity=0.0), data, tmp / "run")
    return ds, tmp / "run"


@pytest.mark.timeout(120)
def test_retarget_from_trained_run(trained, tmp_path, capsys):
    ds, run = trained
    capsys.readouterr()
    rc = main(["retarget", "--run", str(run), "--bottle", "0.35", "0.47",
               "--mouth", "0.05", "0.66", "0.43", "--out", str(tmp_path / "out")])
    out = capsys.readouterr()
    assert rc == 0, out.err
    with np.load(tmp_path / "out" / "retarget.npz") as z:
        human = z["human_joints"]
        assert human.shape == (150, 4, 3)
        assert bool(z["synthetic_reach"])
        # reach ends where the heuristic puts the hand: mean grasp + the bottle's grid offset
        offset = np.array([0.35, 0.47, 0.0]) - Scene().bottles.mean(axis=0)
        offset[2] = 0.0
        expected = ds.joints[:, 29, 3].astype(float).mean(axis=0) + offset
        np.testing.assert_allclose(human[29, 3], expected, atol=1e-5)
        np.testing.assert_allclose(z["tool_xyz"][29], [0.35, 0.47, 0.08], atol=3e-3)
    script = (tmp_path / "out" / "drink.script").read_text()
    assert "synthetic reach: minimum-jerk from the dataset mean" in script


@pytest.mark.timeout(120)
def test_retarget_from_run_with_synth_reach(trained, tmp_path, capsys):
    _, run = trained
    capsys.readouterr()
    rc = main(["retarget", "--run", str(run), "--reach", "synth", "--seed", "3",
               "--out", str(tmp_path / "out")])
    out = capsys.readouterr()
    assert rc == 0, out.err
    script = (tmp_path / "out" / "drink.script").read_text()
    assert "synthetic reach: drinklib.synth.protocol participant, seed 3" in script
    with np.load(tmp_path / "out" / "retarget.npz") as z:
        assert z["human_joints"].shape == (150, 4, 3) and bool(z["synthetic_reach"])
        np.testing.assert_allclose(z["tool_xyz"][29], Scene().bottles[1], atol=3e-3)


def test_retarget_run_missing(tmp_path, capsys):
    assert main(["retarget", "--run", str(tmp_path / "nope"), "--out", str(tmp_path)]) == 2
    assert "config.json: no such file" in capsys.readouterr().err
