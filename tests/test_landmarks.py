"""The landmark-conditioned generator: warp, DCT residual, toy run, generate contract, study."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace

import numpy as np
import pytest
import torch
from drinklib.analysis.comparison import discriminate_methods
from drinklib.cli import main
from drinklib.errors import DataError
from drinklib.learn.landmark_train import (
    POPULATION,
    LandmarkConfig,
    fit_generator,
    generate_landmark_dataset,
    load_landmark_run,
    train_landmarks,
)
from drinklib.learn.landmarks import (
    HAND,
    VARIANTS,
    DurationModel,
    LandmarkGCN,
    Landmarks,
    WarpedMean,
    dct_basis,
    fit_landmark_baselines,
)
from drinklib.prep.dataset import (
    KEYS,
    Dataset,
    load_dataset,
    participant_splits,
    save_dataset,
    split_trials,
    toy_dataset,
)
from drinklib.studies import landmark_study, naturalness
from drinklib.studies.landmark_study import BASE_TEXTURE, NO_TEXTURE, SELECTED, run_study
from scipy.spatial.transform import Rotation

torch.set_num_threads(1)


def _one_repeat(*args, **kwargs):
    return discriminate_methods(*args, **(kwargs | {"n_repeats": 1}))


@pytest.fixture(scope="module", autouse=True)
def _one_discriminator_repeat():
    """The studies' naturalness discriminator runs its folds once instead of three / five times:
    these tests check what the studies select and report, not the discriminator's spread."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(landmark_study, "discriminate_methods", _one_repeat)
        patch.setattr(naturalness, "discriminate_methods", _one_repeat)
        yield


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    root = tmp_path_factory.mktemp("landmarks")
    data = save_dataset(root / "toy.npz", **toy_dataset(np.random.default_rng(1), 4, 6).arrays())
    run = train_landmarks(
        LandmarkConfig(epochs=60, holdout_participants=("TOY004",)), data, root / "run"
    )
    return data, run


def test_warped_mean_hits_the_landmarks_at_its_key_frames():
    ds = toy_dataset(np.random.default_rng(2), 3, 4)
    lm = Landmarks.from_dataset(ds)
    warp = WarpedMean().fit(ds.joints)
    pred = warp.predict(lm)
    k = warp.key_frames
    assert k[0] == 0 and k[1] == 29 and 30 <= k[2] <= 148 and k[3] == 149
    np.testing.assert_allclose(pred[:, 0, HAND], lm.start, atol=1e-9)
    np.testing.assert_allclose(pred[:, 29, HAND], lm.grasp, atol=1e-9)
    np.testing.assert_allclose(pred[:, k[2], HAND], lm.mouth, atol=1e-9)
    np.testing.assert_allclose(pred[:, :, 0], np.broadcast_to(warp.mean[:, 0], pred[:, :, 0].shape))


def test_learned_residual_has_no_frequency_above_the_dct_basis():
    ds = toy_dataset(np.random.default_rng(3), 3, 4)
    lm = Landmarks.from_dataset(ds)
    model = LandmarkGCN("gcn-dct", dct_k=8)
    warp = WarpedMean().fit(ds.joints)
    model.set_statistics(warp, lm.features(), 0.1)
    with torch.no_grad():  # random weights: a non-zero residual
        for p in model.parameters():
            p.add_(0.05 * torch.randn_like(p))
    out = model.generate(lm)
    residual = out - warp.predict(lm)
    assert np.abs(residual).max() > 1e-4
    full = dct_basis(150, 150)
    high = np.einsum("kt,ntvc->nkvc", full[8:], residual)
    assert np.abs(high).max() < 1e-5 * np.abs(residual).max() * 150


def test_landmarks_validate_their_shapes():
    with pytest.raises(ValueError, match="landmark grasp has shape"):
        Landmarks(np.zeros(3), np.zeros(2), np.zeros(3), np.ones(3))
    with pytest.raises(ValueError, match="segment lengths must be > 0"):
        Landmarks(np.zeros(3), np.zeros(3), np.zeros(3), np.array([0.3, 0.0, 0.1]))


def test_duration_model_learns_a_dependence_and_median_baseline_ignores_it():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(80, 12))
    log_d = np.stack([0.2 * x[:, 0], 0.5 + 0.3 * x[:, 6]], axis=1)
    d = np.exp(log_d + rng.normal(0, 0.02, (80, 2)))
    ridge = DurationModel(1.0).fit(x[:60], d[:60])
    median = DurationModel(None).fit(x[:60], d[:60])
    err = lambda m: np.median(np.abs(m.predict(x[60:]) / d[60:] - 1))  # noqa: E731
    assert err(ridge) < 0.5 * err(median)
    assert np.allclose(median.predict(x[60:]), np.median(d[:60], axis=0), rtol=0.05)


def test_toy_landmarks_run_records_its_condition_and_beats_the_population_mean(toy):
    data, run_dir = toy
    meta = json.loads((run_dir / "config.json").read_text())
    assert meta["condition"] == "landmarks" and meta["landmark_config"]["variant"] in VARIANTS
    assert meta["test_trials"]["ids"] and all(
        i.startswith("TOY004/") for i in meta["test_trials"]["ids"]
    )
    assert POPULATION in meta["profiles"] and "TOY004" not in meta["profiles"]
    run = load_landmark_run(run_dir)
    ds = load_dataset(data)
    test = np.flatnonzero(ds.participant == "TOY004")
    fit = np.flatnonzero(ds.participant != "TOY004")
    lm = Landmarks.from_dataset(ds)
    pred, durations = run.generate(lm.subset(test))
    err = np.linalg.norm(pred - ds.joints[test], axis=-1).mean()
    mean = fit_landmark_baselines(ds.joints[fit], lm.subset(fit))["population mean"]
    err_mean = np.linalg.norm(mean.predict(lm.subset(test)) - ds.joints[test], axis=-1).mean()
    assert err < 0.8 * err_mean
    assert durations.shape == (len(test), 2) and np.all(durations > 0)


def test_generate_contract_for_a_landmarks_run_uses_landmarks_only(toy, tmp_path):
    data, run_dir = toy
    out = tmp_path / "gen.npz"
    assert main(["generate", "--run", str(run_dir), "--data", str(data), "--out", str(out)]) == 0
    ds = load_dataset(data)
    with np.load(out, allow_pickle=False) as z:
        joints, durations = z["joints"], z["phase_durations_s"]
        np.testing.assert_array_equal(z["trial"], ds.trial_ids)
        assert str(z["run_id"]).startswith("run-")
    assert joints.shape == (len(ds), 150, 4, 3) and joints.dtype == np.float32
    assert durations.shape == (len(ds), 2) and np.all(durations > 0)
    # Rotate every frame but the first about the shoulder: segment lengths, the start, the
    # dataset's grasp and mouth arrays are unchanged, so the output must be too.
    rot = Rotation.from_euler("z", 40, degrees=True).as_matrix()
    arrays = ds.arrays()
    arrays["joints"] = arrays["joints"].copy()
    arrays["joints"][:, 1:] = arrays["joints"][:, 1:] @ rot.T
    moved = Dataset(**{k: arrays[k] for k in KEYS}, path=None)
    again, again_d = generate_landmark_dataset(load_landmark_run(run_dir), moved)
    np.testing.assert_allclose(again, joints, atol=1e-5)
    np.testing.assert_allclose(again_d, durations, rtol=1e-5)


def test_generate_one_motion_csv(toy, tmp_path, capsys):
    _, run_dir = toy
    run = load_landmark_run(run_dir)
    p = run.profile_landmarks(POPULATION)
    out = tmp_path / "one.csv"
    grasp, mouth = p.grasp[0] + [0.03, 0.0, 0.0], p.mouth[0]
    argv = [
        "generate",
        "--run",
        str(run_dir),
        "--bottle",
        *map(str, grasp),
        "--mouth",
        *map(str, mouth),
        "--start",
        *map(str, p.start[0]),
        "--lengths",
        *map(str, p.lengths[0]),
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    lines = out.read_text().splitlines()
    assert lines[0].startswith("# landmarks (") and "body frame, metres" in lines[0]
    assert lines[1].split(",")[:3] == ["t_s", "phase", "shoulder_x"] and len(lines) == 152
    rows = np.array([[float(v) for v in ln.split(",")[2:]] for ln in lines[2:]])
    expected, _ = run.generate(Landmarks(p.start, grasp, mouth, p.lengths))
    # The skeleton written has exactly the given lengths (shoulder and hand path kept).
    from drinklib.learn.outputs import fit_lengths

    np.testing.assert_allclose(
        rows, fit_lengths(expected[0], p.lengths[0], "x").reshape(150, 12), atol=1e-6
    )
    segments = np.linalg.norm(np.diff(rows.reshape(150, 4, 3), axis=1), axis=-1)
    np.testing.assert_allclose(segments, np.broadcast_to(p.lengths[0], segments.shape), atol=1e-5)
    capsys.readouterr()
    assert (
        main(["generate", "--run", str(run_dir), "--bottle", "0", "0", "0", "--out", str(out)]) == 2
    )
    assert "give --data, or --bottle and --mouth" in capsys.readouterr().err


def test_one_motion_needs_a_landmarks_run(tmp_path, capsys):
    (tmp_path / "config.json").write_text('{"condition": "reach"}')
    assert (
        main(
            [
                "generate",
                "--run",
                str(tmp_path),
                "--bottle",
                "0",
                "0",
                "0",
                "--mouth",
                "0",
                "0",
                "0",
                "--out",
                str(tmp_path / "x.csv"),
            ]
        )
        == 2
    )
    assert "need a landmarks run" in capsys.readouterr().err
    with pytest.raises(DataError, match="condition 'reach'"):
        load_landmark_run(tmp_path)


def test_study_selects_on_validation_and_reports_every_method(toy, tmp_path):
    data, _ = toy
    ds = load_dataset(data)
    study = run_study(
        data,
        tmp_path / "study",
        participant_splits(ds, 2),
        seeds=(0,),
        base_config=LandmarkConfig(epochs=20),
    )
    for sel in study["selected"]:
        k = [s["split"] for s in study["selected"]].index(sel["split"])
        vals = {v: study["validation_mm"][v][k] for v in VARIANTS}
        assert sel["variant"] == min(vals, key=vals.get)
    s = study["summary"]
    for method in (SELECTED, "population mean", "nearest-landmark demo", "warped mean"):
        assert np.isfinite(s["mpjpe"][method]["mpjpe_mm"])
        assert "discriminator_accuracy" in s["naturalness"][method]
    assert set(s["durations"]) == {SELECTED, "training median"}
    assert sum(s["extrapolation"]["n"]) == len(ds)
    assert (tmp_path / "study" / "study.json").is_file()


def test_evaluate_cli_scores_a_landmarks_run_on_its_held_out_trials(toy, tmp_path, capsys):
    data, run_dir = toy
    out = tmp_path / "eval.json"
    assert main(["evaluate", "--run", str(run_dir), "--data", str(data), "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["condition"] == "landmarks" and result["participants"] == ["TOY004"]
    ds = load_dataset(data)
    test = np.flatnonzero(ds.participant == "TOY004")
    pred, _ = load_landmark_run(run_dir).generate(Landmarks.from_dataset(ds.subset(test)))
    expected = 1000 * np.linalg.norm(pred - ds.joints[test], axis=-1).mean()
    assert result["model"]["mpjpe_mm"] == pytest.approx(expected, rel=1e-6)
    assert set(result["baselines"]) == {"population mean", "nearest-landmark demo", "warped mean"}
    assert "| landmarks (" in capsys.readouterr().out


def test_a_truncated_landmarks_run_is_named(toy, tmp_path, capsys):
    _, run_dir = toy
    broken = tmp_path / "broken"
    shutil.copytree(run_dir, broken)
    data = (broken / "model.pt").read_bytes()
    (broken / "model.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(DataError, match=r"model\.pt: unreadable"):
        load_landmark_run(broken)
    assert main(["retarget", "--run", str(broken), "--out", str(tmp_path / "out")]) == 2
    assert "model.pt" in capsys.readouterr().err
    (broken / "config.json").write_text("{not json")
    with pytest.raises(DataError, match=r"config\.json: row 1, column '2': not JSON"):
        load_landmark_run(broken)


def test_full_texture_at_a_training_motion_s_landmarks_gives_that_motion_back():
    # ridge-dct before fitting has a zero residual: the output is the warped mean, and texture 1
    # adds the nearest training motion's deviation from the warped mean at its own landmarks.
    ds = toy_dataset(np.random.default_rng(4), 3, 4)
    lm = Landmarks.from_dataset(ds)
    warp = WarpedMean().fit(ds.joints)
    model = LandmarkGCN("ridge-dct", dct_k=8, bank_size=len(ds))
    model.set_statistics(warp, lm.features(), 0.1)
    model.set_texture_bank(np.asarray(ds.joints, float), lm)
    np.testing.assert_allclose(model.generate(lm), warp.predict(lm), atol=1e-5)
    np.testing.assert_allclose(model.generate(lm, texture=1.0), ds.joints, atol=1e-5)
    half = model.generate(lm, texture=0.5)
    np.testing.assert_allclose(half, 0.5 * (warp.predict(lm) + ds.joints), atol=1e-5)
    with pytest.raises(ValueError, match="no texture bank"):
        LandmarkGCN("ridge-dct", dct_k=8).generate(lm, texture=0.5)
    with pytest.raises(ValueError, match="texture"):
        LandmarkConfig(texture=1.5)


@pytest.mark.parametrize("variant", ["ridge-dct", "gcn-dct"])
def test_a_fitted_generator_s_texture_is_what_it_misses_not_its_deviation_from_the_base(variant):
    ds = toy_dataset(np.random.default_rng(6), 4, 4)
    lm = Landmarks.from_dataset(ds)
    train_idx, val_idx = np.arange(12), np.arange(12, 16)
    model, _, _, _ = fit_generator(
        LandmarkConfig(variant=variant, epochs=5, patience=5), ds, train_idx, val_idx
    )
    sub = lm.subset(train_idx)
    plain = model.generate(sub)
    with torch.inference_mode():
        residual = plain - model.base(sub).double().numpy()
    assert np.abs(residual).max() > 1e-3  # the learned part is not nothing
    # texture 1 at a training motion's landmarks: that motion, residual included once
    np.testing.assert_allclose(model.generate(sub, texture=1.0), ds.joints[train_idx], atol=1e-5)
    np.testing.assert_allclose(
        model.generate(sub, texture=0.5), 0.5 * (plain + ds.joints[train_idx]), atol=1e-5
    )


def test_study_can_choose_the_texture_without_the_test_participants(toy, tmp_path):
    data, _ = toy
    splits = participant_splits(load_dataset(data), 2)
    cfg = LandmarkConfig(epochs=5, patience=5)
    study = run_study(data, tmp_path / "study", splits, seeds=(0,), base_config=cfg, select=True)
    chosen = study["summary"]["texture_selection"]
    assert set(chosen) == {sp.name for sp in splits}
    for entry, sp in zip(study["selected"], splits):
        assert entry["texture"] == chosen[sp.name]["chosen"]
        assert chosen[sp.name]["rows"][0]["texture"] == 0.0
    # the generator without texture is reported beside exactly when some split uses texture
    assert (NO_TEXTURE in study["summary"]["mpjpe"]) == any(e["texture"] for e in study["selected"])


def test_study_reports_the_warped_mean_with_the_same_texture_and_no_residual(toy, tmp_path):
    data, _ = toy
    ds = load_dataset(data)
    splits = participant_splits(ds, 2)
    cfg = LandmarkConfig(epochs=3, patience=3, texture=0.6)
    study = run_study(data, tmp_path / "study", splits, seeds=(0,), base_config=cfg)
    p = {k: v[0] for k, v in study["predictions"].items()}
    assert BASE_TEXTURE in study["summary"]["naturalness"]
    lm = Landmarks.from_dataset(ds)
    feats = lm.features()
    for sp in splits:
        tr, _, te = split_trials(ds, replace(cfg, holdout_participants=sp.holdout_participants))
        warp = WarpedMean().fit(ds.joints[tr])
        # the nearest training motion by landmarks, and its deviation from the same warp
        nearest = tr[np.argmin(((feats[te, None] - feats[None, tr]) ** 2).sum(-1), axis=1)]
        deviation = ds.joints[nearest] - warp.predict(lm.subset(nearest))
        np.testing.assert_allclose(
            p[BASE_TEXTURE][te], warp.predict(lm.subset(te)) + 0.6 * deviation, atol=1e-5
        )
        assert not np.allclose(p[BASE_TEXTURE][te], p[SELECTED][te], atol=1e-4)


def test_subset_is_the_checked_constructor_on_rows():
    rng = np.random.default_rng(0)
    lm = Landmarks(*(rng.uniform(0.1, 0.5, (6, 3)) for _ in range(4)))
    for index in (2, [0, 3], np.array([True, False, True, False, False, True]), slice(1, 4)):
        sub = lm.subset(index)
        ref = Landmarks(lm.start[index], lm.grasp[index], lm.mouth[index], lm.lengths[index])
        for key in ("start", "grasp", "mouth", "lengths"):
            np.testing.assert_array_equal(getattr(sub, key), getattr(ref, key))
            assert getattr(sub, key).shape == (len(ref), 3)
