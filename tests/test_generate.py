"""``drinklib generate``: the output contract, any dataset, determinism, bad input named."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from drinklib.cli import main
from drinklib.learn.generate import generate_dataset, write_generated
from drinklib.learn.run import TrainConfig, load_run
from drinklib.learn.train import train
from drinklib.prep.dataset import load_dataset, save_dataset, toy_dataset

torch.set_num_threads(1)
CFG = TrainConfig(
    model="stsgcn-oneshot",
    epochs=2,
    batch_size=8,
    holdout_participants=("TOY003",),
    model_config={
        "channels": (3, 8, 4, 8, 3),
        "decoder_layers": 2,
        "template": "knn",
        "dct_coefficients": 12,
    },
)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("gen")
    data = save_dataset(root / "toy.npz", **toy_dataset(np.random.default_rng(5), 3, 5).arrays())
    other = save_dataset(root / "other.npz", **toy_dataset(np.random.default_rng(6), 2, 4).arrays())
    return train(CFG, data, root / "run", progress=False), data, other


def test_generate_contract_on_another_dataset(setup, tmp_path):
    run_dir, _, other = setup
    out = tmp_path / "gen.npz"
    assert main(["generate", "--run", str(run_dir), "--data", str(other), "--out", str(out)]) == 0
    ds = load_dataset(other)
    with np.load(out, allow_pickle=False) as z:
        joints, trial, run_id = z["joints"], z["trial"], str(z["run_id"])
        assert z["synthetic"].all()
    assert joints.shape == (len(ds), 150, 4, 3) and joints.dtype == np.float32
    np.testing.assert_array_equal(joints[:, :30], ds.joints[:, :30])  # reach copied
    np.testing.assert_array_equal(trial, ds.trial_ids)  # same order
    run = load_run(run_dir)
    assert run_id == run.run_id and run_id.startswith("run-")
    np.testing.assert_allclose(joints[:, 30:], run.generate(ds.joints[:, :30]), atol=1e-6)
    assert not np.allclose(joints[:, 30:], np.repeat(ds.joints[:, 29:30], 120, axis=1))


def test_generate_is_deterministic(setup, tmp_path):
    run_dir, data, _ = setup
    a = write_generated(run_dir, data, tmp_path / "a.npz")
    b = write_generated(run_dir, data, tmp_path / "b.npz")
    with np.load(a) as za, np.load(b) as zb:
        assert np.array_equal(za["joints"], zb["joints"])
    run = load_run(run_dir)
    np.testing.assert_array_equal(generate_dataset(run, load_dataset(data)), np.load(a)["joints"])


def test_generate_bad_input_is_one_line(setup, tmp_path, capsys):
    run_dir, data, _ = setup
    assert (
        main(
            [
                "generate",
                "--run",
                str(tmp_path / "nope"),
                "--data",
                str(data),
                "--out",
                str(tmp_path / "x.npz"),
            ]
        )
        == 2
    )
    assert "nope/config.json" in capsys.readouterr().err
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"junk")
    assert (
        main(
            [
                "generate",
                "--run",
                str(run_dir),
                "--data",
                str(bad),
                "--out",
                str(tmp_path / "x.npz"),
            ]
        )
        == 2
    )
    assert "bad.npz" in capsys.readouterr().err
    assert not (tmp_path / "x.npz").exists()
