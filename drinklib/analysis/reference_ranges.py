"""Reference ranges of a set of drinking trials: phase durations and hand kinematics.

:func:`human_reference_ranges` gives the 5 / 50 / 95 % percentiles over trials, with the events
of :func:`drinklib.prep.segmentation.detect_events` and the measures of
:mod:`drinklib.analysis.metrics`; run on the real UE-ADL trials it gives the targets against
which the synthetic data generator (:mod:`drinklib.synth`) is calibrated.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from drinklib.analysis.metrics import (
    hysteresis_area,
    kinematic_measures,
    resample_by_arc_length,
    sparc,
    straightness,
)
from drinklib.analysis.path_distance import frechet_distance
from drinklib.errors import DataError
from drinklib.prep.segmentation import detect_events, phase_durations_s


def human_reference_ranges(
    motions: Iterable, *, hand_node: int = 3
) -> dict[str, tuple[float, float, float]]:
    """5th, 50th and 95th percentiles of phase durations and hand kinematics over trials.

    Events come from :func:`drinklib.prep.segmentation.detect_events`; trials it rejects
    (``DataError``) are left out and counted under ``"n_rejected"``. Run it on the real UE-ADL
    trials to get the targets, and on synthetic trials to compare.

    Parameters
    ----------
    motions : iterable
        Each item is an ``ArmMotion`` (anything with ``joints`` (N, 4, 3) m, body frame, and
        ``rate_hz``; an optional ``path`` or ``info["path"]`` names it in errors) or a
        ``(joints, rate_hz)`` pair.
    hand_node : int
        Node index of the hand (``NODE_NAMES``).

    Returns
    -------
    dict of str to (p5, p50, p95)
        ``reach_s``, ``drink_s``, ``return_s``, ``total_s`` (onset -> offset), seconds;
        ``peak_speed_m_s`` (hand, whole movement); ``sparc`` and ``ldlj`` (hand speed, onset ->
        offset), ``sparc_reach``; ``curvature_1_m`` (median over the moving part, onset ->
        offset); ``n_speed_peaks``; ``straightness_reach`` (onset -> grasp);
        ``mouth_height_m`` (hand z at the mouth event minus hand z at grasp);
        ``hysteresis_area_m2`` and ``frechet_outbound_return_m`` between the outbound
        (onset -> mouth) and the return (mouth -> offset) hand paths. Also ``n_trials`` and
        ``n_rejected`` as (n, n, n).
    """
    rows: dict[str, list[float]] = {}
    n_ok = n_rejected = 0
    for item in motions:
        joints, rate_hz, path = _motion_parts(item)
        try:
            events = detect_events(joints, rate_hz, path=path)
        except DataError:
            n_rejected += 1
            continue
        n_ok += 1
        for key, value in _trial_values(joints, rate_hz, events, hand_node).items():
            rows.setdefault(key, []).append(float(value))
    if n_ok == 0:
        raise ValueError(f"no trial gave drinking events ({n_rejected} rejected)")
    out = {
        key: tuple(float(x) for x in np.percentile(vals, [5, 50, 95])) for key, vals in rows.items()
    }
    out["n_trials"] = (float(n_ok),) * 3
    out["n_rejected"] = (float(n_rejected),) * 3
    return out


def _motion_parts(item) -> tuple:
    """``(joints, rate_hz, path or None)`` of an ``ArmMotion``-like item or a
    ``(joints, rate_hz)`` pair."""
    if isinstance(item, tuple):
        return item[0], float(item[1]), None
    info = getattr(item, "info", None) or {}
    path = getattr(item, "path", None) or (info.get("path") if isinstance(info, Mapping) else None)
    return item.joints, float(item.rate_hz), path


def _trial_values(joints, rate_hz: float, events, hand_node: int) -> dict[str, float]:
    """The measures of one accepted trial (see :func:`human_reference_ranges`)."""
    hand = np.asarray(joints, float)[events.onset : events.offset + 1, hand_node]
    reach = np.asarray(joints, float)[events.onset : events.grasp + 1, hand_node]
    reach_s, drink_s, return_s = phase_durations_s(events, rate_hz)
    split = events.mouth - events.onset
    kinematics = kinematic_measures(hand, rate_hz)
    return {
        "reach_s": reach_s,
        "drink_s": drink_s,
        "return_s": return_s,
        "total_s": (events.offset - events.onset) / rate_hz,
        "peak_speed_m_s": kinematics["peak_speed_m_s"],
        "sparc": kinematics["sparc"],
        "sparc_reach": sparc(reach, rate_hz),
        "ldlj": kinematics["ldlj"],
        "curvature_1_m": kinematics["curvature_median_1_m"],
        "n_speed_peaks": kinematics["n_speed_peaks"],
        "straightness_reach": straightness(reach),
        "mouth_height_m": float(
            joints[events.mouth, hand_node, 2] - joints[events.grasp, hand_node, 2]
        ),
        "hysteresis_area_m2": hysteresis_area(hand[: split + 1], hand[split:]),
        "frechet_outbound_return_m": frechet_distance(
            resample_by_arc_length(hand[: split + 1]),
            resample_by_arc_length(hand[split:][::-1]),
        ),
    }
