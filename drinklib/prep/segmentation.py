"""Drinking-trial events, phase durations and time normalisation to 30 + 120 (+ 30) samples.

The task (UE-ADL drinking; the paper's protocol is alike): the hand moves from the start position
to a cup in front of it, grasps it, brings it to the mouth, tilts it (drinks), puts it back and
returns to the start. The hand speed profile therefore has four main movement units (reach,
transport to the mouth, transport back, return) separated by slow phases (grasp, drink,
release), as in the drinking-task protocol of Alt Murphy, Willen & Sunnerhagen (2011,
Neurorehabil. Neural Repair 25:71).

Event detection (:func:`detect_events`), on the hand node (``NODE_NAMES`` index 3) in the body
frame (z up):

1. The hand path is low-passed (4th-order zero-phase Butterworth, ``DETECTION_CUTOFF_HZ``) for
   detection only; speed by central differences.
2. **onset / offset** (with hysteresis): the movement is the span from the first to the last
   time the speed stays above ``MOVING_FRACTION`` (10 %) of the peak speed for at least
   ``MIN_MOVING_S``; onset is the last sample before it at or below ``ONSET_FRACTION`` (3 %, the
   UE-ADL authors' onset threshold; Alt Murphy uses 2 %) of the peak speed, offset the first
   sample after it at or below that threshold.
3. **mouth**: the hand's highest stretch between onset and offset -- the samples within
   ``MOUTH_BAND`` (10 %) of the lift (top height minus start/end height) of the top, as one
   run around the highest sample -- and mouth is the middle of that run (the middle of the
   drinking pause).
4. **grasp**: lift-off is the last sample before the highest one where the hand is still low
   (below ``LOW_BAND`` = 20 % of the lift above its start height) and not yet rising (vertical
   velocity at most ``LIFT_FRACTION`` = 10 % of the peak upward velocity). The reach's speed
   peak is the fastest sample between onset and lift-off. Between that peak and lift-off, where
   the hand is already near the cup (horizontally at least ``FAR_FRACTION`` = 70 % as far from
   the start position as at lift-off), the slowest stretch (speed within ``SLOW_MARGIN`` = 2 %
   of the peak speed of the minimum) is the grasp pause; grasp is its middle. The hand must
   then be at least ``MIN_REACH_M`` (horizontally) away from its start position.
5. **release**: mirrored: put-down is the first low, no longer descending sample after the
   highest one, the return's speed peak the fastest sample between put-down and offset, and
   release the middle of the slowest stretch between the two.
6. Plausibility (else :class:`~drinklib.errors.DataError` naming the event and what was seen):
   the hand must be at rest at the first and last samples, lift at least ``MIN_LIFT_M``, slow
   down at grasp and release below ``SLOW_FRACTION`` of the peak speed, and the phases must last
   within ``PHASE_LIMITS_S``.

Time normalisation (:func:`time_normalise`), as :mod:`drinklib.conventions` defines it:
samples 0..29 of the 150-sample trial are ``linspace(onset, grasp, 30)``, samples 30..149 are
``linspace(grasp, release, 121)[1:]`` (the grasp sample is not repeated, release is included),
and the separate 30-sample return is ``linspace(release, offset, 31)[1:]``. These are fractional
source-sample indices; every node coordinate is linearly interpolated in time between the two
neighbouring source samples.
"""

from __future__ import annotations

from dataclasses import astuple, dataclass, fields

import numpy as np

from drinklib import signals
from drinklib.conventions import GRASP_FRAME, N_DRINK, N_REACH, N_RETURN, N_SAMPLES
from drinklib.errors import DataError

HAND = 3
"""Index of the hand node in ``NODE_NAMES``."""
DETECTION_CUTOFF_HZ = 6.0
ONSET_FRACTION = 0.03
MOVING_FRACTION = 0.10
MIN_MOVING_S = 0.10
MOUTH_BAND = 0.10
LOW_BAND = 0.20
LIFT_FRACTION = 0.10
FAR_FRACTION = 0.70
MIN_REACH_M = 0.03
SLOW_MARGIN = 0.02
SLOW_FRACTION = 0.35
MIN_LIFT_M = 0.10
MIN_PEAK_SPEED_M_S = 0.05
PHASE_LIMITS_S = {"reach": (0.2, 6.0), "drink": (0.5, 30.0), "return": (0.2, 6.0)}
"""Accepted (min, max) durations, seconds, of reach (onset->grasp), drink (grasp->release) and
return (release->offset)."""


class TaskEvents:
    """Base of a task's five-event dataclass (:class:`Events`, ``comb_events.CombEvents``): its
    fields are sample indices (source rate) in the contract's slot order
    (:data:`drinklib.conventions.TASK_EVENT_NAMES`)."""

    def as_array(self) -> np.ndarray:
        """The indices as an int array of shape (5,), in the task's ``TASK_EVENT_NAMES`` order."""
        return np.array(astuple(self), dtype=int)


@dataclass(frozen=True)
class Events(TaskEvents):
    """Sample indices (at the source rate) of the five events of one drinking trial, in order."""

    onset: int
    grasp: int
    mouth: int
    release: int
    offset: int


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[start, stop)`` runs where ``mask`` is True."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()))


def run_around(mask: np.ndarray, index: int) -> tuple[int, int]:
    """``[start, stop)`` of the run of True in ``mask`` (N,) holding ``index``;
    ``(index, index + 1)`` if none."""
    for start, stop in _runs(mask):
        if start <= index < stop:
            return start, stop
    return index, index + 1


def hand_speed(
    joints, rate_hz: float, *, cutoff_hz: float = DETECTION_CUTOFF_HZ
) -> tuple[np.ndarray, np.ndarray]:
    """Low-passed hand path and its speed, as :func:`detect_events` uses them.

    Parameters
    ----------
    joints : array_like, shape (N, V, 3)
        Joint positions, metres, body frame; node ``HAND`` is the hand.
    rate_hz : float
    cutoff_hz : float
        Detection low-pass cut-off, Hz (skipped when it is not below the Nyquist frequency).

    Returns
    -------
    hand : ndarray, shape (N, 3), metres.
    speed : ndarray, shape (N,), m/s.
    """
    hand = np.asarray(joints, dtype=float)[:, HAND]
    if cutoff_hz < rate_hz / 2 and len(hand) > 15:
        hand = signals.lowpass(hand, rate_hz, cutoff_hz)
    return hand, signals.speed(hand, rate_hz)


def detect_events(joints, rate_hz: float, *, path=None) -> Events:
    """Onset, grasp, mouth, release and offset of a drinking trial (method in the module docstring).

    Parameters
    ----------
    joints : array_like, shape (N, 4, 3)
        Joint positions, metres, body frame (x forward, y left, z up), ``NODE_NAMES`` order.
    rate_hz : float
        Sampling rate, Hz.
    path : str or Path, optional
        Source file, named in errors.

    Returns
    -------
    Events
        Sample indices with onset < grasp < mouth < release < offset.

    Raises
    ------
    DataError
        The trial does not show a plausible drinking structure; the message names the event
        (or frame) concerned and what was seen.
    """
    where = path if path is not None else "<joints>"
    hand, speed, peak, onset, offset = detect_movement(
        where, joints, rate_hz, PHASE_LIMITS_S, "drinking"
    )
    z = hand[:, 2]

    top, mouth = _mouth(where, z, onset, offset)

    vz = np.gradient(z, 1.0 / rate_hz)
    grasp = _slow_point(
        where,
        "grasp",
        hand,
        speed,
        vz,
        peak,
        onset,
        offset,
        top,
        before_top=True,
        low_z=z[onset] + LOW_BAND * (z[top] - z[onset]),
    )
    release = _slow_point(
        where,
        "release",
        hand,
        speed,
        vz,
        peak,
        onset,
        offset,
        top,
        before_top=False,
        low_z=z[offset] + LOW_BAND * (z[top] - z[offset]),
    )
    _check_reach(where, hand, onset, grasp, release, offset)
    events = Events(onset, grasp, mouth, release, offset)
    check_phases(where, events, rate_hz, PHASE_LIMITS_S)
    return events


def _mouth(where, z: np.ndarray, onset: int, offset: int) -> tuple[int, int]:
    """``(top, mouth)``: the hand's highest sample of the movement, and the middle of the run of
    samples within :data:`MOUTH_BAND` of the lift below it (the lift at least :data:`MIN_LIFT_M`
    above the start / end height)."""
    top = onset + int(np.argmax(z[onset : offset + 1]))
    base = max(z[onset], z[offset])
    lift = float(z[top] - base)
    if lift < MIN_LIFT_M:
        raise DataError(
            where,
            f"mouth: the hand rises only {lift * 100:.1f} cm above its start/end height",
            frame=top,
            expected=f"a lift of at least {MIN_LIFT_M * 100:.0f} cm to the mouth",
        )
    start, stop = run_around(z >= z[top] - MOUTH_BAND * lift, top)
    start, stop = max(start, onset), min(stop, offset + 1)
    return top, (start + stop - 1) // 2


def _check_reach(where, hand: np.ndarray, onset: int, grasp: int, release: int, offset: int):
    """Grasp and release each at least :data:`MIN_REACH_M` (horizontally) from the hand's start
    and end positions: the cup stands away from the rest position."""
    for name, k, anchor, label in (
        ("grasp", grasp, onset, "start"),
        ("release", release, offset, "end"),
    ):
        dist = float(np.linalg.norm(hand[k, :2] - hand[anchor, :2]))
        if dist < MIN_REACH_M:
            raise DataError(
                where,
                f"{name}: the hand is only {dist * 100:.1f} cm (horizontally) from its "
                f"{label} position",
                frame=k,
                expected=f"a cup at least {MIN_REACH_M * 100:.0f} cm away",
            )


def detect_movement(where, joints, rate_hz: float, phase_limits_s: dict, task: str):
    """Checked input, low-passed hand path, speed and movement bounds: the steps every task's
    event detection (:func:`detect_events`, ``comb_events.detect_comb_events``) starts with.

    Parameters
    ----------
    where : str or Path
        Source named in errors.
    joints : array_like, shape (N, 4, 3)
        Joint positions, metres, body frame, ``NODE_NAMES`` order.
    rate_hz : float
        Sampling rate, Hz.
    phase_limits_s : dict
        The task's accepted phase durations (their minima give the shortest plausible trial).
    task : str
        The task's name in the too-short message (``"drinking"``).

    Returns
    -------
    hand : ndarray, shape (N, 3)
        Low-passed hand path, metres, body frame (:func:`hand_speed`).
    speed : ndarray, shape (N,)
        Its speed, m/s.
    peak : float
        ``speed.max()``, m/s.
    onset, offset : int
        Sample indices (:func:`movement_bounds`).

    Raises
    ------
    DataError
        Wrong shape, too few samples, a non-finite hand position (frame), or no movement.
    """
    j = np.asarray(joints, dtype=float)
    if j.ndim != 3 or j.shape[1] <= HAND or j.shape[2] != 3:
        raise DataError(where, f"joints have shape {j.shape}", expected="(N, 4, 3)")
    min_len = int(np.ceil(sum(lo for lo, _ in phase_limits_s.values()) * rate_hz)) + 3
    if len(j) < min_len:
        raise DataError(
            where,
            f"only {len(j)} samples",
            expected=f"at least {min_len} samples for a {task} trial",
        )
    bad = np.flatnonzero(~np.isfinite(j[:, HAND]).all(axis=1))
    if len(bad):
        raise DataError(
            where, "hand position is NaN or inf", frame=int(bad[0]), expected="finite positions"
        )
    hand, speed = hand_speed(j, rate_hz)
    peak = float(speed.max())
    if peak < MIN_PEAK_SPEED_M_S:
        raise DataError(
            where,
            f"hand peak speed only {peak:.3f} m/s",
            expected=f"a movement faster than {MIN_PEAK_SPEED_M_S} m/s",
        )
    onset, offset = movement_bounds(where, speed, peak, rate_hz)
    return hand, speed, peak, onset, offset


def mouth_frame(path, *, band: float = MOUTH_BAND) -> np.ndarray:
    """Mouth event of time-normalised trajectories: the middle of the highest stretch of the drink.

    The one mouth-event rule for motions that have no source-rate events (generated drinks,
    retargeted tool paths, the app's trials) and, so that every method is split alike, for the
    dataset's trials too. Over the drink -- frames ``GRASP_FRAME .. N_SAMPLES - 1`` (grasp ..
    release) of a 150-frame trial, or all frames of a 120-frame drink -- the samples within ``band``
    (10 %) of the lift (top height minus the mean of the drink's first and last heights) of the top
    form runs; the run around the highest sample is the drinking pause and its middle the mouth
    event: step 3 of :func:`detect_events`, applied to a drink that starts at the grasp and ends at
    the release instead of a recording from onset to offset. On real trials it lies close to the
    detected event mapped through :func:`time_normalise` (``tests/test_segmentation.py`` checks it;
    the measured agreement: ``docs/data.md``).

    Parameters
    ----------
    path : array_like, shape (..., T, 3)
        Positions of the point that carries the bottle (the hand node, or the robot's tool point),
        metres, z up (body frame or robot base frame); ``T = N_SAMPLES`` (150: reach + drink) or
        ``T = N_DRINK`` (120: the drink alone, frames after the grasp).
    band : float
        Share of the lift below the top that still counts as the top stretch.

    Returns
    -------
    ndarray of int, shape (...)
        Frame index into ``path`` along ``T``: in ``[N_REACH, N_SAMPLES - 2]`` for 150 frames,
        ``[1, N_DRINK - 2]`` for 120.
    """
    p = np.asarray(path, dtype=float)
    if p.ndim < 2 or p.shape[-1] != 3 or p.shape[-2] not in (N_SAMPLES, N_DRINK):
        raise ValueError(f"path shape {p.shape}; expected (..., {N_SAMPLES} or {N_DRINK}, 3)")
    first = GRASP_FRAME if p.shape[-2] == N_SAMPLES else 0
    z_all = p[..., first:, 2].reshape(-1, p.shape[-2] - first)
    out = np.empty(len(z_all), dtype=int)
    for k, z in enumerate(z_all):
        top = int(np.argmax(z))
        lift = z[top] - 0.5 * (z[0] + z[-1])
        start, stop = run_around(z >= z[top] - band * max(lift, 0.0), top)
        out[k] = first + int(np.clip((start + stop - 1) // 2, 1, len(z) - 2))
    return out.reshape(p.shape[:-2])


def movement_bounds(where, speed: np.ndarray, peak: float, rate_hz: float) -> tuple[int, int]:
    """Onset and offset sample (step 2 of the module docstring) of a hand ``speed`` (N,) m/s."""
    min_run = max(1, int(round(MIN_MOVING_S * rate_hz)))
    moving = [(a, b) for a, b in _runs(speed > MOVING_FRACTION * peak) if b - a >= min_run]
    if not moving:
        raise DataError(
            where,
            f"no movement faster than {MOVING_FRACTION:.0%} of the peak speed for {MIN_MOVING_S} s",
            expected="a movement from rest back to rest",
        )
    first, last = moving[0][0], moving[-1][1] - 1
    rest = speed <= ONSET_FRACTION * peak
    before = np.flatnonzero(rest[: first + 1])
    after = np.flatnonzero(rest[last:])
    if len(before) == 0:
        raise DataError(
            where,
            f"onset: the hand already moves at {speed[0]:.3f} m/s at the first sample",
            frame=0,
            expected=f"a start at rest (below {ONSET_FRACTION:.0%} of the peak speed "
            f"{peak:.2f} m/s)",
        )
    if len(after) == 0:
        raise DataError(
            where,
            f"offset: the hand still moves at {speed[-1]:.3f} m/s at the last sample",
            frame=len(speed) - 1,
            expected=f"an end at rest (below {ONSET_FRACTION:.0%} of the "
            f"peak speed {peak:.2f} m/s)",
        )
    return int(before[-1]), int(last + after[0])


def _slow_point(
    where,
    name: str,
    hand: np.ndarray,
    speed: np.ndarray,
    vz: np.ndarray,
    peak: float,
    onset: int,
    offset: int,
    top: int,
    *,
    before_top: bool,
    low_z: float,
) -> int:
    """Middle of the slowest stretch at the cup: grasp (``before_top``) or release.

    Grasp: lift-off is the last sample before the top that is still low (``z <= low_z``) and
    not yet rising fast (vertical velocity at most ``LIFT_FRACTION`` of the peak upward
    velocity); the reach's speed peak is the fastest sample between onset and lift-off; the
    grasp pause is the slowest stretch between that peak and lift-off where the hand is at
    least ``FAR_FRACTION`` as far from the start as at lift-off. Release mirrors it:
    put-down, the return's speed peak, and the slowest stretch between them.
    """
    z = hand[:, 2]
    if before_top:
        vz_peak = vz[onset : top + 1].max()
        ok = np.flatnonzero(
            (z[onset : top + 1] <= low_z) & (vz[onset : top + 1] <= LIFT_FRACTION * vz_peak)
        )
        edge = onset + int(ok[-1]) if len(ok) else None
    else:
        vz_peak = -vz[top : offset + 1].min()
        ok = np.flatnonzero(
            (z[top : offset + 1] <= low_z) & (-vz[top : offset + 1] <= LIFT_FRACTION * vz_peak)
        )
        edge = top + int(ok[0]) if len(ok) else None
    if edge is None:
        span = (onset, top) if before_top else (top, offset)
        raise DataError(
            where,
            f"{name}: the hand never comes down near the table between frames "
            f"{span[0]} and {span[1]}",
            frame=span[0],
            expected=f"the hand below {low_z:.3f} m (body z) at the cup",
        )
    lo, hi = (onset, edge) if before_top else (edge, offset)
    if hi - lo < 3:
        raise DataError(
            where,
            f"{name}: only {hi - lo} samples between the {'onset' if before_top else 'cup'} "
            f"and the {'lift-off' if before_top else 'offset'}",
            frame=lo,
            expected="a reach to the cup" if before_top else "a return from the cup",
        )
    unit = lo + 1 + int(np.argmax(speed[lo + 1 : hi]))
    cand = np.arange(unit, edge + 1) if before_top else np.arange(edge, unit + 1)
    # A hesitation early in the reach is not the grasp: the hand must already be near the cup.
    anchor = onset if before_top else offset
    dist = np.linalg.norm(hand[cand, :2] - hand[anchor, :2], axis=1)
    cand = cand[dist >= FAR_FRACTION * np.linalg.norm(hand[edge, :2] - hand[anchor, :2])]
    k = int(cand[np.argmin(speed[cand])])
    v_min = float(speed[k])
    if v_min > SLOW_FRACTION * peak:
        raise DataError(
            where,
            f"{name}: the hand never slows down at the cup (slowest {v_min:.3f} m/s = "
            f"{v_min / peak:.0%} of the peak speed)",
            frame=k,
            expected=f"a pause below {SLOW_FRACTION:.0%} of the peak speed",
        )
    slow = np.zeros(len(speed), dtype=bool)
    slow[cand] = speed[cand] <= v_min + SLOW_MARGIN * peak
    start, stop = run_around(slow, k)
    return (start + stop - 1) // 2


def check_phases(where, events: TaskEvents, rate_hz: float, phase_limits_s: dict) -> None:
    """Raise :class:`DataError` unless ``events`` are in order and each phase (reach, main
    movement, return) lasts within its ``phase_limits_s`` entry (seconds); names the frame."""
    e = events.as_array()
    if np.any(np.diff(e) <= 0):
        names = [f.name for f in fields(events)]
        raise DataError(
            where,
            "events out of order: " + ", ".join(f"{n} {k}" for n, k in zip(names, e.tolist())),
            frame=int(e[np.flatnonzero(np.diff(e) <= 0)[0]]),
            expected=" < ".join(names),
        )
    for (name, (lo, hi)), value, frame in zip(
        phase_limits_s.items(), phase_durations_s(events, rate_hz), e[[0, 1, 3]]
    ):
        if not lo <= value <= hi:
            raise DataError(
                where,
                f"{name} phase lasts {value:.2f} s",
                frame=int(frame),
                expected=f"{lo}-{hi} s",
            )


def phase_durations_s(events, rate_hz: float) -> tuple[float, float, float]:
    """Durations of reach (onset->grasp), drink (grasp->release) and return (release->offset), s.

    ``events`` is any five-event object with ``as_array()`` in the contract's slot order
    (:data:`drinklib.conventions.TASK_EVENT_NAMES`), e.g. :class:`Events` or
    :class:`drinklib.prep.comb_events.CombEvents`.
    """
    e = events.as_array()
    return ((e[1] - e[0]) / rate_hz, (e[3] - e[1]) / rate_hz, (e[4] - e[3]) / rate_hz)


def _interpolate(x: np.ndarray, s: np.ndarray) -> np.ndarray:
    i0 = np.clip(np.floor(s).astype(int), 0, len(x) - 2)
    w = (s - i0).reshape(-1, *([1] * (x.ndim - 1)))
    return (1.0 - w) * x[i0] + w * x[i0 + 1]


def time_normalise(joints, events: Events) -> tuple[np.ndarray, np.ndarray]:
    """Resample a trial to the 150-sample reach+drink and the 30-sample return (module docstring).

    Parameters
    ----------
    joints : array_like, shape (N, V, 3)
        Joint positions, metres, body frame.
    events : Events or CombEvents
        Sample indices into ``joints``, ordered, ``offset < N`` (any object with ``as_array()``
        in the contract's slot order: reach 0 -> 1, main movement 1 -> 3, return 3 -> 4).

    Returns
    -------
    trial : ndarray, shape (150, V, 3)
        Samples 0..29 reach (onset..grasp), 30..149 drink (after grasp..release), metres.
    return_ : ndarray, shape (30, V, 3)
        After release..offset, metres.
    """
    x = np.asarray(joints, dtype=float)
    e = events.as_array()
    if np.any(np.diff(e) <= 0) or e[0] < 0 or e[-1] >= len(x):
        raise ValueError(
            f"events {e.tolist()} must be increasing sample indices into {len(x)} samples"
        )
    reach = np.linspace(e[0], e[1], N_REACH)
    drink = np.linspace(e[1], e[3], N_DRINK + 1)[1:]
    back = np.linspace(e[3], e[4], N_RETURN + 1)[1:]
    return _interpolate(x, np.concatenate([reach, drink])), _interpolate(x, back)
