"""Oracles, duration ceiling and the participant learning curve (drinklib.studies.headroom)."""

from __future__ import annotations

import json
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from drinklib.cli import build_parser, main
from drinklib.errors import DataError
from drinklib.learn.baselines import MeanTemplate
from drinklib.learn.landmarks import HAND
from drinklib.prep.dataset import save_dataset, toy_dataset
from drinklib.prep.segmentation import mouth_frame
from drinklib.studies.headroom import (
    BEST_DEMO,
    BEST_MIXTURE,
    KNN,
    LANDMARK,
    MODEL,
    OTHERS_MEAN,
    OTHERS_WARPED,
    OWN_MEAN,
    OWN_WARPED,
    best_mixture,
    curve_plan,
    duration_ceiling,
    learning_curve,
    motion_headroom,
)
from drinklib.studies.results import HeadroomResult, LearningCurve, read_headroom
from drinklib.studies.statistics import log_line_crossing


def _repeating_people(n_people: int = 4, trials: int = 3):
    """A toy dataset where each person repeats one motion exactly; person 3 moves as the
    average of persons 0 and 1; bottle and mouth read off the motion itself."""
    ds = toy_dataset(np.random.default_rng(5), n_people, trials)
    j = np.asarray(ds.joints, dtype=float).copy()
    first = {p: np.flatnonzero(ds.participant == p)[0] for p in np.unique(ds.participant)}
    names = sorted(first)
    motion = {p: j[first[p]] for p in names}
    motion[names[3]] = 0.5 * (motion[names[0]] + motion[names[1]])
    for i, p in enumerate(ds.participant):
        j[i] = motion[p]
    mouth = j[np.arange(len(j)), mouth_frame(j[:, :, HAND]), HAND]
    return replace(
        ds,
        joints=j.astype(np.float32),
        bottle=j[:, 29, HAND].astype(np.float32),
        mouth=mouth.astype(np.float32),
    ), names


def test_oracles_are_exact_where_the_data_make_them_exact():
    ds, names = _repeating_people()
    res = motion_headroom(ds)
    drink, whole = res["drink_from_reach"], res["motion_from_landmarks"]
    assert drink[OWN_MEAN]["mpjpe_mm"] == pytest.approx(0.0, abs=1e-3)  # knows the person
    assert whole[OWN_WARPED]["mpjpe_mm"] == pytest.approx(0.0, abs=1e-3)
    # person 3 is a mixture of persons 0 and 1: the mixture oracle finds it, one demo does not
    assert drink[BEST_MIXTURE]["per_participant"][names[3]] == pytest.approx(0.0, abs=0.05)
    assert drink[BEST_DEMO]["per_participant"][names[3]] > 1.0
    for p in names:  # one demonstration and the mean are both convex mixtures
        row = {m: drink[m]["per_participant"][p] for m in drink}
        assert row[BEST_MIXTURE] <= min(row[BEST_DEMO], row[OTHERS_MEAN]) + 1e-3
    assert drink[OTHERS_MEAN]["mpjpe_mm"] > 5.0 and whole[OTHERS_WARPED]["mpjpe_mm"] > 1.0


def test_best_mixture_recovers_known_convex_weights():
    bank = np.random.default_rng(0).normal(size=(5, 40, 3))
    w = best_mixture(bank, 0.2 * bank[0] + 0.8 * bank[3])
    np.testing.assert_allclose(w, [0.2, 0, 0, 0.8, 0], atol=1e-5)
    outside = best_mixture(bank, 3.0 * bank[1])  # outside the hull: still convex weights
    assert np.all(outside >= 0) and outside.sum() == pytest.approx(1.0, abs=1e-5)


def test_duration_ceiling_separates_who_moves_from_how_each_trial_goes():
    participant = np.repeat(["P1", "P2", "P3", "P4"], 5)
    pace = np.repeat([1.0, 1.5, 2.0, 3.0], 5)  # each person their own pace, exactly
    trials = SimpleNamespace(
        participant=participant, phase_durations_s=np.stack([pace, 2 * pace, pace], axis=1)
    )
    ceiling = duration_ceiling(trials)
    for phase in ("reach", "drink"):
        assert ceiling[phase]["between_share"] == pytest.approx(1.0)
        assert ceiling[phase]["own_median_rel_error"] == 0.0  # knowing the person is exact
        assert ceiling[phase]["others_median_rel_error"] > 0.3
    noisy = SimpleNamespace(
        participant=participant,
        phase_durations_s=np.stack([np.tile([1.0, 2.0, 3.0, 4.0, 5.0], 4)] * 3, axis=1),
    )  # everyone alike
    assert duration_ceiling(noisy)["drink"]["between_share"] == pytest.approx(0.0, abs=1e-12)


def test_curve_plan_never_trains_on_the_test_person_and_is_seeded():
    people = np.repeat(["A", "B", "C", "D", "E"], 2)
    plan = curve_plan(people, (2, 4), draws=3, seed=1)
    assert all(
        item.test not in item.train and len(item.train) == item.n and not item.errors
        for item in plan
    )
    # 3 draws of 2 people, 1 of all 4 others, for each of 5 test people
    assert len(plan) == 5 * (3 + 1)
    assert plan == curve_plan(people, (4, 2), draws=3, seed=1)
    assert plan != curve_plan(people, (2, 4), draws=3, seed=2)
    for bad in ((1, 2), (2, 5), ()):
        with pytest.raises(DataError, match="sizes between 2 and 4"):
            curve_plan(people, bad, draws=1, seed=0)


def test_log_line_crossing():
    n = np.array([3.0, 5.0, 9.0])
    falling = log_line_crossing(n, 1.0 - 0.1 * np.log(n), 0.75)
    assert falling["slope_per_log_n"] == pytest.approx(-0.1)
    assert falling["crossing_n"] == pytest.approx(np.exp(2.5))
    assert log_line_crossing(n, 0.9 + 0.1 * np.log(n), 0.75)["crossing_n"] is None


def test_learning_curve_at_all_other_people_is_the_leave_one_out_baseline(tmp_path):
    ds = toy_dataset(np.random.default_rng(6), 4, 3)
    data = save_dataset(tmp_path / "toy.npz", **ds.arrays())
    typed = learning_curve(data, sizes=(2, 3), draws=2, seed=0)
    assert isinstance(typed, LearningCurve) and LearningCurve.from_json(typed.to_json()) == typed
    curve = typed.to_json()
    assert curve["sizes"] == [2, 3] and set(curve["mpjpe_mm"]) == {
        MeanTemplate.name,
        KNN,
        OTHERS_WARPED,
    }
    assert curve["ratio"] == {} and curve["ratio_trend"] == {}
    oracles = motion_headroom(ds)
    # trained on all 3 other people = leave one participant out, a second code path
    assert curve["mpjpe_mm"][MeanTemplate.name][-1] == pytest.approx(
        oracles["drink_from_reach"][OTHERS_MEAN]["mpjpe_mm"], rel=1e-9
    )
    assert curve["mpjpe_mm"][OTHERS_WARPED][-1] == pytest.approx(
        oracles["motion_from_landmarks"][OTHERS_WARPED]["mpjpe_mm"], rel=1e-9
    )
    assert curve == learning_curve(data, sizes=(2, 3), draws=2, seed=0).to_json()  # deterministic


def test_headroom_command_with_the_model(tmp_path, capsys):
    data = save_dataset(
        tmp_path / "toy.npz", **toy_dataset(np.random.default_rng(7), 4, 3).arrays()
    )
    out = tmp_path / "head"
    argv = [
        "headroom",
        "--data",
        str(data),
        "--out",
        str(out),
        "--sizes",
        "2",
        "3",
        "--draws",
        "1",
        "--model-epochs",
        "2",
        "--landmark-epochs",
        "3",
    ]
    assert main(argv) == 0
    res = json.loads((out / "headroom.json").read_text())
    curve = res["curve"]
    typed = read_headroom(out / "headroom.json")
    assert isinstance(typed, HeadroomResult) and typed.to_json() == res
    assert typed.curve.fits[0].train and typed.curve.sizes == [2, 3]
    best = np.minimum(curve["mpjpe_mm"][MeanTemplate.name], curve["mpjpe_mm"][KNN])
    np.testing.assert_allclose(curve["ratio"][MODEL], np.asarray(curve["mpjpe_mm"][MODEL]) / best)
    np.testing.assert_allclose(
        curve["ratio"][LANDMARK],
        np.asarray(curve["mpjpe_mm"][LANDMARK]) / curve["mpjpe_mm"][OTHERS_WARPED],
    )
    assert len(list((out / "runs").iterdir())) == 4 * 2  # 4 test people x 2 sizes x 1 draw
    md = (out / "headroom.md").read_text()
    assert "Learning curve" in md and f"Ratio trend of the {LANDMARK}" in md and OWN_MEAN in md
    assert "wrote" in capsys.readouterr().out
    assert main(argv) == 0  # the runs are reused
    assert json.loads((out / "headroom.json").read_text())["curve"] == curve
    one = json.loads((out / "headroom.json").read_text())
    assert main(argv[:5] + ["--sizes", "3", "--draws", "1", "--model-epochs", "2"]) == 0
    single = json.loads((out / "headroom.json").read_text())["curve"]  # no line through 1 size
    assert single["ratio"][MODEL] == one["curve"]["ratio"][MODEL][-1:] and not single["ratio_trend"]
    assert "training people" in capsys.readouterr().out
    assert (
        main(["headroom", "--data", str(data), "--out", str(tmp_path / "bad"), "--sizes", "4"]) == 2
    )
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "sizes between 2 and 3" in err
    assert not (tmp_path / "bad" / "headroom.json").exists()
    (tmp_path / "a_file").write_text("keep")  # --out on a file: refused before any fitting
    assert main(argv[:4] + [str(tmp_path / "a_file")] + argv[5:]) == 4
    err = capsys.readouterr().err.strip()
    assert err == f"drinklib headroom: {tmp_path / 'a_file'}: is a file; expected a folder"


@pytest.mark.parametrize("command", ["headroom", "crossval"])
def test_jobs_take_minus_one_for_all_cores_and_refuse_other_non_positive_counts(command, capsys):
    parser = build_parser()
    base = [command, "--data", "d.npz", "--out", "o"]
    assert parser.parse_args(base + ["--jobs", "-1"]).jobs == -1
    assert parser.parse_args(base + ["--jobs", "2"]).jobs == 2
    for bad in ("0", "-2"):
        with pytest.raises(SystemExit) as exit_:
            parser.parse_args(base + ["--jobs", bad])
        assert exit_.value.code == 2
        assert "neither >= 1 nor -1" in capsys.readouterr().err
    if command == "headroom":
        with pytest.raises(SystemExit):
            parser.parse_args(base + ["--seed", "-1"])
        assert "expected an integer >= 0" in capsys.readouterr().err
