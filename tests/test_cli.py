"""The console script: ``train --config`` takes every TrainConfig field, ``--device`` any torch
device, and the commands do not call the CLI entry point themselves."""

from __future__ import annotations

import json
import re
from dataclasses import fields

import numpy as np
import pytest
from drinklib.cli import build_parser, main
from drinklib.learn.run import TrainConfig
from drinklib.prep.dataset import save_dataset, toy_dataset

from conftest import REPO


@pytest.fixture(scope="module")
def toy_npz(tmp_path_factory):
    """A SYNTHETIC toy dataset (3 participants x 4 trials)."""
    path = tmp_path_factory.mktemp("toy") / "toy.npz"
    return save_dataset(path, **toy_dataset(np.random.default_rng(0), 3, 4).arrays())


def test_train_config_file_sets_fields_and_the_resolved_config_is_written(toy_npz, tmp_path):
    config = {
        "epochs": 1,
        "batch_size": 4,
        "patience": 3,
        "milestones": [0.4, 0.9],
        "augment_yaw_deg": 5.0,
        "smooth_velocity": None,
        "holdout_participants": ["TOY003"],
        "model_config": {"channels": [3, 8, 4, 8, 3], "decoder_layers": 2},
    }
    (tmp_path / "c.json").write_text(json.dumps(config))
    out = tmp_path / "run"
    code = main(
        [
            "train",
            "--data",
            str(toy_npz),
            "--out",
            str(out),
            "--config",
            str(tmp_path / "c.json"),
            "--seed",
            "7",
            "--quiet",
        ]
    )
    assert code == 0
    resolved = json.loads((out / "train_config.json").read_text())
    assert set(resolved) == {f.name for f in fields(TrainConfig)}
    assert resolved["seed"] == 7  # the option overrides the file
    for key in (
        "epochs",
        "batch_size",
        "patience",
        "milestones",
        "augment_yaw_deg",
        "holdout_participants",
    ):
        assert resolved[key] == config[key], key
    assert resolved["model_config"]["decoder_layers"] == 2
    # The resolved file is itself a valid --config (repeat the run).
    again = tmp_path / "again"
    assert (
        main(
            [
                "train",
                "--data",
                str(toy_npz),
                "--out",
                str(again),
                "--config",
                str(out / "train_config.json"),
                "--quiet",
            ]
        )
        == 0
    )
    assert json.loads((again / "train_config.json").read_text()) == resolved


@pytest.mark.parametrize(
    "content, message",
    [
        (
            '{"epoch": 3}',
            r"c\.json: unknown key 'epoch'; expected one of the TrainConfig keys: model, seed",
        ),
        ('{"epochs": "ten"}', r"c\.json: key 'epochs' is \"ten\"; expected an integer"),
        ("[1, 2]", r"c\.json: holds \[1, 2\] \(list\); expected a JSON object"),
        ('{"epochs": ', r"c\.json: row 1, column '\d+': not JSON"),
        ('{"model": "gpt"}', r"c\.json: key 'model' is \"gpt\"; expected one of ar-stsgcn"),
        ('{"pretrain_data": 3}', r"c\.json: key 'pretrain_data' is 3; expected a string or null"),
        ('{"pretrain_data": "nowhere.npz"}', r"nowhere\.npz"),
    ],
)
def test_train_config_file_errors_are_one_line(toy_npz, tmp_path, capsys, content, message):
    (tmp_path / "c.json").write_text(content)
    code = main(
        [
            "train",
            "--data",
            str(toy_npz),
            "--out",
            str(tmp_path / "run"),
            "--config",
            str(tmp_path / "c.json"),
            "--quiet",
        ]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert re.search(message, err), err


@pytest.mark.parametrize("device", ["cpu", "cuda", "cuda:1", "mps", "meta"])
def test_device_takes_any_torch_device_string(device):
    args = build_parser().parse_args(["train", "--data", "d.npz", "--out", "o", "--device", device])
    assert args.device == device


def test_device_rejects_a_non_device(capsys):
    with pytest.raises(SystemExit) as stop:
        build_parser().parse_args(["train", "--data", "d.npz", "--out", "o", "--device", "gpu0"])
    assert stop.value.code == 2
    assert "'gpu0' is not a torch device" in capsys.readouterr().err


def test_no_library_module_calls_the_cli_entry_point():
    """The hidden loop cli -> commands -> ... -> cli.main is gone: nothing imports drinklib.cli."""
    pattern = re.compile(
        r"^\s*(from drinklib\.cli import|import drinklib\.cli|from drinklib import cli)", re.M
    )
    importers = [
        str(p.relative_to(REPO))
        for p in (REPO / "drinklib").rglob("*.py")
        if pattern.search(p.read_text())
    ]
    assert importers == []


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_demo_runs_every_step_without_the_cli_entry_point(tmp_path, capsys):
    out = tmp_path / "demo"
    assert (
        main(["demo", "--out", str(out), "--participants", "2", "--demos", "1", "--epochs", "1"])
        == 0
    )
    printed = capsys.readouterr().out
    for step in ("synth", "preprocess", "train", "evaluate", "retarget"):
        assert f"$ drinklib {step} " in printed, step
    assert json.loads((out / "evaluation.json").read_text())["model"]["mpjpe_mm"] > 0
    assert (out / "robot").is_dir() and any((out / "robot").iterdir())
