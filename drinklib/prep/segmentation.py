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

from dataclasses import astuple, dataclass

import numpy as np

from drinklib.conventions import N_DRINK, N_REACH, N_RETURN
from drinklib.errors import DataError
from drinklib.signals import lowpass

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


@dataclass(frozen=True)
class Events:
    """Sample indices (at the source rate) of the five events of one drinking trial, in order."""

    onset: int
    grasp: int
    mouth: int
    release: int
    offset: int

    def as_array(self) -> np.ndarray:
        """The indices as an int array of shape (5,), ``EVENT_NAMES`` order."""
        return np.array(astuple(self), dtype=int)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[start, stop)`` runs where ``mask`` is True."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()))


def _run_around(mask: np.ndarray, index: int) -> tuple[int, int]:
    for start, stop in _runs(mask):
        if start <= index < stop:
            return start, stop
    return index, index + 1


def hand_speed(joints, rate_hz: float, *, cutoff_hz: float = DETECTION_CUTOFF_HZ) -> tuple[np.ndarray, np.ndarray]:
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
        hand = lowpass(hand, rate_hz, cutoff_hz)
    speed = np.linalg.norm(np.gradient(hand, 1.0 / rate_hz, axis=0), axis=1)
    return hand, speed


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
    j = np.asarray(joints, dtype=float)
    if j.ndim != 3 or j.shape[1] <= HAND or j.shape[2] != 3:
        raise DataError(where, f"joints have shape {j.shape}", expected="(N, 4, 3)")
    n = len(j)
    min_len = int(np.ceil(sum(lo for lo, _ in PHASE_LIMITS_S.values()) * rate_hz)) + 3
    if n < min_len:
        raise DataError(where, f"only {n} samples", expected=f"at least {min_len} samples for a drinking trial")
    bad = np.flatnonzero(~np.isfinite(j[:, HAND]).all(axis=1))
    if len(bad):
        raise DataError(where, "hand position is NaN or inf", frame=int(bad[0]), expected="finite positions")

    hand, speed = hand_speed(j, rate_hz)
    z = hand[:, 2]
    peak = float(speed.max())
    if peak < MIN_PEAK_SPEED_M_S:
        raise DataError(where, f"hand peak speed only {peak:.3f} m/s",
                        expected=f"a movement faster than {MIN_PEAK_SPEED_M_S} m/s")

    onset, offset = _onset_offset(where, speed, peak, rate_hz)

    top = onset + int(np.argmax(z[onset:offset + 1]))
    base = max(z[onset], z[offset])
    lift = float(z[top] - base)
    if lift < MIN_LIFT_M:
        raise DataError(where, f"mouth: the hand rises only {lift * 100:.1f} cm above its start/end height",
                        frame=top, expected=f"a lift of at least {MIN_LIFT_M * 100:.0f} cm to the mouth")
    start, stop = _run_around(z >= z[top] - MOUTH_BAND * lift, top)
    start, stop = max(start, onset), min(stop, offset + 1)
    mouth = (start + stop - 1) // 2

    vz = np.gradient(z, 1.0 / rate_hz)
    grasp = _slow_point(where, "grasp", hand, speed, vz, peak, onset, offset, top, before_top=True,
                        low_z=z[onset] + LOW_BAND * (z[top] - z[onset]))
    release = _slow_point(where, "release", hand, speed, vz, peak, onset, offset, top, before_top=False,
                          low_z=z[offset] + LOW_BAND * (z[top] - z[offset]))
    for name, k, anchor, label in (("grasp", grasp, onset, "start"), ("release", release, offset, "end")):
        dist = float(np.linalg.norm(hand[k, :2] - hand[anchor, :2]))
        if dist < MIN_REACH_M:
            raise DataError(where, f"{name}: the hand is only {dist * 100:.1f} cm (horizontally) from its "
                            f"{label} position", frame=k,
                            expected=f"a cup at least {MIN_REACH_M * 100:.0f} cm away")
    events = Events(onset, grasp, mouth, release, offset)
    _check_phases(where, events, rate_hz)
    return events


def _onset_offset(where, speed: np.ndarray, peak: float, rate_hz: float) -> tuple[int, int]:
    min_run = max(1, int(round(MIN_MOVING_S * rate_hz)))
    moving = [(a, b) for a, b in _runs(speed > MOVING_FRACTION * peak) if b - a >= min_run]
    if not moving:
        raise DataError(where, f"no movement faster than {MOVING_FRACTION:.0%} of the peak speed "
                        f"for {MIN_MOVING_S} s", expected="a drinking movement")
    first, last = moving[0][0], moving[-1][1] - 1
    rest = speed <= ONSET_FRACTION * peak
    before = np.flatnonzero(rest[:first + 1])
    after = np.flatnonzero(rest[last:])
    if len(before) == 0:
        raise DataError(where, f"onset: the hand already moves at {speed[0]:.3f} m/s at the first sample",
                        frame=0, expected=f"a start at rest (below {ONSET_FRACTION:.0%} of the peak speed "
                        f"{peak:.2f} m/s)")
    if len(after) == 0:
        raise DataError(where, f"offset: the hand still moves at {speed[-1]:.3f} m/s at the last sample",
                        frame=len(speed) - 1, expected=f"an end at rest (below {ONSET_FRACTION:.0%} of the "
                        f"peak speed {peak:.2f} m/s)")
    return int(before[-1]), int(last + after[0])


def _slow_point(where, name: str, hand: np.ndarray, speed: np.ndarray, vz: np.ndarray, peak: float,
                onset: int, offset: int, top: int, *, before_top: bool, low_z: float) -> int:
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
        vz_peak = vz[onset:top + 1].max()
        ok = np.flatnonzero((z[onset:top + 1] <= low_z) & (vz[onset:top + 1] <= LIFT_FRACTION * vz_peak))
        edge = onset + int(ok[-1]) if len(ok) else None
    else:
        vz_peak = -vz[top:offset + 1].min()
        ok = np.flatnonzero((z[top:offset + 1] <= low_z) & (-vz[top:offset + 1] <= LIFT_FRACTION * vz_peak))
        edge = top + int(ok[0]) if len(ok) else None
    if edge is None:
        span = (onset, top) if before_top else (top, offset)
        raise DataError(where, f"{name}: the hand never comes down near the table between frames "
                        f"{span[0]} and {span[1]}", frame=span[0],
                        expected=f"the hand below {low_z:.3f} m (body z) at the cup")
    lo, hi = (onset, edge) if before_top else (edge, offset)
    if hi - lo < 3:
        raise DataError(where, f"{name}: only {hi - lo} samples between the {'onset' if before_top else 'cup'} "
                        f"and the {'lift-off' if before_top else 'offset'}", frame=lo,
                        expected="a reach to the cup" if before_top else "a return from the cup")
    unit = lo + 1 + int(np.argmax(speed[lo + 1:hi]))
    cand = np.arange(unit, edge + 1) if before_top else np.arange(edge, unit + 1)
    # A hesitation early in the reach is not the grasp: the hand must already be near the cup.
    anchor = onset if before_top else offset
    dist = np.linalg.norm(hand[cand, :2] - hand[anchor, :2], axis=1)
    cand = cand[dist >= FAR_FRACTION * np.linalg.norm(hand[edge, :2] - hand[anchor, :2])]
    k = int(cand[np.argmin(speed[cand])])
    v_min = float(speed[k])
    if v_min > SLOW_FRACTION * peak:
        raise DataError(where, f"{name}: the hand never slows down at the cup (slowest {v_min:.3f} m/s = "
                        f"{v_min / peak:.0%} of the peak speed)", frame=k,
                        expected=f"a pause below {SLOW_FRACTION:.0%} of the peak speed")
    slow = np.zeros(len(speed), dtype=bool)
    slow[cand] = speed[cand] <= v_min + SLOW_MARGIN * peak
    start, stop = _run_around(slow, k)
    return (start + stop - 1) // 2


def _check_phases(where, events: Events, rate_hz: float) -> None:
    e = events.as_array()
    if np.any(np.diff(e) <= 0):
        raise DataError(where, f"events out of order: onset {events.onset}, grasp {events.grasp}, mouth "
                        f"{events.mouth}, release {events.release}, offset {events.offset}",
                        frame=int(e[np.flatnonzero(np.diff(e) <= 0)[0]]),
                        expected="onset < grasp < mouth < release < offset")
    for (name, (lo, hi)), value, frame in zip(PHASE_LIMITS_S.items(), phase_durations_s(events, rate_hz),
                                              (events.onset, events.grasp, events.release)):
        if not lo <= value <= hi:
            raise DataError(where, f"{name} phase lasts {value:.2f} s", frame=int(frame),
                            expected=f"{lo}-{hi} s")


def phase_durations_s(events: Events, rate_hz: float) -> tuple[float, float, float]:
    """Durations of reach (onset->grasp), drink (grasp->release) and return (release->offset), s."""
    return ((events.grasp - events.onset) / rate_hz,
            (events.release - events.grasp) / rate_hz,
            (events.offset - events.release) / rate_hz)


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
    events : Events
        Sample indices into ``joints``, ordered, ``offset < N``.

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
        raise ValueError(f"events {e.tolist()} must be increasing sample indices into {len(x)} samples")
    reach = np.linspace(events.onset, events.grasp, N_REACH)
    drink = np.linspace(events.grasp, events.release, N_DRINK + 1)[1:]
    back = np.linspace(events.release, events.offset, N_RETURN + 1)[1:]
    return _interpolate(x, np.concatenate([reach, drink])), _interpolate(x, back)
