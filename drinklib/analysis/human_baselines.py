"""The paper's IK baselines in human space: a task-space straight line and joint-space IK of a
4-DOF human arm, through the key poses of a human drinking demonstration.

Lee & Spiers compare the GNN's drinking path with a joint-space IK interpolation with a
trapezoidal velocity profile (and a task-space straight line). These are the human-space
versions, with the human's own arm geometry, so that every method of
:mod:`drinklib.analysis.comparison` lies in one frame (metres, body frame,
:mod:`drinklib.conventions`):

* :func:`straight_line_drink` -- straight lines grasp point -> mouth point -> release point.
* :func:`joint_space_drink` -- a 4-DOF arm (3-DOF shoulder, 1-DOF elbow; upper arm shoulder ->
  elbow, forearm elbow -> hand node, the key poses' mean segment lengths). At the key poses its
  joint angles come from IK on the key hand position with the human's own swivel (elbow) plane
  (:func:`arm_ik`), then the angles are interpolated linearly per segment and mapped back
  through FK (:func:`arm_fk`).

Both time each segment with the trapezoidal velocity profile through
:func:`drinklib.robot.timing.interpolate_key_frames`, the interpolation the robot's own
baselines (:mod:`drinklib.robot.ik_baselines`) use. *Choice*: building the analogue in human
space keeps the human's arm geometry; mapping the robot's joint-space baseline back through the
landmark scaling of :mod:`drinklib.robot.retarget` would need to invert its position-dependent
blend. The robot-space comparison uses the robot module's baselines as they are.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from drinklib.conventions import NODE_NAMES
from drinklib.robot.timing import BASELINE_ACCEL_FRACTION, interpolate_key_frames

SHOULDER, ELBOW, HAND = (NODE_NAMES.index(n) for n in ("shoulder", "elbow", "hand"))


def straight_line_drink(
    key_points: np.ndarray,
    key_frames: Sequence[int],
    n: int,
    *,
    accel_fraction: float = BASELINE_ACCEL_FRACTION,
) -> np.ndarray:
    """Task-space straight-line path through key points, trapezoidal timing per segment.

    Parameters
    ----------
    key_points : ndarray (K, 3), metres (e.g. grasp, mouth, release hand positions).
    key_frames : sequence of K int, frames at which they are reached (0 and n - 1 at the ends).
    n : int, frames.
    accel_fraction : float, see :func:`drinklib.robot.timing.trapezoidal_profile`.

    Returns
    -------
    ndarray (n, 3), metres.
    """
    return interpolate_key_frames(key_points, key_frames, n, accel_fraction)


def _perpendicular_basis(u: np.ndarray):
    """Polar angle from +y (across the chest, where the right upper arm does not point), azimuth
    in the x-z plane; e1 = d u / d polar, e2 = u x e1. u: (..., 3) unit vectors."""
    polar = np.arccos(np.clip(u[..., 1], -1.0, 1.0))
    azimuth = np.arctan2(u[..., 2], u[..., 0])
    e1 = np.stack(
        [np.cos(polar) * np.cos(azimuth), -np.sin(polar), np.cos(polar) * np.sin(azimuth)], axis=-1
    )
    e2 = np.cross(u, e1)
    return polar, azimuth, e1, e2


def arm_angles(shoulder, elbow, hand) -> np.ndarray:
    """Joint angles of the 4-DOF arm (module docstring) from its three points.

    Angles: upper-arm polar angle from body +y and azimuth in the x-z plane (from +x toward +z),
    humeral rotation psi of the elbow plane about the upper arm (from e1 = d u / d polar), elbow
    flexion beta (0 = straight). All radians.

    Parameters
    ----------
    shoulder, elbow, hand : ndarray (..., 3), metres.

    Returns
    -------
    ndarray (..., 4): polar, azimuth, psi, beta.
    """
    s, e, h = (np.asarray(x, dtype=float) for x in (shoulder, elbow, hand))
    u = (e - s) / np.linalg.norm(e - s, axis=-1, keepdims=True)
    f = (h - e) / np.linalg.norm(h - e, axis=-1, keepdims=True)
    polar, azimuth, e1, e2 = _perpendicular_basis(u)
    cos_beta = np.sum(f * u, axis=-1)
    normal = f - cos_beta[..., None] * u
    psi = np.arctan2(np.sum(normal * e2, axis=-1), np.sum(normal * e1, axis=-1))
    return np.stack([polar, azimuth, psi, np.arccos(np.clip(cos_beta, -1.0, 1.0))], axis=-1)


def arm_fk(angles, shoulder, upper_m: float, fore_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Forward kinematics of the 4-DOF arm (inverse of :func:`arm_angles`).

    Parameters
    ----------
    angles : ndarray (..., 4), radians (polar, azimuth, psi, beta).
    shoulder : ndarray (..., 3), metres.
    upper_m, fore_m : shoulder -> elbow and elbow -> hand lengths, metres.

    Returns
    -------
    elbow, hand : ndarray (..., 3), metres.
    """
    a = np.asarray(angles, dtype=float)
    polar, azimuth, psi, beta = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    u = np.stack(
        [np.sin(polar) * np.cos(azimuth), np.cos(polar), np.sin(polar) * np.sin(azimuth)], axis=-1
    )
    _, _, e1, e2 = _perpendicular_basis(u)
    normal = np.cos(psi)[..., None] * e1 + np.sin(psi)[..., None] * e2
    f = np.cos(beta)[..., None] * u + np.sin(beta)[..., None] * normal
    elbow = np.asarray(shoulder, dtype=float) + upper_m * u
    return elbow, elbow + fore_m * f


def arm_ik(shoulder, hand, elbow_hint, upper_m: float, fore_m: float) -> np.ndarray:
    """Elbow position that puts the hand of the 2-link arm on ``hand``, in the swivel plane of
    ``elbow_hint`` (the human's own elbow).

    The elbow lies on the circle of points ``upper_m`` from the shoulder and ``fore_m`` from the
    hand; the point chosen is the one nearest the hint. A target out of reach is pulled onto
    the reachable sphere (arm straight).

    Parameters
    ----------
    shoulder, hand, elbow_hint : ndarray (3,), metres.
    upper_m, fore_m : float, metres.

    Returns
    -------
    ndarray (3,), metres.
    """
    s, h, hint = (np.asarray(x, dtype=float) for x in (shoulder, hand, elbow_hint))
    axis = h - s
    d = float(np.clip(np.linalg.norm(axis), abs(upper_m - fore_m) + 1e-9, upper_m + fore_m))
    axis = axis / np.linalg.norm(axis)
    along = (upper_m**2 - fore_m**2 + d**2) / (2.0 * d)
    radius = math.sqrt(max(upper_m**2 - along**2, 0.0))
    side = (hint - s) - np.dot(hint - s, axis) * axis
    side = side / np.linalg.norm(side)
    return s + along * axis + radius * side


def joint_space_drink(
    key_joints: np.ndarray,
    key_frames: Sequence[int],
    n: int,
    *,
    accel_fraction: float = BASELINE_ACCEL_FRACTION,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint-space interpolation of the 4-DOF human arm between key poses, trapezoidal timing.

    Segment lengths are the key poses' mean shoulder -> elbow and elbow -> hand distances; the
    key configurations are :func:`arm_ik` of the key hand positions with the human's elbow as
    swivel hint, so the hand passes exactly through the key hand positions. Angles are unwrapped
    along the keys (shortest way round); the shoulder point moves on the straight line between
    its key positions with the same timing.

    Parameters
    ----------
    key_joints : ndarray (K, 4, 3), the human's joints at the key frames, metres.
    key_frames : sequence of K int (0 and n - 1 at the ends).
    n : int, frames.
    accel_fraction : float

    Returns
    -------
    hand : ndarray (n, 3), metres; elbow : ndarray (n, 3), metres.
    """
    kj = np.asarray(key_joints, dtype=float)
    upper = float(np.mean(np.linalg.norm(kj[:, ELBOW] - kj[:, SHOULDER], axis=1)))
    fore = float(np.mean(np.linalg.norm(kj[:, HAND] - kj[:, ELBOW], axis=1)))
    elbows = np.stack([arm_ik(j[SHOULDER], j[HAND], j[ELBOW], upper, fore) for j in kj])
    q = arm_angles(kj[:, SHOULDER], elbows, kj[:, HAND])
    q = np.unwrap(q, axis=0)
    q_path = interpolate_key_frames(q, key_frames, n, accel_fraction)
    shoulder = interpolate_key_frames(kj[:, SHOULDER], key_frames, n, accel_fraction)
    elbow, hand = arm_fk(q_path, shoulder, upper, fore)
    return hand, elbow
