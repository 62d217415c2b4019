"""``drinklib retarget --run``: a landmarks run generates the whole motion -> checked UR5e files."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from drinklib.app.bottle_app import BottleApp, generate_for_scene
from drinklib.cli import main
from drinklib.learn.landmark_train import (
    POPULATION,
    LandmarkConfig,
    load_landmark_run,
    train_landmarks,
)
from drinklib.prep.dataset import save_dataset, toy_dataset
from drinklib.robot.scene import Scene

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("run")
    ds = toy_dataset(np.random.default_rng(0), 3, 4)
    data = save_dataset(tmp / "toy_synthetic.npz", **ds.arrays())
    train_landmarks(LandmarkConfig(epochs=30), data, tmp / "run")
    return ds, tmp / "run"


@pytest.mark.timeout(120)
def test_retarget_from_landmarks_run_is_the_apps_motion(trained, tmp_path, capsys):
    _, run = trained
    capsys.readouterr()
    rc = main(
        [
            "retarget",
            "--run",
            str(run),
            "--bottle",
            "0.35",
            "0.47",
            "--mouth",
            "0.05",
            "0.66",
            "0.43",
            "--out",
            str(tmp_path / "out"),
        ]
    )
    out = capsys.readouterr()
    assert rc == 0, out.err
    scene = Scene()
    desk_xy = scene.desk.to_desk([0.35, 0.47, 0.0])
    expected, _, _ = generate_for_scene(
        load_landmark_run(run), scene, POPULATION, desk_xy, (0.05, 0.66, 0.43)
    )
    state = BottleApp(run).update(desk_xy, (0.05, 0.66, 0.43), POPULATION, robot=False)
    np.testing.assert_array_equal(np.concatenate([state.human.reach, state.human.drink]), expected)
    unmoved, _, _ = generate_for_scene(load_landmark_run(run), scene, POPULATION, desk_xy)
    assert np.abs(unmoved - expected).max() > 1e-4  # --mouth reached the generator
    with np.load(tmp_path / "out" / "retarget.npz") as z:
        np.testing.assert_array_equal(z["human_joints"], expected)
        assert bool(z["generated"])
        np.testing.assert_allclose(z["tool_xyz"][29], [0.35, 0.47, 0.08], atol=3e-3)
    script = (tmp_path / "out" / "drink.script").read_text()
    assert "whole motion generated from the bottle, mouth" in script


@pytest.mark.timeout(120)
def test_retarget_participant_choice_and_a_reach_run_is_refused(trained, tmp_path, capsys):
    _, run = trained
    capsys.readouterr()
    assert (
        main(
            [
                "retarget",
                "--run",
                str(run),
                "--participant",
                "TOY002",
                "--out",
                str(tmp_path / "out"),
            ]
        )
        == 0
    )
    with np.load(tmp_path / "out" / "retarget.npz") as z:
        np.testing.assert_allclose(z["tool_xyz"][29], Scene().bottles[1], atol=3e-3)
    capsys.readouterr()
    assert (
        main(
            [
                "retarget",
                "--run",
                str(run),
                "--participant",
                "NOBODY",
                "--out",
                str(tmp_path / "out2"),
            ]
        )
        == 2
    )
    assert "participant 'NOBODY' not in the run" in capsys.readouterr().err
    reach_run = tmp_path / "reach_run"
    reach_run.mkdir()
    (reach_run / "config.json").write_text('{"condition": "reach"}')
    assert main(["retarget", "--run", str(reach_run), "--out", str(tmp_path / "out3")]) == 2
    assert "condition 'reach'" in capsys.readouterr().err


def test_retarget_run_missing(tmp_path, capsys):
    assert main(["retarget", "--run", str(tmp_path / "nope"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "nope/config.json: cannot read (No such file or directory)" in err
    assert err.count("\n") == 1
