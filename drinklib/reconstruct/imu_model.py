"""A realistic model of three MetaMotion IMUs on an arm, writing what the real apps write.

Given segment orientations in the body frame (from a synthetic motion or from motion capture),
:func:`write_imu_session` simulates what three strapped-on MetaMotion boards would log and writes
the three Euler-angle CSVs and a ``session.json`` that records every perturbation applied (under
``"sensor_model"``). Everything this module writes is simulated sensor output; the caller marks
the session ``synthetic`` in its metadata.

Measured orientation of sensor k (sensor -> world), at the sensor's own sample times::

    R_meas(t) = Rz(h_k + r_k * t) @ R_world_body @ R_body_segment(t) @ M_k @ Exp(n(t))

``h_k`` a constant heading offset (each magnetometer sees its own heading error), ``r_k`` a heading
drift rate, ``M_k`` a mounting misalignment (rotation by up to ``mounting_max_deg`` about a random
axis; the sensor's nominal mounting is the segment frame), ``n(t)`` white rotation-vector noise.
The result is wrapped to the device Euler ranges and quantised to the BNO055 resolution.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from drinklib.conventions import RATE_HZ, SEGMENTS
from drinklib.errors import DataError
from drinklib.io.metamotion import metamotion_filename, write_metamotion_euler_csv
from drinklib.io.metamotion_session import (
    IMURecording,
    SessionMetadata,
    rotation_world_body,
    write_session_metadata,
)
from drinklib.orientation import quat_to_euler_deg, slerp_resample

DEFAULT_START_EPOCH_S = 1547548805.0
"""2019-01-15T10:40:05 UTC: an arbitrary, fixed epoch for simulated sessions."""


@dataclass(frozen=True)
class SensorModel:
    """Perturbations of a simulated MetaMotion board (all draws from the caller's Generator).

    Attributes
    ----------
    angle_noise_deg : float
        Standard deviation of white rotation-vector noise per axis on the fused orientation, deg.
        Assumed: fused-orientation jitter of MEMS AHRS units is of the order of tenths of a degree
        to a degree; 0.5 deg is a middle value (not measured on a MetaMotion here).
    heading_offset_sd_deg : float
        Standard deviation of the constant per-sensor heading offset, deg (normal draw). The three
        magnetometers see different local fields (and calibrations), so their headings disagree;
        roll and pitch are gravity-referenced and are not offset.
    heading_drift_deg_per_min : float
        Heading drift rates are drawn uniform in +- this value, deg/min ("a few deg/min").
    mounting_max_deg : float
        Mounting misalignment: rotation about a uniformly random axis by an angle uniform in
        [0, mounting_max_deg], deg (Velcro straps on soft tissue: up to ~10-15 deg).
    start_delay_max_s : float
        Each board starts logging a uniform [0, start_delay_max_s] s before the motion starts
        and stops uniform [0, start_delay_max_s] s after it ends (the first / last pose is held
        meanwhile), so the three files begin and end at different epochs.
    clock_skew_ppm : float
        Each board's clock runs fast or slow by uniform +- this many parts per million (crystal
        tolerance class): it logs at nominally ``rate_hz`` but its epochs drift from true time.
    euler_resolution_deg : float
        Quantisation of the Euler output: BNO055 fusion registers hold 1/16 deg
        (BST-BNO055-DS000-14, Table 3-29: 1 degree = 16 LSB).
    rate_hz : float
        Nominal logging rate, Hz (the paper logs at 100 Hz).
    """

    angle_noise_deg: float = 0.5
    heading_offset_sd_deg: float = 5.0
    heading_drift_deg_per_min: float = 2.0
    mounting_max_deg: float = 12.0
    start_delay_max_s: float = 1.0
    clock_skew_ppm: float = 100.0
    euler_resolution_deg: float = 1.0 / 16.0
    rate_hz: float = RATE_HZ

    @classmethod
    def ideal(cls) -> SensorModel:
        """No perturbation at all (for tests of the rest of the chain)."""
        return cls(
            angle_noise_deg=0.0,
            heading_offset_sd_deg=0.0,
            heading_drift_deg_per_min=0.0,
            mounting_max_deg=0.0,
            start_delay_max_s=0.0,
            clock_skew_ppm=0.0,
            euler_resolution_deg=0.0,
        )


def motion_time_s(recording: IMURecording) -> np.ndarray:
    """Motion time of each sample of a recording read from a :func:`write_imu_session` session.

    The simulated boards start logging at random delays before the motion, so the reader's clock
    (``time_s == 0`` at the first common sample) is offset from the motion's clock by the
    ``recording_start_in_motion_time_s`` this module writes into session.json.

    Parameters
    ----------
    recording : IMURecording
        From :func:`drinklib.io.metamotion_session.read_imu_session` on a simulated session.

    Returns
    -------
    ndarray, shape (M,)
        Seconds on the motion clock (``time_s`` passed to :func:`write_imu_session`), one per
        recording sample.

    Raises
    ------
    DataError
        The session was not written by :func:`write_imu_session` (no ``sensor_model`` record).
    """
    try:
        offset = float(recording.metadata.extra["sensor_model"]["recording_start_in_motion_time_s"])
    except (KeyError, TypeError, ValueError):
        raise DataError(
            recording.directory / "session.json",
            "no sensor_model.recording_start_in_motion_time_s",
            column="sensor_model",
            expected="a session simulated by drinklib.reconstruct.imu_model",
        ) from None
    return recording.time_s + offset


def motion_sample_index(
    recording: IMURecording, rate_hz: float, n_samples: int, start_s: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Match each recording sample to the nearest sample of the uniformly sampled source motion.

    Parameters
    ----------
    recording : IMURecording
        A simulated session (see :func:`motion_time_s`).
    rate_hz : float
        Sampling rate of the source motion, Hz.
    n_samples : int
        Number of source-motion samples.
    start_s : float
        Motion time of source sample 0, s.

    Returns
    -------
    keep : ndarray, shape (M,), bool
        Recording samples that fall inside the source motion (the others only pad its start or end).
    index : ndarray, shape (keep.sum(),), int
        Source-motion sample index of each kept recording sample.
    """
    index = np.round((motion_time_s(recording) - start_s) * rate_hz).astype(int)
    keep = (index >= 0) & (index < n_samples)
    return keep, index[keep]


def _random_mounting(rng: np.random.Generator, max_deg: float) -> Rotation:
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return Rotation.from_rotvec(axis * np.radians(rng.uniform(0.0, max_deg)))


def write_imu_session(
    out_dir,
    segment_orientation_body: dict,
    time_s: np.ndarray,
    metadata: SessionMetadata,
    rng: np.random.Generator,
    model: SensorModel = SensorModel(),
    *,
    start_epoch_s: float = DEFAULT_START_EPOCH_S,
    variant: str = "android",
    utc_offset_min: int = 0,
) -> list[Path]:
    """Simulate three MetaMotion boards on the arm and write their Euler CSVs + session.json.

    Parameters
    ----------
    out_dir : str or Path
        Trial directory (created).
    segment_orientation_body : dict
        segment (``SEGMENTS``) -> ndarray (N, 4) ``(x, y, z, w)``, segment -> body frame.
    time_s : ndarray, shape (N,)
        Strictly increasing sample times of the orientations, s (motion time; need not be uniform).
    metadata : SessionMetadata
        Written to session.json; ``facing_heading_deg`` rotates body -> world
        (``R_world_body = Rz(facing)``) and ``calibration.start_s`` is given in motion time: it is
        shifted here to the time base of the aligned recording the reader will produce.
    rng : numpy.random.Generator
        Source of every random draw.
    model : SensorModel
    start_epoch_s : float
        Unix time of motion time 0.
    variant, utc_offset_min
        CSV header variant and zone (:func:`drinklib.io.metamotion.write_metamotion_euler_csv`).

    Returns
    -------
    list of Path: the three CSVs (``SEGMENTS`` order), then session.json.

    Notes
    -----
    session.json gains ``"sensor_model"``: the model settings, the per-sensor draws (heading
    offset and drift, mounting rotation vector, start/stop padding, clock skew) and
    ``recording_start_in_motion_time_s`` (motion time of the reader's ``time_s == 0``).
    """
    out_dir = Path(out_dir)
    time_s = np.asarray(time_s, dtype=float)
    R_wb = rotation_world_body(metadata)
    draws = {seg: _sensor_draws(rng, model) for seg in SEGMENTS}
    recording_start = -min(d["lead_s"] for d in draws.values())
    paths = []
    for seg in SEGMENTS:
        d = draws[seg]
        epoch, euler = _simulated_euler(
            time_s, segment_orientation_body[seg], R_wb, d, model, rng, start_epoch_s
        )
        path = out_dir / metamotion_filename(
            seg, epoch[0], d["mac"], rate_hz=model.rate_hz, utc_offset_min=utc_offset_min
        )
        write_metamotion_euler_csv(
            path, epoch, euler, variant=variant, utc_offset_min=utc_offset_min
        )
        paths.append(path)

    cal = replace(metadata.calibration, start_s=metadata.calibration.start_s - recording_start)
    extra = dict(metadata.extra)
    extra["sensor_model"] = _sensor_model_record(model, draws, recording_start)
    paths.append(write_session_metadata(out_dir, replace(metadata, calibration=cal, extra=extra)))
    return paths


def _sensor_model_record(model: SensorModel, draws: dict, recording_start: float) -> dict:
    """``session.json``'s ``"sensor_model"``: the settings, each board's draws (angles in deg)
    and the motion time of the aligned recording's start."""
    applied = {
        seg: {
            "heading_offset_deg": d["heading_offset_deg"],
            "heading_drift_deg_per_min": d["heading_drift_deg_per_min"],
            "mounting_rotvec_deg": np.degrees(d["mounting"].as_rotvec()).tolist(),
            "start_padding_s": d["lead_s"],
            "stop_padding_s": d["tail_s"],
            "clock_skew_ppm": d["clock_skew_ppm"],
            "mac": d["mac"],
        }
        for seg, d in draws.items()
    }
    return {
        "settings": asdict(model),
        "per_sensor": applied,
        "recording_start_in_motion_time_s": recording_start,
        "note": "simulated MetaMotion output (drinklib.reconstruct.imu_model), "
        "not a real recording",
    }


def _sensor_draws(rng: np.random.Generator, model: SensorModel) -> dict:
    """One board's random draws (heading offset and drift, mounting, start / stop padding, clock
    skew, MAC address), in a fixed order so a seed gives the same session."""
    return {
        "heading_offset_deg": float(rng.normal(0.0, model.heading_offset_sd_deg)),
        "heading_drift_deg_per_min": float(rng.uniform(-1, 1) * model.heading_drift_deg_per_min),
        "mounting": _random_mounting(rng, model.mounting_max_deg),
        "lead_s": float(rng.uniform(0.0, model.start_delay_max_s)),
        "tail_s": float(rng.uniform(0.0, model.start_delay_max_s)),
        "clock_skew_ppm": float(rng.uniform(-1, 1) * model.clock_skew_ppm),
        "mac": "-".join(f"{b:02X}" for b in rng.integers(0, 256, 6)),
    }


def _simulated_euler(
    time_s: np.ndarray,
    q_body_segment: np.ndarray,
    R_wb: Rotation,
    d: dict,
    model: SensorModel,
    rng: np.random.Generator,
    start_epoch_s: float,
) -> tuple[np.ndarray, np.ndarray]:
    """One board's output: ``(epoch (n,) s as its clock stamped it, Euler angles (n, 3) deg)``.

    ``q_body_segment``: (N, 4) xyzw segment -> body at ``time_s``; ``d``: its
    :func:`_sensor_draws`; noise from ``rng``."""
    skew = 1.0 + d["clock_skew_ppm"] * 1e-6
    n = int(np.floor((time_s[-1] - time_s[0] + d["lead_s"] + d["tail_s"]) * model.rate_hz)) + 1
    ticks = np.arange(n) / model.rate_hz
    t_true = time_s[0] - d["lead_s"] + ticks / skew  # when the board really sampled
    epoch = start_epoch_s + time_s[0] - d["lead_s"] + ticks  # what its clock stamped
    q_bs = slerp_resample(time_s, q_body_segment, np.clip(t_true, time_s[0], time_s[-1]))
    R = R_wb * Rotation.from_quat(q_bs) * d["mounting"]
    if model.angle_noise_deg > 0:
        R = R * Rotation.from_rotvec(rng.normal(0.0, np.radians(model.angle_noise_deg), (n, 3)))
    heading = d["heading_offset_deg"] + d["heading_drift_deg_per_min"] * (t_true - time_s[0]) / 60.0
    R = Rotation.from_euler("z", heading[:, None], degrees=True) * R
    euler = quat_to_euler_deg(R.as_quat())
    if model.euler_resolution_deg > 0:
        euler = np.round(euler / model.euler_resolution_deg) * model.euler_resolution_deg
        euler[:, 2] = np.mod(euler[:, 2], 360.0)
    return epoch, euler
