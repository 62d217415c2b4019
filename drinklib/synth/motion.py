"""The SYNTHETIC motion model: one drinking demonstration of a synthetic participant, with its
ground truth (joints, segment orientations, events).

Part of :mod:`drinklib.synth` (participants: :mod:`drinklib.synth.participants`; the protocol on
disk: :mod:`drinklib.synth.protocol`). Frames and units as there: body frame of
:mod:`drinklib.conventions` (metres, x forward, y left, z up, origin at the resting right
shoulder), seconds, radians, quaternions ``(x, y, z, w)`` segment -> body. Nothing here is
human data.

The motion model (one trial)
----------------------------
Phases, in order: rest at the start pose (hand flat on the desk near the body, palm down,
0.20-0.24 m forward of the shoulder (times height / 1.72 m) and 2-7 cm to its right, at least
:data:`~drinklib.conventions.STATIC_WINDOW_S` plus :data:`STATIC_MARGIN_S` still: the IMU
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
  flatter and swings the other way. Together with the drinking motion (the way back starts where
  the drink left the hand) and the independent corrections this gives the hysteresis of human
  reaching: outbound and return paths differ.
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
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.special import betainc

from drinklib.conventions import EVENT_NAMES, RATE_HZ, SEGMENTS, STATIC_WINDOW_S
from drinklib.signals import lowpass
from drinklib.synth.arm import UP, elbow_ik, hand_key, segment_quaternions
from drinklib.synth.participants import ParticipantStyle

GRASP_HEIGHT_M = 0.08
"""Height of the hand node above the desk when holding the bottle, m."""
GRASP_STANDOFF_M = 0.05
"""Horizontal distance from the bottle axis back to the hand node at the grasp, m."""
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
    bulges: tuple = ()  # ((vector (3,), skew), ...)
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


def _bulge_vectors(
    start: np.ndarray, end: np.ndarray, arc_frac: float, lateral_frac: float, *, outward: bool
) -> tuple[np.ndarray, np.ndarray]:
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
    arc = 0.5 * (start + end) if outward else UP
    arc = arc - c * (c @ arc)
    arc = arc / np.linalg.norm(arc)
    right = np.array([0.0, -1.0, 0.0])
    right = right - c * (c @ right) - arc * (arc @ right)
    right = right / np.linalg.norm(right)
    return arc_frac * length * arc, lateral_frac * length * right


_FITTS = {"transport": (0.40, 1.45), "reach": (0.60, 1.8), "return": (0.40, 1.35)}
"""Movement time ``a + b D`` (s, D in m) per kind of movement: the reach to the bottle is the most
precise (Fitts 1954: more time for a smaller target), the return to rest the least."""


def _duration(
    distance: float, speed: float, rng: np.random.Generator, kind: str, slow: float = 1.0
) -> float:
    """Fitts-like movement time :data:`_FITTS` times ``slow / speed``, with 6 % log-normal trial
    jitter, s."""
    a, b = _FITTS[kind]
    return (a + b * distance) * slow / speed * float(np.exp(rng.normal(0.0, 0.06)))


def _targeted(
    units: list,
    t0: float,
    start: np.ndarray,
    end: np.ndarray,
    duration: float,
    bulge: np.ndarray,
    peak_time: float,
    rng: np.random.Generator,
    *,
    undershoot: float,
    correction_s: float,
    correction_start: tuple = (0.5, 0.7),
    outward: bool = False,
) -> tuple[_Unit, float]:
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
    arc_vec, lat_vec = _bulge_vectors(
        start, end, *(bulge * np.exp(rng.normal(0.0, 0.15, 2))), outward=outward
    )
    miss = -chord * undershoot * float(np.exp(rng.normal(0.0, 0.25))) + rng.normal(
        0.0, 0.01 * d + 0.002, 3
    )
    main = _Unit(
        t0,
        duration,
        chord + miss,
        ((arc_vec, rng.uniform(-0.3, 0.3)), (lat_vec, rng.uniform(-0.3, 0.3))),
        peak_time,
    )
    t_corr = t0 + duration * rng.uniform(*correction_start)
    corr_duration = correction_s * float(np.exp(rng.normal(0.0, 0.15)))
    units += [main, _Unit(t_corr, corr_duration, -miss, (), 0.5)]
    return main, max(main.t1, t_corr + corr_duration)


def _motor_noise(
    time_s: np.ndarray,
    hand: np.ndarray,
    amplitude_m: float,
    rng: np.random.Generator,
    rate_hz: float,
) -> np.ndarray:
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


def _hand_orientation(t: np.ndarray, keys: list[Rotation], units: list[_Unit]) -> Rotation:
    """Slerp key ``i`` -> ``i + 1`` with the timing of ``units[i]``; held between units."""
    q = np.tile(keys[0].as_quat(), (len(t), 1))
    for key_a, key_b, unit in zip(keys[:-1], keys[1:], units):
        active = t >= unit.t0
        s = _timing(t[active], unit.t0, unit.duration, unit.peak_time)
        rel = (key_a.inv() * key_b).as_rotvec()
        q[active] = (key_a * Rotation.from_rotvec(s[:, None] * rel)).as_quat()
    return Rotation.from_quat(q)


@dataclass(frozen=True)
class _Keypoints:
    """Where one trial's hand goes (body frame, m): start, grasp, mouth, the hand at the mouth,
    where the bottle is put down and where the hand comes to rest."""

    start: np.ndarray
    grasp: np.ndarray
    mouth: np.ndarray
    at_mouth: np.ndarray
    put_down: np.ndarray
    home: np.ndarray


def _keypoints(p: ParticipantStyle, bottle: np.ndarray, rng: np.random.Generator) -> _Keypoints:
    """The trial's key hand positions, jittered from the participant's (rng draws in order)."""
    start = p.start_xyz + rng.normal(0.0, 0.005, 3) * np.array([1.0, 1.0, 0.0])
    approach = bottle[:2] - start[:2]
    approach = approach / np.linalg.norm(approach)
    grasp = np.array([*(bottle[:2] - GRASP_STANDOFF_M * approach), p.desk_z_m + GRASP_HEIGHT_M])
    mouth = p.mouth_xyz + rng.normal(0.0, 0.003, 3)
    at_mouth = mouth + p.mouth_hand_offset + rng.normal(0.0, 0.006, 3)
    put_down = grasp + np.array([*rng.normal(0.0, 0.004, 2), 0.0])
    home = start + np.array([*rng.normal(0.0, 0.008, 2), 0.0])
    return _Keypoints(start, grasp, mouth, at_mouth, put_down, home)


def _sub_movement(
    units: list,
    t0: float,
    start: np.ndarray,
    end: np.ndarray,
    kind: str,
    bulge: np.ndarray,
    p: ParticipantStyle,
    peak: float,
    rng: np.random.Generator,
    slow: float = 1.0,
) -> tuple[_Unit, float]:
    """One targeted movement ``start -> end`` of ``kind`` (:data:`_FITTS`) at the participant's
    speed (:func:`_duration`, then :func:`_targeted`); transports get the longer, earlier
    corrections and arc away from the shoulder."""
    duration = _duration(np.linalg.norm(end - start), p.speed, rng, kind, slow)
    if kind == "transport":
        return _targeted(
            units,
            t0,
            start,
            end,
            duration,
            bulge,
            peak,
            rng,
            undershoot=p.undershoot,
            correction_s=TRANSPORT_CORRECTION_SCALE * p.correction_s,
            correction_start=TRANSPORT_CORRECTION_START,
            outward=True,
        )
    return _targeted(
        units,
        t0,
        start,
        end,
        duration,
        bulge,
        peak,
        rng,
        undershoot=p.undershoot,
        correction_s=p.correction_s,
    )


def _sip(
    units: list, k: _Keypoints, t_at_mouth: float, pauses: dict, rng: np.random.Generator
) -> tuple[dict, float, np.ndarray]:
    """The drink at the mouth: the tilt timing and the slow sip movement appended to ``units``.

    While drinking the hand keeps moving slowly: it draws the bottle to the lips and lifts its
    base. Returns ``(times, t_leave, leave)``: ``tilt_up`` / ``tilt_down`` durations and the
    ``mouth`` / ``tilt_back`` times (s), when the hand leaves (while the bottle comes upright),
    and where it leaves from (m).
    """
    tilt_up = rng.uniform(0.3, 0.5)
    tilt_down = rng.uniform(0.3, 0.5)
    t_tilt_back = t_at_mouth + tilt_up + pauses["drink_hold"]
    t_mouth = t_at_mouth + tilt_up + 0.5 * pauses["drink_hold"]
    t_leave = t_tilt_back + tilt_down * rng.uniform(0.3, 0.6)
    sip = k.mouth - k.at_mouth
    sip = (sip / np.linalg.norm(sip) + UP) / np.sqrt(2.0) * rng.uniform(0.03, 0.06)
    units.append(_Unit(t_at_mouth - 0.1, t_leave - t_at_mouth + 0.1, sip))
    times = {"mouth": t_mouth, "tilt_back": t_tilt_back, "tilt_up": tilt_up, "tilt_down": tilt_down}
    return times, t_leave, k.at_mouth + sip


def _movement_units(
    p: ParticipantStyle, k: _Keypoints, pauses: dict, peak: float, rng: np.random.Generator
) -> tuple[list, dict, list]:
    """The hand's movement units of the four movements and the sip between them.

    Returns ``(units, times, segments)``: the :class:`_Unit` list, the event and tilt times (s,
    ``onset``, ``grasp``, ``at_mouth``, ``mouth``, ``tilt_back``, ``release``, ``offset``,
    ``end``; ``tilt_up`` / ``tilt_down`` durations) and the four movements' (start, end) times.
    """
    units: list[_Unit] = []
    t_onset = pauses["rest_start"]
    reach, t_at_bottle = _sub_movement(
        units, t_onset, k.start, k.grasp, "reach", p.bulge_reach, p, peak, rng
    )
    t = t_at_bottle + pauses["grasp"]
    t_grasp = 0.5 * (t_at_bottle + t)
    out, t_at_mouth = _sub_movement(
        units, t, k.grasp, k.at_mouth, "transport", p.bulge_out, p, peak, rng
    )
    drink, t, leave = _sip(units, k, t_at_mouth, pauses, rng)
    back, t_on_desk = _sub_movement(
        units, t, leave, k.put_down, "transport", p.bulge_back, p, peak, rng, 0.95
    )
    t = t_on_desk + pauses["release"]
    t_release = 0.5 * (t_on_desk + t)
    ret, t_offset = _sub_movement(
        units, t, k.put_down, k.home, "return", p.bulge_reach * [1.0, -1.0], p, peak, rng
    )
    times = {
        "onset": t_onset,
        "grasp": t_grasp,
        "at_mouth": t_at_mouth,
        "mouth": drink["mouth"],
        "tilt_back": drink["tilt_back"],
        "release": t_release,
        "offset": t_offset,
        "end": t_offset + pauses["rest_end"],
        "tilt_up": drink["tilt_up"],
        "tilt_down": drink["tilt_down"],
    }
    return units, times, [reach, out, back, ret]


def _bottle_tilt(
    p: ParticipantStyle, k: _Keypoints, times: dict, time_s: np.ndarray, rng: np.random.Generator
) -> tuple[Rotation, np.ndarray, float, np.ndarray]:
    """The bottle tilt while drinking: ``(rotation per sample, angle theta (N,) rad, peak angle
    rad, the hand's lever about the pivot near the mouth (3,) m)``; the tilt moves the hand by
    ``rotation.apply(lever) - lever``."""
    tilt_angle = p.tilt_rad * float(np.exp(rng.normal(0.0, 0.1)))
    theta = tilt_angle * (
        _timing(time_s, times["at_mouth"], times["tilt_up"], 0.5)
        - _timing(time_s, times["tilt_back"], times["tilt_down"], 0.5)
    )
    face = k.mouth[:2] - k.at_mouth[:2]
    axis = np.cross(UP, np.array([*(face / np.linalg.norm(face)), 0.0]))
    tilt = Rotation.from_rotvec(theta[:, None] * axis)
    pivot = k.mouth + p.tilt_pivot * (k.at_mouth - k.mouth)
    return tilt, theta, tilt_angle, k.at_mouth - pivot


def _hand_rotation(
    p: ParticipantStyle,
    time_s: np.ndarray,
    segments: list,
    tilt: Rotation,
    rng: np.random.Generator,
) -> Rotation:
    """Hand orientation (hand -> body frame) per sample: the five key orientations (rest, grasp,
    mouth, grasp, rest) blended over the movements, then the bottle tilt."""
    pron = np.deg2rad(rng.normal(15.0, 5.0))
    keys = [
        hand_key(p.rest_yaw_rad, np.deg2rad(-5.0), thumb_up=False),
        hand_key(p.grasp_yaw_rad + rng.normal(0.0, 0.05), 0.0, thumb_up=True, pronation=pron),
        hand_key(
            p.mouth_yaw_rad + rng.normal(0.0, 0.05), np.deg2rad(10.0), thumb_up=True, pronation=pron
        ),
        hand_key(p.grasp_yaw_rad + rng.normal(0.0, 0.05), 0.0, thumb_up=True, pronation=pron),
        hand_key(p.rest_yaw_rad + rng.normal(0.0, 0.05), np.deg2rad(-5.0), thumb_up=False),
    ]
    return tilt * _hand_orientation(time_s, keys, segments)


def _arm_joints(
    p: ParticipantStyle,
    k: _Keypoints,
    hand: np.ndarray,
    hand_rot: Rotation,
    theta: np.ndarray,
    tilt_angle: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Shoulder (swaying with the hand), elbow by IK with the participant's swivel, wrist and
    hand: ``(joints (N, 4, 3) m body frame, IK-clamped frames (N,) bool)``."""
    shoulder = (hand - hand[0]) * p.sway_gain
    lift = (hand[:, 2] - k.start[2]) / (k.at_mouth[2] - k.start[2])
    swivel = (
        p.swivel_rad + p.swivel_lift_rad * lift + p.swivel_tilt_rad * theta / max(tilt_angle, 1e-9)
    )
    l_hand = p.segment_lengths_m["hand"]
    wrist = hand - l_hand * hand_rot.as_matrix()[:, :, 0]
    elbow, wrist, clamped = elbow_ik(
        shoulder, wrist, p.segment_lengths_m["upperarm"], p.segment_lengths_m["forearm"], swivel
    )
    hand = wrist + l_hand * hand_rot.as_matrix()[:, :, 0]
    return np.stack([shoulder, elbow, wrist, hand], axis=1), clamped


def _trial_info(joints: np.ndarray, clamped: np.ndarray, tilt_angle: float, times: dict) -> dict:
    """Diagnostics of a trial: elbow flexion range (rad), IK-clamped frames, tilt (rad), phase
    durations (s)."""
    u = joints[:, 1] - joints[:, 0]
    f = joints[:, 2] - joints[:, 1]
    cos_flex = np.sum(u * f, axis=1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(f, axis=1))
    flexion = np.arccos(np.clip(cos_flex, -1.0, 1.0))
    return {
        "elbow_flexion_rad": (float(flexion.min()), float(flexion.max())),
        "ik_clamped_frames": int(clamped.sum()),
        "tilt_rad": float(tilt_angle),
        "phase_durations_s": {
            "reach": float(times["grasp"] - times["onset"]),
            "drink": float(times["release"] - times["grasp"]),
            "return": float(times["offset"] - times["release"]),
        },
    }


def synthesize_trial(
    participant: ParticipantStyle, bottle_xyz, rng: np.random.Generator, rate_hz: float = RATE_HZ
) -> SyntheticTrial:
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
    k = _keypoints(p, bottle, rng)
    units, times, segments = _movement_units(p, k, pauses, peak, rng)

    n = int(np.ceil(times["end"] * rate_hz)) + 1
    time_s = np.arange(n) / rate_hz
    hand = k.start + sum(u.displacement(time_s) for u in units)
    hand = hand + _motor_noise(time_s, hand, p.noise_m, rng, rate_hz)
    tilt, theta, tilt_angle, lever = _bottle_tilt(p, k, times, time_s, rng)
    hand = hand + tilt.apply(lever) - lever
    hand_rot = _hand_rotation(p, time_s, segments, tilt, rng)
    joints, clamped = _arm_joints(p, k, hand, hand_rot, theta, tilt_angle)
    idx = {
        name: int(round(times[key] * rate_hz))
        for name, key in zip(EVENT_NAMES, ("onset", "grasp", "mouth", "release", "offset"))
    }
    return SyntheticTrial(
        time_s=time_s,
        joints=joints,
        segment_orientation=segment_quaternions(joints, hand_rot),
        events=idx,
        bottle_xyz=bottle,
        mouth_xyz=k.mouth,
        rate_hz=float(rate_hz),
        static_window_s=(0.0, STATIC_WINDOW_S),
        info=_trial_info(joints, clamped, tilt_angle, times),
    )
