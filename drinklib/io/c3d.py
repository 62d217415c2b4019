"""C3D marker files (Vicon Nexus, Qualisys, OptiTrack, Motion Analysis) -> :class:`MocapTrial`.

C3D is the biomechanics field's binary standard for marker trajectories.  :func:`read_c3d` reads
one with ``ezc3d`` (MIT) and returns the same :class:`~drinklib.io.ue_adl.MocapTrial` the UE-ADL
CSV reader does, so reconstruction, segmentation and the report are shared:

* marker labels with or without a ``Subject:`` prefix (``ADL001:RSHO1`` or ``RSHO1``; the
  prefix is dropped), from ``POINT:LABELS`` (and ``LABELS2``, ... past 255 markers);
* units from ``POINT:UNITS`` (``mm``, ``cm`` or ``m``), returned in metres;
* rate from ``POINT:RATE``, Hz; frame numbers from the header's first frame (1-based as Vicon
  numbers them);
* a point with a negative residual (the C3D convention for "not reconstructed": occluded or
  invalid) or non-finite coordinates is a gap (NaN); short gaps of the markers the
  reconstruction needs are filled as in the CSV path (:func:`drinklib.io.ue_adl.fill_required_gaps`).

Trial names follow the UE-ADL scheme (``ADL003DR2.c3d``, ``ADL003CL1.c3d``,
``ADL003_static.c3d``); other names need ``participant=``, ``hand=``, ``trial=``.

Another lab's marker set
------------------------
drinklib needs, per arm side ``R``/``L``, four 4-marker clusters (``SHO1..4`` acromion, ``UAR1..4``
upper arm, ``LAR1..4`` forearm, ``HAN1..4`` back of the hand), plus the other side's ``SHO``
cluster and ``STRN`` (:func:`drinklib.io.ue_adl.required_markers`), and for the anatomical check
the static trial's ``LEP``/``MEP`` epicondyles and ``SPR``/``SPU`` styloids.  A JSON file maps
drinklib's names onto the lab's labels (:func:`read_marker_map`; ``--markers MAP.json``)::

    {"markers": {"RSHO1": "R_ACR_A", "RSHO2": "R_ACR_B", "RUAR1": "RUPA1", "STRN": "CLAV"}}

Names not listed are looked up under their own name.  Any four markers rigid with a segment serve
as its cluster (a technical cluster or, with care, anatomical markers on bony landmarks); the
order of the four does not matter.  ``docs/c3d.md`` walks through it.
"""

from __future__ import annotations

import json
import os
from dataclasses import replace
from pathlib import Path

import ezc3d
import numpy as np

from drinklib.errors import DataError
from drinklib.io.ue_adl import (CLUSTER_SIZE, CLUSTERS, MAX_GAP_S, MocapTrial, fill_required_gaps,
                                required_markers, static_trial_participant, trial_identity)

UNIT_SCALE = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
"""``POINT:UNITS`` -> metres per unit."""

ANATOMICAL = ("LEP", "MEP", "SPR", "SPU")


def known_marker_names() -> tuple[str, ...]:
    """Every marker name drinklib reads (both sides): clusters, sternum, anatomical landmarks."""
    names = [f"{side}{c}{i}" for side in "RL" for c in CLUSTERS for i in range(1, CLUSTER_SIZE + 1)]
    names += [f"{side}{m}" for side in "RL" for m in ANATOMICAL]
    return tuple(names + ["STRN"])


def read_marker_map(path) -> dict[str, str]:
    """Read a marker-mapping JSON file: drinklib marker name -> the lab's label.

    Format: ``{"markers": {"RSHO1": "their label", ...}}`` (module docstring).

    Returns
    -------
    dict[str, str]

    Raises
    ------
    DataError
        Not readable JSON, no ``markers`` object, a drinklib name drinklib does not know, a
        label that is not a non-empty string, or two names mapped to one label (names the key).
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(path, f"cannot read ({exc})", expected="a marker-mapping JSON file") from exc
    except json.JSONDecodeError as exc:
        raise DataError(path, f"not JSON ({exc.msg})", row=exc.lineno, column=str(exc.colno),
                        expected='{"markers": {"RSHO1": "label", ...}}') from exc
    markers = doc.get("markers") if isinstance(doc, dict) else None
    if not isinstance(markers, dict):
        raise DataError(path, "no 'markers' object", column="markers",
                        expected='{"markers": {"RSHO1": "label", ...}}')
    known = set(known_marker_names())
    seen: dict[str, str] = {}
    for name, label in markers.items():
        if name not in known:
            raise DataError(path, f"unknown drinklib marker {name!r}", column=f"markers.{name}",
                            expected="a name like RSHO1..4, RUAR1..4, RLAR1..4, RHAN1..4, L..., STRN, RLEP")
        if not isinstance(label, str) or not label.strip():
            raise DataError(path, f"label {label!r}", column=f"markers.{name}", expected="a non-empty string")
        if label in seen:
            raise DataError(path, f"label {label!r} used for {seen[label]} and {name}", column=f"markers.{name}",
                            expected="one drinklib marker per label")
        seen[label] = name
    return {name: label.strip() for name, label in markers.items()}


def _parameter(c3d, path: Path, group: str, name: str):
    try:
        return c3d["parameters"][group][name]["value"]
    except KeyError:
        raise DataError(path, "parameter missing", column=f"{group}:{name}",
                        expected=f"a C3D file with {group}:{name}") from None


def read_c3d(path, *, participant: str | None = None, hand: str | None = None, trial: int | None = None,
             required: tuple[str, ...] | None = None, max_gap_s: float = MAX_GAP_S,
             marker_map: dict[str, str] | None = None) -> MocapTrial:
    """Read a C3D file's marker trajectories (conventions in the module docstring).

    Parameters
    ----------
    path : str or Path
        The ``.c3d`` file.
    participant, hand, trial : optional
        Trial identity; from a UE-ADL style name unless given (explicit values win).
    required : tuple of str, optional
        drinklib marker names that must be present and complete after gap filling; default
        :func:`drinklib.io.ue_adl.required_markers` of the hand.
    max_gap_s : float
        Longest gap of a required marker that is filled, seconds.
    marker_map : dict, optional
        drinklib name -> the file's label (:func:`read_marker_map`).

    Returns
    -------
    MocapTrial
        ``markers``: drinklib name (mapped) or label without prefix -> (N, 3) m, the file's lab
        frame (drinklib expects z up, as Vicon writes it); NaN = gap.

    Raises
    ------
    DataError
        Unreadable file, missing ``POINT`` parameters, an unknown unit, a non-positive rate, no
        frames, a label present twice, a missing required marker or a gap longer than ``max_gap_s``.
    """
    path = Path(path)
    participant, hand, trial, task = trial_identity(path, participant, hand, trial, suffix=".c3d")
    if not path.is_file():
        raise DataError(path, "no such file", expected="a C3D file")
    try:
        c3d = ezc3d.c3d(str(path))
    except Exception as exc:  # ezc3d raises RuntimeError / IOError / ValueError for damaged files
        raise DataError(path, f"cannot read as C3D ({exc})", expected="a C3D file") from exc

    point = c3d["parameters"].get("POINT", {})
    labels = list(_parameter(c3d, path, "POINT", "LABELS"))
    for k in range(2, 100):
        more = point.get(f"LABELS{k}")
        if more is None:
            break
        labels += list(more["value"])
    units = _parameter(c3d, path, "POINT", "UNITS")
    unit = str(units[0]).strip().lower() if len(units) else ""
    if unit not in UNIT_SCALE:
        raise DataError(path, f"unit {unit!r}", column="POINT:UNITS", expected=" or ".join(UNIT_SCALE))
    rate = _parameter(c3d, path, "POINT", "RATE")
    rate_hz = float(rate[0]) if len(rate) else float("nan")
    if not np.isfinite(rate_hz) or rate_hz <= 0:
        raise DataError(path, f"rate {rate_hz:g}", column="POINT:RATE", expected="a positive sampling rate in Hz")

    points = np.asarray(c3d["data"]["points"], dtype=float)  # (4, n_points, n_frames)
    n_frames = points.shape[2] if points.ndim == 3 else 0
    if n_frames == 0:
        raise DataError(path, "no frames", expected="marker trajectories")
    if points.shape[1] < len(labels):
        raise DataError(path, f"{points.shape[1]} points for {len(labels)} labels", column="POINT:LABELS",
                        expected="one label per point")
    residuals = np.asarray(c3d["data"]["meta_points"]["residuals"], dtype=float)[0]
    xyz = np.transpose(points[:3], (1, 2, 0)) * UNIT_SCALE[unit]  # (n_points, n_frames, 3)
    gap = (residuals < 0) | ~np.isfinite(xyz).all(axis=-1)
    xyz[gap] = np.nan

    by_label: dict[str, np.ndarray] = {}
    for k, label in enumerate(labels):
        name = str(label).split(":")[-1].strip()
        if not name:
            continue
        if name in by_label:
            raise DataError(path, f"marker label {name!r} twice", column="POINT:LABELS",
                            expected="unique marker labels (after the Subject: prefix)")
        by_label[name] = xyz[k]
    markers = dict(by_label)
    for name, label in (marker_map or {}).items():
        if label in by_label:
            markers[name] = by_label[label]
    first = int(c3d["header"]["points"]["first_frame"]) + 1
    frame = np.arange(first, first + n_frames)

    required = required_markers(hand) if required is None else tuple(required)
    missing = next((name for name in required if name not in markers), None)
    if missing is not None:
        mapped = (marker_map or {}).get(missing)
        raise DataError(path, "required marker not in the file", marker=missing if mapped is None
                        else f"{missing} (mapped to {mapped!r})", column="POINT:LABELS",
                        expected=f"all of {', '.join(required)} (or a --markers mapping onto the file's labels)")
    filled = fill_required_gaps(path, markers, frame, rate_hz, required, max_gap_s)
    return MocapTrial(path=path, participant=participant, hand=hand, trial=int(trial), rate_hz=rate_hz,
                      frame=frame, markers=markers, filled=filled, task=task)


def read_c3d_static(path, participant: str | None = None, *,
                    marker_map: dict[str, str] | None = None) -> MocapTrial:
    """A static calibration trial in C3D (``ADLxxx_static.c3d``): every marker as recorded.

    Returns
    -------
    MocapTrial
        ``task="static"``, ``hand="RL"``, ``trial=0``; metres, lab frame, NaN gaps.
    """
    path = Path(path)
    participant = participant or static_trial_participant(path)
    if participant is None:
        raise DataError(path, "cannot tell the participant from the file name",
                        expected="a name like ADL003_static.c3d, or participant= passed")
    trial = read_c3d(path, participant=participant, hand="R", trial=0, required=(), marker_map=marker_map)
    return replace(trial, hand="RL", task="static")


def write_c3d(path, trial: MocapTrial, *, subject: str | None = None, unit: str = "mm") -> Path:
    """Write a :class:`MocapTrial`'s markers as a C3D file (residual -1 where a marker is missing).

    Used to turn UE-ADL CSV trials into the field's format (tests, examples).

    Parameters
    ----------
    path : str or Path
    trial : MocapTrial
        Markers in metres.
    subject : str, optional
        Label prefix (``"ADL001"`` -> ``ADL001:RSHO1``); default: none.
    unit : str
        ``POINT:UNITS`` to write (``mm``, ``cm`` or ``m``).

    Returns
    -------
    Path written.
    """
    path = Path(path)
    names = list(trial.markers)
    xyz = np.stack([trial.markers[n] for n in names]) / UNIT_SCALE[unit]  # (n_points, N, 3)
    missing = ~np.isfinite(xyz).all(axis=-1)
    points = np.ones((4, len(names), trial.n_frames))
    points[:3] = np.transpose(np.where(missing[..., None], 0.0, xyz), (2, 0, 1))
    residuals = np.where(missing, -1.0, 0.0)[None]
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [float(trial.rate_hz)]
    c3d["parameters"]["POINT"]["UNITS"]["value"] = [unit]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(f"{subject}:{n}" if subject else n for n in names)
    c3d["data"]["points"] = points
    c3d["data"]["meta_points"] = {"residuals": residuals,
                                  "camera_masks": np.zeros((7, len(names), trial.n_frames), dtype=bool)}
    c3d["header"]["points"]["first_frame"] = int(trial.frame[0]) - 1
    path.parent.mkdir(parents=True, exist_ok=True)
    # ezc3d writes to a path, not a file object: write beside it, then rename (never half-written).
    tmp = path.with_name(f".{path.stem}.tmp.c3d")  # ezc3d insists on the .c3d suffix
    try:
        c3d.write(str(tmp))
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
