"""MetaMotion Euler convention <-> rotations, quaternion continuity, unwrapping, rotation low-pass.

The MetaMotion Euler convention
-------------------------------
MbientLab MetaMotion boards run the Bosch BNO055-style sensor fusion, whose Euler output
ranges are (BNO055 datasheet BST-BNO055-DS000-14, Table 3-13): heading 0..360 deg about the
vertical, roll -90..+90 deg, pitch -180..+180 deg. drinklib reads those three angles as the
intrinsic rotation sequence z-y'-x'' (``scipy.spatial.transform.Rotation.from_euler("ZYX",
[heading, roll, pitch], degrees=True)``)::

    R_world_sensor = Rz(heading) @ Ry(roll) @ Rx(pitch)

Heading is about the world vertical z (right-handed, counter-clockwise seen from above), roll
about the once-rotated y axis and pitch about the twice-rotated x axis. The middle angle of a
Tait-Bryan sequence spans +-90 deg, which is why roll (not pitch) is the middle angle: the
sequence reproduces exactly the BNO055 ranges. The world frame is z up, x towards heading 0.

Caveat for real recordings: the BNO055 datasheet says heading "turning clockwise increases
values" and Bosch states heading 0 is the sensor's +y axis pointing north, while the exact
sequence and signs the MetaMotion firmware uses are not published. drinklib is self-consistent
(this convention writes and reads every file it makes), but before trusting real Euler exports,
check one: turn a level board counter-clockwise seen from above; under this convention its
heading must increase. Quaternion exports avoid the question for the rotation itself.

Euler arrays are ``(N, 3)`` ``[pitch, roll, heading]`` in degrees (the column order of the
MetaMotion CSV, yaw left out because the apps write yaw = heading). Quaternions are scalar-last
``(x, y, z, w)`` and map sensor-frame vectors into the world frame.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from drinklib.signals import lowpass

_SEQ = "ZYX"


def euler_deg_to_quat(euler_deg: np.ndarray) -> np.ndarray:
    """MetaMotion Euler angles -> unit quaternions.

    Parameters
    ----------
    euler_deg : ndarray, shape (N, 3)
        ``[pitch, roll, heading]`` in degrees (any wrap; the sequence is periodic).

    Returns
    -------
    ndarray, shape (N, 4)
        ``(x, y, z, w)`` sensor -> world, sign-continuous along axis 0.
    """
    e = np.asarray(euler_deg, dtype=float).reshape(-1, 3)
    q = Rotation.from_euler(_SEQ, e[:, [2, 1, 0]], degrees=True).as_quat()
    return quat_continuous(q)


def quat_to_euler_deg(q: np.ndarray) -> np.ndarray:
    """Unit quaternions -> MetaMotion Euler angles wrapped to the device ranges.

    Parameters
    ----------
    q : ndarray, shape (N, 4)
        ``(x, y, z, w)`` sensor -> world.

    Returns
    -------
    ndarray, shape (N, 3)
        ``[pitch, roll, heading]`` deg with pitch in [-180, 180), roll in [-90, 90],
        heading in [0, 360). At gimbal lock (roll = +-90 deg) pitch is set to 0 and heading
        carries the whole rotation about the vertical, as scipy does.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock: the split is documented above
        hrp = Rotation.from_quat(np.asarray(q, dtype=float).reshape(-1, 4)).as_euler(
            _SEQ, degrees=True
        )
    pitch = _wrap180(hrp[:, 2])
    roll = hrp[:, 1]
    heading = np.mod(hrp[:, 0], 360.0)
    heading[heading >= 360.0] = 0.0
    return np.stack([pitch, roll, heading], axis=1)


def quat_continuous(q: np.ndarray) -> np.ndarray:
    """Flip quaternion signs so consecutive samples lie in the same hemisphere.

    ``q`` and ``-q`` are the same rotation; filters and interpolators need the sign choice
    that makes the components continuous in time.

    Parameters
    ----------
    q : ndarray, shape (N, 4)

    Returns
    -------
    ndarray, shape (N, 4), a copy with ``dot(q[i], q[i-1]) >= 0``.
    """
    out = np.array(q, dtype=float, copy=True).reshape(-1, 4)
    if len(out) < 2:
        return out
    flips = np.sum(out[1:] * out[:-1], axis=1) < 0
    sign = np.concatenate(([1.0], np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)))
    return out * sign[:, None]


def _wrap180(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a, dtype=float) + 180.0) % 360.0 - 180.0


def unwrap_euler_deg(euler_deg: np.ndarray, lock_tol_deg: float = 0.05) -> np.ndarray:
    """Continuous Euler angles for display: no 360-deg wraps and no gimbal-lock flips.

    Two triples describe every rotation in the z-y'-x'' sequence:
    ``(p, r, h)`` and ``(p + 180, 180 - r, h + 180)``. Near roll = +-90 deg the device output
    jumps between them (pitch and heading leap by 180 deg and roll folds back). Each sample is
    converted to a rotation (through quaternions), both triples are formed, every angle is
    shifted by the multiple of 360 deg nearest the previous sample, and the triple closer to the
    previous sample is kept (roll may then leave +-90). Samples within ``lock_tol_deg`` of the
    lock, where only ``h -+ p`` is defined, keep the previous pitch and put the rest in heading.

    Parameters
    ----------
    euler_deg : ndarray, shape (N, 3)
        ``[pitch, roll, heading]`` deg as logged.
    lock_tol_deg : float
        Distance of roll from +-90 deg treated as gimbal lock.

    Returns
    -------
    ndarray, shape (N, 3)
        ``[pitch, roll, heading]`` deg, continuous; every row is the same rotation as the
        input row.
    """
    e = np.asarray(euler_deg, dtype=float).reshape(-1, 3)
    rot = Rotation.from_euler(_SEQ, e[:, [2, 1, 0]], degrees=True)
    base = quat_to_euler_deg(rot.as_quat())
    out = np.empty_like(base)
    prev = base[0].copy()
    lock_cos = np.sin(np.radians(lock_tol_deg))
    for i in range(len(base)):
        p, r, h = base[i]
        if i > 0 and abs(np.cos(np.radians(r))) < lock_cos:
            # Only h -+ p is observable: keep the previous pitch, solve the remaining heading.
            rest = rot[i] * Rotation.from_euler("x", prev[0], degrees=True).inv()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                h_, r_, _ = rest.as_euler(_SEQ, degrees=True)
            cands = [
                np.array([prev[0], r_, h_]),
                np.array([prev[0] + 180.0, 180.0 - r_, h_ + 180.0]),
            ]
        else:
            cands = [np.array([p, r, h]), np.array([p + 180.0, 180.0 - r, h + 180.0])]
        best, best_d = None, np.inf
        for c in cands:
            c = c + 360.0 * np.round((prev - c) / 360.0)
            d = np.sum((c - prev) ** 2)
            if d < best_d:
                best, best_d = c, d
        out[i] = best
        prev = best
    return out


def slerp_resample(t_src: np.ndarray, q_src: np.ndarray, t_new: np.ndarray) -> np.ndarray:
    """Spherical-linear interpolation of an orientation series onto new times.

    Parameters
    ----------
    t_src : ndarray, shape (N,), seconds, strictly increasing
    q_src : ndarray, shape (N, 4), ``(x, y, z, w)``
    t_new : ndarray, shape (M,), seconds, within ``[t_src[0], t_src[-1]]``

    Returns
    -------
    ndarray, shape (M, 4), sign-continuous.
    """
    slerp = Slerp(np.asarray(t_src, dtype=float), Rotation.from_quat(q_src))
    return quat_continuous(slerp(np.asarray(t_new, dtype=float)).as_quat())


def lowpass_orientation(
    q: np.ndarray, rate_hz: float, cutoff_hz: float, order: int = 4
) -> np.ndarray:
    """Zero-phase low-pass of an orientation series.

    The series is made sign-continuous, expressed relative to its chordal mean rotation
    ``R_ref`` (so the filtered components stay far from the ``w = 0`` fold for arm-sized
    rotations), each quaternion component is filtered with :func:`drinklib.signals.lowpass`
    (forward-backward Butterworth), and the result is renormalised and rotated back:
    ``q_out = R_ref * normalise(lowpass(R_ref^-1 * q))``. For small angular steps per sample this
    equals filtering on the tangent space; renormalisation keeps every output a rotation.

    Parameters
    ----------
    q : ndarray, shape (N, 4)
        ``(x, y, z, w)``, any sign choice.
    rate_hz, cutoff_hz : float
        Sampling rate and cut-off, Hz.
    order : int
        Butterworth order of one pass.

    Returns
    -------
    ndarray, shape (N, 4), unit, sign-continuous.
    """
    rot = Rotation.from_quat(np.asarray(q, dtype=float).reshape(-1, 4))
    ref = rot.mean()
    rel = quat_continuous((ref.inv() * rot).as_quat())
    if rel[len(rel) // 2, 3] < 0:
        rel = -rel
    filt = lowpass(rel, rate_hz, cutoff_hz, order=order)
    filt /= np.linalg.norm(filt, axis=1, keepdims=True)
    return quat_continuous((ref * Rotation.from_quat(filt)).as_quat())


def angle_between_deg(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """Rotation angle of ``q_a^-1 q_b`` per sample.

    Parameters
    ----------
    q_a, q_b : ndarray, shape (N, 4), ``(x, y, z, w)``

    Returns
    -------
    ndarray, shape (N,), degrees in [0, 180].
    """
    rel = Rotation.from_quat(q_a).inv() * Rotation.from_quat(q_b)
    return np.degrees(rel.magnitude())
