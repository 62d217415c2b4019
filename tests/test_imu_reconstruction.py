"""Known analytic arm motion -> simulated MetaMotion session -> read -> imu_to_joints."""

from dataclasses import replace

import numpy as np
import pytest
from drinklib.conventions import SEGMENTS
from drinklib.errors import DataError
from drinklib.io.metamotion_session import Calibration, SessionMetadata, read_imu_session
from drinklib.reconstruct.imu import imu_to_joints
from drinklib.reconstruct.imu_model import (
    SensorModel,
    motion_sample_index,
    motion_time_s,
    write_imu_session,
)
from scipy.spatial.transform import Rotation

LENGTHS = {"upperarm": 0.30, "forearm": 0.26, "hand": 0.08}
RATE = 100.0


def analytic_arm(duration_s=6.0, static_s=1.0):
    """Synthetic drinking-like arm motion: n-pose, then flexion, elbow bend, abduction, pronation.

    Returns time (N,), segment -> body quaternions (segment frames = body frame in the n-pose,
    each segment along its -z), and the true joints (N, 4, 3) m.
    """
    t = np.arange(int(duration_s * RATE)) / RATE
    s = np.clip((t - static_s) / (duration_s - static_s), 0, 1)
    ramp = 0.5 - 0.5 * np.cos(np.pi * np.sin(np.pi * s))  # 0 -> 1 -> 0, smooth
    flex = np.radians(70) * ramp
    abd = np.radians(25) * ramp
    humeral = np.radians(30) * ramp
    elbow = np.radians(110) * ramp
    wrist = np.radians(30) * np.sin(2 * np.pi * s)
    R_ua = (
        Rotation.from_euler("x", abd[:, None])
        * Rotation.from_euler("y", -flex[:, None])
        * Rotation.from_euler("z", humeral[:, None])
    )
    R_fa = (
        R_ua
        * Rotation.from_euler("y", -elbow[:, None])
        * Rotation.from_euler("z", 0.5 * humeral[:, None])
    )
    R_h = R_fa * Rotation.from_euler("y", -wrist[:, None])
    orient = {"upperarm": R_ua, "forearm": R_fa, "hand": R_h}
    joints = np.zeros((len(t), 4, 3))
    for i, seg in enumerate(SEGMENTS):
        joints[:, i + 1] = joints[:, i] + LENGTHS[seg] * orient[seg].apply([0, 0, -1])
    return t, {k: v.as_quat() for k, v in orient.items()}, joints


def _meta(**kw):
    base = dict(
        participant="SYN01",
        hand="R",
        trial=1,
        segment_lengths_m=LENGTHS,
        facing_heading_deg=137.0,
        synthetic=True,
        calibration=Calibration(start_s=0.2, duration_s=0.5),
    )
    base.update(kw)
    return SessionMetadata(**base)


def _run(tmp_path, model, rng, meta=None):
    t, orient, truth = analytic_arm()
    meta = meta or _meta()
    write_imu_session(tmp_path, orient, t, meta, rng, model)
    rec = read_imu_session(tmp_path)
    arm = imu_to_joints(rec)
    keep, idx = motion_sample_index(rec, RATE, len(t), start_s=t[0])
    err = np.linalg.norm(arm.joints[keep] - truth[idx], axis=-1) * 1000.0
    return arm, err, rec


@pytest.mark.parametrize("facing", [137.0, 359.5])
def test_ideal_sensors_recover_joints(tmp_path, rng, facing):
    arm, err, rec = _run(tmp_path, SensorModel.ideal(), rng, _meta(facing_heading_deg=facing))
    logged = rec.streams["forearm"].euler_deg
    assert (
        logged[:, 0].min() < -170 and logged[:, 1].min() < -85
    )  # passes the pitch wrap near gimbal lock
    if facing > 359:
        assert logged[:, 2].min() < 1 and logged[:, 2].max() > 359 and logged[:, 2].max() < 360
    assert arm.joints.shape[1:] == (4, 3) and not arm.mirrored
    assert np.abs(arm.joints[:, 0]).max() == 0.0  # shoulder fixed
    assert err.max() < 3.0, err.max(axis=0)
    assert max(arm.info["calibration_motion_deg"].values()) < 0.1 and not arm.info["warnings"]
    assert rec.metadata.extra["sensor_model"]["settings"]["angle_noise_deg"] == 0.0


def test_motion_clock_of_a_simulated_session(tmp_path, rng):
    """The boards start up to 1 s early: the aligned recording maps back onto the motion's clock."""
    t, _, _ = analytic_arm()
    model = replace(SensorModel.ideal(), start_delay_max_s=1.0)
    _, _, rec = _run(tmp_path, model, rng)
    start = rec.metadata.extra["sensor_model"]["recording_start_in_motion_time_s"]
    assert -1.0 <= start < 0.0
    np.testing.assert_allclose(motion_time_s(rec), rec.time_s + start)
    keep, idx = motion_sample_index(rec, RATE, len(t), start_s=t[0])
    assert len(idx) == keep.sum() and idx.min() == 0 and idx.max() == len(t) - 1
    assert not keep[0]  # the first samples only pad the start
    with pytest.raises(DataError, match="no sensor_model.recording_start_in_motion_time_s"):
        motion_time_s(replace(rec, metadata=replace(rec.metadata, extra={})))


def test_mounting_and_delays_are_calibrated_out(tmp_path, rng):
    model = replace(
        SensorModel.ideal(),
        mounting_max_deg=15.0,
        start_delay_max_s=1.0,
        clock_skew_ppm=200.0,
        euler_resolution_deg=1 / 16,
    )
    arm, err, rec = _run(tmp_path, model, rng)
    per_sensor = rec.metadata.extra["sensor_model"]["per_sensor"]
    assert max(np.linalg.norm(v["mounting_rotvec_deg"]) for v in per_sensor.values()) > 3.0
    starts = [st.epoch_s[0] for st in rec.streams.values()]
    assert np.ptp(starts) > 0.05  # the files really start at different epochs
    assert err.max() < 5.0, err.max(axis=0)


def test_default_sensor_model_error_bound(tmp_path, rng):
    arm, err, _ = _run(tmp_path, SensorModel(), rng)
    hand_err = err[:, 3]
    # heading offsets (sd 5 deg) tilt the rotation axes: a few cm at the hand, never more
    assert np.median(hand_err) < 40.0 and np.percentile(hand_err, 95) < 80.0, (
        np.median(hand_err),
        np.percentile(hand_err, 95),
    )
    assert np.median(hand_err) > 1.0  # the model does perturb


def test_wrong_calibration_pose_fails(tmp_path):
    good = _run(tmp_path / "a", SensorModel.ideal(), np.random.default_rng(1))[1]
    wrong = Calibration(
        start_s=0.2,
        duration_s=0.5,
        segment_directions_body={"upperarm": (0, 0, -1), "forearm": (1, 0, 0), "hand": (1, 0, 0)},
    )
    bad = _run(
        tmp_path / "b", SensorModel.ideal(), np.random.default_rng(1), _meta(calibration=wrong)
    )[1]
    moving = Calibration(start_s=1.5, duration_s=0.5)  # the arm is already moving here
    arm = _run(
        tmp_path / "c", SensorModel.ideal(), np.random.default_rng(1), _meta(calibration=moving)
    )[0]
    assert any("inside the calibration window" in w for w in arm.info["warnings"])
    assert np.median(bad[:, 3]) > 100.0 > 10 * np.median(good[:, 3])


def test_left_arm_is_mirrored(tmp_path):
    arm_r = _run(tmp_path / "r", SensorModel.ideal(), np.random.default_rng(2))[0]
    arm_l = _run(tmp_path / "l", SensorModel.ideal(), np.random.default_rng(2), _meta(hand="L"))[0]
    assert arm_l.mirrored
    np.testing.assert_allclose(arm_l.joints[..., 1], -arm_r.joints[..., 1], atol=1e-9)
    np.testing.assert_allclose(arm_l.joints[..., 0], arm_r.joints[..., 0], atol=1e-9)


def test_calibration_window_outside_recording(tmp_path, rng):
    t, orient, _ = analytic_arm()
    write_imu_session(
        tmp_path,
        orient,
        t,
        _meta(calibration=Calibration(start_s=50.0, duration_s=0.5)),
        rng,
        SensorModel.ideal(),
    )
    with pytest.raises(
        DataError, match=r"session.json: column 'calibration': calibration window 50"
    ):
        imu_to_joints(read_imu_session(tmp_path))
