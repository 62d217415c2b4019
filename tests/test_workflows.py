"""Notebook set-up (drinklib.app.workflows) and the one UE-ADL data lookup (drinklib.io.ue_adl)."""

from __future__ import annotations

import json
import re
from dataclasses import replace

import numpy as np
import pytest
from drinklib.app.workflows import (
    broken_session_copy,
    cached_landmark_run,
    cached_run,
    notebook_dataset,
    tiny_train_config,
)
from drinklib.errors import DataError
from drinklib.io.ue_adl import find_ue_adl_root, ue_adl_search_path
from drinklib.prep.dataset import save_dataset, toy_dataset
from drinklib.prep.pipeline import preprocess_directory
from drinklib.synth.protocol import generate_protocol


def _fake_ue_adl(folder):
    folder.mkdir(parents=True)
    (folder / "ADLinfo.xlsx").write_bytes(b"")
    return folder


def test_data_lookup_order(tmp_path, monkeypatch):
    monkeypatch.delenv("DRINKLIB_DATA", raising=False)
    shared = tmp_path / "shared"
    monkeypatch.setenv("DRINKLIB_SHARED", str(shared))
    assert ue_adl_search_path()[-1] == shared / "data" / "ue-adl"
    if ue_adl_search_path()[0].joinpath("ADLinfo.xlsx").is_file():
        pytest.skip("data/ue-adl exists in this checkout (make data): it comes first")
    assert find_ue_adl_root() is None
    _fake_ue_adl(shared / "data" / "ue-adl")
    assert find_ue_adl_root() == shared / "data" / "ue-adl"
    own = _fake_ue_adl(tmp_path / "mine")
    monkeypatch.setenv("DRINKLIB_DATA", str(own))
    assert ue_adl_search_path() == [own] and find_ue_adl_root() == own
    monkeypatch.setenv("DRINKLIB_DATA", str(tmp_path / "typo"))  # explicit and wrong: no fallback
    assert find_ue_adl_root() is None


def test_notebook_dataset_falls_back_to_labelled_synthetic_data(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DRINKLIB_DATA", str(tmp_path / "nowhere"))
    data = notebook_dataset(
        False, tmp_path / "ue_adl.npz", tmp_path / "out", toy_participants=2, toy_trials=2
    )
    assert data.synthetic and data.label == "SYNTHETIC " and "SYNTHETIC" in data.description
    assert len(data.dataset) == 2 * 4 * 2  # the fallback has 4x the smoke trials
    assert "make data" in capsys.readouterr().out
    smoke = notebook_dataset(
        True, tmp_path / "ue_adl.npz", tmp_path / "out", toy_participants=2, toy_trials=2
    )
    assert smoke.synthetic and len(smoke.dataset) == 4


def test_cached_run_reuses_its_run_and_refuses_another_config(tmp_path):
    data = save_dataset(
        tmp_path / "toy.npz", **toy_dataset(np.random.default_rng(0), 3, 3).arrays()
    )
    config = tiny_train_config(holdout_participants=("TOY003",), epochs=1)
    run = cached_run(config, data, tmp_path / "run", progress=False)
    stamp = (run / "model.pt").stat().st_mtime_ns
    assert cached_run(config, data, tmp_path / "run", progress=False) == run
    assert (run / "model.pt").stat().st_mtime_ns == stamp  # not retrained
    with pytest.raises(
        DataError, match=r"config\.json: a run of another config \(differs in seed\)"
    ):
        cached_run(
            tiny_train_config(holdout_participants=("TOY003",), epochs=1, seed=5),
            data,
            tmp_path / "run",
            progress=False,
        )
    # the same TrainConfig naming another architecture (e.g. after a change of the defaults)
    other = replace(config, model_config={**config.model_config, "dct_coefficients": 8})
    with pytest.raises(DataError, match=r"differs in architecture, model_config"):
        cached_run(other, data, tmp_path / "run", progress=False)


def test_cached_landmark_run_reuses_its_run_and_refuses_another_config(tmp_path):
    data = save_dataset(
        tmp_path / "toy.npz", **toy_dataset(np.random.default_rng(0), 3, 3).arrays()
    )
    run = cached_landmark_run(data, tmp_path / "lm", smoke=True)
    stamp = (run / "model.pt").stat().st_mtime_ns
    assert cached_landmark_run(data, tmp_path / "lm", smoke=True) == run
    assert (run / "model.pt").stat().st_mtime_ns == stamp
    with pytest.raises(DataError, match=r"differs in epochs"):
        cached_landmark_run(data, tmp_path / "lm", smoke=False)
    meta = json.loads((run / "config.json").read_text())
    del meta["landmark_config"]["texture"]  # a run from before the setting
    (run / "config.json").write_text(json.dumps(meta))
    with pytest.raises(DataError, match=r"differs in texture"):
        cached_landmark_run(data, tmp_path / "lm", smoke=True)


@pytest.mark.parametrize(
    "fault, message",
    [
        ("bad_value", r"'n/a' is not a number"),
        ("truncated", r"fields in the last row \(truncated file\?\)"),
    ],
)
def test_broken_session_copies_are_rejected_by_the_batch(tmp_path, fault, message):
    protocol = generate_protocol(tmp_path / "in", seed=0, n_participants=1, n_bottles=1, n_demos=1)
    broken = broken_session_copy(
        protocol.trial_dirs[0], tmp_path / "in" / "broken", "upperarm", fault
    )
    assert broken.is_file()
    report = preprocess_directory(
        "metamotion", tmp_path / "in", tmp_path / "out.npz", progress=False
    )
    assert report["n_accepted"] == 1 and report["n_rejected"] == 1
    assert "upperarm" in report["rejected"][0]["error"]
    assert re.search(message, report["rejected"][0]["error"])
