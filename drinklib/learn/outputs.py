"""Checks on what a generator reads and writes: plausible arms in, finite motion out, the arm's
own segment lengths in the skeleton it writes and targets within its reach.

Every array ``drinklib generate`` writes (``GEN.npz``, the one-motion CSV) passes
:func:`check_finite` first, so a run whose weights or buffers were edited to NaN / inf is
refused with the trial id instead of writing non-finite joints.
"""

from __future__ import annotations

import numpy as np

from drinklib.conventions import SEGMENTS
from drinklib.errors import DataError

PLAUSIBLE_SEGMENT_M = (0.01, 1.0)
"""Median segment lengths (m) a dataset given to a generator may have: outside it the joints are
not metres (millimetres read as metres give arms of hundreds of metres)."""


def check_segment_lengths(joints: np.ndarray, trial_ids, where) -> None:
    """Refuse trials whose median upper arm, forearm or hand length is outside
    :data:`PLAUSIBLE_SEGMENT_M`.

    Parameters
    ----------
    joints : ndarray (N, T, 4, 3), metres, body frame.
    trial_ids : (N,) the trial ids named in the error.
    where : the dataset file named in the error.
    """
    lengths = np.median(np.linalg.norm(np.diff(np.asarray(joints, float), axis=2), axis=-1), axis=1)
    lo, hi = PLAUSIBLE_SEGMENT_M
    bad = ~((lengths >= lo) & (lengths <= hi))
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise DataError(
            where,
            f"trial {trial_ids[i]}: {SEGMENTS[j]} length {lengths[i, j]:.4g} m",
            column="joints",
            expected=f"segment lengths of {lo:g}-{hi:g} m (joints in metres)",
        )


def check_finite(arrays: dict, trial_ids, where) -> None:
    """Refuse to write generated ``arrays`` (name -> (N, ...) array, one row per trial) that hold
    a NaN or inf: a DataError naming ``where`` (the run), the array and the first trial id."""
    for name, a in arrays.items():
        a = np.asarray(a)
        if a.dtype.kind != "f" or np.isfinite(a).all():
            continue
        i = int(np.argwhere(~np.isfinite(a.reshape(len(a), -1)))[0, 0])
        raise DataError(
            where,
            f"the generated {name} of trial {trial_ids[i]} hold non-finite "
            "values (NaN or inf); nothing written",
            expected="a run whose weights and buffers give finite motion",
        )


def check_durations(durations_s: np.ndarray, trial_ids, where) -> None:
    """Refuse generated phase durations (N, 2), seconds, that are not finite and > 0."""
    d = np.asarray(durations_s, float)
    bad = ~(np.isfinite(d) & (d > 0))
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise DataError(
            where,
            f"the generated {('reach', 'drink')[j]} duration of trial "
            f"{trial_ids[i]} is {d[i, j]:g} s; nothing written",
            expected="finite durations > 0 s (the run's duration model)",
        )


REACH_SLACK = 0.1
"""Share of the arm's length a target may lie beyond it (joint centres and the hand node are
not on one rigid line); farther is out of reach."""


def check_reach(targets: dict, shoulder: np.ndarray, lengths, where) -> None:
    """Refuse hand targets (name -> (3,) body frame, m) farther from ``shoulder`` (3,) than the
    arm's length (the sum of ``lengths``: upper arm, forearm, hand, m) and :data:`REACH_SLACK`."""
    reach = (1.0 + REACH_SLACK) * float(np.sum(lengths))
    for name, point in targets.items():
        dist = float(np.linalg.norm(np.asarray(point, float) - shoulder))
        if not dist <= reach:
            raise DataError(
                where,
                f"{name} {np.round(point, 4).tolist()} m is {dist:.3f} m from "
                f"the shoulder, out of the arm's reach; nothing written",
                expected=f"a target at most {reach:.3f} m (upper arm + forearm + "
                f"hand + {REACH_SLACK:.0%}) from the shoulder",
            )


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def fit_lengths(joints: np.ndarray, lengths, where) -> np.ndarray:
    """The motion ``joints`` with exactly the segment ``lengths``: the shoulder and the hand
    stay where they are, the wrist moves along the generated hand direction, and the elbow is
    placed in the plane of shoulder, wrist and generated elbow (two-bone inverse kinematics).

    Parameters
    ----------
    joints : ndarray (T, 4, 3), metres, body frame (shoulder, elbow, wrist, hand).
    lengths : (3,) upper arm, forearm, hand, metres.
    where : named in the error.

    Returns
    -------
    ndarray (T, 4, 3), metres, body frame.

    Raises
    ------
    DataError
        A frame's hand is out of the arm's reach: the wrist farther from the shoulder than
        upper arm + forearm, or closer than their difference, by more than :data:`REACH_SLACK`
        of the arm's length (within it, wrist and hand move along the shoulder-wrist line).
    """
    upper, fore, hand = (float(x) for x in lengths)
    j = np.asarray(joints, dtype=float)
    s, e, h = j[:, 0], j[:, 1], j[:, 3]
    w = h - hand * _unit(h - j[:, 2])
    dist = np.linalg.norm(w - s, axis=-1)
    near, far = abs(upper - fore) + 1e-6, upper + fore - 1e-6
    miss = np.maximum(np.maximum(dist - far, near - dist), 0.0)
    slack = REACH_SLACK * (upper + fore + hand)
    if (miss > slack).any():
        k = int(np.argmax(miss > slack))
        raise DataError(
            where,
            f"frame {k}: the wrist would be {dist[k]:.3f} m from the shoulder "
            f"(hand {np.linalg.norm(h[k] - s[k]):.3f} m), out of the reach of an arm "
            f"of {upper:.3f}, {fore:.3f}, {hand:.3f} m; nothing written",
            expected=f"a wrist {near:.3f}-{far:.3f} m from the shoulder",
        )
    # Within the slack (the hand node is not on the arm's axis), the wrist and hand move along
    # the shoulder-wrist line to the nearest reachable distance.
    v = w - s
    shift = _unit(v) * (np.clip(dist, near, far) - dist)[:, None]
    w, h = w + shift, h + shift
    v = w - s
    dist = np.linalg.norm(v, axis=-1)
    n = _unit(v)
    along = (upper**2 - fore**2 + dist**2) / (2 * np.maximum(dist, 1e-9))
    radius = np.sqrt(np.maximum(upper**2 - along**2, 0.0))
    off = (e - s) - np.sum((e - s) * n, axis=-1, keepdims=True) * n
    fallback = np.cross(n, [0.0, 0.0, 1.0])  # elbow on the generated line: any perpendicular
    off = np.where(np.linalg.norm(off, axis=-1, keepdims=True) > 1e-9, off, fallback)
    elbow = s + along[:, None] * n + radius[:, None] * _unit(off)
    return np.stack([s, elbow, w, h], axis=1)
