"""Evaluation: JSON shape, baselines fitted on the run's training trials, CLI, tables, plot."""

from __future__ import annotations

import csv
import json
import shutil
from dataclasses import replace

import numpy as np
import pytest
import torch
from drinklib.cli import main
from drinklib.errors import DataError
from drinklib.learn.baselines import fit_baselines
from drinklib.learn.evaluate import errors_mm, evaluate_run, evaluation_figures, summarise
from drinklib.learn.run import TrainConfig
from drinklib.learn.train import train
from drinklib.prep.dataset import load_dataset, save_dataset, toy_dataset

torch.set_num_threads(1)
CFG = TrainConfig(
    model="ar-stsgcn",
    epochs=2,
    batch_size=8,
    holdout_participants=("TOY003",),
    model_config={"channels": (3, 16, 8, 16, 3), "decoder_layers": 2},
)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    ds = toy_dataset(np.random.default_rng(5), n_participants=3, trials_per_participant=5)
    return save_dataset(tmp_path_factory.mktemp("d") / "toy.npz", **ds.arrays())


@pytest.fixture(scope="module")
def runs(data, tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    ar = train(CFG, data, root / "ar", progress=False)
    one = train(replace(CFG, model="stsgcn-oneshot"), data, root / "one", progress=False)
    return ar, one


def test_summary_numbers():
    err = np.zeros((2, 120, 4))
    err[:, 30:60] = 4.0
    err[:, :, 3] += 2.0
    s = summarise("m", err)
    assert s["per_chunk_mm"] == pytest.approx([0.5, 4.5, 0.5, 0.5])
    assert s["per_joint_mm"]["hand"] == pytest.approx(3.0) and s["per_joint_mm"]["elbow"] == 1.0
    assert s["mpjpe_mm"] == pytest.approx(1.5)
    assert errors_mm(
        np.zeros((1, 120, 4, 3)), np.full((1, 120, 4, 3), 0.001)
    ).mean() == pytest.approx(1000 * 0.001 * 3**0.5)


def test_evaluate_run_json_shape(runs, data):
    ar, one = runs
    res = evaluate_run(ar, data, extra_runs=[one])
    assert res["model"]["name"] == "ar-stsgcn"
    assert set(res["baselines"]) == {
        "hold-last-pose",
        "mean-template",
        "knn-template",
        "body-scaled-template",
        "nearest-neighbour",
        "promp",
        "dmp",
        "stsgcn-oneshot",
    }
    assert res["n_trials"] == 5 and res["participants"] == ["TOY003"]
    assert res["seen_in_training"] == 0 and res["synthetic"] is True
    for entry in [res["model"], *res["baselines"].values()]:
        assert len(entry["per_chunk_mm"]) == 4
        assert np.mean(entry["per_chunk_mm"]) == pytest.approx(entry["mpjpe_mm"], rel=1e-6)
        assert set(entry["per_joint_mm"]) == {"shoulder", "elbow", "wrist", "hand"}
    # baselines were fitted on the run's training trials: nearest neighbour of a held-out
    # reach must come from them, so its error is the same when refitted on exactly those.
    from drinklib.learn.baselines import NearestNeighbour

    ds = load_dataset(data)
    meta = json.loads((ar / "config.json").read_text())
    nn = NearestNeighbour().fit(ds.joints[meta["training_trials"]["index"]])
    test = meta["test_trials"]["index"]
    e = errors_mm(nn.predict(ds.joints[test, :30]), ds.joints[test, 30:]).mean()
    assert res["baselines"]["nearest-neighbour"]["mpjpe_mm"] == pytest.approx(e)
    json.dumps(res)


def test_evaluate_named_participants_flags_seen(runs, data):
    res = evaluate_run(runs[0], data, participants=["TOY001"])
    assert res["participants"] == ["TOY001"] and res["seen_in_training"] + 0 >= 0
    meta = json.loads((runs[0] / "config.json").read_text())
    assert res["seen_in_training"] == sum(
        i.startswith("TOY001") for i in meta["training_trials"]["ids"]
    )
    with pytest.raises(DataError, match="participant.*'NOBODY'"):
        evaluate_run(runs[0], data, participants=["NOBODY"])


def test_another_dataset_is_evaluated_whole_with_baselines_from_the_training_trials(
    runs, data, tmp_path
):
    ds = toy_dataset(np.random.default_rng(6), n_participants=2, trials_per_participant=4)
    other = save_dataset(tmp_path / "other.npz", **ds.arrays())
    res = evaluate_run(runs[0], other)
    assert res["n_trials"] == 8 and "other.npz" in res["test_set"]
    train_ds, meta = load_dataset(data), json.loads((runs[0] / "config.json").read_text())
    idx = np.asarray(meta["training_trials"]["index"])
    nn = fit_baselines(train_ds.joints[idx])["nearest-neighbour"]
    expected = summarise("nn", errors_mm(nn.predict(ds.joints[:, :30]), ds.joints[:, 30:]))
    assert res["baselines"]["nearest-neighbour"]["mpjpe_mm"] == pytest.approx(expected["mpjpe_mm"])
    # the toy generator reuses participant names, so the run saw some of these trial ids
    assert res["seen_in_training"] == int(
        np.isin(load_dataset(other).trial_ids, train_ds.trial_ids[idx]).sum()
    )


def test_missing_or_changed_training_dataset_is_named(runs, data, tmp_path):
    other = save_dataset(
        tmp_path / "other.npz", **toy_dataset(np.random.default_rng(6), 2, 4).arrays()
    )
    moved = tmp_path / "run"
    shutil.copytree(runs[0], moved)
    config = json.loads((moved / "config.json").read_text())
    config["data"]["path"] = str(tmp_path / "gone.npz")
    (moved / "config.json").write_text(json.dumps(config))
    with pytest.raises(DataError, match=r"config\.json.*data\.path.*gone\.npz not found"):
        evaluate_run(moved, other)
    changed = save_dataset(
        tmp_path / "changed.npz", **toy_dataset(np.random.default_rng(9), 3, 5).arrays()
    )
    config["data"]["path"] = str(changed)
    (moved / "config.json").write_text(json.dumps(config))
    with pytest.raises(DataError, match=r"changed\.npz.*data hash"):
        evaluate_run(moved, other)


def test_figures_and_tables(runs, data, tmp_path):
    res, paths = evaluation_figures(runs[0], data, tmp_path / "fig", extra_runs=[runs[1]])
    md = (tmp_path / "fig" / "results.md").read_text()
    assert "SYNTHETIC" in md and "| ar-stsgcn |" in md and "TOY003" in md
    rows = list(csv.DictReader((tmp_path / "fig" / "results.csv").read_text().splitlines()))
    assert rows[0]["method"] == "ar-stsgcn" and len(rows) == 9
    assert float(rows[0]["mpjpe_mm"]) == pytest.approx(res["model"]["mpjpe_mm"], abs=0.01)
    png = (tmp_path / "fig" / "trajectories.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_cli_train_and_evaluate(data, tmp_path, capsys):
    run = tmp_path / "clirun"
    assert (
        main(
            [
                "train",
                "--data",
                str(data),
                "--out",
                str(run),
                "--epochs",
                "1",
                "--holdout-participants",
                "TOY002",
                "--quiet",
            ]
        )
        == 0
    )
    assert (run / "model.pt").is_file()
    out_json = tmp_path / "eval.json"
    assert main(["evaluate", "--run", str(run), "--data", str(data), "--json", str(out_json)]) == 0
    res = json.loads(out_json.read_text())
    assert res["participants"] == ["TOY002"] and res["model"]["mpjpe_mm"] > 0
    assert "| stsgcn-oneshot |" in capsys.readouterr().out  # the default model
    meta = json.loads((run / "config.json").read_text())
    assert meta["model_config"]["template"] == "knn-scaled"
    assert meta["model_config"]["dct_coefficients"] == 16 and meta["condition"] == "reach"
    paper = tmp_path / "paper"
    assert (
        main(
            [
                "train",
                "--data",
                str(data),
                "--out",
                str(paper),
                "--epochs",
                "1",
                "--paper-config",
                "--quiet",
            ]
        )
        == 0
    )
    meta = json.loads((paper / "config.json").read_text())
    assert meta["model_config"]["name"] == "ar-stsgcn" and meta["model_config"]["norm"] == "batch"
    assert meta["model_config"]["residual_output"] is False and meta["objective"]["velocity"] == 0
    capsys.readouterr()
    assert (
        main(
            [
                "evaluate",
                "--run",
                str(tmp_path / "nope"),
                "--data",
                str(data),
                "--json",
                str(out_json),
            ]
        )
        == 2
    )
    assert "nope/config.json" in capsys.readouterr().err
