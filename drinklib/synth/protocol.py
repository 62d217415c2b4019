"""The paper's protocol, synthesised: SYNTHETIC drinking demonstrations with known ground truth.

Lee & Spiers recorded 5 participants x 6 bottle positions (a 2-by-3 grid on a desk) x 10
demonstrations with three MetaMotionS+ IMUs (upper arm, forearm, back of hand). That data is
not public. This module makes a **synthetic** stand-in with the same structure, so the whole
pipeline (IMU CSVs -> reconstruction -> dataset -> model) runs without a download and every
stage can be checked against a known truth. Nothing here is human data; everything it writes
says ``synthetic``.

Frames and units
----------------
Body frame of :mod:`drinklib.conventions`: metres, x forward, y to the participant's left,
z up, origin at the right shoulder's joint centre averaged over the static start window (the
shoulder rests there at the start, so the origin is the resting shoulder). Times in seconds,
angles in radians. Quaternions ``(x, y, z, w)``, segment -> body.

The desk and the bottle grid
----------------------------
The desk surface lies ``desk_z_m`` (0.25-0.35 m, per participant) below the shoulder. The bottle
grid has 2 rows x 3 columns with :data:`GRID_SPACING_M` = 0.10 m between neighbours in both
directions: rows at ``grid_x_m`` (0.33-0.37 m times height / 1.72 m, per participant) and ``grid_x_m + 0.10``
forward of the shoulder (near row first),
columns at y = +0.10, 0, -0.10 m (the participant's left, in line with the right shoulder,
right). Index ``b = 3 * row + column`` (0..5; trial directories call it ``B{b+1}``). Each trial
jitters the placement by N(0, 7 mm) per horizontal axis (about 1 cm radial). The bottle
position is the centre of the bottle's base on the desk.

The motion model (one trial)
----------------------------
Phases, in order: rest at the start pose (hand flat on the desk near the body, palm down, 0.20-0.24 m
forward of the shoulder (times height / 1.72 m) and 2-7 cm to its right, at
least :data:`~drinklib.conventions.STATIC_WINDOW_S` plus :data:`STATIC_MARGIN_S` still: the IMU
calibration window, whose true segment directions go into session.json), reach to the bottle,
grasp pause, transport to the mouth, drink, transport back to the desk, release pause, return to
the start pose, rest.

* Hand path of each sub-movement: the hand node moves from A to B as
  ``p(s) = A + (B - A) s + sum_k b_k sin(pi s) (1 + g_k (1 - 2 s))`` with the timing ``s(t)``
  the regularised incomplete beta function ``I_u(1 + 4 c, 1 + 4 (1 - c))``, ``u = (t - t0) / T``.
  For ``c = 0.5`` that is exactly the minimum-jerk profile ``10u^3 - 15u^4 + 6u^5`` (Flash &
  Hogan 1985); ``c`` (0.40-0.50 per participant) is the relative time of peak speed. ``b_k``
  are an arc and a lateral bulge perpendicular to the chord, given as fractions of the chord
  length, and ``g_k`` skews each bulge, so the path is a smooth 3-D curve. The reach and the
  return arc upwards (lifting the hand off the desk); the transports arc away from the shoulder.
  The transport to the mouth arcs more and swings out to the right; the transport back is
  flatter and swings the other way. Together with the drinking motion (the way back starts where the drink left the
  hand) and the independent corrections this gives the hysteresis of human reaching: outbound
  and return paths differ.
* Every movement unit is a main sub-movement that falls short by ``undershoot`` (10-18 %, plus a
  random miss of about 1 % of the distance) and an overlapping corrective sub-movement that
  starts at 50-70 % (transports: 40-55 %) of the main one and brings the hand onto the target
  (superposition of minimum-jerk sub-movements, Flash & Henis 1991). This is what gives human
  speed profiles their long decelerations and extra peaks.
* Durations follow a Fitts-like law ``T = (a + b D) / speed`` (:data:`_FITTS`) with a
  per-participant speed factor and per-trial log-normal jitter; the corrections of the two
  transports last :data:`TRANSPORT_CORRECTION_SCALE` times longer than those of the reach and
  the return.
* Drink: the bottle is tilted up and back (35-60 deg, minimum-jerk in angle) about a pivot on the
  segment lips -> hand node; meanwhile the hand keeps drawing the bottle towards the lips and
  lifting its base by 3-6 cm, as people do not freeze at the mouth.
* Signal-dependent motor noise (Harris & Wolpert 1998): a smooth (4 Hz) random deviation
  perpendicular to the planned direction of motion, 2.5-4 mm at peak speed, zero at rest.
* Hand orientation: key orientations (palm down at rest, thumb up on the bottle and at the
  mouth) interpolated by slerp with the timing ``s(t)`` of the main sub-movements; the drinking
  tilt rotates the hand about the horizontal axis perpendicular to the hand -> mouth direction,
  so the bottle top tips towards the face.
* Arm: the shoulder sways with the hand (a lean: 4-8 % of the hand's forward displacement from
  the start pose, 1-3 % of its lateral and vertical ones), the wrist is the hand node minus the
  hand vector (hand length along the hand's long axis), the elbow comes from two-link inverse
  kinematics with a swivel angle (rotation of the elbow about the shoulder -> wrist axis,
  0 = elbow as low as possible, positive = elbow out to the side) that rises with hand height
  and with the tilt (elbow elevation while drinking). Wrist targets outside the reachable shell
  (elbow flexion 10-145 deg) are pulled onto it and counted in ``info``.
* Segment frames (segment -> body), the IMU-carrying segments of
  :data:`~drinklib.conventions.SEGMENTS`: x along the segment (proximal -> distal) for all
  three; upper arm y = elbow flexion axis ``unit(x_forearm x x_upperarm)``, z = x x y; hand y =
  radial (thumb) side, z = dorsal normal (back of the hand, where the IMU sits); forearm z =
  the hand's dorsal normal made perpendicular to the forearm axis (the wrist has no axial
  degree of freedom, so forearm pronation follows the hand), y = z x x. The axial rotation of
  the upper arm therefore follows the swivel plane.
* True events (sample indices): onset = start of the reach; grasp = middle of the grasp pause
  (hand on the bottle); mouth = middle of the drink (bottle at full tilt); release = middle of
  the release pause (bottle back on the desk); offset = end of the return. These match the
  definitions of :func:`drinklib.prep.segmentation.detect_events`.

Participants
------------
Height N(1.72, 0.08) m (1.55-1.95); segment lengths from the Drillis & Contini (1966) ratios as
tabulated by Winter (2009): upper arm 0.186 H, forearm 0.146 H, wrist -> hand node 0.054 H
(half the 0.108 H hand length: the palm centre, where the back-of-hand IMU sits), each with a
3 % individual spread; the mouth and the start pose scale with height. Style: speed factor, time
of peak speed, elbow swivel at rest and its rise, path bulges, undershoot and correction time,
pause lengths, tilt angle and pivot, motor-noise size, trunk sway gain, hand headings, start
pose, the desk height and the grid's distance. Each trial varies the pauses (30 % log-normal),
durations (6 %), bulges (15 %), peak time, start/target points (a few mm) and the bottle.

Calibration
-----------
The style ranges were tuned so that phase durations, peak hand speed, path curvature, SPARC
(and the other statistics of :func:`drinklib.analysis.metrics.human_reference_ranges`) of the synthetic
trials fall inside the 5-95 % range of the real right-hand UE-ADL drinking trials (Vicon,
reconstructed by :func:`drinklib.reconstruct.mocap.mocap_to_joints`); ``tests/test_synth.py``
checks the medians and that most trials lie inside. The UE-ADL cup stands closer to the start
than this grid's bottles, so the synthetic reach is a little faster than the real one.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.special import betainc

from drinklib.conventions import EVENT_NAMES, NODE_NAMES, RATE_HZ, SEGMENTS, STATIC_WINDOW_S
from drinklib.errors import DataError
from drinklib.fileio import atomic_write, atomic_write_text
from drinklib.orientation import quat_continuous
from drinklib.signals import lowpass

SYNTHETIC_NOTE = (
    "SYNTHETIC DATA made by drinklib.synth.protocol: not recorded from any person. A stand-in for the "
    "protocol of Lee & Spiers (5 participants x 6 bottle positions x 10 demonstrations, three "
    "MetaMotion IMUs), generated from a documented kinematic model with known ground truth.")

GRID_ROWS = 2
GRID_COLUMNS = 3
GRID_SPACING_M = 0.10
"""Distance between neighbouring bottle positions, along x (rows) and y (columns), m."""
GRID_COLUMN_Y_M = (GRID_SPACING_M, 0.0, -GRID_SPACING_M)
"""Column offsets in body y: the participant's left, in line with the right shoulder, right."""
BOTTLE_JITTER_M = 0.007
"""Per-axis standard deviation of the bottle placement in a trial (about 1 cm radial), m."""
GRASP_HEIGHT_M = 0.08
"""Height of the hand node above the desk when holding the bottle, m."""
GRASP_STANDOFF_M = 0.05
"""Horizontal distance from the bottle axis back to the hand node at the grasp, m."""
DRILLIS_RATIOS = {"upperarm": 0.186, "forearm": 0.146, "hand": 0.054}
"""Segment length / body height (Drillis & Contini 1966 via Winter 2009); hand = wrist -> palm centre."""
MAX_ELBOW_FLEXION_RAD = np.deg2rad(145.0)
MIN_ELBOW_FLEXION_RAD = np.deg2rad(10.0)
STATIC_MARGIN_S = 0.2
"""The start rest lasts at least STATIC_WINDOW_S plus this, so the calibration window is still."""

TRANSPORT_CORRECTION_SCALE = 1.5
TRANSPORT_CORRECTION_START = (0.4, 0.55)
"""The corrective sub-movements of the two transports (bottle to the mouth and back) last this much
longer than those of the reach and the return, and start earlier (TRANSPORT_CORRECTION_START, a
fraction of the main sub-movement, instead of 0.5-0.7): carrying a bottle near the face ends
slowly, in one long deceleration rather than a second movement."""
NOISE_CUTOFF_HZ = 4.0
"""Bandwidth of the signal-dependent motor noise, Hz."""

_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class ParticipantStyle:
    """Anthropometrics and movement style of one SYNTHETIC participant.

    Attributes
    ----------
    name : str
        e.g. ``"P01"``.
    height_m : float
        Body height, m.
    segment_lengths_m : dict
        segment -> length, m (keys :data:`~drinklib.conventions.SEGMENTS`; ``hand`` is wrist ->
        hand node).
    desk_z_m : float
        Desk surface height in the body frame (negative: below the shoulder), m.
    grid_x_m : float
        Forward distance of the near bottle row from the shoulder, m.
    start_xyz : ndarray, shape (3,)
        Hand node at rest on the desk, body frame, m.
    mouth_xyz : ndarray, shape (3,)
        The lips, body frame, m.
    mouth_hand_offset : ndarray, shape (3,)
        Hand node minus lips when the (untilted) bottle reaches the mouth, body frame, m.
    speed : float
        Speed factor (1 = typical); durations are divided by it.
    peak_time : float
        Relative time of peak speed of each movement unit (0.5 = symmetric minimum jerk).
    swivel_rad, swivel_lift_rad, swivel_tilt_rad : float
        Elbow swivel at rest, its rise when the hand is at mouth height, and its extra rise at
        full tilt, rad.
    bulge_out, bulge_back, bulge_reach : ndarray, shape (2,)
        Arc (upward for the reach, away from the shoulder for the transports) and lateral (to
        the body's right, -y) bulge of the transport to the mouth, the transport back and the
        reach, as fractions of the chord length; the return to rest uses
        the reach's with the lateral part mirrored.
    tilt_rad : float
        Drinking tilt angle, rad.
    tilt_pivot : float
        Where the tilt pivot lies on the segment lips (0) -> hand node (1).
    pauses_s : dict
        Mean pause lengths, s: ``rest_start``, ``grasp``, ``drink_hold``, ``release``,
        ``rest_end``.
    sway_gain : ndarray, shape (3,)
        Shoulder displacement per hand displacement from the start pose, per body axis.
    rest_yaw_rad, grasp_yaw_rad, mouth_yaw_rad : float
        Heading of the hand's long axis at rest, on the bottle and at the mouth (0 = forward,
        positive = towards the left), rad.
    undershoot : float
        Fraction of the distance the main sub-movement of each unit falls short by (the
        corrective sub-movement covers it).
    correction_s : float
        Mean duration of a corrective sub-movement, s.
    noise_m : float
        Size of the signal-dependent motor noise at peak speed, m.
    synthetic : bool
        Always True.
    """

    name: str
    height_m: float
    segment_lengths_m: dict
    desk_z_m: float
    grid_x_m: float
    start_xyz: np.ndarray
    mouth_xyz: np.ndarray
    mouth_hand_offset: np.ndarray
    speed: float
    peak_time: float
    swivel_rad: float
    swivel_lift_rad: float
    swivel_tilt_rad: float
    bulge_out: np.ndarray
    bulge_back: np.ndarray
    bulge_reach: np.ndarray
    tilt_rad: float
    tilt_pivot: float
    pauses_s: dict
    sway_gain: np.ndarray
    rest_yaw_rad: float
    grasp_yaw_rad: float
    mouth_yaw_rad: float
    undershoot: float
    correction_s: float
    noise_m: float
    synthetic: bool = True

    def to_json(self) -> dict:
        """The style as JSON-ready values (arrays as lists), with ``synthetic: true``."""
        out = {}
        for key, value in self.__dict__.items():
            out[key] = value.tolist() if isinstance(value, np.ndarray) else value
        return out


def sample_participant(rng: np.random.Generator, name: str) -> ParticipantStyle:
    """Draw one SYNTHETIC participant (anthropometrics + style).

    Parameters
    ----------
    rng : numpy.random.Generator
    name : str

    Returns
    -------
    ParticipantStyle
    """
    height = float(np.clip(rng.normal(1.72, 0.08), 1.55, 1.95))
    lengths = {seg: float(DRILLIS_RATIOS[seg] * height * np.exp(rng.normal(0.0, 0.03))) for seg in SEGMENTS}
    scale = height / 1.72
    desk_z = float(-rng.uniform(0.25, 0.35))
    start = np.array([rng.uniform(0.20, 0.24) * scale, rng.uniform(-0.07, -0.02), desk_z + 0.03])
    mouth = np.array([0.10, 0.17, 0.17]) * scale + rng.normal(0.0, 0.008, 3)
    mouth_offset = np.array([0.16, -0.05, -0.04]) * scale + rng.normal(0.0, 0.008, 3)
    return ParticipantStyle(
        name=name, height_m=height, segment_lengths_m=lengths, desk_z_m=desk_z,
        grid_x_m=float(rng.uniform(0.33, 0.37) * scale), start_xyz=start, mouth_xyz=mouth,
        mouth_hand_offset=mouth_offset,
        speed=float(np.exp(rng.normal(0.0, 0.2))),
        peak_time=float(rng.uniform(0.40, 0.50)),
        swivel_rad=float(np.deg2rad(rng.uniform(10.0, 30.0))),
        swivel_lift_rad=float(np.deg2rad(rng.uniform(15.0, 35.0))),
        swivel_tilt_rad=float(np.deg2rad(rng.uniform(5.0, 20.0))),
        bulge_out=np.array([rng.uniform(0.10, 0.18), rng.uniform(0.02, 0.08)]),
        bulge_back=np.array([rng.uniform(0.05, 0.10), rng.uniform(-0.04, 0.0)]),
        bulge_reach=np.array([rng.uniform(0.25, 0.45), rng.uniform(-0.15, 0.15)]),
        tilt_rad=float(np.deg2rad(rng.uniform(35.0, 60.0))),
        tilt_pivot=float(rng.uniform(0.8, 0.95)),
        pauses_s={"rest_start": float(rng.uniform(0.8, 1.2)), "grasp": float(rng.uniform(0.02, 0.2)),
                  "drink_hold": float(rng.uniform(0.05, 0.3)), "release": float(rng.uniform(0.02, 0.15)),
                  "rest_end": float(rng.uniform(0.8, 1.5))},
        sway_gain=np.array([rng.uniform(0.04, 0.08), rng.uniform(0.01, 0.03), rng.uniform(0.01, 0.03)]),
        rest_yaw_rad=float(np.deg2rad(rng.uniform(10.0, 30.0))),
        grasp_yaw_rad=float(np.deg2rad(rng.uniform(10.0, 25.0))),
        mouth_yaw_rad=float(np.deg2rad(rng.uniform(75.0, 100.0))),
        undershoot=float(rng.uniform(0.10, 0.18)),
        correction_s=float(rng.uniform(0.35, 0.55)),
        noise_m=float(rng.uniform(0.0025, 0.004)),
    )


def bottle_grid(participant: ParticipantStyle) -> np.ndarray:
    """The six nominal bottle positions (centre of the base, on the desk) of a participant.

    Returns
    -------
    ndarray, shape (6, 3)
        Body frame, m; index ``3 * row + column`` (module docstring).
    """
    return np.array([[participant.grid_x_m + GRID_SPACING_M * r, y, participant.desk_z_m]
                     for r in range(GRID_ROWS) for y in GRID_COLUMN_Y_M])


@dataclass(frozen=True)
class SyntheticTrial:
    """One SYNTHETIC drinking demonstration with its ground truth.

    Attributes
    ----------
    time_s : ndarray, shape (N,)
        Seconds from the start of the trial, uniform at ``rate_hz``.
    joints : ndarray, shape (N, 4, 3)
        Shoulder, elbow, wrist, hand node (:data:`~drinklib.conventions.NODE_NAMES`), body
        frame, m.
    segment_orientation : dict
        segment -> ndarray (N, 4) ``(x, y, z, w)`` segment -> body (frames in the module
        docstring), sign-continuous.
    events : dict
        ``onset``, ``grasp``, ``mouth``, ``release``, ``offset`` -> sample index: start of the
        reach, middle of the grasp pause, middle of the drink (full tilt), middle of the release
        pause, end of the return (module docstring).
    bottle_xyz : ndarray, shape (3,)
        Centre of the bottle's base on the desk (after this trial's placement jitter), body
        frame, m.
    mouth_xyz : ndarray, shape (3,)
        The lips, body frame, m.
    rate_hz : float
    static_window_s : tuple of float
        (start, duration) of the still start window, s.
    info : dict
        Diagnostics: ``elbow_flexion_rad`` (min, max), ``ik_clamped_frames`` (frames whose wrist
        target was pulled onto the reachable shell), ``tilt_rad``, ``phase_durations_s`` (true
        reach, drink and return durations, s).
    synthetic : bool
        Always True.
    """

    time_s: np.ndarray
    joints: np.ndarray
    segment_orientation: dict
    events: dict
    bottle_xyz: np.ndarray
    mouth_xyz: np.ndarray
    rate_hz: float
    static_window_s: tuple
    info: dict = field(default_factory=dict)
    synthetic: bool = True

    def calibration_directions(self) -> dict:
        """Mean unit segment direction (proximal -> distal, body frame) over the static window.

        Returns
        -------
        dict of segment -> tuple of 3 floats.
        """
        start, duration = self.static_window_s
        sl = slice(int(round(start * self.rate_hz)), int(round((start + duration) * self.rate_hz)))
        out = {}
        for k, seg in enumerate(SEGMENTS):
            d = self.joints[sl, k + 1] - self.joints[sl, k]
            d = d / np.linalg.norm(d, axis=1, keepdims=True)
            m = d.mean(axis=0)
            out[seg] = tuple(float(x) for x in m / np.linalg.norm(m))
        return out


# --------------------------------------------------------------------------- timing and paths

def _timing(t: np.ndarray, t0: float, duration: float, peak_time: float) -> np.ndarray:
    """Movement progress s(t) in [0, 1]: minimum jerk for ``peak_time = 0.5``, skewed otherwise."""
    u = np.clip((t - t0) / duration, 0.0, 1.0)
    return betainc(1.0 + 4.0 * peak_time, 1.0 + 4.0 * (1.0 - peak_time), u)


@dataclass(frozen=True)
class _Unit:
    """A point-to-point sub-movement of the hand node; displacements superpose."""

    t0: float
    duration: float
    delta: np.ndarray
    bulges: tuple = ()      # ((vector (3,), skew), ...)
    peak_time: float = 0.5

    @property
    def t1(self) -> float:
        return self.t0 + self.duration

    def displacement(self, t: np.ndarray) -> np.ndarray:
        s = _timing(t, self.t0, self.duration, self.peak_time)[:, None]
        out = s * self.delta
        for vec, skew in self.bulges:
            out = out + np.sin(np.pi * s) * (1.0 + skew * (1.0 - 2.0 * s)) * vec
        return out


def _bulge_vectors(start: np.ndarray, end: np.ndarray, arc_frac: float, lateral_frac: float, *,
                   outward: bool) -> tuple[np.ndarray, np.ndarray]:
    """Bulge vectors of the chord ``start -> end``, m.

    The arc direction is up (``outward=False``: the reach and the return lift the hand off the
    desk) or away from the shoulder, i.e. from the body origin through the chord's midpoint
    (``outward=True``: the transports to and from the mouth arc away from the body rather than
    cutting past the shoulder); the lateral direction is the body's right (-y). Both are made
    perpendicular to the chord (and to each other) and scaled by ``arc_frac`` / ``lateral_frac``
    of the chord length.
    """
    chord = end - start
    length = np.linalg.norm(chord)
    c = chord / length
    arc = 0.5 * (start + end) if outward else _UP
    arc = arc - c * (c @ arc)
    arc = arc / np.linalg.norm(arc)
    right = np.array([0.0, -1.0, 0.0])
    right = right - c * (c @ right) - arc * (arc @ right)
    right = right / np.linalg.norm(right)
    return arc_frac * length * arc, lateral_frac * length * right


_FITTS = {"transport": (0.40, 1.45), "reach": (0.60, 1.8), "return": (0.40, 1.35)}
"""Movement time ``a + b D`` (s, D in m) per kind of movement: the reach to the bottle is the most
precise (Fitts 1954: more time for a smaller target), the return to rest the least."""


def _duration(distance: float, speed: float, rng: np.random.Generator, kind: str, slow: float = 1.0) -> float:
    """Fitts-like movement time :data:`_FITTS` times ``slow / speed``, with 6 % log-normal trial jitter, s."""
    a, b = _FITTS[kind]
    return (a + b * distance) * slow / speed * float(np.exp(rng.normal(0.0, 0.06)))


def _targeted(units: list, t0: float, start: np.ndarray, end: np.ndarray, duration: float,
              bulge: np.ndarray, peak_time: float, rng: np.random.Generator, *,
              undershoot: float, correction_s: float, correction_start: tuple = (0.5, 0.7),
              outward: bool = False) -> tuple[_Unit, float]:
    """Main sub-movement start -> end that falls short by ``undershoot`` of the chord (plus a small
    random miss), and the overlapping corrective sub-movement of ``correction_s`` seconds that
    starts at a fraction drawn uniformly from ``correction_start`` of the main one and brings the
    hand onto ``end``; appends both to ``units``.

    Returns
    -------
    main : _Unit
    end_time : float
        When the hand arrives at ``end``, s.
    """
    chord = end - start
    d = float(np.linalg.norm(chord))
    arc_vec, lat_vec = _bulge_vectors(start, end, *(bulge * np.exp(rng.normal(0.0, 0.15, 2))), outward=outward)
    miss = -chord * undershoot * float(np.exp(rng.normal(0.0, 0.25))) + rng.normal(0.0, 0.01 * d + 0.002, 3)
    main = _Unit(t0, duration, chord + miss,
                 ((arc_vec, rng.uniform(-0.3, 0.3)), (lat_vec, rng.uniform(-0.3, 0.3))), peak_time)
    t_corr = t0 + duration * rng.uniform(*correction_start)
    corr_duration = correction_s * float(np.exp(rng.normal(0.0, 0.15)))
    units += [main, _Unit(t_corr, corr_duration, -miss, (), 0.5)]
    return main, max(main.t1, t_corr + corr_duration)


def _motor_noise(time_s: np.ndarray, hand: np.ndarray, amplitude_m: float, rng: np.random.Generator,
                 rate_hz: float) -> np.ndarray:
    """Signal-dependent motor noise (Harris & Wolpert 1998): a smooth random deviation of the hand
    from its planned path whose size grows with the planned hand speed and vanishes at rest.

    Band-limited (4th-order zero-phase low-pass at :data:`NOISE_CUTOFF_HZ`) white noise of unit
    standard deviation per axis, made perpendicular to the planned direction of motion (the
    noise bends the path; the speed profile keeps the shape of its sub-movements), times
    ``amplitude_m * speed / peak speed``.

    Returns
    -------
    ndarray, shape (N, 3), m.
    """
    xi = rng.normal(0.0, 1.0, (len(time_s), 3))
    xi = lowpass(xi, rate_hz, min(NOISE_CUTOFF_HZ, 0.4 * rate_hz))
    xi = xi / xi.std(axis=0, keepdims=True)
    vel = np.gradient(hand, time_s, axis=0)
    spd = np.linalg.norm(vel, axis=1)
    direction = vel / np.maximum(spd, 1e-9)[:, None]
    xi = xi - direction * np.sum(xi * direction, axis=1, keepdims=True)
    return amplitude_m * (spd / spd.max())[:, None] * xi


# --------------------------------------------------------------------------- orientations

def _frame_from_axes(x: np.ndarray, y_hint: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) with columns x, y (``y_hint`` made perpendicular to x), z = x cross y."""
    x = x / np.linalg.norm(x, axis=-1, keepdims=True)
    y = y_hint - x * np.sum(y_hint * x, axis=-1, keepdims=True)
    y = y / np.linalg.norm(y, axis=-1, keepdims=True)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


def _hand_key(yaw: float, pitch: float, thumb_up: bool, pronation: float = 0.0) -> Rotation:
    """Hand orientation: long axis at heading ``yaw`` and elevation ``pitch``; palm down (dorsal up)
    or thumb up (radial side up), then pronated by ``pronation`` (rad) about the long axis: for the
    right hand that is a rotation about -x of the hand frame, the thumb turning towards the palm
    side."""
    x = np.array([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), np.sin(pitch)])
    if thumb_up:
        m = _frame_from_axes(x, _UP)
    else:
        left = np.cross(_UP, x)  # z = x cross y = up when y points left of the long axis
        m = _frame_from_axes(x, left)
    return Rotation.from_matrix(m) * Rotation.from_rotvec([-pronation, 0.0, 0.0])


def _hand_orientation(t: np.ndarray, keys: list[Rotation], units: list[_Unit]) -> Rotation:
    """Slerp key ``i`` -> ``i + 1`` with the timing of ``units[i]``; held between units."""
    q = np.tile(keys[0].as_quat(), (len(t), 1))
    for key_a, key_b, unit in zip(keys[:-1], keys[1:], units):
        active = t >= unit.t0
        s = _timing(t[active], unit.t0, unit.duration, unit.peak_time)
        rel = (key_a.inv() * key_b).as_rotvec()
        q[active] = (key_a * Rotation.from_rotvec(s[:, None] * rel)).as_quat()
    return Rotation.from_quat(q)


# --------------------------------------------------------------------------- the arm

def _elbow_ik(shoulder: np.ndarray, wrist: np.ndarray, upper: float, fore: float,
              swivel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
    lo = np.sqrt(upper ** 2 + fore ** 2 - 2 * upper * fore * np.cos(np.pi - MAX_ELBOW_FLEXION_RAD))
    hi = np.sqrt(upper ** 2 + fore ** 2 - 2 * upper * fore * np.cos(np.pi - MIN_ELBOW_FLEXION_RAD))
    clamped = (dist < lo) | (dist > hi)
    dist = np.clip(dist, lo, hi)
    wrist = shoulder + n * dist[:, None]
    cos_a = (upper ** 2 + dist ** 2 - fore ** 2) / (2 * upper * dist)
    alpha = np.arccos(np.clip(cos_a, -1.0, 1.0))
    down = -_UP - n * (n @ -_UP)[:, None]
    down = down / np.linalg.norm(down, axis=1, keepdims=True)
    out = np.cross(down, n)  # for n forward, down x n points to the right (-y)
    centre = shoulder + n * (upper * np.cos(alpha))[:, None]
    radius = (upper * np.sin(alpha))[:, None]
    elbow = centre + radius * (np.cos(swivel)[:, None] * down + np.sin(swivel)[:, None] * out)
    return elbow, wrist, clamped


def _segment_quaternions(joints: np.ndarray, hand_rot: Rotation) -> dict:
    """Segment -> body quaternions (N, 4) from the joints and the hand orientation (module docstring)."""
    x_u = joints[:, 1] - joints[:, 0]
    x_f = joints[:, 2] - joints[:, 1]
    hand_m = hand_rot.as_matrix()
    upper = _frame_from_axes(x_u, np.cross(x_f, x_u))
    z_h = hand_m[:, :, 2]
    xf = x_f / np.linalg.norm(x_f, axis=1, keepdims=True)
    z_f = z_h - xf * np.sum(z_h * xf, axis=1, keepdims=True)
    z_f = z_f / np.linalg.norm(z_f, axis=1, keepdims=True)
    y_f = np.cross(z_f, xf)
    fore = np.stack([xf, y_f, z_f], axis=-1)
    return {seg: quat_continuous(Rotation.from_matrix(m).as_quat())
            for seg, m in zip(SEGMENTS, (upper, fore, hand_m))}


# --------------------------------------------------------------------------- one trial

def synthesize_trial(participant: ParticipantStyle, bottle_xyz, rng: np.random.Generator,
                     rate_hz: float = RATE_HZ) -> SyntheticTrial:
    """Generate one SYNTHETIC drinking demonstration (no files).

    Parameters
    ----------
    participant : ParticipantStyle
    bottle_xyz : array_like, shape (3,)
        Centre of the bottle's base on the desk, body frame, m (e.g. a row of
        :func:`bottle_grid`, jittered by the caller; ``z`` is taken from the participant's desk).
    rng : numpy.random.Generator
        Source of the trial-to-trial variation.
    rate_hz : float
        Sampling rate, Hz.

    Returns
    -------
    SyntheticTrial
    """
    p = participant
    bottle = np.array(bottle_xyz, dtype=float)
    bottle[2] = p.desk_z_m
    pauses = {k: v * float(np.exp(rng.normal(0.0, 0.3))) for k, v in p.pauses_s.items()}
    pauses["rest_start"] = max(pauses["rest_start"], STATIC_WINDOW_S + STATIC_MARGIN_S)
    peak = float(np.clip(p.peak_time + rng.normal(0.0, 0.02), 0.3, 0.7))

    start = p.start_xyz + rng.normal(0.0, 0.005, 3) * np.array([1.0, 1.0, 0.0])
    approach = bottle[:2] - start[:2]
    approach = approach / np.linalg.norm(approach)
    grasp = np.array([*(bottle[:2] - GRASP_STANDOFF_M * approach), p.desk_z_m + GRASP_HEIGHT_M])
    mouth = p.mouth_xyz + rng.normal(0.0, 0.003, 3)
    at_mouth = mouth + p.mouth_hand_offset + rng.normal(0.0, 0.006, 3)
    put_down = grasp + np.array([*rng.normal(0.0, 0.004, 2), 0.0])
    home = start + np.array([*rng.normal(0.0, 0.008, 2), 0.0])

    units: list[_Unit] = []
    corr, corr_transport = p.correction_s, TRANSPORT_CORRECTION_SCALE * p.correction_s
    t_onset = pauses["rest_start"]
    reach, t_at_bottle = _targeted(
        units, t_onset, start, grasp, _duration(np.linalg.norm(grasp - start), p.speed, rng, "reach"),
        p.bulge_reach, peak, rng, undershoot=p.undershoot, correction_s=corr)
    t = t_at_bottle + pauses["grasp"]
    t_grasp = 0.5 * (t_at_bottle + t)
    out, t_at_mouth = _targeted(
        units, t, grasp, at_mouth, _duration(np.linalg.norm(at_mouth - grasp), p.speed, rng, "transport"),
        p.bulge_out, peak, rng, undershoot=p.undershoot, correction_s=corr_transport,
        correction_start=TRANSPORT_CORRECTION_START, outward=True)
    tilt_up = rng.uniform(0.3, 0.5)
    tilt_down = rng.uniform(0.3, 0.5)
    t_tilt_back = t_at_mouth + tilt_up + pauses["drink_hold"]
    t_mouth = t_at_mouth + tilt_up + 0.5 * pauses["drink_hold"]
    t = t_tilt_back + tilt_down * rng.uniform(0.3, 0.6)   # the hand leaves while the bottle comes upright
    # While drinking the hand keeps moving slowly: it draws the bottle to the lips and lifts its base.
    sip = mouth - at_mouth
    sip = (sip / np.linalg.norm(sip) + _UP) / np.sqrt(2.0) * rng.uniform(0.03, 0.06)
    units.append(_Unit(t_at_mouth - 0.1, t - t_at_mouth + 0.1, sip))
    leave = at_mouth + sip
    back, t_on_desk = _targeted(
        units, t, leave, put_down, _duration(np.linalg.norm(put_down - leave), p.speed, rng, "transport", 0.95),
        p.bulge_back, peak, rng, undershoot=p.undershoot, correction_s=corr_transport,
        correction_start=TRANSPORT_CORRECTION_START, outward=True)
    t = t_on_desk + pauses["release"]
    t_release = 0.5 * (t_on_desk + t)
    ret, t_offset = _targeted(
        units, t, put_down, home, _duration(np.linalg.norm(home - put_down), p.speed, rng, "return"),
        p.bulge_reach * [1.0, -1.0], peak, rng, undershoot=p.undershoot, correction_s=corr)
    t_end = t_offset + pauses["rest_end"]

    n = int(np.ceil(t_end * rate_hz)) + 1
    time_s = np.arange(n) / rate_hz
    hand = start + sum(u.displacement(time_s) for u in units)
    hand = hand + _motor_noise(time_s, hand, p.noise_m, rng, rate_hz)

    tilt_angle = p.tilt_rad * float(np.exp(rng.normal(0.0, 0.1)))
    theta = tilt_angle * (_timing(time_s, t_at_mouth, tilt_up, 0.5)
                          - _timing(time_s, t_tilt_back, tilt_down, 0.5))
    face = mouth[:2] - at_mouth[:2]
    axis = np.cross(_UP, np.array([*(face / np.linalg.norm(face)), 0.0]))
    tilt = Rotation.from_rotvec(theta[:, None] * axis)
    pivot = mouth + p.tilt_pivot * (at_mouth - mouth)
    hand = hand + tilt.apply(at_mouth - pivot) - (at_mouth - pivot)

    pron = np.deg2rad(rng.normal(15.0, 5.0))
    keys = [_hand_key(p.rest_yaw_rad, np.deg2rad(-5.0), thumb_up=False),
            _hand_key(p.grasp_yaw_rad + rng.normal(0.0, 0.05), 0.0, thumb_up=True, pronation=pron),
            _hand_key(p.mouth_yaw_rad + rng.normal(0.0, 0.05), np.deg2rad(10.0), thumb_up=True, pronation=pron),
            _hand_key(p.grasp_yaw_rad + rng.normal(0.0, 0.05), 0.0, thumb_up=True, pronation=pron),
            _hand_key(p.rest_yaw_rad + rng.normal(0.0, 0.05), np.deg2rad(-5.0), thumb_up=False)]
    hand_rot = tilt * _hand_orientation(time_s, keys, [reach, out, back, ret])

    shoulder = (hand - hand[0]) * p.sway_gain
    lift = (hand[:, 2] - start[2]) / (at_mouth[2] - start[2])
    swivel = p.swivel_rad + p.swivel_lift_rad * lift + p.swivel_tilt_rad * theta / max(tilt_angle, 1e-9)
    l_hand = p.segment_lengths_m["hand"]
    wrist = hand - l_hand * hand_rot.as_matrix()[:, :, 0]
    elbow, wrist, clamped = _elbow_ik(shoulder, wrist, p.segment_lengths_m["upperarm"],
                                      p.segment_lengths_m["forearm"], swivel)
    hand = wrist + l_hand * hand_rot.as_matrix()[:, :, 0]
    joints = np.stack([shoulder, elbow, wrist, hand], axis=1)

    u = joints[:, 1] - joints[:, 0]
    f = joints[:, 2] - joints[:, 1]
    cos_flex = np.sum(u * f, axis=1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(f, axis=1))
    flexion = np.arccos(np.clip(cos_flex, -1.0, 1.0))
    idx = {name: int(round(tt * rate_hz)) for name, tt in
           zip(EVENT_NAMES, (t_onset, t_grasp, t_mouth, t_release, t_offset))}
    info = {"elbow_flexion_rad": (float(flexion.min()), float(flexion.max())),
            "ik_clamped_frames": int(clamped.sum()), "tilt_rad": float(tilt_angle),
            "phase_durations_s": {"reach": float(t_grasp - t_onset), "drink": float(t_release - t_grasp),
                                  "return": float(t_offset - t_release)}}
    return SyntheticTrial(time_s=time_s, joints=joints, segment_orientation=_segment_quaternions(joints, hand_rot),
                          events=idx, bottle_xyz=bottle, mouth_xyz=mouth, rate_hz=float(rate_hz),
                          static_window_s=(0.0, STATIC_WINDOW_S), info=info)


# --------------------------------------------------------------------------- the protocol on disk

TRUTH_FILE = "truth.npz"


@dataclass(frozen=True)
class SynthResult:
    """What :func:`generate_protocol` wrote (all of it SYNTHETIC).

    Attributes
    ----------
    out_dir : Path
    trial_dirs : list of Path
        ``P01/B1/T01``-style trial directories in participant, bottle, demonstration order.
    participants : list of ParticipantStyle
    seed : int
    elapsed_s : float
        Wall time of the generation, s.
    synthetic : bool
        Always True.
    """

    out_dir: Path
    trial_dirs: list
    participants: list
    seed: int
    elapsed_s: float
    synthetic: bool = True


def normalised_trial(trial: SyntheticTrial) -> tuple[np.ndarray, np.ndarray]:
    """A synthetic trial time-normalised like the dataset (reach 30 + drink 120 samples).

    Uses the trial's true events and :func:`drinklib.prep.segmentation.time_normalise`, so a
    SYNTHETIC reach built here is what the model would get from a preprocessed recording.

    Returns
    -------
    joints : ndarray (150, 4, 3)
        m, body frame, ``NODE_NAMES`` order.
    time_s : ndarray (150,)
        Time of each sample, s, 0 at movement onset.
    """
    from drinklib.conventions import N_DRINK, N_REACH
    from drinklib.prep.segmentation import Events, time_normalise

    joints, _ = time_normalise(trial.joints, Events(**trial.events))
    onset, grasp, release = (trial.events[k] / trial.rate_hz for k in ("onset", "grasp", "release"))
    time_s = np.concatenate([np.linspace(0.0, grasp - onset, N_REACH),
                             np.linspace(grasp, release, N_DRINK + 1)[1:] - onset])
    return joints, time_s


def trial_dir_name(participant: int, bottle: int, demo: int) -> Path:
    """Relative trial directory ``P{participant+1:02d}/B{bottle+1}/T{demo+1:02d}`` (0-based arguments)."""
    return Path(f"P{participant + 1:02d}") / f"B{bottle + 1}" / f"T{demo + 1:02d}"


def write_truth(path, trial: SyntheticTrial, *, participant: str, bottle_index: int, demo: int) -> Path:
    """Write the ground truth of one SYNTHETIC trial as an NPZ (atomically).

    Keys: ``joints`` (N, 4, 3) m body frame, ``time_s`` (N,) s, ``node_names`` (4,),
    ``event_names`` (5,) and ``events`` (5,) sample indices, ``q_<segment>`` (N, 4) xyzw
    segment -> body, ``bottle_xyz`` (3,) m, ``mouth_xyz`` (3,) m, ``rate_hz``, ``participant``,
    ``bottle_index``, ``trial``, ``static_window_s`` (2,) (start, duration) s, ``synthetic``
    (True) and ``note`` (:data:`SYNTHETIC_NOTE`).
    """
    arrays = {
        "joints": trial.joints, "time_s": trial.time_s, "node_names": np.array(NODE_NAMES),
        "event_names": np.array(EVENT_NAMES), "events": np.array([trial.events[e] for e in EVENT_NAMES]),
        "bottle_xyz": trial.bottle_xyz, "mouth_xyz": trial.mouth_xyz, "rate_hz": np.float64(trial.rate_hz),
        "participant": np.array(participant), "bottle_index": np.int64(bottle_index), "trial": np.int64(demo),
        "static_window_s": np.array(trial.static_window_s, dtype=float), "synthetic": np.bool_(True),
        "note": np.array(SYNTHETIC_NOTE),
    }
    arrays.update({f"q_{seg}": trial.segment_orientation[seg] for seg in SEGMENTS})
    path = Path(path)
    with atomic_write(path, "wb") as f:
        np.savez(f, **arrays)
    return path


def read_truth(path) -> SyntheticTrial:
    """Read a ``truth.npz`` written by :func:`write_truth` (a file path or its trial directory).

    Raises
    ------
    DataError
        Missing file, a missing key, or a ``joints`` array that is not (N, 4, 3) matching ``time_s``.
    """
    path = Path(path)
    if path.is_dir():
        path = path / TRUTH_FILE
    if not path.is_file():
        raise DataError(path, "no ground-truth file", expected=f"{TRUTH_FILE} written by drinklib.synth.protocol")
    with np.load(path, allow_pickle=False) as z:
        need = ("joints", "time_s", "events", "bottle_xyz", "mouth_xyz", "rate_hz", "static_window_s",
                *(f"q_{s}" for s in SEGMENTS))
        for key in need:
            if key not in z.files:
                raise DataError(path, f"missing key {key!r}", column=key, expected=f"the keys {list(need)}")
        joints, time_s = z["joints"], z["time_s"]
        if joints.ndim != 3 or joints.shape[1:] != (4, 3) or len(joints) != len(time_s):
            raise DataError(path, f"joints have shape {joints.shape} for {len(time_s)} times", column="joints",
                            expected="(N, 4, 3) with N = len(time_s)")
        return SyntheticTrial(
            time_s=time_s, joints=joints, segment_orientation={s: z[f"q_{s}"] for s in SEGMENTS},
            events={e: int(i) for e, i in zip(EVENT_NAMES, z["events"])}, bottle_xyz=z["bottle_xyz"],
            mouth_xyz=z["mouth_xyz"], rate_hz=float(z["rate_hz"]),
            static_window_s=tuple(float(x) for x in z["static_window_s"]))


def _readme(seed: int, n_participants: int, n_bottles: int, n_demos: int, rate_hz: float) -> str:
    return f"""# SYNTHETIC drinking protocol (drinklib synth)

{SYNTHETIC_NOTE}

* seed {seed}; {n_participants} participants x {n_bottles} bottle positions x {n_demos} demonstrations
  = {n_participants * n_bottles * n_demos} trials, {rate_hz:g} Hz.
* Layout: `P01/B1/T01/` = participant 1, bottle position 1, demonstration 1. Each trial holds three
  simulated MetaMotion Euler-angle CSVs (upper arm, forearm, hand), `session.json` (segment lengths,
  facing heading, the static calibration window with its true segment directions, the simulated
  sensor perturbations, `"synthetic": true`) and `{TRUTH_FILE}` (true joints, segment orientations and
  events).
* Bottle grid: 2 rows x 3 columns, {GRID_SPACING_M:.2f} m apart, on the desk in front of the right shoulder;
  index 3 * row + column, near row first, columns left / in line with the shoulder / right.
* `protocol.json` lists the synthetic participants' anthropometrics and style parameters.
* The motion model is documented in the `drinklib.synth.protocol` module docstring.
"""


def generate_protocol(out_dir, *, seed: int = 0, n_participants: int = 5, n_bottles: int = 6,
                      n_demos: int = 10, rate_hz: float = RATE_HZ, sensor_model=None) -> SynthResult:
    """Write the SYNTHETIC protocol: per trial three MetaMotion Euler CSVs, session.json, truth.npz.

    Every random draw comes from ``numpy.random.SeedSequence(seed)``: one child sequence per
    participant, split into the participant's style and one motion and one sensor generator per
    trial, so a trial does not depend on how many trials follow it. The same seed gives
    byte-identical CSVs and session.json files.

    Parameters
    ----------
    out_dir : str or Path
        Output directory (created; existing trial files are overwritten).
    seed : int
    n_participants : int
        At most 99.
    n_bottles : int
        Bottle positions used, 1..6 (grid indices 0..n_bottles-1).
    n_demos : int
        Demonstrations per bottle position, at most 99.
    rate_hz : float
        Sampling rate of the motion and of the simulated sensors, Hz.
    sensor_model : drinklib.reconstruct.imu_model.SensorModel, optional
        Default: ``SensorModel(rate_hz=rate_hz)`` (realistic noise, heading offsets and drift,
        mounting error, start delays, clock skew).

    Returns
    -------
    SynthResult
    """
    from dataclasses import replace as _replace

    from drinklib.reconstruct.imu_model import SensorModel, write_imu_session
    from drinklib.io.metamotion import Calibration, SessionMetadata

    if not 1 <= n_bottles <= GRID_ROWS * GRID_COLUMNS:
        raise ValueError(f"n_bottles must lie in 1..{GRID_ROWS * GRID_COLUMNS}, got {n_bottles}")
    if not (1 <= n_participants <= 99 and 1 <= n_demos <= 99):
        raise ValueError(f"n_participants and n_demos must lie in 1..99, got {n_participants}, {n_demos}")
    model = SensorModel(rate_hz=rate_hz) if sensor_model is None else sensor_model
    out_dir = Path(out_dir)
    t_start = time.perf_counter()
    participants, trial_dirs = [], []
    for pi, p_seq in enumerate(np.random.SeedSequence(seed).spawn(n_participants)):
        style_seq, facing_seq, *trial_seqs = p_seq.spawn(2 + GRID_ROWS * GRID_COLUMNS * n_demos)
        style = sample_participant(np.random.default_rng(style_seq), f"P{pi + 1:02d}")
        facing = float(np.random.default_rng(facing_seq).uniform(0.0, 360.0))
        participants.append(style)
        grid = bottle_grid(style)
        for b in range(n_bottles):
            for d in range(n_demos):
                motion_seq, sensor_seq = trial_seqs[b * n_demos + d].spawn(2)
                rng = np.random.default_rng(motion_seq)
                bottle = grid[b] + np.array([*rng.normal(0.0, BOTTLE_JITTER_M, 2), 0.0])
                trial = synthesize_trial(style, bottle, rng, rate_hz)
                rel = trial_dir_name(pi, b, d)
                directory = out_dir / rel
                start, duration = trial.static_window_s
                meta = SessionMetadata(
                    participant=style.name, hand="R", trial=d + 1,
                    segment_lengths_m=dict(style.segment_lengths_m),
                    calibration=Calibration(start_s=start, duration_s=duration,
                                            segment_directions_body=trial.calibration_directions(),
                                            pose="synthetic rest: hand flat on the desk, arm still"),
                    facing_heading_deg=facing, bottle_index=b, synthetic=True,
                    extra={"synthetic_note": SYNTHETIC_NOTE, "ground_truth": TRUTH_FILE,
                           "bottle_xyz_body_m": trial.bottle_xyz.tolist(),
                           "generator": {"module": "drinklib.synth.protocol", "seed": seed,
                                         "participant_index": pi, "bottle_index": b, "demo": d}})
                write_imu_session(directory, trial.segment_orientation, trial.time_s, meta,
                                  np.random.default_rng(sensor_seq), _replace(model))
                write_truth(directory / TRUTH_FILE, trial, participant=style.name, bottle_index=b, demo=d + 1)
                trial_dirs.append(directory)
    atomic_write_text(out_dir / "SYNTHETIC.md", _readme(seed, n_participants, n_bottles, n_demos, rate_hz))
    atomic_write_text(out_dir / "protocol.json", json.dumps({
        "synthetic": True, "note": SYNTHETIC_NOTE, "seed": seed, "rate_hz": rate_hz,
        "n_participants": n_participants, "n_bottles": n_bottles, "n_demos": n_demos,
        "grid_spacing_m": GRID_SPACING_M, "trial_dirs": [str(p.relative_to(out_dir)) for p in trial_dirs],
        "participants": [s.to_json() for s in participants]}, indent=2) + "\n")
    return SynthResult(out_dir=out_dir, trial_dirs=trial_dirs, participants=participants, seed=seed,
                       elapsed_s=time.perf_counter() - t_start)
