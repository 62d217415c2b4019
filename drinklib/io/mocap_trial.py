"""One marker trial, whatever file it came from: :class:`MocapTrial`, the marker clusters
drinklib reconstructs an arm from, and the checks and gap filling every marker reader shares.

The Vicon CSV reader (:mod:`drinklib.io.ue_adl`) and the C3D reader (:mod:`drinklib.io.c3d`) both
return a :class:`MocapTrial` built through :func:`check_rate`, :func:`check_marker_positions` and
:func:`fill_required_gaps`, so a damaged rate, an implausible position or an occlusion is treated
alike whichever format it came in.

Clusters: per arm side ``R``/``L``, four 4-marker clusters (``SHO1..4`` acromion, ``UAR1..4``
upper arm, ``LAR1..4`` forearm, ``HAN1..4`` back of the hand); the reconstruction also needs the
other side's ``SHO`` cluster and the sternum ``STRN`` (:func:`required_markers`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drinklib.errors import DataError
from drinklib.signals import fill_gaps, find_gaps

CLUSTERS = ("SHO", "UAR", "LAR", "HAN")
"""4-marker clusters per side: acromion/shoulder, upper arm, forearm (lower arm), hand."""

CLUSTER_SIZE = 4

MAX_GAP_S = 0.2
"""Longest run of missing samples of a required marker that is filled (PCHIP); longer ->
DataError."""

RATE_RANGE_HZ = (1.0, 10000.0)
"""Plausible marker frame rates, Hz; outside is a damaged rate field."""

MAX_COORDINATE_M = 10.0
"""m; no marker of a lab recording lies farther from the lab origin (after unit conversion)."""

_AXES = ("X", "Y", "Z")


@dataclass(frozen=True)
class MocapTrial:
    """One marker trial, markers in the lab frame.

    Attributes
    ----------
    path : Path
        Source file (Vicon CSV or C3D).
    participant : str
        e.g. ``"ADL003"``.
    hand : str
        Acting hand, ``"R"`` or ``"L"``.
    trial : int
        Trial number within participant and hand.
    rate_hz : float
        Sampling rate from the file, Hz.
    frame : ndarray, shape (N,), int
        Frame numbers, consecutive.
    markers : dict[str, ndarray]
        Marker name without the subject prefix -> (N, 3) positions, metres, lab frame
        (Z up); NaN = missing.  Required markers have their short gaps filled.
    filled : dict[str, list[tuple[int, int]]]
        Marker -> filled gaps as frame ranges ``(first, last)`` (inclusive); only markers
        that had gaps filled appear.
    task : str
        ``"drink"`` or ``"comb"`` (:data:`drinklib.io.ue_adl.TASK_LETTERS`), or ``"static"`` for a
        static calibration trial (then ``hand`` is ``"RL"``: both arms, no acting hand).
    """

    path: Path
    participant: str
    hand: str
    trial: int
    rate_hz: float
    frame: np.ndarray
    markers: dict[str, np.ndarray]
    filled: dict[str, list[tuple[int, int]]] = field(default_factory=dict)
    task: str = "drink"

    @property
    def n_frames(self) -> int:
        return len(self.frame)


def required_markers(hand: str) -> tuple[str, ...]:
    """Markers :mod:`drinklib.reconstruct.mocap` needs for a ``hand`` (``"R"``/``"L"``) trial.

    The acting side's four clusters, the other side's shoulder cluster (body frame y axis) and
    the sternum.
    """
    other = {"R": "L", "L": "R"}[hand]
    names = [f"{hand}{c}{i}" for c in CLUSTERS for i in range(1, CLUSTER_SIZE + 1)]
    names += [f"{other}SHO{i}" for i in range(1, CLUSTER_SIZE + 1)]
    names.append("STRN")
    return tuple(names)


def check_rate(path, rate_hz: float, text: str, **place) -> float:
    """``rate_hz`` if it lies in :data:`RATE_RANGE_HZ`, else DataError naming ``text`` (the
    field as the file wrote it) at ``place`` (``row=`` / ``column=``)."""
    if not RATE_RANGE_HZ[0] <= rate_hz <= RATE_RANGE_HZ[1]:
        raise DataError(
            path,
            f"rate {text}",
            **place,
            expected=f"a positive sampling rate in Hz, {RATE_RANGE_HZ[0]:g}..{RATE_RANGE_HZ[1]:g}",
        )
    return rate_hz


def check_marker_positions(
    path,
    xyz: np.ndarray,
    names,
    frame: np.ndarray,
    *,
    first_row: int | None = None,
    unit_hint: str = "millimetres labelled 'm'?",
) -> None:
    """Refuse ``inf`` and positions farther than :data:`MAX_COORDINATE_M` from the lab origin.

    The Kabsch SVD of the reconstruction hangs on 1e300 and fails on inf, and millimetre values
    read as metres would make a 274 m upper arm.  NaN (a gap) passes.

    Parameters
    ----------
    path : path
        The file, named in errors.
    xyz : ndarray, shape (N, 3 * M)
        Positions after unit conversion, metres; marker ``k`` in columns ``3k..3k+2``.
    names : sequence of str
        The M marker names.
    frame : ndarray, shape (N,), int
        Frame numbers, named in errors.
    first_row : int, optional
        File row (1-based) of frame 0, for text formats; named in errors when given.
    unit_hint : str
        The likely cause, in the message's ``expected`` part.
    """
    bad = np.isinf(xyz) | (np.abs(np.nan_to_num(xyz)) > MAX_COORDINATE_M)
    if bad.any():
        i, j = (int(v[0]) for v in np.nonzero(bad))
        raise DataError(
            path,
            f"position {xyz[i, j]:.6g} m",
            row=None if first_row is None else first_row + i,
            frame=int(frame[i]),
            marker=names[j // 3],
            column=_AXES[j % 3],
            expected=f"finite metres within {MAX_COORDINATE_M:g} m of the lab origin ({unit_hint})",
        )


def fill_required_gaps(
    path,
    markers: dict[str, np.ndarray],
    frame: np.ndarray,
    rate_hz: float,
    required: tuple[str, ...],
    max_gap_s: float = MAX_GAP_S,
) -> dict[str, list[tuple[int, int]]]:
    """Fill the short gaps of the ``required`` markers in place; refuse a longer one.

    Interior gaps are filled by PCHIP (:func:`drinklib.signals.fill_gaps`); a gap at either end
    of at most ``max_gap_s`` is held at the nearest recorded sample.  Shared by every marker
    reader (Vicon CSV, C3D) so all of them treat occlusions alike.

    Parameters
    ----------
    path : path
        The file, named in errors.
    markers : dict[str, ndarray]
        Marker -> (N, 3) positions, m, NaN = missing; the required ones are replaced by filled
        copies.
    frame : ndarray, shape (N,), int
        Frame numbers, named in errors.
    rate_hz : float
    required : tuple of str
        Markers that must be complete after filling (all must be keys of ``markers``).
    max_gap_s : float
        Longest gap that is filled, seconds.

    Returns
    -------
    dict
        Marker -> filled gaps as frame ranges ``(first, last)`` (inclusive).

    Raises
    ------
    DataError
        A gap longer than ``max_gap_s`` (marker and frame range).
    """
    max_gap = int(round(max_gap_s * rate_hz))
    filled = {}
    for name in required:
        x = markers[name]
        gaps = find_gaps(x)
        if not gaps:
            continue
        longest = max(gaps, key=lambda g: g.length)
        if longest.length > max_gap:
            raise DataError(
                path,
                f"gap of {longest.length} frames "
                f"({frame[longest.start]}-{frame[longest.stop - 1]})",
                marker=name,
                frame=int(frame[longest.start]),
                expected=f"gaps of at most {max_gap} frames ({max_gap_s:g} s) in a required marker",
            )
        x, edge = fill_gaps(x, max_gap)
        for gap in edge:
            src = gap.stop if gap.start == 0 else gap.start - 1
            x[gap.start : gap.stop] = x[src]
        markers[name] = x
        filled[name] = [(int(frame[g.start]), int(frame[g.stop - 1])) for g in gaps]
    return filled
