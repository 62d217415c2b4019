"""Tests of the SYNTHETIC protocol generator (drinklib.synth: participants, motion, protocol),
including its calibration against the real UE-ADL drinking trials."""

from __future__ import annotations

import inspect
import json

import numpy as np
import pytest
from drinklib.analysis import metrics
from drinklib.analysis.path_distance import frechet_distance
from drinklib.analysis.reference_ranges import human_reference_ranges
from drinklib.conventions import EVENT_NAMES, SEGMENTS, STATIC_WINDOW_S
from drinklib.desk import GRID_SPACING_M
from drinklib.errors import DataError
from drinklib.synth import protocol as synth
from drinklib.synth.motion import GRASP_HEIGHT_M, synthesize_trial
from drinklib.synth.participants import bottle_grid, sample_participant
from scipy.spatial.transform import Rotation

CALIBRATED = (
    "reach_s",
    "drink_s",
    "return_s",
    "total_s",
    "peak_speed_m_s",
    "curvature_1_m",
    "sparc",
)
"""Statistics the brief names: phase durations, peak hand speed, path curvature, smoothness."""
MOST = 0.6
"""'Most synthetic trials inside the real 5-95 % range': at least this fraction, per statistic."""


def _trials(seed: int, n_participants: int = 5, n_demos: int = 2):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n_participants):
        style = sample_participant(rng, f"P{i + 1:02d}")
        for bottle in bottle_grid(style):
            for _ in range(n_demos):
                out.append(synthesize_trial(style, bottle, rng))
    return out


@pytest.fixture(scope="module")
def synthetic_trials():
    # Many participants, few demonstrations: the spread between participants dominates.
    return _trials(2024, n_participants=12, n_demos=1)


@pytest.fixture(scope="module")
def real_ranges(ue_adl_root):
    """5/50/95 % of the right-hand UE-ADL drinking trials (real human Vicon data)."""
    from drinklib.io.ue_adl import find_trials, read_adl_info, read_vicon_csv
    from drinklib.reconstruct.mocap import mocap_to_joints

    info = read_adl_info(ue_adl_root / "ADLinfo.xlsx")
    motions = []
    for path in find_trials(ue_adl_root):
        trial = read_vicon_csv(path)
        if trial.hand != "R":  # the synthetic protocol is a right-arm protocol
            continue
        motions.append(mocap_to_joints(trial, info.get(trial.participant)))
    assert len(motions) >= 30
    return human_reference_ranges(motions)


@pytest.fixture(scope="module")
def small_protocol(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth")
    return synth.generate_protocol(out, seed=5, n_participants=2, n_bottles=2, n_demos=2)


# --------------------------------------------------------------------------- calibration


def test_calibrated_against_real_ue_adl(real_ranges, synthetic_trials):
    syn = human_reference_ranges([(t.joints, t.rate_hz) for t in synthetic_trials])
    assert syn["n_rejected"][0] == 0
    table = []
    for key, (lo, mid, hi) in real_ranges.items():
        if key.startswith("n_trials") or key.startswith("n_rejected"):
            continue
        table.append(
            f"{key:28s} synthetic median {syn[key][1]:8.3f} | real {lo:8.3f} {mid:8.3f} {hi:8.3f}"
        )
        assert lo <= syn[key][1] <= hi, (
            f"{key}: synthetic median {syn[key][1]:.3f} outside real [{lo:.3f}, {hi:.3f}]"
        )
    print("\n".join(table))
    for key in CALIBRATED:
        lo, _, hi = real_ranges[key]
        per_trial = [
            human_reference_ranges([(t.joints, t.rate_hz)])[key][1] for t in synthetic_trials
        ]
        inside = np.mean([lo <= v <= hi for v in per_trial])
        assert inside >= MOST, (
            f"{key}: only {inside:.0%} of synthetic trials inside the real 5-95 % range"
        )


def test_true_events_agree_with_detection(synthetic_trials):
    from drinklib.prep.segmentation import detect_events

    err = (
        np.array(
            [
                detect_events(t.joints, t.rate_hz).as_array() - [t.events[e] for e in EVENT_NAMES]
                for t in synthetic_trials
            ]
        )
        / 100.0
    )
    # onset/grasp/release are sharp; mouth (middle of the highest stretch vs middle of the hold) and
    # offset (3 % speed threshold vs the end of the corrective sub-movement) are defined
    # differently.
    assert np.all(np.abs(err[:, [0, 1, 3]]) < 0.2), np.abs(err).max(axis=0)
    assert np.all(np.abs(err[:, [2, 4]]) < 0.6), np.abs(err).max(axis=0)


def test_outbound_and_return_paths_differ(synthetic_trials):
    areas, frechet = [], []
    for t in synthetic_trials:
        e = t.events
        hand = t.joints[e["onset"] : e["offset"] + 1, 3]
        split = e["mouth"] - e["onset"]
        areas.append(metrics.hysteresis_area(hand[: split + 1], hand[split:]))
        frechet.append(
            frechet_distance(
                metrics.resample_by_arc_length(hand[: split + 1]),
                metrics.resample_by_arc_length(hand[split:][::-1]),
            )
        )
    assert min(areas) > 0.004  # m^2; the real right-hand trials: 5 % 0.007, median 0.013
    assert np.median(frechet) > 0.02  # m


# --------------------------------------------------------------------------- one trial


def test_trial_is_a_consistent_arm(synthetic_trials):
    t = synthetic_trials[7]
    n = len(t.time_s)
    assert t.joints.shape == (n, 4, 3) and t.synthetic
    lengths = np.linalg.norm(np.diff(t.joints, axis=1), axis=2)
    np.testing.assert_allclose(lengths, np.broadcast_to(lengths[0], lengths.shape), atol=1e-9)
    ev = [t.events[e] for e in EVENT_NAMES]
    assert ev == sorted(ev) and len(set(ev)) == 5
    still = t.joints[: int(round(STATIC_WINDOW_S * t.rate_hz)) + 1]
    assert np.ptp(still, axis=0).max() < 1e-9  # the calibration window is truly static
    np.testing.assert_allclose(t.joints[:50, 0], 0.0, atol=1e-12)  # shoulder = body origin at rest
    for k, seg in enumerate(SEGMENTS):
        x_axis = Rotation.from_quat(t.segment_orientation[seg]).apply([1.0, 0.0, 0.0])
        d = t.joints[:, k + 1] - t.joints[:, k]
        np.testing.assert_allclose(x_axis, d / np.linalg.norm(d, axis=1, keepdims=True), atol=1e-9)
    flex = np.degrees(t.info["elbow_flexion_rad"])
    assert 10.0 <= flex[0] < flex[1] <= 145.0 + 1e-9  # the reachable shell of _elbow_ik
    hand_at_grasp = t.joints[t.events["grasp"], 3]
    assert np.linalg.norm(hand_at_grasp[:2] - t.bottle_xyz[:2]) < 0.08
    assert abs(hand_at_grasp[2] - t.bottle_xyz[2] - GRASP_HEIGHT_M) < 0.03


def test_bottle_grid_layout():
    style = sample_participant(np.random.default_rng(0), "P01")
    grid = bottle_grid(style)
    assert grid.shape == (6, 3)
    np.testing.assert_allclose(np.diff(grid[:3, 1]), -GRID_SPACING_M)
    np.testing.assert_allclose(grid[3:, 0] - grid[:3, 0], GRID_SPACING_M)
    np.testing.assert_allclose(grid[:, 2], style.desk_z_m)
    assert 0.25 <= -style.desk_z_m <= 0.35


# --------------------------------------------------------------------------- files


def test_default_protocol_layout_counts():
    sig = inspect.signature(synth.generate_protocol).parameters
    n_p, n_b, n_d = sig["n_participants"].default, sig["n_bottles"].default, sig["n_demos"].default
    assert (n_p, n_b, n_d) == (5, 6, 10)
    names = {
        synth.trial_dir_name(p, b, d).as_posix()
        for p in range(n_p)
        for b in range(n_b)
        for d in range(n_d)
    }
    assert len(names) == 300
    assert "P01/B1/T01" in names and "P05/B6/T10" in names


def test_protocol_files(small_protocol):
    r = small_protocol
    assert r.synthetic and len(r.trial_dirs) == 2 * 2 * 2
    assert [p.relative_to(r.out_dir).as_posix() for p in r.trial_dirs[:3]] == [
        "P01/B1/T01",
        "P01/B1/T02",
        "P01/B2/T01",
    ]
    assert "SYNTHETIC" in (r.out_dir / "SYNTHETIC.md").read_text()
    protocol = json.loads((r.out_dir / "protocol.json").read_text())
    assert protocol["synthetic"] is True and len(protocol["participants"]) == 2
    for d in r.trial_dirs:
        csvs = sorted(p.name.split("_")[0] for p in d.glob("*.csv"))
        assert csvs == sorted(SEGMENTS)
        meta = json.loads((d / "session.json").read_text())
        assert meta["synthetic"] is True and meta["hand"] == "R"
        truth = synth.read_truth(d)
        assert meta["bottle_index"] == int(d.parent.name[1:]) - 1
        cal = truth.calibration_directions()
        for seg in SEGMENTS:
            np.testing.assert_allclose(
                meta["calibration"]["segment_directions_body"][seg], cal[seg], atol=1e-12
            )
        with np.load(d / synth.TRUTH_FILE) as z:
            assert bool(z["synthetic"]) and "SYNTHETIC" in str(z["note"])
            assert z["joints"].shape == (len(z["time_s"]), 4, 3)


def _contents(result):
    return {
        p.relative_to(result.out_dir).as_posix(): p.read_bytes()
        for d in result.trial_dirs
        for p in sorted(d.iterdir())
        if p.suffix in (".csv", ".json")
    }


def test_deterministic(tmp_path):
    a = synth.generate_protocol(tmp_path / "a", seed=11, n_participants=1, n_bottles=2, n_demos=1)
    b = synth.generate_protocol(tmp_path / "b", seed=11, n_participants=1, n_bottles=2, n_demos=1)
    c = synth.generate_protocol(tmp_path / "c", seed=12, n_participants=1, n_bottles=2, n_demos=1)
    ca, cb, cc = _contents(a), _contents(b), _contents(c)
    assert len(ca) == 2 * 4 and ca == cb
    csv_a = [v for k, v in sorted(ca.items()) if k.endswith(".csv")]
    csv_c = [v for k, v in sorted(cc.items()) if k.endswith(".csv")]
    assert len(csv_c) == len(csv_a) and all(x != y for x, y in zip(csv_a, csv_c))
    np.testing.assert_array_equal(
        synth.read_truth(a.trial_dirs[1]).joints, synth.read_truth(b.trial_dirs[1]).joints
    )


def _reconstruction_errors(result):
    """Per trial: (max error of the joints relative to the shoulder, max absolute joint error,
    RMS hand error relative to the shoulder), m, IMU reconstruction vs truth on the motion clock."""
    from drinklib.io.metamotion_session import read_imu_session
    from drinklib.reconstruct.imu import imu_to_joints
    from drinklib.reconstruct.imu_model import motion_time_s

    out = []
    for d in result.trial_dirs:
        truth = synth.read_truth(d)
        rec = read_imu_session(d)
        arm = imu_to_joints(rec)
        t = motion_time_s(rec)
        ok = (t >= 0.0) & (t <= truth.time_s[-1])
        ref = np.stack(
            [
                np.stack(
                    [np.interp(t[ok], truth.time_s, truth.joints[:, j, k]) for k in range(3)], -1
                )
                for j in range(4)
            ],
            axis=1,
        )
        got = arm.joints[ok]
        rel = np.linalg.norm((got - got[:, :1]) - (ref - ref[:, :1]), axis=-1)
        out.append(
            (rel.max(), np.linalg.norm(got - ref, axis=-1).max(), np.sqrt(np.mean(rel[:, 3] ** 2)))
        )
    return np.array(out)


def test_imu_csvs_reconstruct_to_truth(tmp_path):
    from drinklib.reconstruct.imu_model import SensorModel

    ideal = synth.generate_protocol(
        tmp_path / "ideal",
        seed=4,
        n_participants=2,
        n_bottles=3,
        n_demos=1,
        sensor_model=SensorModel.ideal(),
    )
    err = _reconstruction_errors(ideal)
    # Ideal sensors: the CSVs hold the truth up to Euler rounding (3 decimals) and the 6 Hz
    # low-pass of the reconstruction; measured (18 trials) max 1.6 mm, median 0.5 mm. The absolute
    # error adds the trunk sway the IMUs cannot see (shoulder fixed at the origin); measured max
    # 18.5 mm.
    assert err[:, 0].max() < 0.003
    assert err[:, 1].max() < 0.035
    realistic = synth.generate_protocol(
        tmp_path / "real", seed=4, n_participants=2, n_bottles=3, n_demos=1
    )
    err = _reconstruction_errors(realistic)
    # Default sensor model (heading offsets, drift, mounting error, noise): measured hand RMS
    # error relative to the shoulder median 24 mm, max 74 mm (18 trials).
    assert np.median(err[:, 2]) < 0.05


# --------------------------------------------------------------------------- errors


def test_read_truth_errors_name_file_and_key(tmp_path):
    with pytest.raises(DataError, match="no ground-truth file"):
        synth.read_truth(tmp_path)
    bad = tmp_path / "truth.npz"
    np.savez(bad, joints=np.zeros((3, 4, 3)), time_s=np.zeros(3))
    with pytest.raises(DataError) as exc:
        synth.read_truth(bad)
    assert str(bad) in str(exc.value) and "'events'" in str(exc.value)


def test_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="n_bottles"):
        synth.generate_protocol(tmp_path, n_bottles=7)
    with pytest.raises(ValueError, match="n_participants"):
        synth.generate_protocol(tmp_path, n_participants=0)
