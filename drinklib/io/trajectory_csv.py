"""The plain path CSV: one point path with header ``t,x,y,z`` (seconds, metres).

The format the ``drinklib metrics`` command reads: a header row naming at least the columns
``t``, ``x``, ``y`` and ``z`` (any order, other columns ignored), then one row per sample, time
strictly increasing and uniform (within 1 % of the median step); blank rows are skipped. Any
fixed Cartesian frame (drinklib's body frame is x forward, y left, z up).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from drinklib.errors import DataError

MAX_VALUE = 1e4
"""s or m; anything larger is a unit or export error (and would overflow the metrics)."""
MIN_EXTENT_M = 1e-6
"""m; a path whose every coordinate stays within this is still."""
MIN_ROWS = 5
"""Samples; fewer leave the speed-based metrics undefined."""
MAX_BYTES = 200_000_000
"""Bytes; a larger CSV is refused unread."""
MAX_SAMPLES = 2_000_000
"""Samples (after resampling onto the median step); more is a unit error or a gap."""
STEP_RANGE_S = (1e-5, 1.0)
"""s; the plausible median time step (100 kHz .. 1 Hz): outside, the times are in another unit."""
MAX_STEP_RATIO = 10.0
"""An uneven step may be this many times longer or shorter than the median (``uniform=False``)."""


def read_trajectory_csv(path, *, uniform: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Read a path from a CSV with header ``t,x,y,z`` (seconds, metres).

    Parameters
    ----------
    path : str or Path
    uniform : bool
        Refuse uneven time steps (default); False accepts them (the caller resamples, e.g.
        :func:`drinklib.signals.resample_uniform`).

    Returns
    -------
    t : ndarray, shape (N,), seconds, strictly increasing (and uniform unless ``uniform=False``).
    positions : ndarray, shape (N, 3), metres.

    Raises
    ------
    DataError
        A file over :data:`MAX_BYTES`, not UTF-8 or binary, missing or repeated columns, a value
        that is not a finite number or beyond +-:data:`MAX_VALUE` (row and column named), fewer than
        :data:`MIN_ROWS` rows, time not strictly increasing (row named), a median step outside
        :data:`STEP_RANGE_S`, steps not uniform (or, ``uniform=False``, beyond
        :data:`MAX_STEP_RATIO` of the median; row named), more than :data:`MAX_SAMPLES` samples, or
        a path that does not move.
    """
    path = Path(path)
    lines, data = _read_rows(path)
    t, positions = data[:, 0], data[:, 1:]
    _check_times(path, t, lines, uniform)
    if np.ptp(positions, axis=0).max() < MIN_EXTENT_M:
        raise DataError(
            path,
            f"the path does not move (extent {np.ptp(positions, axis=0).max():.3g} m)",
            column="x",
            expected=f"a path spanning at least {MIN_EXTENT_M:g} m: "
            "speed-based metrics are undefined for a still point",
        )
    return t, positions


def _read_text(path: Path) -> str:
    """The file as text (at most :data:`MAX_BYTES`, UTF-8, BOM dropped, no NUL)."""
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise DataError(
            path, f"cannot read the file ({exc.strerror})", expected="a CSV file t,x,y,z"
        ) from None
    if len(raw) > MAX_BYTES:
        raise DataError(path, f"larger than {MAX_BYTES} bytes", expected="a path CSV t,x,y,z")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataError(
            path, f"not UTF-8 text (byte {exc.start})", expected="a CSV file t,x,y,z"
        ) from None
    if "\x00" in text:
        raise DataError(
            path,
            "NUL byte (binary file?)",
            row=text[: text.index("\x00")].count("\n") + 1,
            expected="a CSV file t,x,y,z",
        )
    return text


def _read_rows(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """``(file row of each sample (N,), values (N, 4) t,x,y,z)``: finite, within
    +-:data:`MAX_VALUE`."""
    rows = list(csv.reader(_read_text(path).splitlines()))
    if not rows:
        raise DataError(path, "the file is empty", expected="a header t,x,y,z")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in ("t", "x", "y", "z") if c not in header]
    if missing:
        raise DataError(
            path, f"missing column(s) {', '.join(missing)}", row=1, expected="a header with t,x,y,z"
        )
    twice = [c for c in ("t", "x", "y", "z") if header.count(c) > 1]
    if twice:
        raise DataError(
            path,
            f"column {twice[0]!r} {header.count(twice[0])} times",
            row=1,
            column=twice[0],
            expected="each of t, x, y, z once",
        )
    index = {c: header.index(c) for c in ("t", "x", "y", "z")}
    values = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or all(not cell.strip() for cell in row):
            continue
        record = []
        for name, col in index.items():
            cell = row[col].strip() if col < len(row) else ""
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise DataError(
                    path,
                    f"value {cell!r} is not a finite number",
                    row=lineno,
                    column=name,
                    expected="seconds for t, metres for x, y, z",
                )
            if abs(value) > MAX_VALUE:
                # Bounded here so the metrics' sums of squares (1e308 ** 2) stay finite.
                raise DataError(
                    path,
                    f"value {cell!r} is implausibly large",
                    row=lineno,
                    column=name,
                    expected=f"seconds / metres within +-{MAX_VALUE:g} (millimetres?)",
                )
            record.append(value)
        values.append((lineno, record))
    if len(values) < MIN_ROWS:
        raise DataError(path, f"only {len(values)} data rows", expected=f"at least {MIN_ROWS}")
    return np.array([v[0] for v in values]), np.array([v[1] for v in values])


def _check_times(path: Path, t: np.ndarray, lines: np.ndarray, uniform: bool) -> None:
    """Times strictly increasing, a median step within :data:`STEP_RANGE_S`, and every step within
    1 % of the median (``uniform``) or within :data:`MAX_STEP_RATIO` of it either way (otherwise:
    a gap or a near-duplicate a resampling would bridge with invented samples)."""
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if len(bad):
        kind = "repeated" if dt[bad[0]] == 0 else "going back"
        raise DataError(
            path,
            f"time {t[bad[0] + 1]} s does not increase ({kind}, after {t[bad[0]]} s)",
            row=int(lines[bad[0] + 1]),
            column="t",
            expected="strictly increasing times",
        )
    step = float(np.median(dt))
    if not STEP_RANGE_S[0] <= step <= STEP_RANGE_S[1]:
        raise DataError(
            path,
            f"median time step {step:.6g} s",
            column="t",
            expected=f"seconds: a step of {STEP_RANGE_S[0]:g}..{STEP_RANGE_S[1]:g} s "
            "(times in milliseconds, or in another unit?)",
        )
    ratio = dt / step
    off = (
        np.flatnonzero(np.abs(ratio - 1.0) > 0.01)
        if uniform
        else np.flatnonzero((ratio > MAX_STEP_RATIO) | (ratio < 1.0 / MAX_STEP_RATIO))
    )
    if len(off):
        k = off[0] + 1
        expected = (
            "uniformly sampled times"
            if uniform
            else f"steps within {MAX_STEP_RATIO:g}x of the median either way "
            "(no gaps, no near-duplicate times)"
        )
        raise DataError(
            path,
            f"time step {dt[k - 1]:.6g} s differs from the median {step:.6g} s",
            row=int(lines[k]),
            column="t",
            expected=expected,
        )
    if (t[-1] - t[0]) / step + 1 > MAX_SAMPLES:
        raise DataError(
            path,
            f"{(t[-1] - t[0]) / step + 1:.3g} samples at the median step",
            column="t",
            expected=f"at most {MAX_SAMPLES} samples",
        )
