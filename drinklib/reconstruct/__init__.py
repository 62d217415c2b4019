"""Arm reconstruction: IMU orientations (:mod:`drinklib.reconstruct.imu`) or Vicon marker clusters
(:mod:`drinklib.reconstruct.mocap`) -> shoulder, elbow, wrist, hand joint paths in the body frame.

Both paths return :class:`ArmMotion`. :mod:`drinklib.reconstruct.anatomy` checks the mocap elbow and
wrist centres against a static trial's anatomical markers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

MIRROR = np.diag([1.0, -1.0, 1.0])
"""The left-to-right mirror (y -> -y) that maps a left-arm trial into the right-arm frame:
positions ``p @ MIRROR``, rotations ``MIRROR @ R @ MIRROR``."""


@dataclass(frozen=True)
class ArmMotion:
    """Reconstructed arm motion of one trial.

    Attributes
    ----------
    joints : ndarray, shape (N, 4, 3)
        Metres, body frame (:mod:`drinklib.conventions`: x forward, y left, z up, origin at the
        shoulder joint centre), nodes in ``NODE_NAMES`` order (shoulder, elbow, wrist, hand).
    rate_hz : float
        Sampling rate of ``joints``, Hz.
    mirrored : bool
        True when a left-arm trial was mirrored (y -> -y) into the right-arm frame.
    segment_orientation : dict
        segment (``SEGMENTS``) -> ndarray (N, 4) ``(x, y, z, w)``, segment -> body frame (after
        mirroring, if any). Which frame "segment" is depends on the path; its docstring says.
    info : dict
        Diagnostics (segment-length check in mm, calibration quality, warnings, ...).
    """

    joints: np.ndarray
    rate_hz: float
    mirrored: bool
    segment_orientation: dict
    info: dict = field(default_factory=dict)
