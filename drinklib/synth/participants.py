"""SYNTHETIC participants of the paper's protocol: anthropometrics, movement style, desk and grid.

Part of :mod:`drinklib.synth` (the protocol on disk: :mod:`drinklib.synth.protocol`; one trial's
motion: :mod:`drinklib.synth.motion`). Nothing here is human data.

Frames and units
----------------
Body frame of :mod:`drinklib.conventions`: metres, x forward, y to the participant's left,
z up, origin at the right shoulder's joint centre averaged over the static start window (the
shoulder rests there at the start, so the origin is the resting shoulder). Times in seconds,
angles in radians. Quaternions ``(x, y, z, w)``, segment -> body.

The desk and the bottle grid
----------------------------
The desk surface lies ``desk_z_m`` (0.25-0.35 m, per participant) below the shoulder. The bottle
grid has 2 rows x 3 columns with :data:`drinklib.desk.GRID_SPACING_M` = 0.10 m between neighbours
in both directions: rows at ``grid_x_m`` (0.33-0.37 m times height / 1.72 m, per participant) and
``grid_x_m + 0.10`` forward of the shoulder (near row first), columns at y = +0.10, 0, -0.10 m
(the participant's left, in line with the right shoulder, right). Index ``b = 3 * row + column``
(0..5; trial directories call it ``B{b+1}``). Each trial jitters the placement by N(0, 7 mm) per
horizontal axis (about 1 cm radial). The bottle position is the centre of the bottle's base on the
desk.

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
The style ranges are chosen so that phase durations, peak hand speed, path curvature, SPARC
(and the other statistics of :func:`drinklib.analysis.reference_ranges.human_reference_ranges`)
of the synthetic trials fall inside the 5-95 % range of the real right-hand UE-ADL drinking
trials (Vicon, reconstructed by :func:`drinklib.reconstruct.mocap.mocap_to_joints`);
``tests/test_synth.py`` checks the medians and that most trials lie inside. The UE-ADL cup stands
closer to the start than this grid's bottles, so the synthetic reach is a little faster than the
real one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drinklib.conventions import SEGMENTS
from drinklib.desk import GRID_ROWS, GRID_SPACING_M, DeskFrame

DRILLIS_RATIOS = {"upperarm": 0.186, "forearm": 0.146, "hand": 0.054}
"""Segment length / body height (Drillis & Contini 1966 via Winter 2009); hand = wrist -> palm
centre."""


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
    lengths = {
        seg: float(DRILLIS_RATIOS[seg] * height * np.exp(rng.normal(0.0, 0.03))) for seg in SEGMENTS
    }
    scale = height / 1.72
    desk_z = float(-rng.uniform(0.25, 0.35))
    start = np.array([rng.uniform(0.20, 0.24) * scale, rng.uniform(-0.07, -0.02), desk_z + 0.03])
    mouth = np.array([0.10, 0.17, 0.17]) * scale + rng.normal(0.0, 0.008, 3)
    mouth_offset = np.array([0.16, -0.05, -0.04]) * scale + rng.normal(0.0, 0.008, 3)
    return ParticipantStyle(
        name=name,
        height_m=height,
        segment_lengths_m=lengths,
        desk_z_m=desk_z,
        grid_x_m=float(rng.uniform(0.33, 0.37) * scale),
        start_xyz=start,
        mouth_xyz=mouth,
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
        pauses_s={
            "rest_start": float(rng.uniform(0.8, 1.2)),
            "grasp": float(rng.uniform(0.02, 0.2)),
            "drink_hold": float(rng.uniform(0.05, 0.3)),
            "release": float(rng.uniform(0.02, 0.15)),
            "rest_end": float(rng.uniform(0.8, 1.5)),
        },
        sway_gain=np.array(
            [rng.uniform(0.04, 0.08), rng.uniform(0.01, 0.03), rng.uniform(0.01, 0.03)]
        ),
        rest_yaw_rad=float(np.deg2rad(rng.uniform(10.0, 30.0))),
        grasp_yaw_rad=float(np.deg2rad(rng.uniform(10.0, 25.0))),
        mouth_yaw_rad=float(np.deg2rad(rng.uniform(75.0, 100.0))),
        undershoot=float(rng.uniform(0.10, 0.18)),
        correction_s=float(rng.uniform(0.35, 0.55)),
        noise_m=float(rng.uniform(0.0025, 0.004)),
    )


def desk_frame(participant: ParticipantStyle) -> DeskFrame:
    """The participant's desk frame (:mod:`drinklib.desk`) in their body frame.

    Origin: the grid centre (half a grid spacing beyond the near row at ``grid_x_m``, in line
    with the shoulder) on the desk top ``desk_z_m``; forward = body x.
    """
    return DeskFrame(
        origin=(
            participant.grid_x_m + GRID_SPACING_M * (GRID_ROWS - 1) / 2,
            0.0,
            participant.desk_z_m,
        )
    )


def bottle_grid(participant: ParticipantStyle) -> np.ndarray:
    """The six nominal bottle positions (``bottle_base_xyz``: centre of the base, on the desk).

    Returns
    -------
    ndarray, shape (6, 3)
        Body frame, m; index ``3 * row + column`` (:mod:`drinklib.desk`).
    """
    return desk_frame(participant).grid()
