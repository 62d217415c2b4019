"""MbientLab MetaMotion CSV exports: the reader of one sensor stream (file names and the writer:
:mod:`drinklib.io.metamotion_export`, re-exported here).

One CSV per sensor stream, as the MetaBase / MetaWear apps export them, named
``<name>_MetaWear_<local ISO time>_<MAC>_Euler Angles_100.000Hz_1.7.3.csv``. Columns start with
the time triple ``epoch (ms)`` (``epoc (ms)`` in older iOS builds), a zone-stamped local time
(``time (-13:00)`` or ``timestamp (+01:00)``, values like ``2019-01-15T10.40.05.123``) and
``elapsed (s)``; then ``pitch (deg), roll (deg), yaw (deg), heading (deg)`` for Euler streams
(the apps write yaw = heading) or ``w (number), x (number), y (number), z (number)`` for
quaternion streams. Angle conventions: :mod:`drinklib.orientation`.

The three streams of a trial, its ``session.json`` and their alignment on one clock live in
:mod:`drinklib.io.metamotion_session`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np

from drinklib.errors import DataError
from drinklib.io.metamotion_export import (
    ELAPSED_COLUMN,
    EPOCH_COLUMNS,
    EULER_COLUMNS,
    QUAT_COLUMNS,
    TIME_FMT,
)
from drinklib.io.metamotion_export import STREAMS as STREAMS
from drinklib.io.metamotion_export import VARIANTS as VARIANTS
from drinklib.io.metamotion_export import metamotion_filename as metamotion_filename
from drinklib.io.metamotion_export import parse_metamotion_filename as parse_metamotion_filename
from drinklib.io.metamotion_export import write_metamotion_euler_csv as write_metamotion_euler_csv
from drinklib.io.metamotion_export import (
    write_metamotion_quaternion_csv as write_metamotion_quaternion_csv,
)
from drinklib.orientation import (
    euler_deg_to_quat,
    quat_continuous,
    quat_to_euler_deg,
    slerp_resample,
)
from drinklib.signals import find_gaps

_TIME_COL = re.compile(r"^(time|timestamp) \(([+-])(\d\d):(\d\d)\)$")


@dataclass(frozen=True)
class SensorStream:
    """One MetaMotion orientation stream.

    Attributes
    ----------
    path : Path
    sensor : str
        The ``<name>`` part of the file name, e.g. ``"upperarm"``.
    kind : str
        ``"euler"`` or ``"quaternion"``.
    epoch_s : ndarray, shape (N,)
        Unix time, seconds, strictly increasing.
    orientation : ndarray, shape (N, 4)
        ``(x, y, z, w)``, sensor -> world (earth) frame, sign-continuous, short gaps filled.
    euler_deg : ndarray, shape (N, 3) or None
        ``[pitch, roll, heading]`` deg as logged (filled rows recomputed); None for quaternions.
    warnings : tuple of str
        What the reader repaired (filled gaps, a rebuilt epoch column).
    """

    path: Path
    sensor: str
    kind: str
    epoch_s: np.ndarray
    orientation: np.ndarray
    euler_deg: np.ndarray | None
    warnings: tuple[str, ...] = ()


# --------------------------------------------------------------------------- reader

EPOCH_RANGE_S = (946684800.0, 4102444800.0)
"""Plausible Unix times of a recording, s (2000-01-01 .. 2100-01-01 UTC): the apps stamp the phone's
clock; anything else is a damaged cell, and bounding it keeps the clock arithmetic finite."""

_EULER_LIMITS = {
    "pitch (deg)": (-180.0, 180.0),
    "roll (deg)": (-90.0, 90.0),
    "heading (deg)": (0.0, 360.0),
}


@dataclass(frozen=True)
class _Header:
    """Where the columns of one export are (header row parsed)."""

    names: list
    col: dict
    epoch_name: str
    time_name: str | None
    kind: str
    angle_names: tuple


@dataclass(frozen=True)
class _Rows:
    """The cells of the data rows: text of the epoch / local time columns, numbers of the rest."""

    epoch_txt: list
    epoch_ms: np.ndarray  # (N,) as written
    elapsed: np.ndarray  # (N,) s
    times_txt: list
    angles: np.ndarray  # (N, 3) deg or (N, 4) w, x, y, z; NaN = empty cell


def _parse_float(text, path, row, column, allow_empty):
    t = text.strip()
    if t == "" or t.lower() == "nan":
        if allow_empty:
            return np.nan
        raise DataError(path, "empty value", row=row, column=column, expected="a number")
    try:
        value = float(t)
    except ValueError:
        raise DataError(
            path, f"{t!r} is not a number", row=row, column=column, expected="a number"
        ) from None
    if not np.isfinite(value):
        raise DataError(
            path, f"{t!r} is not finite", row=row, column=column, expected="a finite number"
        )
    return value


def _read_lines(path: Path) -> list[str]:
    """The file's non-blank-terminated lines; unreadable, binary or non-UTF-8 -> DataError."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise DataError(
            path, f"cannot read file ({exc.strerror})", expected="a MetaMotion CSV"
        ) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise DataError(
            path,
            f"byte 0x{raw[exc.start]:02x} is not UTF-8 text (binary file or another encoding?)",
            row=line,
            expected="a UTF-8 MetaMotion CSV",
        ) from None
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise DataError(
            path, "NUL byte (binary file?)", row=line, expected="a UTF-8 MetaMotion CSV"
        )
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise DataError(path, "empty file", expected="a MetaMotion CSV header and rows")
    return lines


def _parse_header(path: Path, header_line: str) -> _Header:
    """Find the epoch, elapsed, local-time and angle columns; decide Euler or quaternion."""
    header = [c.strip() for c in header_line.split(",")]
    while header and header[-1] == "":
        header.pop()
    col = {name: i for i, name in enumerate(header)}
    found = ", ".join(repr(h) for h in header)

    epoch_name = next((n for n in EPOCH_COLUMNS if n in col), None)
    if epoch_name is None:
        raise DataError(
            path,
            f"no epoch column (header: {found})",
            row=1,
            column="epoch (ms)",
            expected="'epoch (ms)' or 'epoc (ms)'",
        )
    if ELAPSED_COLUMN not in col:
        raise DataError(
            path,
            f"no elapsed column (header: {found})",
            row=1,
            column=ELAPSED_COLUMN,
            expected="'elapsed (s)'",
        )
    time_name = next((n for n in header if _TIME_COL.match(n)), None)

    parsed = parse_metamotion_filename(path)
    wants_quat = parsed is not None and parsed["stream"] == "Quaternion"
    if not wants_quat and all(c in col for c in ("pitch (deg)", "roll (deg)", "heading (deg)")):
        kind, angle_names = "euler", ("pitch (deg)", "roll (deg)", "heading (deg)")
    elif all(c in col for c in QUAT_COLUMNS):
        kind, angle_names = "quaternion", QUAT_COLUMNS
    else:
        wanted = (
            QUAT_COLUMNS if wants_quat or any(c in col for c in QUAT_COLUMNS) else EULER_COLUMNS
        )
        missing = [c for c in wanted if c not in col and c != "yaw (deg)"]
        rad = [h for h in header if h.endswith("(rad)")]
        problem = f"missing column(s) {', '.join(repr(m) for m in missing)} (header: {found})"
        if rad:
            problem += "; the angles are in radians"
        raise DataError(
            path,
            problem,
            row=1,
            column=missing[0],
            expected="Euler columns 'pitch (deg)', 'roll (deg)', 'heading (deg)' or "
            "quaternion columns 'w (number)' .. 'z (number)'",
        )
    return _Header(
        names=header,
        col=col,
        epoch_name=epoch_name,
        time_name=time_name,
        kind=kind,
        angle_names=angle_names,
    )


def _parse_rows(path: Path, lines: list[str], h: _Header) -> _Rows:
    """Split every data row into the header's fields and parse the numbers (row, column named)."""
    ncol = len(h.names)
    n = len(lines) - 1
    if n < 2:
        raise DataError(path, f"only {n} data row(s)", row=n + 1, expected="at least 2 samples")
    epoch_txt, times_txt = [], []
    elapsed = np.empty(n)
    angles = np.empty((n, len(h.angle_names)))
    for k, line in enumerate(lines[1:]):
        row = k + 2
        cells = line.split(",")
        while len(cells) > ncol and cells[-1].strip() == "":
            cells.pop()
        if len(cells) != ncol:
            where = "the last row (truncated file?)" if k == n - 1 else "row"
            raise DataError(
                path,
                f"{len(cells)} fields in {where}",
                row=row,
                expected=f"{ncol} fields as in the header",
            )
        epoch_txt.append(cells[h.col[h.epoch_name]].strip())
        elapsed[k] = _parse_float(cells[h.col[ELAPSED_COLUMN]], path, row, ELAPSED_COLUMN, False)
        if h.time_name is not None:
            times_txt.append(cells[h.col[h.time_name]].strip())
        for j, name in enumerate(h.angle_names):
            angles[k, j] = _parse_float(cells[h.col[name]], path, row, name, True)
    epoch_ms = np.array(
        [_parse_float(t, path, k + 2, h.epoch_name, False) for k, t in enumerate(epoch_txt)]
    )
    lo, hi = EPOCH_RANGE_S
    bad = np.flatnonzero((epoch_ms < lo * 1e3) | (epoch_ms > hi * 1e3))
    if len(bad):
        raise DataError(
            path,
            f"epoch {epoch_txt[bad[0]]} ms is not a date between 2000 and 2100",
            row=int(bad[0]) + 2,
            column=h.epoch_name,
            expected="Unix time in milliseconds",
        )
    return _Rows(
        epoch_txt=epoch_txt, epoch_ms=epoch_ms, elapsed=elapsed, times_txt=times_txt, angles=angles
    )


def _local_start_s(time_name: str, first_text: str) -> float | None:
    """Unix time of the first local-time cell (zone from the header), None if it does not parse."""
    m = _TIME_COL.match(time_name)
    offset = timedelta(hours=int(m.group(3)), minutes=int(m.group(4)))
    if m.group(2) == "-":
        offset = -offset
    try:
        return datetime.strptime(first_text, TIME_FMT).replace(tzinfo=timezone(offset)).timestamp()
    except ValueError:
        return None


def _time_column(path: Path, h: _Header, r: _Rows, warnings: list) -> np.ndarray:
    """(N,) Unix time, s, strictly increasing: the epoch column, or (spreadsheet re-save) the
    epoch rebuilt from the first local time (or first epoch) + ``elapsed (s)``."""
    epoch_bad = np.flatnonzero(np.diff(r.epoch_ms) <= 0)
    elapsed_bad = np.flatnonzero(np.diff(r.elapsed) <= 0)
    scientific = any("e" in t.lower() for t in r.epoch_txt)
    if scientific or (len(epoch_bad) and not len(elapsed_bad)):
        if len(elapsed_bad):
            k = int(elapsed_bad[0]) + 1
            raise DataError(
                path,
                f"elapsed time {r.elapsed[k]} s does not increase",
                row=k + 2,
                column=ELAPSED_COLUMN,
                expected="strictly increasing timestamps",
            )
        start_s, source = r.epoch_ms[0] / 1000.0, f"the first '{h.epoch_name}' value"
        if h.time_name is not None:
            local = _local_start_s(h.time_name, r.times_txt[0])
            # The time text only rescues the epoch if it agrees with the rounded epoch.
            if local is not None and abs(local - start_s) < max(1.0, 1e-5 * start_s):
                start_s, source = local, f"the first '{h.time_name}' value"
        warnings.append(
            f"'{h.epoch_name}' lost precision (spreadsheet re-save?); epoch rebuilt from "
            f"{source} + '{ELAPSED_COLUMN}'"
        )
        return start_s + (r.elapsed - r.elapsed[0])
    if len(epoch_bad):
        k = int(epoch_bad[0]) + 1
        what = "repeats" if r.epoch_ms[k] == r.epoch_ms[k - 1] else "goes back"
        raise DataError(
            path,
            f"timestamp {r.epoch_txt[k]} {what} (previous row has {r.epoch_txt[k - 1]})",
            row=k + 2,
            column=h.epoch_name,
            expected="strictly increasing timestamps",
        )
    return r.epoch_ms / 1000.0


def _check_time_holes(path: Path, h: _Header, epoch_s: np.ndarray, max_gap_s: float) -> None:
    """Refuse rows missing from the file (a time step longer than the median step + ``max_gap_s``):
    resampling would silently interpolate over them and stretch the motion."""
    step = np.diff(epoch_s)
    hole = np.flatnonzero(step > np.median(step) + max_gap_s + 1e-9)
    if len(hole):
        k = int(hole[0])
        raise DataError(
            path,
            f"{step[k]:.3f} s between two samples (elapsed {epoch_s[k] - epoch_s[0]:.3f} s "
            f"to {epoch_s[k + 1] - epoch_s[0]:.3f} s): rows are missing",
            row=k + 3,
            column=h.epoch_name,
            expected=f"no time hole longer than {max_gap_s} s",
        )


def _validate_angles(path: Path, h: _Header, angles: np.ndarray) -> None:
    """Device ranges for Euler angles (degrees, not radians), unit norm for quaternions."""
    finite = angles[np.isfinite(angles).all(axis=1)]
    if len(finite) == 0:
        raise DataError(
            path, "no sample has all angles", column=h.angle_names[0], expected="numbers"
        )
    if h.kind == "euler":
        if np.abs(finite).max() <= 2 * np.pi and np.ptp(finite) > 0:
            raise DataError(
                path,
                "every angle of the trial lies within +-2*pi: the values look like radians",
                column=h.angle_names[0],
                expected="degrees (pitch +-180, roll +-90, heading 0..360)",
            )
        for j, name in enumerate(h.angle_names):
            lo, hi = _EULER_LIMITS[name]
            bad = np.flatnonzero((angles[:, j] < lo - 0.5) | (angles[:, j] > hi + 0.5))
            if len(bad):
                raise DataError(
                    path,
                    f"angle {angles[bad[0], j]} out of range",
                    row=int(bad[0]) + 2,
                    column=name,
                    expected=f"degrees in [{lo:g}, {hi:g}]",
                )
    else:
        norms = np.linalg.norm(angles, axis=1)
        bad = np.flatnonzero(np.isfinite(norms) & (np.abs(norms - 1.0) > 0.05))
        if len(bad):
            raise DataError(
                path,
                f"quaternion norm {norms[bad[0]]:.3f}",
                row=int(bad[0]) + 2,
                column=h.angle_names[0],
                expected="unit quaternions (norm 1 +- 0.05)",
            )


def read_metamotion_csv(path, *, max_gap_s: float = 0.1) -> SensorStream:
    """Read one MetaMotion Euler-angle or quaternion export.

    Accepts every header variant the apps write (``epoch (ms)`` / ``epoc (ms)``, ``time (..)`` /
    ``timestamp (..)``, spaces after commas, a UTF-8 BOM). When a spreadsheet re-save has rounded
    the epoch column (``1.54747E+12``, seen as scientific notation or as repeated / decreasing
    epochs while ``elapsed (s)`` still increases), the epoch is rebuilt as the first local time
    value (zone from the header; the first epoch if that fails) plus ``elapsed (s)``, and a warning
    says so. Runs of missing angles up to ``max_gap_s`` are filled by slerp.

    Steps: read the text (:func:`_read_lines`), the header (:func:`_parse_header`), the rows
    (:func:`_parse_rows`), the time column (:func:`_time_column`, :func:`_check_time_holes`), the
    value ranges (:func:`_validate_angles`), then fill short gaps (:func:`_fill_or_reject`).

    Parameters
    ----------
    path : str or Path
    max_gap_s : float
        Longest run of missing samples (seconds of missing data) that is filled; also the longest
        hole in the time column (rows missing altogether) that is accepted.

    Returns
    -------
    SensorStream

    Raises
    ------
    DataError
        An unreadable, binary or non-UTF-8 file, an empty or truncated file, a short row, a missing
        / renamed column, a non-number or non-finite number, an epoch that is no date in 2000-2100,
        repeated or decreasing timestamps (row), a hole in the time column, angles outside the
        device ranges, angles in radians, quaternions far from unit norm, or a longer gap (its time
        range).
    """
    path = Path(path)
    lines = _read_lines(path)
    header = _parse_header(path, lines[0])
    rows = _parse_rows(path, lines, header)
    warnings: list[str] = []
    epoch_s = _time_column(path, header, rows, warnings)
    _check_time_holes(path, header, epoch_s, max_gap_s)
    _validate_angles(path, header, rows.angles)
    epoch_s, angles = _fill_or_reject(path, epoch_s, rows.angles, max_gap_s, warnings)
    if header.kind == "euler":
        q = euler_deg_to_quat(angles)
        euler = angles
    else:
        q = quat_continuous(angles[:, [1, 2, 3, 0]] / np.linalg.norm(angles, axis=1, keepdims=True))
        euler = None
    parsed = parse_metamotion_filename(path)
    sensor = parsed["name"] if parsed is not None and parsed["name"] else path.stem
    return SensorStream(
        path=path,
        sensor=sensor,
        kind=header.kind,
        epoch_s=epoch_s,
        orientation=q,
        euler_deg=euler,
        warnings=tuple(warnings),
    )


def _fill_or_reject(path, epoch_s, angles, max_gap_s, warnings):
    """Fill short NaN runs by slerp; trim short runs at either end; reject longer runs."""
    gaps = find_gaps(angles)
    if not gaps:
        return epoch_s, angles
    dt = float(np.median(np.diff(epoch_s)))
    n = len(epoch_s)
    for g in gaps:
        missing_s = g.length * dt
        if missing_s > max_gap_s + 1e-9:
            t0, t1 = epoch_s[g.start] - epoch_s[0], epoch_s[g.stop - 1] - epoch_s[0]
            raise DataError(
                path,
                f"{g.length} samples missing from elapsed {t0:.3f} s to {t1:.3f} s "
                f"({missing_s:.3f} s)",
                row=g.start + 2,
                expected=f"gaps of at most {max_gap_s} s",
            )
    good = np.isfinite(angles).all(axis=1)
    lo, hi = int(np.argmax(good)), n - int(np.argmax(good[::-1]))
    if lo > 0 or hi < n:
        warnings.append(f"trimmed {lo} missing sample(s) at the start and {n - hi} at the end")
    epoch_s, angles, good = epoch_s[lo:hi], angles[lo:hi], good[lo:hi]
    if not good.all():
        euler = angles.shape[1] == 3
        q_good = (
            euler_deg_to_quat(angles[good])
            if euler
            else angles[good][:, [1, 2, 3, 0]] / np.linalg.norm(angles[good], axis=1, keepdims=True)
        )
        q_fill = slerp_resample(epoch_s[good], q_good, epoch_s[~good])
        angles = angles.copy()
        if euler:
            angles[~good] = quat_to_euler_deg(q_fill)
        else:
            angles[~good] = q_fill[:, [3, 0, 1, 2]]
        warnings.append(f"filled {int((~good).sum())} missing sample(s) by slerp")
    return epoch_s, angles
