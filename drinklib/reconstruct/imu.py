"""Three arm IMUs -> shoulder, elbow, wrist, hand paths: static-pose calibration + forward
kinematics.

Algorithm (:func:`imu_to_joints`)
---------------------------------
1. Zero-phase low-pass of each sensor's orientation
   (:func:`drinklib.orientation.lowpass_orientation`).
2. Static-window sensor-to-segment calibration. In the window ``metadata.calibration`` names,
   each segment is assumed to point along a known body-frame direction ``d_body`` (default: the
   n-pose, arm hanging down, ``(0, 0, -1)``). With ``R_world_body = Rz(facing_heading_deg)``,
   ``d_world = R_world_body d_body`` and, with ``R_s`` the mean sensor orientation over the window,
   the segment axis in the sensor frame is ``d_sensor = R_s^-1 d_world`` (constant: the strap
   does not slip).
3. Segment directions over time, in the body frame: ``d(t) = R_world_body^-1 R_world_sensor(t)
   d_sensor``.
4. Forward kinematics with the session's segment lengths: shoulder fixed at the body origin
   (the IMU set has no trunk sensor, so trunk motion is not observed and the shoulder cannot
   move), ``elbow = L_upperarm d_upperarm``, ``wrist = elbow + L_forearm d_forearm``,
   ``hand = wrist + L_hand d_hand``.
5. Left arm (``metadata.hand == "L"``): mirrored y -> -y into the right-arm frame.

Limits: a direction-only calibration from one pose cannot tell a sensor's heading offset (its
magnetometer's error) apart from its mounting, so heading offsets between sensors turn the rotation
axes about the vertical and show up as joint error (measured in
:mod:`drinklib.reconstruct.virtual_imu`); rotation about a segment's own long axis does not move the
joints.

Segment frames in ``ArmMotion.segment_orientation``: each segment frame is fixed to its sensor and
coincides with the body frame during the calibration window (the IMU path knows no anatomical
axes beyond the segment direction).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from drinklib.conventions import SEGMENTS
from drinklib.errors import DataError
from drinklib.io.metamotion_session import IMURecording, rotation_world_body
from drinklib.orientation import lowpass_orientation, quat_continuous
from drinklib.reconstruct import MIRROR, ArmMotion

CALIBRATION_MOTION_WARN_DEG = 5.0
"""A segment that rotates more than this inside the calibration window gets a warning in
``info``."""


def imu_to_joints(recording: IMURecording, *, cutoff_hz: float = 6.0) -> ArmMotion:
    """Reconstruct the instrumented arm from an aligned IMU session (algorithm in the module
    docstring).

    Parameters
    ----------
    recording : IMURecording
        From :func:`drinklib.io.metamotion_session.read_imu_session`.
    cutoff_hz : float
        Orientation low-pass cut-off, Hz (4th-order Butterworth, forward-backward).

    Returns
    -------
    ArmMotion
        ``joints`` (M, 4, 3) m in the body frame with the shoulder at the origin;
        ``segment_orientation`` segment -> body (M, 4) xyzw; ``info`` holds ``calibration_window``
        (first, last sample), ``calibration_motion_deg`` (per segment, largest rotation from the
        window mean inside the window; above ``CALIBRATION_MOTION_WARN_DEG`` it is also listed in
        ``warnings``: the pose was not held),
        ``segment_directions_sensor`` (unit 3-vectors), ``segment_lengths_m``, ``cutoff_hz``,
        ``warnings`` and ``shoulder_fixed`` = True.

    Raises
    ------
    DataError
        The calibration window holds fewer than 2 samples of the recording.
    """
    meta = recording.metadata
    rate = recording.rate_hz
    cal = meta.calibration
    t = recording.time_s
    window = _calibration_window(recording)
    R_wb = rotation_world_body(meta)
    R_bw = R_wb.inv()
    joints = np.zeros((len(t), 4, 3))
    orient, d_sensor, motion = {}, {}, {}
    for i, seg in enumerate(SEGMENTS):
        q = recording.orientation[seg]
        if len(t) > 30:
            q = lowpass_orientation(q, rate, cutoff_hz)
        R_ws = Rotation.from_quat(q)
        R_s = R_ws[window].mean()
        motion[seg] = float(np.degrees((R_s.inv() * R_ws[window]).magnitude().max()))
        d_world = R_wb.apply(np.asarray(cal.segment_directions_body[seg], dtype=float))
        d_s = R_s.inv().apply(d_world)
        d_sensor[seg] = d_s
        direction = (R_bw * R_ws).apply(d_s)
        joints[:, i + 1] = joints[:, i] + meta.segment_lengths_m[seg] * direction
        orient[seg] = R_bw * R_ws * R_s.inv() * R_wb
    mirrored = meta.hand.upper().startswith("L")
    if mirrored:
        joints = joints @ MIRROR
        orient = {
            s: Rotation.from_matrix(MIRROR @ r.as_matrix() @ MIRROR) for s, r in orient.items()
        }
    warnings = list(recording.warnings)
    warnings += [
        f"{seg}: rotated {deg:.1f} deg inside the calibration window (pose not held?)"
        for seg, deg in motion.items()
        if deg > CALIBRATION_MOTION_WARN_DEG
    ]
    info = {
        "calibration_window": (int(window[0]), int(window[-1])),
        "calibration_motion_deg": motion,
        "segment_directions_sensor": {s: v.tolist() for s, v in d_sensor.items()},
        "segment_lengths_m": dict(meta.segment_lengths_m),
        "cutoff_hz": cutoff_hz,
        "shoulder_fixed": True,
        "warnings": warnings,
        "directory": str(recording.directory),
    }
    return ArmMotion(
        joints=joints,
        rate_hz=rate,
        mirrored=mirrored,
        segment_orientation={s: quat_continuous(r.as_quat()) for s, r in orient.items()},
        info=info,
    )


def _calibration_window(recording: IMURecording) -> np.ndarray:
    """Sample indices of the recording inside the calibration window (at least 2, else a
    DataError naming ``session.json``)."""
    cal = recording.metadata.calibration
    t = recording.time_s
    window = np.flatnonzero((t >= cal.start_s - 1e-9) & (t < cal.start_s + cal.duration_s - 1e-9))
    if len(window) < 2:
        raise DataError(
            recording.directory / "session.json",
            f"calibration window {cal.start_s:.3f}..{cal.start_s + cal.duration_s:.3f} s holds "
            f"{len(window)} sample(s) of a {t[-1]:.2f} s recording",
            column="calibration",
            expected="a static window inside the recording",
        )
    return window
