"""Virtual IMUs from real motion: UE-ADL Vicon trials -> simulated MetaMotion sessions -> IMU path
error.

:func:`make_virtual_session` takes a real drinking trial, reconstructs it from the markers
(:func:`drinklib.reconstruct.mocap.mocap_to_joints`), and straps three simulated MetaMotion boards
(:mod:`drinklib.reconstruct.imu_model`) onto the segment frames, which are rigid with the marker
clusters. The session's calibration pose is the trial's own start-window segment directions from
mocap and its segment lengths are the mocap joint-centre distances, so the IMU path is measured
*given a correct calibration pose and correct lengths*. The sessions are synthetic (virtual sensors
on real motion) and are labelled so in session.json.

:func:`virtual_imu_errors` runs the whole IMU path (CSV -> :func:`read_imu_session` ->
:func:`imu_to_joints`) on such sessions and compares its joints with the mocap joints. The
error includes the sensor model's perturbations, the IMU path's fixed shoulder (no trunk sensor:
the mocap shoulder moves with the trunk), and everything the rigid-cluster assumption hides:
the IMU directions come from cluster orientations, while the mocap joints are functional joint
centres whose distances and directions also change through soft-tissue motion of the clusters.
"""

from __future__ import annotations

import tempfile
from dataclasses import asdict
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation
from tqdm.std import tqdm

from drinklib.conventions import NODE_NAMES, SEGMENTS, STATIC_WINDOW_S
from drinklib.errors import DataError
from drinklib.io.metamotion_session import Calibration, SessionMetadata, read_imu_session
from drinklib.io.ue_adl import read_vicon_csv
from drinklib.reconstruct import MIRROR, ArmMotion
from drinklib.reconstruct.imu import imu_to_joints
from drinklib.reconstruct.imu_model import SensorModel, motion_sample_index, write_imu_session
from drinklib.reconstruct.mocap import mocap_to_joints


def _session_from_trial(trial_path, out_dir, rng, model) -> tuple[Path, ArmMotion]:
    trial = read_vicon_csv(trial_path)
    arm = mocap_to_joints(trial)
    n = len(arm.joints)
    time_s = np.arange(n) / arm.rate_hz
    n_static = max(2, int(round(STATIC_WINDOW_S * arm.rate_hz)))
    seg_vec = np.diff(arm.joints, axis=1)  # (N, 3, 3) proximal -> distal
    lengths = np.median(np.linalg.norm(seg_vec, axis=-1), axis=0)
    directions = seg_vec[:n_static].mean(axis=0)
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    orient = dict(arm.segment_orientation)
    if arm.mirrored:
        # Back to the physical left arm: the IMU path mirrors left-arm sessions itself.
        directions = directions @ MIRROR
        orient = {
            s: Rotation.from_matrix(MIRROR @ Rotation.from_quat(q).as_matrix() @ MIRROR).as_quat()
            for s, q in orient.items()
        }
    meta = SessionMetadata(
        participant=trial.participant,
        hand=trial.hand,
        trial=trial.trial,
        segment_lengths_m={s: float(lengths[i]) for i, s in enumerate(SEGMENTS)},
        calibration=Calibration(
            start_s=0.0,
            duration_s=n_static / arm.rate_hz,
            segment_directions_body={
                s: tuple(float(x) for x in directions[i]) for i, s in enumerate(SEGMENTS)
            },
            pose="trial start window (from mocap)",
        ),
        facing_heading_deg=float(rng.uniform(0.0, 360.0)),
        synthetic=True,
        extra={
            "virtual_imu": {
                "source": str(trial_path),
                "note": "virtual MetaMotion sensors on real UE-ADL motion (rigid with the "
                "marker clusters); calibration pose and segment lengths from mocap",
            }
        },
    )
    write_imu_session(out_dir, orient, time_s, meta, rng, model)
    return Path(out_dir), arm


def make_virtual_session(
    trial_path, out_dir, rng: np.random.Generator, model: SensorModel = SensorModel()
) -> Path:
    """Turn one UE-ADL drinking trial into a simulated MetaMotion session.

    Parameters
    ----------
    trial_path : str or Path
        A UE-ADL trajectory CSV (``ADLxxxD{R,L}n.csv``).
    out_dir : str or Path
        Directory for the three Euler CSVs and session.json (created).
    rng : numpy.random.Generator
        Draws the facing heading (uniform 0..360 deg) and every sensor perturbation.
    model : SensorModel

    Returns
    -------
    Path of ``out_dir``. Its session.json has ``synthetic: true``, ``virtual_imu.source`` (the
    trial), the sensor model draws, the calibration window = the first ``STATIC_WINDOW_S`` of the
    trial with the mocap segment directions of that window (body frame, unmirrored), and segment
    lengths = median mocap joint-centre distances.

    Raises
    ------
    DataError
        From the Vicon reader or the mocap reconstruction (names the file and marker).
    """
    return _session_from_trial(trial_path, out_dir, rng, model)[0]


def _summary(err_mm: np.ndarray) -> dict:
    return {
        "median_mm": {j: float(np.median(err_mm[:, i])) for i, j in enumerate(NODE_NAMES)},
        "p95_mm": {j: float(np.percentile(err_mm[:, i], 95)) for i, j in enumerate(NODE_NAMES)},
    }


def virtual_imu_errors(
    trial_paths,
    rng: np.random.Generator,
    model: SensorModel = SensorModel(),
    *,
    progress: bool = False,
) -> dict:
    """IMU-path reconstruction error against mocap on virtual sessions of real trials.

    For each trial: :func:`make_virtual_session` into a temporary directory, then
    :func:`read_imu_session` + :func:`imu_to_joints`, then the Euclidean distance of each joint to
    the mocap joint at the same motion time (samples where a board was only padding the start or
    end are left out). Errors are pooled over all samples of all trials.

    Parameters
    ----------
    trial_paths : iterable of path
    rng : numpy.random.Generator
    model : SensorModel
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    dict
        ``median_mm`` / ``p95_mm``: joint name -> error vs the mocap joints, mm (the shoulder error
        is the mocap shoulder's own motion, as the IMU path holds the shoulder still);
        ``shoulder_relative``: the same with both skeletons translated so their shoulders coincide
        (the orientation-driven part alone); ``per_trial``: list of dicts (``path``, ``median_mm``,
        ``p95_mm``); ``n_trials``, ``n_samples``; ``failed``: list of (path, message) for trials the
        mocap path rejected; ``sensor_model``: the settings used.
    """
    paths = [Path(p) for p in trial_paths]
    pooled, pooled_rel, per_trial, failed = [], [], [], []
    with tempfile.TemporaryDirectory(prefix="drinklib-virtual-imu-") as tmp:
        for k, path in enumerate(tqdm(paths, disable=not progress, desc="virtual IMU")):
            try:
                session, arm = _session_from_trial(path, Path(tmp) / f"trial{k:04d}", rng, model)
            except DataError as exc:
                failed.append((str(path), str(exc)))
                continue
            rec = read_imu_session(session, rate_hz=arm.rate_hz)
            imu = imu_to_joints(rec)
            keep, idx = motion_sample_index(rec, arm.rate_hz, len(arm.joints))
            truth = arm.joints[idx]
            est = imu.joints[keep]
            err = np.linalg.norm(est - truth, axis=-1) * 1000.0
            rel = np.linalg.norm((est - est[:, :1]) - (truth - truth[:, :1]), axis=-1) * 1000.0
            pooled.append(err)
            pooled_rel.append(rel)
            per_trial.append({"path": str(path), **_summary(err)})
    if not pooled:
        raise DataError(
            paths[0] if paths else Path("."),
            "no trial could be reconstructed",
            expected="at least one readable UE-ADL trial",
        )
    err = np.concatenate(pooled)
    out = _summary(err)
    out.update(
        {
            "shoulder_relative": _summary(np.concatenate(pooled_rel)),
            "per_trial": per_trial,
            "n_trials": len(per_trial),
            "n_samples": int(len(err)),
            "failed": failed,
            "sensor_model": asdict(model),
        }
    )
    return out
