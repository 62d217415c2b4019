"""Anatomical check: functional elbow/wrist centres against the static trial's epicondyles and
styloids."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from drinklib.errors import DataError
from drinklib.io.ue_adl import MocapTrial, find_static_trial, read_static_trial
from drinklib.reconstruct.anatomy import (
    TARGET_MM,
    anatomical_check,
    anatomical_landmarks,
    summarise_check,
    with_anatomical_centres,
)
from drinklib.reconstruct.mocap import fit_joint_centres

from test_mocap_reconstruction import synthetic_right_arm, synthetic_trial


def synthetic_static(rng, shift_m=np.zeros(3), n=30):
    """SYNTHETIC static trial of the synthetic arm: landmarks either side of the true elbow and
    wrist.

    Epicondyles 40 mm either side of the elbow along the hinge axis (lab x in the start pose),
    styloids 28 mm either side of the wrist; ``shift_m`` moves both epicondyles (a misplaced
    marker). Returns the static trial and the joint-centre model fitted on the synthetic motion.
    """
    markers, truth = synthetic_right_arm(rng, pronation_deg=40.0)
    model = fit_joint_centres(synthetic_trial(markers))
    k = slice(0, n)  # the start window: the arm hangs still
    static = {name: x[k].copy() for name, x in markers.items()}
    elbow, wrist = truth["joints"][k, 1], truth["joints"][k, 2]
    ex = np.array([0.04, 0.0, 0.0])
    static["RLEP"], static["RMEP"] = elbow + ex + shift_m, elbow - ex + shift_m
    static["RSPR"], static["RSPU"] = (
        wrist + np.array([0.028, 0, 0]),
        wrist - np.array([0.028, 0, 0]),
    )
    trial = MocapTrial(
        path=Path("SYNTH_static.csv"),
        participant="SYNTH",
        hand="RL",
        trial=0,
        rate_hz=100.0,
        frame=np.arange(1, n + 1),
        markers=static,
        task="static",
    )
    return trial, model


def test_synthetic_landmarks_agree_with_true_centres(rng):
    """SYNTHETIC: landmarks placed symmetrically about the true centres -> the functional centres
    are within 2 mm."""
    static, model = synthetic_static(rng)
    rows = {r["joint"]: r for r in anatomical_check(model, anatomical_landmarks(static, model))}
    assert set(rows) == {"elbow", "wrist"}
    assert rows["elbow"]["distance_mm"] < 2.0 and rows["wrist"]["distance_mm"] < 2.0, rows
    assert rows["elbow"]["participant"] == "SYNTH" and rows["elbow"]["arm"] == "R"


def test_synthetic_misplaced_marker_shows_as_distance(rng):
    """SYNTHETIC: epicondyles 12 mm off -> the check reports ~12 mm at the elbow, nothing at the
    wrist."""
    static, model = synthetic_static(rng, shift_m=np.array([0.0, 0.012, 0.0]))
    rows = {r["joint"]: r for r in anatomical_check(model, anatomical_landmarks(static, model))}
    assert abs(rows["elbow"]["distance_mm"] - 12.0) < 2.0 and rows["wrist"]["distance_mm"] < 2.0, (
        rows
    )
    summary = summarise_check(list(rows.values()))
    assert summary["elbow"]["median_mm"] == pytest.approx(rows["elbow"]["distance_mm"])
    assert summary["elbow"]["target_mm"] == TARGET_MM["elbow"] and summary["elbow"]["meets_target"]


def test_anatomical_centres_replace_the_functional_ones(rng):
    static, model = synthetic_static(rng, shift_m=np.array([0.0, 0.012, 0.0]))
    landmarks = anatomical_landmarks(static, model)
    anat = with_anatomical_centres(model, landmarks)
    rows = anatomical_check(anat, landmarks)
    assert (
        max(r["distance_mm"] for r in rows) < 1e-9
        and max(r["distal_distance_mm"] for r in rows) < 1e-9
    )
    np.testing.assert_array_equal(anat.centres["shoulder"]["UAR"], model.centres["shoulder"]["UAR"])
    assert anat.quality["centres"] == "anatomical" and "centres" not in model.quality


def test_static_trial_problems_are_data_errors(rng):
    static, model = synthetic_static(rng)
    no_styloid = replace(static, markers={k: v for k, v in static.markers.items() if k != "RSPU"})
    with pytest.raises(
        DataError, match=r"SYNTH_static\.csv: marker 'RSPU': marker not in the static trial"
    ):
        anatomical_landmarks(no_styloid, model)
    gappy = {k: v.copy() for k, v in static.markers.items()}
    gappy["RLEP"][:] = np.nan
    with pytest.raises(DataError, match=r"no frame has all of .*RLEP.* recorded"):
        anatomical_landmarks(replace(static, markers=gappy), model)


def test_real_static_trials_found_and_read(ue_adl_root):
    path = find_static_trial(ue_adl_root / "ADL003", "ADL003")
    assert path is not None and path.name == "ADL003_static.csv"
    static = read_static_trial(path)
    assert static.task == "static" and static.hand == "RL" and static.participant == "ADL003"
    assert all(
        np.isfinite(static.markers[m]).all()
        for m in ("RLEP", "RMEP", "RSPR", "RSPU", "LLEP", "LSPU")
    )
    assert find_static_trial(ue_adl_root / "ADL003", "ADL004") is None


def test_real_anatomical_check_in_the_report(ue_adl_drink_run, ue_adl_root):
    """Every shared participant's two arms are checked; the elbow meets its target, the wrist's miss
    is the documented systematic volar offset (measured: elbow median 18.6 mm, wrist 23.5 mm of
    which 19.7 mm volar, every arm volar)."""
    _, report = ue_adl_drink_run
    participants = sorted(
        p.name for p in ue_adl_root.iterdir() if find_static_trial(p, p.name) is not None
    )
    rows = report["anatomical_check"]
    assert not report["anatomical_errors"]
    assert {(r["participant"], r["arm"], r["joint"]) for r in rows} == {
        (p, arm, joint) for p in participants for arm in "RL" for joint in ("elbow", "wrist")
    }
    assert all(set(r) >= {"participant", "arm", "joint", "distance_mm"} for r in rows)
    summary = report["anatomical_summary"]
    assert summary["elbow"]["median_mm"] <= TARGET_MM["elbow"], summary["elbow"]
    assert summary["elbow"]["max_mm"] < 40.0
    wrist = [r for r in rows if r["joint"] == "wrist"]
    assert summary["wrist"]["median_mm"] < 30.0
    # The wrist miss is one direction, not scatter: the functional (rotation) centre lies volar of
    # the styloid-marker midpoint on every arm, and the volar part dominates the distance.
    volar = np.array([r["volar_mm"] for r in wrist])
    assert (volar > 0).all() and (volar > 10.0).mean() > 0.9, (
        volar
    )  # measured: min 2.9 mm, 23 of 24 above 10
    assert summary["wrist"]["median_volar_mm"] > 0.7 * summary["wrist"]["median_mm"]
    assert abs(summary["wrist"]["median_proximodistal_mm"]) < 10.0
