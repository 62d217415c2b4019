"""Events of a combing-hair trial (UE-ADL ``ADLxxxC{R,L}n.csv``) in the drinking trials' contract.

The task (UE-ADL protocol, after van Andel et al. 2008, Gait Posture 27:120): from the start
position on the table, place the palm on the forehead, move the hand over the top of the head
down to the neck, and put the hand back on the start position.  Five events fill the same five
slots as a drink (:data:`drinklib.conventions.COMB_EVENT_NAMES`), so the same time normalisation
(:func:`drinklib.prep.segmentation.time_normalise`) gives reach 30 + main movement 120 (+ return
30) samples.

Event definitions (:func:`detect_comb_events`, on the low-passed hand node of the reconstructed
arm, body frame, z up; :func:`drinklib.prep.segmentation.hand_speed`)
----------------------------------------------------------------------------------------------
The hand lifts fast from the table to the forehead, slows down there, moves slowly backwards over
the top of the head and down to the neck, pauses there, and returns fast to the table.

1. **onset / offset**: as for drinking (:func:`drinklib.prep.segmentation.movement_bounds`:
   3 % of the peak hand speed around the span moving faster than 10 % of it).
2. **head** (end of the reach, palm at the forehead): the lift's speed peak is the fastest sample
   between onset and the hand's highest sample; head is the first sample after it where the
   speed has fallen to ``HEAD_FRACTION`` (40 %) of that peak.
3. **neck** (end of the stroke): the return's speed peak is the fastest sample between the
   highest sample and offset; the neck pause is the slowest stretch between the highest sample
   (after head) and that peak -- the hand has come down the back of the head -- (speed within
   ``SLOW_MARGIN`` = 2 % of the peak speed of its minimum), and neck is its middle (as drinking
   puts grasp and release in the middle of their pauses).  The slowest stretch is looked for
   only after the top because some people pause longer at the forehead than at the neck.
4. **top**: the hand's highest sample between head and neck (over the top of the head), the
   middle slot of the contract.
5. Plausibility (else :class:`~drinklib.errors.DataError` naming the event and what was seen):
   at the head the hand is at least ``MIN_HEAD_LIFT_M`` above its start height and at least
   ``MIN_ABOVE_SHOULDER_M`` above the shoulder centre (the head, not the face or chest), so is it
   at the neck; from head to neck it travels at least ``MIN_STROKE_M`` (horizontally, backwards
   over the head); the phases last within ``COMB_PHASE_LIMITS_S``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drinklib.errors import DataError
from drinklib.prep.segmentation import TaskEvents, check_phases, detect_movement, run_around

HEAD_FRACTION = 0.40
SLOW_MARGIN = 0.02
MIN_HEAD_LIFT_M = 0.25
MIN_ABOVE_SHOULDER_M = 0.0
MIN_STROKE_M = 0.08
COMB_PHASE_LIMITS_S = {"reach": (0.2, 6.0), "stroke": (0.2, 30.0), "return": (0.2, 6.0)}
"""Accepted (min, max) durations, seconds, of reach (onset->head), stroke (head->neck) and
return (neck->offset)."""


@dataclass(frozen=True)
class CombEvents(TaskEvents):
    """Sample indices (source rate) of the five events of one combing-hair trial, in order."""

    onset: int
    head: int
    top: int
    neck: int
    offset: int


def detect_comb_events(joints, rate_hz: float, *, path=None) -> CombEvents:
    """Onset, head, top, neck and offset of a combing-hair trial (definitions in the module
    docstring).

    Parameters
    ----------
    joints : array_like, shape (N, 4, 3)
        Joint positions, metres, body frame (x forward, y left, z up, origin at the shoulder
        centre), ``NODE_NAMES`` order.
    rate_hz : float
        Sampling rate, Hz.
    path : str or Path, optional
        Source file, named in errors.

    Returns
    -------
    CombEvents
        Sample indices with onset < head < top < neck < offset.

    Raises
    ------
    DataError
        The trial does not show a plausible combing structure; the message names the event
        (with its frame) and what was seen.
    """
    where = path if path is not None else "<joints>"
    hand, speed, peak, onset, offset = detect_movement(
        where, joints, rate_hz, COMB_PHASE_LIMITS_S, "combing"
    )
    z = hand[:, 2]
    highest, head = _head(where, z, speed, onset, offset)
    neck = _neck(where, speed, peak, highest, head, offset)
    top = head + 1 + int(np.argmax(z[head + 1 : neck])) if neck - head >= 2 else head
    _check_comb_shape(where, hand, onset, head, neck)
    events = CombEvents(onset, head, top, neck, offset)
    check_phases(where, events, rate_hz, COMB_PHASE_LIMITS_S)
    return events


def _head(where, z: np.ndarray, speed: np.ndarray, onset: int, offset: int) -> tuple[int, int]:
    """``(highest, head)``: the hand's highest sample of the movement, and the first sample after
    the lift's speed peak where the speed has fallen to :data:`HEAD_FRACTION` of it."""
    highest = onset + int(np.argmax(z[onset : offset + 1]))
    if not onset + 2 <= highest <= offset - 2:
        raise DataError(
            where,
            "top: the hand is highest at the start or end of the movement",
            frame=highest,
            expected="the hand rising to the head and coming back down",
        )
    lift_peak = onset + int(np.argmax(speed[onset:highest]))
    slowed = np.flatnonzero(speed[lift_peak : highest + 1] <= HEAD_FRACTION * speed[lift_peak])
    head = lift_peak + int(slowed[0]) if len(slowed) else highest
    return highest, head


def _neck(where, speed: np.ndarray, peak: float, highest: int, head: int, offset: int) -> int:
    """The middle of the slowest stretch between the top (after ``head``) and the return's speed
    peak (within :data:`SLOW_MARGIN` of the peak speed of its minimum)."""
    return_peak = highest + int(np.argmax(speed[highest : offset + 1]))
    lo = max(highest, head + 1)
    if return_peak - lo < 2:
        raise DataError(
            where,
            f"neck: only {return_peak - lo} samples between the top of the head and the "
            "return's speed peak",
            frame=lo,
            expected="a stroke down to the neck before the return",
        )
    k = lo + int(np.argmin(speed[lo:return_peak]))
    slow = np.zeros(len(speed), dtype=bool)
    slow[lo:return_peak] = speed[lo:return_peak] <= speed[k] + SLOW_MARGIN * peak
    start, stop = run_around(slow, k)
    return (start + stop - 1) // 2


def _check_comb_shape(where, hand: np.ndarray, onset: int, head: int, neck: int) -> None:
    """The plausibility checks of the module docstring (item 5) but the phase durations: the lift
    to the head, the hand above the shoulder at head and neck, and the stroke over the head."""
    z = hand[:, 2]
    lift = float(z[head] - z[onset])
    if lift < MIN_HEAD_LIFT_M:
        raise DataError(
            where,
            f"head: the hand rises only {lift * 100:.1f} cm above its start height",
            frame=head,
            expected=f"a lift of at least {MIN_HEAD_LIFT_M * 100:.0f} cm to the head",
        )
    for name, frame in (("head", head), ("neck", neck)):
        if z[frame] < MIN_ABOVE_SHOULDER_M:
            raise DataError(
                where,
                f"{name}: the hand is {-z[frame] * 100:.1f} cm below shoulder height",
                frame=frame,
                expected=f"the hand above the shoulder centre at the {name}",
            )
    stroke = float(np.linalg.norm(hand[neck, :2] - hand[head, :2]))
    if stroke < MIN_STROKE_M:
        raise DataError(
            where,
            f"neck: the hand moves only {stroke * 100:.1f} cm (horizontally) from the head",
            frame=neck,
            expected=f"a stroke of at least {MIN_STROKE_M * 100:.0f} cm over the head",
        )
