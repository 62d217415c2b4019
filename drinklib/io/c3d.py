"""C3D marker files (Vicon Nexus, Qualisys, OptiTrack, Motion Analysis) -> :class:`MocapTrial`.

C3D is the biomechanics field's binary standard for marker trajectories.  :func:`read_c3d` reads one
with ``ezc3d`` (MIT) and returns the same :class:`~drinklib.io.mocap_trial.MocapTrial` the UE-ADL
CSV reader does, so reconstruction, segmentation and the report are shared:

* marker labels with or without a ``Subject:`` prefix (``ADL001:RSHO1`` or ``RSHO1``; the
  prefix is dropped), from ``POINT:LABELS`` (and ``LABELS2``, ... past 255 markers);
* units from ``POINT:UNITS`` (``mm``, ``cm`` or ``m``), returned in metres;
* rate from ``POINT:RATE``, Hz; frame numbers from the header's first frame (1-based as Vicon
  numbers them);
* a point with a negative residual (the C3D convention for "not reconstructed": occluded or
  invalid) or a NaN coordinate is a gap (NaN); short gaps of the markers the reconstruction
  needs are filled as in the CSV path (:func:`drinklib.io.mocap_trial.fill_required_gaps`);
* refused, naming the marker and frame: an infinite coordinate or one farther than
  :data:`drinklib.io.mocap_trial.MAX_COORDINATE_M` from the origin after unit conversion, of a
  marker drinklib reads (other points, e.g. modelled angles or forces, are passed through as read);
  refused too: a header frame count that disagrees with the frames the data hold (a file cut short).

Trial names follow the UE-ADL scheme (``ADL003DR2.c3d``, ``ADL003CL1.c3d``,
``ADL003_static.c3d``); other names need ``participant=``, ``hand=``, ``trial=``.

Another lab's marker set
------------------------
drinklib needs, per arm side ``R``/``L``, four 4-marker clusters (``SHO1..4`` acromion, ``UAR1..4``
upper arm, ``LAR1..4`` forearm, ``HAN1..4`` back of the hand), plus the other side's ``SHO`` cluster
and ``STRN`` (:func:`drinklib.io.mocap_trial.required_markers`), and for the anatomical check the
static trial's ``LEP``/``MEP`` epicondyles and ``SPR``/``SPU`` styloids.  A JSON file maps
drinklib's names onto the lab's labels (:func:`read_marker_map`; ``--markers MAP.json``)::

    {"markers": {"RSHO1": "R_ACR_A", "RSHO2": "R_ACR_B", "RUAR1": "RUPA1", "STRN": "CLAV"}}

Names not listed are looked up under their own name; a listed name only under its label (a label
missing from the file is not replaced by a marker of the drinklib name: a required one is refused,
naming the mapping). Labels are stripped; one label may serve one drinklib marker only.  Any four
markers rigid with a segment serve as its cluster (a technical cluster or, with care, anatomical
markers on bony landmarks); the order of the four does not matter.  ``docs/c3d.md`` walks through
it.
"""

from __future__ import annotations

import os
import struct
from dataclasses import replace
from pathlib import Path

import ezc3d
import numpy as np

from drinklib.errors import DataError
from drinklib.fileio import read_json
from drinklib.io.mocap_trial import (
    CLUSTER_SIZE,
    CLUSTERS,
    MAX_GAP_S,
    MocapTrial,
    check_marker_positions,
    check_rate,
    fill_required_gaps,
    required_markers,
)
from drinklib.io.ue_adl import static_trial_participant, trial_identity

UNIT_SCALE = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
"""``POINT:UNITS`` -> metres per unit."""

ANATOMICAL = ("LEP", "MEP", "SPR", "SPU")


def known_marker_names() -> tuple[str, ...]:
    """Every marker name drinklib reads (both sides): clusters, sternum, anatomical landmarks."""
    names = [f"{side}{c}{i}" for side in "RL" for c in CLUSTERS for i in range(1, CLUSTER_SIZE + 1)]
    names += [f"{side}{m}" for side in "RL" for m in ANATOMICAL]
    return tuple(names + ["STRN"])


MAP_MAX_BYTES = 1_000_000
"""Bytes; a larger marker-mapping JSON is refused unread."""
_MAP_FORMAT = '{"markers": {"RSHO1": "label", ...}}'


def read_marker_map(path) -> dict[str, str]:
    """Read a marker-mapping JSON file: drinklib marker name -> the lab's label.

    Format: ``{"markers": {"RSHO1": "their label", ...}}`` (module docstring). Read through
    :func:`drinklib.fileio.read_json` (size and nesting limits).

    Returns
    -------
    dict[str, str]
        Labels stripped of surrounding white space.

    Raises
    ------
    DataError
        Not readable JSON, too large or too deep, no ``markers`` object, a drinklib name drinklib
        does not know, a label that is not a non-empty string, or two names mapped to one label
        (after stripping; names the key).
    """
    path = Path(path)
    doc = read_json(
        path, what=f"a marker-mapping JSON object {_MAP_FORMAT}", max_bytes=MAP_MAX_BYTES
    )
    markers = doc.get("markers") if isinstance(doc, dict) else None
    if not isinstance(markers, dict):
        raise DataError(path, "no 'markers' object", column="markers", expected=_MAP_FORMAT)
    known = set(known_marker_names())
    seen: dict[str, str] = {}
    for name, label in markers.items():
        if name not in known:
            raise DataError(
                path,
                f"unknown drinklib marker {name!r}",
                column=f"markers.{name}",
                expected="a name like RSHO1..4, RUAR1..4, RLAR1..4, RHAN1..4, L..., STRN, RLEP",
            )
        if not isinstance(label, str) or not label.strip():
            raise DataError(
                path, f"label {label!r}", column=f"markers.{name}", expected="a non-empty string"
            )
        if label.strip() in seen:
            raise DataError(
                path,
                f"label {label.strip()!r} used for {seen[label.strip()]} and {name}",
                column=f"markers.{name}",
                expected="one drinklib marker per label",
            )
        seen[label.strip()] = name
    return {name: label.strip() for name, label in markers.items()}


def _parameter(c3d, path: Path, group: str, name: str):
    try:
        return c3d["parameters"][group][name]["value"]
    except KeyError:
        raise DataError(
            path,
            "parameter missing",
            column=f"{group}:{name}",
            expected=f"a C3D file with {group}:{name}",
        ) from None


def read_c3d(
    path,
    *,
    participant: str | None = None,
    hand: str | None = None,
    trial: int | None = None,
    required: tuple[str, ...] | None = None,
    max_gap_s: float = MAX_GAP_S,
    marker_map: dict[str, str] | None = None,
) -> MocapTrial:
    """Read a C3D file's marker trajectories (conventions in the module docstring).

    Parameters
    ----------
    path : str or Path
        The ``.c3d`` file.
    participant, hand, trial : optional
        Trial identity; from a UE-ADL style name unless given (explicit values win).
    required : tuple of str, optional
        drinklib marker names that must be present and complete after gap filling; default
        :func:`drinklib.io.mocap_trial.required_markers` of the hand.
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
        Unreadable file, missing ``POINT`` parameters, an unknown unit, a rate outside
        :data:`drinklib.io.mocap_trial.RATE_RANGE_HZ`, no frames, a header frame count that
        disagrees with the data (a file cut short), a label present twice, an infinite or
        implausibly far position of a marker drinklib reads, a mapped label missing from the file
        or one label serving two drinklib markers, a missing required marker or a gap longer than
        ``max_gap_s``.
    """
    path = Path(path)
    participant, hand, trial, task = trial_identity(path, participant, hand, trial, suffix=".c3d")
    c3d = _open_c3d(path)
    labels = _point_labels(c3d, path)
    unit, rate_hz = _point_unit_and_rate(c3d, path)
    xyz = _point_positions(c3d, path, labels, unit)
    by_label = _by_label(path, labels, xyz)
    required = required_markers(hand) if required is None else tuple(required)
    markers = _resolve_markers(path, by_label, marker_map or {}, required)
    first = int(c3d["header"]["points"]["first_frame"]) + 1
    frame = np.arange(first, first + xyz.shape[1])
    known = [name for name in known_marker_names() if name in markers]
    check_marker_positions(
        path,
        np.concatenate([markers[n] for n in known], axis=1) if known else np.zeros((len(frame), 0)),
        known,
        frame,
        unit_hint=f"POINT:UNITS says {unit!r}: values in another unit?",
    )
    filled = fill_required_gaps(path, markers, frame, rate_hz, required, max_gap_s)
    return MocapTrial(
        path=path,
        participant=participant,
        hand=hand,
        trial=int(trial),
        rate_hz=rate_hz,
        frame=frame,
        markers=markers,
        filled=filled,
        task=task,
    )


def _by_label(path: Path, labels: list[str], xyz: np.ndarray) -> dict[str, np.ndarray]:
    """Label without the ``Subject:`` prefix -> (N, 3) positions; empty labels are skipped, a
    label present twice is a DataError."""
    by_label: dict[str, np.ndarray] = {}
    for k, label in enumerate(labels):
        name = str(label).split(":")[-1].strip()
        if not name:
            continue
        if name in by_label:
            raise DataError(
                path,
                f"marker label {name!r} twice",
                column="POINT:LABELS",
                expected="unique marker labels (after the Subject: prefix)",
            )
        by_label[name] = xyz[k]
    return by_label


def _open_c3d(path: Path):
    """The file parsed by ezc3d, its data frames checked against the header's frame count."""
    if not path.is_file():
        raise DataError(path, "no such file", expected="a C3D file")
    _check_parameter_section(path)
    try:
        c3d = ezc3d.c3d(str(path))
    except Exception as exc:  # ezc3d raises RuntimeError / IOError / ValueError for damaged files
        raise DataError(path, f"cannot read as C3D ({exc})", expected="a C3D file") from exc
    points = c3d["data"]["points"]
    n_frames = points.shape[2] if points.ndim == 3 else 0
    if n_frames == 0:
        raise DataError(path, "no frames", expected="marker trajectories")
    declared = _header_frame_count(path)
    # The header's 16-bit last frame cannot count past 65535 frames: longer files are not compared.
    if declared is not None and declared < 65535 and declared != n_frames:
        raise DataError(
            path,
            f"the header declares {declared} frames, the data hold {n_frames}",
            column="header first/last frame",
            expected="as many frames as the header declares "
            "(a file cut short or a damaged header?)",
        )
    return c3d


def _check_parameter_section(path: Path) -> None:
    """Refuse a parameter section whose records do not fit where their own offsets say they end.

    Walks the records (C3D spec: name length, group id, name, offset to the next record, then for a
    parameter its type, dimensions, data and description) without reading their values: a damaged
    length there made ezc3d allocate gigabytes before failing."""
    try:
        with open(path, "rb") as f:
            first = f.read(1)
            if not first or first[0] < 2:
                return  # ezc3d names a header it cannot read
            f.seek((first[0] - 1) * 512)
            block = f.read(4)
            if len(block) < 4:
                return
            section = f.read(max(block[2] * 512 - 4, 0))
    except OSError:
        return
    order = ">" if block[3] == 86 else "<"
    pos = 0
    while pos + 4 <= len(section):
        name_len, group = struct.unpack("bb", section[pos : pos + 2])
        if name_len == 0:
            return
        name = section[pos + 2 : pos + 2 + abs(name_len)].decode("latin-1")
        offset_at = pos + 2 + abs(name_len)
        if offset_at + 2 > len(section):
            break
        (step,) = struct.unpack(f"{order}h", section[offset_at : offset_at + 2])
        body = section[offset_at + 2 :]
        need = _record_length(body, parameter=group > 0)
        if (
            need is None
            or step < 0
            or (step > 0 and need > step - 2)
            or (step == 0 and need > len(body))
        ):
            raise DataError(
                path,
                f"parameter record {name!r} does not fit its section",
                column="parameters",
                expected="an undamaged C3D parameter section",
            )
        if step == 0:
            return
        pos = offset_at + step
    if pos < len(section):
        raise DataError(
            path,
            "parameter section ends inside a record",
            column="parameters",
            expected="an undamaged C3D parameter section",
        )


def _record_length(body: bytes, parameter: bool) -> int | None:
    """Bytes a parameter (or group) record takes after its offset field; None when cut short."""
    k = 0
    if parameter:
        if len(body) < 2:
            return None
        size, n_dims = abs(struct.unpack("b", body[:1])[0]), body[1]
        dims = body[2 : 2 + n_dims]
        if len(dims) < n_dims:
            return None
        for d in dims:
            size *= d
        k = 2 + n_dims + size
    if k >= len(body):
        return None
    return k + 1 + body[k]


def _header_frame_count(path: Path) -> int | None:
    """``last - first + 1`` from the raw 512-byte C3D header (words 4 and 5, in the processor's
    byte order: big-endian for MIPS files); None when the header cannot be read. ezc3d itself
    silently shortens its frame count to the frames a cut file still holds."""
    try:
        with open(path, "rb") as f:
            head = f.read(512)
            if len(head) < 512 or head[1] != 0x50 or head[0] < 2:
                return None
            f.seek((head[0] - 1) * 512 + 3)
            processor = f.read(1)
    except OSError:
        return None
    order = ">" if processor == bytes([86]) else "<"
    first, last = struct.unpack(f"{order}HH", head[6:10])
    return last - first + 1


def _point_labels(c3d, path: Path) -> list[str]:
    """``POINT:LABELS`` then ``LABELS2``, ``LABELS3``, ... (files with more than 255 points)."""
    point = c3d["parameters"].get("POINT", {})
    labels = list(_parameter(c3d, path, "POINT", "LABELS"))
    for k in range(2, 100):
        more = point.get(f"LABELS{k}")
        if more is None:
            break
        labels += list(more["value"])
    return labels


def _point_unit_and_rate(c3d, path: Path) -> tuple[str, float]:
    """``POINT:UNITS`` (one of :data:`UNIT_SCALE`) and ``POINT:RATE`` (Hz, checked)."""
    units = _parameter(c3d, path, "POINT", "UNITS")
    unit = str(units[0]).strip().lower() if len(units) else ""
    if unit not in UNIT_SCALE:
        raise DataError(
            path, f"unit {unit!r}", column="POINT:UNITS", expected=" or ".join(UNIT_SCALE)
        )
    rate = _parameter(c3d, path, "POINT", "RATE")
    rate_hz = float(rate[0]) if len(rate) else float("nan")
    return unit, check_rate(path, rate_hz, f"{rate_hz:g}", column="POINT:RATE")


def _point_positions(c3d, path: Path, labels: list[str], unit: str) -> np.ndarray:
    """(n_points, N, 3) positions, metres; NaN where the residual is negative (not reconstructed)
    or a coordinate is NaN: both are gaps. An infinite coordinate stays (refused later)."""
    points = np.asarray(c3d["data"]["points"], dtype=float)  # (4, n_points, n_frames)
    if points.shape[1] < len(labels):
        raise DataError(
            path,
            f"{points.shape[1]} points for {len(labels)} labels",
            column="POINT:LABELS",
            expected="one label per point",
        )
    residuals = np.asarray(c3d["data"]["meta_points"]["residuals"], dtype=float)[0]
    with np.errstate(over="ignore", invalid="ignore"):
        xyz = np.transpose(points[:3], (1, 2, 0)) * UNIT_SCALE[unit]  # (n_points, n_frames, 3)
    gap = (residuals < 0) | np.isnan(xyz).any(axis=-1)
    xyz[gap] = np.nan
    return xyz


def _resolve_markers(
    path: Path,
    by_label: dict[str, np.ndarray],
    marker_map: dict[str, str],
    required: tuple[str, ...],
) -> dict[str, np.ndarray]:
    """File label -> positions, plus every drinklib name of ``marker_map`` under its mapped label.

    A mapped name is looked up under its label only (never under its own name); every drinklib
    marker drinklib reads must come from a label of its own. Raises DataError for a required
    marker that is absent (naming the mapping), or a label serving two drinklib names.
    """
    markers = dict(by_label)
    for name in marker_map:
        markers.pop(name, None)  # a mapped name never falls back to a label of the same name
    source: dict[str, str] = {}
    for name in known_marker_names():
        label = marker_map.get(name, name)
        if label not in by_label:
            continue
        if label in source:
            raise DataError(
                path,
                f"label {label!r} serves both {source[label]} and {name}",
                column="POINT:LABELS",
                marker=name,
                expected="one file label per drinklib marker (check the --markers map)",
            )
        source[label] = name
        markers[name] = by_label[label]
    missing = next((name for name in required if name not in markers), None)
    if missing is not None:
        mapped = marker_map.get(missing)
        raise DataError(
            path,
            "required marker not in the file",
            marker=missing if mapped is None else f"{missing} (mapped to {mapped!r})",
            column="POINT:LABELS",
            expected=f"all of {', '.join(required)} "
            "(or a --markers mapping onto the file's labels)",
        )
    return markers


def read_c3d_static(
    path, participant: str | None = None, *, marker_map: dict[str, str] | None = None
) -> MocapTrial:
    """A static calibration trial in C3D (``ADLxxx_static.c3d``): every marker as recorded.

    Returns
    -------
    MocapTrial
        ``task="static"``, ``hand="RL"``, ``trial=0``; metres, lab frame, NaN gaps.
    """
    path = Path(path)
    participant = participant or static_trial_participant(path)
    if participant is None:
        raise DataError(
            path,
            "cannot tell the participant from the file name",
            expected="a name like ADL003_static.c3d, or participant= passed",
        )
    trial = read_c3d(
        path, participant=participant, hand="R", trial=0, required=(), marker_map=marker_map
    )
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
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(
        f"{subject}:{n}" if subject else n for n in names
    )
    c3d["data"]["points"] = points
    c3d["data"]["meta_points"] = {
        "residuals": residuals,
        "camera_masks": np.zeros((7, len(names), trial.n_frames), dtype=bool),
    }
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
