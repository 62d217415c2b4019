"""A MetaMotion trial: ``session.json`` metadata and three sensor streams aligned on one clock.

A trial directory holds the three sensor CSVs (upper arm, forearm, back of hand; read by
:func:`drinklib.io.metamotion.read_metamotion_csv`) and a ``session.json``
(:class:`SessionMetadata`) that drinklib adds: segment lengths, the facing heading and the static
calibration pose, which the reconstruction needs and the CSVs lack. Every field of session.json
is type- and range-checked (:func:`read_session_metadata`); a bad one is a DataError naming the key.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from drinklib.conventions import SEGMENT_LENGTH_RANGE_M, SEGMENTS, STATIC_WINDOW_S
from drinklib.errors import DataError
from drinklib.fileio import atomic_write_text, existing_directory, find_files, read_json
from drinklib.io.metamotion import STREAMS, parse_metamotion_filename, read_metamotion_csv
from drinklib.io.names import check_name
from drinklib.orientation import slerp_resample

SESSION_MAX_BYTES = 1_000_000
"""Bytes; a larger ``session.json`` is refused unread (a symlink to an endless file, a damaged
export)."""

N_POSE = {seg: (0.0, 0.0, -1.0) for seg in SEGMENTS}
"""Default calibration pose ("n-pose"): arm hanging straight down beside the trunk, so every
segment points from proximal to distal along body -z."""

_SEGMENT_KEYWORDS = (
    ("upperarm", ("upper",)),
    ("forearm", ("fore", "lower")),
    ("hand", ("hand", "wrist")),
)


@dataclass(frozen=True)
class Calibration:
    """Static calibration window and the segment directions known to hold during it.

    Attributes
    ----------
    start_s, duration_s : float
        Window, seconds from the start of the aligned recording (``IMURecording.time_s``).
    segment_directions_body : dict
        segment -> unit 3-vector, proximal -> distal, in the body frame (x forward, y left, z up),
        during the window. Default :data:`N_POSE` (arm hanging straight down).
    pose : str
        Name of the pose, for people reading session.json.
    """

    start_s: float = 0.0
    duration_s: float = STATIC_WINDOW_S
    segment_directions_body: dict = field(default_factory=lambda: dict(N_POSE))
    pose: str = "n-pose"


@dataclass(frozen=True)
class SessionMetadata:
    """Contents of ``session.json`` beside the three CSVs of one trial.

    Attributes
    ----------
    participant, hand : str
        e.g. ``"P01"``, ``"R"`` / ``"L"`` (the instrumented arm).
    trial : int
    segment_lengths_m : dict
        segment -> length, m, keys :data:`drinklib.conventions.SEGMENTS`; ``hand`` is wrist ->
        hand node.
    calibration : Calibration
    facing_heading_deg : float
        World heading (MetaMotion convention, :mod:`drinklib.orientation`) of body +x, deg:
        ``R_world_body = Rz(facing_heading_deg)``.
    bottle_index : int
        Bottle grid index, -1 if unknown.
    synthetic : bool
        True for data drinklib generated (synthetic or virtual sensors), never for real recordings.
    sensor_segments : dict or None
        sensor name -> segment. None: the name rule of :func:`segment_for_sensor`.
    extra : dict
        Any other JSON keys (e.g. ``sensor_model``), kept as read and written back at the top level.
    """

    participant: str
    hand: str
    trial: int
    segment_lengths_m: dict
    calibration: Calibration = field(default_factory=Calibration)
    facing_heading_deg: float = 0.0
    bottle_index: int = -1
    synthetic: bool = False
    sensor_segments: dict | None = None
    extra: dict = field(default_factory=dict)


@dataclass(frozen=True)
class IMURecording:
    """Three sensor streams of one trial aligned on epoch and resampled to one uniform clock.

    Attributes
    ----------
    directory : Path
    time_s : ndarray, shape (M,)
        Seconds from the common start (the latest first sample of the three), uniform at rate_hz.
    orientation : dict
        segment -> ndarray (M, 4) ``(x, y, z, w)``, sensor -> world, slerp-resampled.
    rate_hz : float
    streams : dict
        segment -> :class:`SensorStream` as read.
    metadata : SessionMetadata
    start_epoch_s : float
        Unix time of ``time_s == 0``.
    warnings : tuple of str
        Warnings of the streams, prefixed with the sensor.
    """

    directory: Path
    time_s: np.ndarray
    orientation: dict
    rate_hz: float
    streams: dict
    metadata: SessionMetadata
    start_epoch_s: float = float("nan")
    warnings: tuple[str, ...] = ()


# --------------------------------------------------------------------------- session metadata


def segment_for_sensor(sensor: str, mapping: dict | None = None) -> str | None:
    """Segment a sensor is worn on.

    Parameters
    ----------
    sensor : str
        Sensor name from the file name.
    mapping : dict or None
        Explicit sensor -> segment mapping (``SessionMetadata.sensor_segments``); used when given.

    Returns
    -------
    str or None
        ``"upperarm"`` for names containing ``upper``, ``"forearm"`` for ``fore`` / ``lower``,
        ``"hand"`` for ``hand`` / ``wrist`` (case-insensitive, first rule that matches); None if
        none matches.
    """
    if mapping is not None:
        return mapping.get(sensor)
    low = sensor.lower()
    for segment, words in _SEGMENT_KEYWORDS:
        if any(w in low for w in words):
            return segment
    return None


_META_KEYS = (
    "participant",
    "hand",
    "trial",
    "segment_lengths_m",
    "calibration",
    "facing_heading_deg",
    "bottle_index",
    "synthetic",
    "sensor_segments",
)


def write_session_metadata(directory, meta: SessionMetadata) -> Path:
    """Write ``session.json`` into ``directory`` (atomically).

    ``meta.extra`` items are written as top-level keys beside the named fields.

    Returns
    -------
    Path of the written file.
    """
    d = asdict(meta)
    extra = d.pop("extra")
    clash = set(extra) & set(d)
    if clash:
        raise ValueError(f"extra keys {sorted(clash)} clash with SessionMetadata fields")
    d["calibration"]["segment_directions_body"] = {
        k: list(v) for k, v in d["calibration"]["segment_directions_body"].items()
    }
    d.update(extra)
    path = Path(directory) / "session.json"
    atomic_write_text(path, json.dumps(d, indent=2, sort_keys=False) + "\n")
    return path


def _json_type(value) -> str:
    return {
        dict: "an object",
        list: "a list",
        str: "a string",
        bool: "a boolean",
        type(None): "null",
    }.get(type(value), f"the number {value!r}")


def _number(path, key, value, lo=-math.inf, hi=math.inf) -> float:
    """A finite JSON number in [lo, hi] (booleans are not numbers)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DataError(path, f"{key} is {_json_type(value)}", column=key, expected="a number")
    if not lo <= value <= hi or not math.isfinite(
        float(value)
    ):  # bounds first: 10**400 has no float
        raise DataError(
            path,
            f"{key} is {value!r:.40}",
            column=key,
            expected=f"a finite number in [{lo:g}, {hi:g}]",
        )
    return float(value)


def _integer(path, key, value, lo: int, hi: int = 10**6) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        what = (
            f"{value!r:.40}"
            if isinstance(value, int) and not isinstance(value, bool)
            else _json_type(value)
        )
        raise DataError(path, f"{key} is {what}", column=key, expected=f"an integer in {lo}..{hi}")
    return int(value)


def _text(path, key, value, choices=None) -> str:
    if not isinstance(value, str) or not value.strip() or (choices and value not in choices):
        raise DataError(
            path,
            f"{key} is {_json_type(value) if not isinstance(value, str) else repr(value)}",
            column=key,
            expected=f"one of {list(choices)}" if choices else "a non-empty string",
        )
    return value


def _unit(v, path, where):
    if (
        not isinstance(v, list)
        or len(v) != 3
        or any(
            isinstance(x, bool) or not isinstance(x, (int, float)) or not abs(x) < 1e6 for x in v
        )
    ):
        raise DataError(
            path,
            f"{where} is {_json_type(v) if not isinstance(v, list) else v}",
            column=where,
            expected="a non-zero 3-vector [x, y, z]",
        )
    v = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(v)) or not np.linalg.norm(v) > 1e-9:
        raise DataError(
            path, f"{where} is {v.tolist()}", column=where, expected="a finite non-zero 3-vector"
        )
    return tuple(float(x) for x in v / np.linalg.norm(v))


def _segment_lengths(path, lengths) -> dict:
    if not isinstance(lengths, dict) or set(lengths) != set(SEGMENTS):
        raise DataError(
            path,
            "segment_lengths_m has keys "
            f"{sorted(lengths) if isinstance(lengths, dict) else lengths}",
            column="segment_lengths_m",
            expected=f"keys {list(SEGMENTS)}",
        )
    out = {}
    for seg in SEGMENTS:
        lo, hi = SEGMENT_LENGTH_RANGE_M[seg]
        v = lengths[seg]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
            raise DataError(
                path,
                f"length {v!r}",
                column=f"segment_lengths_m.{seg}",
                expected=f"a length in metres between {lo:g} and {hi:g}",
            )
        out[seg] = float(v)
    return out


def _calibration(path, cal) -> Calibration:
    if not isinstance(cal, dict):
        raise DataError(
            path,
            f"calibration is {_json_type(cal)}",
            column="calibration",
            expected="an object with start_s, duration_s, segment_directions_body, pose",
        )
    dirs = cal.get("segment_directions_body", {k: list(v) for k, v in N_POSE.items()})
    where = "calibration.segment_directions_body"
    if not isinstance(dirs, dict):
        raise DataError(
            path,
            f"{where} is {_json_type(dirs)}",
            column=where,
            expected=f"an object with a direction for each of {list(SEGMENTS)}",
        )
    missing = [s for s in SEGMENTS if s not in dirs]
    if missing:
        raise DataError(
            path,
            f"no direction for {missing}",
            column=where,
            expected=f"a direction for each of {list(SEGMENTS)}",
        )
    return Calibration(
        start_s=_number(path, "calibration.start_s", cal.get("start_s", 0.0), 0.0, 1e5),
        duration_s=_number(
            path, "calibration.duration_s", cal.get("duration_s", STATIC_WINDOW_S), 0.01, 60.0
        ),
        segment_directions_body={s: _unit(dirs[s], path, f"{where}.{s}") for s in SEGMENTS},
        pose=_text(path, "calibration.pose", cal.get("pose", "n-pose")),
    )


def _sensor_segments(path, mapping) -> dict | None:
    if mapping is None:
        return None
    if not isinstance(mapping, dict):
        raise DataError(
            path,
            f"sensor_segments is {_json_type(mapping)}",
            column="sensor_segments",
            expected="an object sensor name -> segment, or null",
        )
    for sensor, segment in mapping.items():
        _text(path, f"sensor_segments.{sensor}", segment, SEGMENTS)
    return dict(mapping)


def read_session_metadata(directory) -> SessionMetadata:
    """Read and check ``session.json`` in ``directory``.

    Raises
    ------
    DataError
        Missing or unreadable file, non-UTF-8 text, invalid JSON (its line), a missing key, a value
        of the wrong JSON type (e.g. ``trial: "abc"``, ``calibration`` as a list), a non-finite or
        implausible number (segment lengths outside
        :data:`drinklib.conventions.SEGMENT_LENGTH_RANGE_M` metres, a heading outside +-720 deg),
        a hand other than R / L, or a calibration direction that is not a non-zero 3-vector. The
        message names the key.
    """
    path = Path(directory) / "session.json"
    if not path.is_file():
        raise DataError(
            path,
            "no session.json",
            expected="session metadata written by "
            "drinklib.io.metamotion_session.write_session_metadata (segment lengths, facing, "
            "calibration)",
        )
    d = read_json(path, what="a session.json object", max_bytes=SESSION_MAX_BYTES)
    if not isinstance(d, dict):
        raise DataError(path, "not a JSON object", expected="a JSON object")
    for key in ("participant", "hand", "trial", "segment_lengths_m"):
        if key not in d:
            raise DataError(
                path, f"missing key {key!r}", column=key, expected="all SessionMetadata fields"
            )
    synthetic = d.get("synthetic", False)
    if not isinstance(synthetic, bool):
        raise DataError(
            path,
            f"synthetic is {_json_type(synthetic)}",
            column="synthetic",
            expected="true or false",
        )
    return SessionMetadata(
        participant=check_name(
            path, _text(path, "participant", d["participant"]), column="participant"
        ),
        hand=_text(path, "hand", d["hand"], ("R", "L")),
        trial=_integer(path, "trial", d["trial"], 0),
        segment_lengths_m=_segment_lengths(path, d["segment_lengths_m"]),
        calibration=_calibration(path, d.get("calibration", {})),
        facing_heading_deg=_number(
            path, "facing_heading_deg", d.get("facing_heading_deg", 0.0), -720.0, 720.0
        ),
        bottle_index=_integer(path, "bottle_index", d.get("bottle_index", -1), -1),
        synthetic=synthetic,
        sensor_segments=_sensor_segments(path, d.get("sensor_segments")),
        extra={k: v for k, v in d.items() if k not in _META_KEYS},
    )


# --------------------------------------------------------------------------- sessions


def find_imu_sessions(root) -> list[Path]:
    """Every MetaMotion trial directory under ``root`` (``root`` included), sorted.

    A trial directory holds a ``session.json`` or at least one file named like a MetaMotion
    export; the reader then decides whether it is complete, so incomplete trials get reported
    rather than skipped.

    Raises
    ------
    DataError
        ``root`` is not a directory.
    """
    root = existing_directory(root, "a directory of MetaMotion trial directories")
    found = {p.parent for p in find_files(root, "session.json")}
    found |= {
        p.parent for p in find_files(root, "*.csv") if parse_metamotion_filename(p) is not None
    }
    return sorted(found)


def read_imu_session(
    directory, rate_hz: float = 100.0, *, max_gap_s: float = 0.1, min_overlap: float = 0.8
) -> IMURecording:
    """Read one trial directory: three sensor streams aligned on epoch + session.json.

    Each segment's Euler export is used (its quaternion export when there is no Euler one).
    The three sensors start at different epochs and their clocks drift, so they are aligned on
    epoch (never on row index): the common clock runs from the latest first sample to the
    earliest last sample at ``rate_hz`` and each stream is slerp-resampled onto it.

    Parameters
    ----------
    directory : str or Path
    rate_hz : float
        Rate of the common clock, Hz.
    max_gap_s : float
        Passed to :func:`read_metamotion_csv`.
    min_overlap : float
        The three streams must overlap for at least this fraction of the longest one.

    Returns
    -------
    IMURecording

    Raises
    ------
    DataError
        Not a directory, no CSVs, no session.json, a missing or doubled sensor, a sensor whose name
        gives no segment, any bad file, or an overlap shorter than ``min_overlap`` (names the
        shortest sensor).
    """
    directory = existing_directory(directory, "a trial directory of MetaMotion CSVs")
    if isinstance(rate_hz, bool) or not 1.0 <= rate_hz <= 1000.0:
        raise ValueError(f"rate_hz = {rate_hz!r}; expected a common clock of 1..1000 Hz")
    csvs = sorted(directory.glob("*.csv"))
    if not csvs:
        raise DataError(
            directory,
            "no CSV files",
            expected="three MetaMotion exports (upper arm, forearm, hand)",
        )
    meta = read_session_metadata(directory)
    chosen = _segment_files(directory, csvs, meta)
    streams = {s: read_metamotion_csv(chosen[s], max_gap_s=max_gap_s) for s in SEGMENTS}

    start = max(st.epoch_s[0] for st in streams.values())
    stop = min(st.epoch_s[-1] for st in streams.values())
    durations = {s: st.epoch_s[-1] - st.epoch_s[0] for s, st in streams.items()}
    longest = max(durations.values())
    if stop - start < min_overlap * longest:
        short = min(durations, key=durations.get)
        raise DataError(
            streams[short].path,
            f"the three sensors overlap for {max(stop - start, 0):.2f} s, "
            f"{100 * max(stop - start, 0) / longest:.0f}% of the longest ({longest:.2f} s); this "
            f"sensor lasts {durations[short]:.2f} s",
            sensor=streams[short].sensor,
            expected=f"an overlap of at least {100 * min_overlap:.0f}% of the longest stream",
        )
    n = int(np.floor((stop - start) * rate_hz + 1e-9)) + 1
    t = np.arange(n) / rate_hz
    orientation = {
        s: slerp_resample(st.epoch_s - start, st.orientation, t) for s, st in streams.items()
    }
    warn = tuple(f"{st.sensor}: {w}" for st in streams.values() for w in st.warnings)
    return IMURecording(
        directory=directory,
        time_s=t,
        orientation=orientation,
        rate_hz=float(rate_hz),
        streams=streams,
        metadata=meta,
        start_epoch_s=float(start),
        warnings=warn,
    )


def _segment_files(directory: Path, csvs: list[Path], meta: SessionMetadata) -> dict[str, Path]:
    """Segment -> the export to read (Euler Angles, else Quaternion) among ``csvs``; DataError for a
    sensor with no segment, two exports of one kind for a segment, or a segment without one."""
    chosen: dict[str, Path] = {}
    chosen_kind: dict[str, str] = {}
    for p in csvs:
        parts = parse_metamotion_filename(p)
        stream = STREAMS.get(parts["stream"]) if parts else None
        if parts is None or stream is None:
            continue
        segment = segment_for_sensor(parts["name"], meta.sensor_segments)
        if segment is None:
            raise DataError(
                p,
                "cannot tell which segment this sensor is on",
                sensor=parts["name"],
                expected="a name containing upper / fore|lower / hand|wrist, or a "
                "sensor_segments entry in session.json",
            )
        if segment in chosen:
            if chosen_kind[segment] == stream:
                raise DataError(
                    p,
                    f"a second {parts['stream']} file for segment {segment!r} "
                    f"(first: {chosen[segment].name})",
                    sensor=parts["name"],
                    expected="one file per segment and stream",
                )
            if stream == "quaternion":
                continue
        chosen[segment], chosen_kind[segment] = p, stream
    missing = [s for s in SEGMENTS if s not in chosen]
    if missing:
        found = ", ".join(f"{s}={chosen[s].name}" for s in chosen) or "none"
        raise DataError(
            directory,
            f"no Euler Angles or Quaternion export for segment(s) {missing} (found: {found})",
            sensor=missing[0],
            expected="one export per segment in " + ", ".join(SEGMENTS),
        )
    return chosen


def rotation_world_body(meta: SessionMetadata) -> Rotation:
    """``R_world_body = Rz(facing_heading_deg)`` (MetaMotion heading convention)."""
    return Rotation.from_euler("z", float(meta.facing_heading_deg), degrees=True)
