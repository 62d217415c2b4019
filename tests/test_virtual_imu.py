"""Virtual IMUs on real UE-ADL motion: session format and IMU-path error against mocap."""

import json
from dataclasses import replace

import numpy as np
import pytest
from drinklib.io.metamotion_session import read_imu_session
from drinklib.io.ue_adl import find_trials
from drinklib.reconstruct.imu_model import SensorModel
from drinklib.reconstruct.virtual_imu import make_virtual_session, virtual_imu_errors


@pytest.fixture(scope="module")
def few_trials(ue_adl_root):
    trials = find_trials(ue_adl_root)
    right = [p for p in trials if "DR" in p.name]
    left = [p for p in trials if "DL" in p.name]
    assert right and left
    return [right[0], right[len(right) // 2], left[0], left[len(left) // 2]]


def test_virtual_session_is_labelled_and_readable(tmp_path, few_trials, rng):
    out = make_virtual_session(few_trials[2], tmp_path / "s", rng)
    csvs = sorted(out.glob("*_MetaWear_*_Euler Angles_100.000Hz_1.7.3.csv"))
    assert len(csvs) == 3
    raw = json.loads((out / "session.json").read_text())
    assert raw["synthetic"] is True and raw["hand"] == "L"
    assert raw["virtual_imu"]["source"] == str(few_trials[2])
    assert "per_sensor" in raw["sensor_model"]
    lengths = raw["segment_lengths_m"]
    assert 0.2 < lengths["upperarm"] < 0.4 and 0.15 < lengths["forearm"] < 0.35
    rec = read_imu_session(out)
    assert len(rec.time_s) > 100


def test_error_finite_bounded_and_grows_with_noise(few_trials):
    base = virtual_imu_errors(few_trials, np.random.default_rng(7), SensorModel())
    assert base["n_trials"] == len(few_trials) and not base["failed"]
    med, p95 = base["median_mm"], base["p95_mm"]
    assert all(np.isfinite(v) for v in list(med.values()) + list(p95.values()))
    assert med["hand"] < 60.0 and p95["hand"] < 150.0, (med, p95)
    rel = base["shoulder_relative"]["median_mm"]
    assert rel["shoulder"] == 0.0 and 1.0 < rel["elbow"] < 30.0
    noisy = virtual_imu_errors(
        few_trials,
        np.random.default_rng(7),
        replace(SensorModel(), angle_noise_deg=3.0, heading_offset_sd_deg=20.0),
    )
    for joint in ("elbow", "wrist", "hand"):
        assert noisy["p95_mm"][joint] > p95[joint] + 5.0, (joint, noisy["p95_mm"], p95)
        assert noisy["shoulder_relative"]["median_mm"][joint] > rel[joint]
