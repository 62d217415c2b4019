"""The SYNTHETIC arm's geometry: segment frames, hand key orientations, two-link inverse
kinematics with a swivel angle, and the segment -> body quaternions of the IMU-carrying segments.

Part of :mod:`drinklib.synth` (the motion model that uses it: :mod:`drinklib.synth.motion`, whose
module docstring defines the frames). Body frame of :mod:`drinklib.conventions` (metres, x
forward, y left, z up), radians, quaternions ``(x, y, z, w)`` segment -> body.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from drinklib.conventions import SEGMENTS
from drinklib.orientation import quat_continuous

MAX_ELBOW_FLEXION_RAD = np.deg2rad(145.0)
MIN_ELBOW_FLEXION_RAD = np.deg2rad(10.0)

UP = np.array([0.0, 0.0, 1.0])
"""Body-frame up (+z)."""


def frame_from_axes(x: np.ndarray, y_hint: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) with columns x, y (``y_hint`` made perpendicular to x),
    z = x cross y."""
    x = x / np.linalg.norm(x, axis=-1, keepdims=True)
    y = y_hint - x * np.sum(y_hint * x, axis=-1, keepdims=True)
    y = y / np.linalg.norm(y, axis=-1, keepdims=True)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


def hand_key(yaw: float, pitch: float, thumb_up: bool, pronation: float = 0.0) -> Rotation:
    """Hand orientation: long axis at heading ``yaw`` and elevation ``pitch``; palm down (dorsal up)
    or thumb up (radial side up), then pronated by ``pronation`` (rad) about the long axis: for the
    right hand that is a rotation about -x of the hand frame, the thumb turning towards the palm
    side."""
    x = np.array([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), np.sin(pitch)])
    if thumb_up:
        m = frame_from_axes(x, UP)
    else:
        left = np.cross(UP, x)  # z = x cross y = up when y points left of the long axis
        m = frame_from_axes(x, left)
    return Rotation.from_matrix(m) * Rotation.from_rotvec([-pronation, 0.0, 0.0])


def elbow_ik(
    shoulder: np.ndarray, wrist: np.ndarray, upper: float, fore: float, swivel: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two-link inverse kinematics with a swivel angle.

    Parameters
    ----------
    shoulder, wrist : ndarray, shape (N, 3), m
    upper, fore : float
        Segment lengths, m.
    swivel : ndarray, shape (N,), rad
        Rotation of the elbow about the shoulder -> wrist axis from its lowest position,
        positive towards the body's right (elbow out).

    Returns
    -------
    elbow, wrist : ndarray, shape (N, 3), m
        The wrist is moved along the shoulder -> wrist line where it lay outside the reachable
        shell (elbow flexion outside [MIN, MAX]_ELBOW_FLEXION_RAD).
    clamped : ndarray of bool, shape (N,)
    """
    d_vec = wrist - shoulder
    dist = np.linalg.norm(d_vec, axis=1)
    n = d_vec / dist[:, None]
    lo = np.sqrt(upper**2 + fore**2 - 2 * upper * fore * np.cos(np.pi - MAX_ELBOW_FLEXION_RAD))
    hi = np.sqrt(upper**2 + fore**2 - 2 * upper * fore * np.cos(np.pi - MIN_ELBOW_FLEXION_RAD))
    clamped = (dist < lo) | (dist > hi)
    dist = np.clip(dist, lo, hi)
    wrist = shoulder + n * dist[:, None]
    cos_a = (upper**2 + dist**2 - fore**2) / (2 * upper * dist)
    alpha = np.arccos(np.clip(cos_a, -1.0, 1.0))
    down = -UP - n * (n @ -UP)[:, None]
    down = down / np.linalg.norm(down, axis=1, keepdims=True)
    out = np.cross(down, n)  # for n forward, down x n points to the right (-y)
    centre = shoulder + n * (upper * np.cos(alpha))[:, None]
    radius = (upper * np.sin(alpha))[:, None]
    elbow = centre + radius * (np.cos(swivel)[:, None] * down + np.sin(swivel)[:, None] * out)
    return elbow, wrist, clamped


def segment_quaternions(joints: np.ndarray, hand_rot: Rotation) -> dict:
    """Segment -> body quaternions (N, 4) from the joints and the hand orientation (frames in the
    :mod:`drinklib.synth.motion` module docstring)."""
    x_u = joints[:, 1] - joints[:, 0]
    x_f = joints[:, 2] - joints[:, 1]
    hand_m = hand_rot.as_matrix()
    upper = frame_from_axes(x_u, np.cross(x_f, x_u))
    z_h = hand_m[:, :, 2]
    xf = x_f / np.linalg.norm(x_f, axis=1, keepdims=True)
    z_f = z_h - xf * np.sum(z_h * xf, axis=1, keepdims=True)
    z_f = z_f / np.linalg.norm(z_f, axis=1, keepdims=True)
    y_f = np.cross(z_f, xf)
    fore = np.stack([xf, y_f, z_f], axis=-1)
    return {
        seg: quat_continuous(Rotation.from_matrix(m).as_quat())
        for seg, m in zip(SEGMENTS, (upper, fore, hand_m))
    }
