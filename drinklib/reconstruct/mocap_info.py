"""The diagnostics of one mocap reconstruction (:func:`drinklib.reconstruct.mocap.mocap_to_joints`):
the segment-length check (an adult's lengths; against ``ADLinfo.xlsx``), the joint-centre quality
and the ``info`` dict whose keys that function's docstring lists."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from drinklib.conventions import NODE_NAMES, SEGMENT_LENGTH_RANGE_M, SEGMENTS
from drinklib.errors import DataError
from drinklib.io.mocap_trial import CLUSTERS, MocapTrial
from drinklib.io.ue_adl import ParticipantInfo

if TYPE_CHECKING:
    from drinklib.reconstruct.mocap import JointCentreModel


def joint_centre_quality(residual_mm: dict, poses: dict, model: JointCentreModel) -> dict:
    """``info["joint_centre_quality"]`` of :func:`~drinklib.reconstruct.mocap.mocap_to_joints`: the
    two clusters' joint-centre disagreement, each cluster's rigid-fit RMS (mm) and the model's own
    fit."""
    return {
        **residual_mm,
        "cluster_fit_rms_mm": {cl: float(poses[cl][3].mean() * 1000.0) for cl in CLUSTERS},
        "model": model.quality,
        "model_trials": len(model.sources),
    }


def trial_info(
    trial: MocapTrial, cutoff_hz: float, lengths: np.ndarray, quality: dict, body_frame: dict
) -> dict:
    """The ``info`` dict of :func:`~drinklib.reconstruct.mocap.mocap_to_joints` (its docstring lists
    the keys) but the ADLinfo lengths."""
    return {
        "participant": trial.participant,
        "trial": trial.trial,
        "side": trial.hand,
        "path": str(trial.path),
        "cutoff_hz": cutoff_hz,
        "node_names": NODE_NAMES,
        "hand_node": f"{trial.hand}HAN cluster centroid",
        "segment_length_mm": {s: float(np.median(lengths[:, i])) for i, s in enumerate(SEGMENTS)},
        "segment_length_std_mm": {s: float(np.std(lengths[:, i])) for i, s in enumerate(SEGMENTS)},
        "joint_centre_quality": quality,
        "body_frame": body_frame,
    }


def checked_lengths_mm(trial: MocapTrial, joints: np.ndarray) -> np.ndarray:
    """(N, 3) segment lengths per frame, mm (:data:`SEGMENTS` order); DataError when the median
    upper arm or forearm is not an adult's (:data:`SEGMENT_LENGTH_RANGE_M`)."""
    lengths = np.linalg.norm(np.diff(joints, axis=1), axis=-1) * 1000.0
    for i, seg in enumerate(SEGMENTS[:2]):  # the hand node is a cluster centroid, not a joint
        lo, hi = SEGMENT_LENGTH_RANGE_M[seg]
        median_m = float(np.median(lengths[:, i])) / 1000.0
        if not lo <= median_m <= hi:
            raise DataError(
                trial.path,
                f"reconstructed {seg} length {median_m:.3f} m",
                marker=f"{trial.hand}{CLUSTERS[i + 1]}",
                expected=f"an adult {seg} of {lo:g}..{hi:g} m "
                "(marker units wrong, or markers swapped?)",
            )
    return lengths


def adlinfo_lengths(info: ParticipantInfo | None, side: str, measured_mm: dict) -> dict:
    """``adlinfo_length_mm`` and ``length_error_mm`` (measured - ADLinfo) of upper arm and forearm,
    mm, when ``info`` has both lengths; else empty."""
    if info is None:
        return {}
    ua, la = info.arm_lengths_m(side)
    if ua is None or la is None:
        return {}
    ref = {"upperarm": ua * 1000.0, "forearm": la * 1000.0}
    return {"adlinfo_length_mm": ref, "length_error_mm": {s: measured_mm[s] - ref[s] for s in ref}}
