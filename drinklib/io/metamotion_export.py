"""The MbientLab MetaMotion export format as the MetaBase / MetaWear apps write it: column and
file names (:func:`metamotion_filename`, :func:`parse_metamotion_filename`) and the writer of one
sensor stream (:func:`write_metamotion_euler_csv`, :func:`write_metamotion_quaternion_csv`).

The format and its reader: :mod:`drinklib.io.metamotion`, which re-exports these names.
"""

from __future__ import annotations

import re
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np

from drinklib.fileio import atomic_write_text

EULER_COLUMNS = ("pitch (deg)", "roll (deg)", "yaw (deg)", "heading (deg)")
QUAT_COLUMNS = ("w (number)", "x (number)", "y (number)", "z (number)")
EPOCH_COLUMNS = ("epoch (ms)", "epoc (ms)")
ELAPSED_COLUMN = "elapsed (s)"
VARIANTS = ("android", "ios", "spaced", "spreadsheet")
"""Header/number variants the writer reproduces: ``android`` (``epoch (ms),time (+hh:mm)``),
``ios`` (``epoc (ms),timestamp (+hh:mm)``), ``spaced`` (android with ``", "`` separators) and
``spreadsheet`` (android re-saved by a spreadsheet: epoch as ``1.54747E+12``)."""
TIME_FMT = "%Y-%m-%dT%H.%M.%S.%f"
"""``strptime`` format of the local time column (``2019-01-15T10.40.05.123``, milliseconds)."""
_FILENAME = re.compile(
    r"^(?P<name>.*?)_?MetaWear_(?P<time>\d{4}-\d\d-\d\dT\d\d\.\d\d\.\d\d\.\d{3})_"
    r"(?P<mac>[0-9A-Fa-f]{2}(?:[-:][0-9A-Fa-f]{2}){5})_(?P<stream>[A-Za-z ]+?)_"
    r"(?P<rate>\d+(?:\.\d+)?)Hz_(?P<fw>[\d.]+)\.csv$"
)
STREAMS = {"Euler Angles": "euler", "Quaternion": "quaternion"}


def parse_metamotion_filename(path) -> dict | None:
    """Split a MetaMotion export name into its parts.

    Returns
    -------
    dict with ``name``, ``time`` (local time text), ``mac``, ``stream`` (e.g. ``"Euler Angles"``),
    ``rate_hz`` (float) and ``firmware``; None when the name does not follow the pattern.
    """
    m = _FILENAME.match(Path(path).name)
    if m is None:
        return None
    d = m.groupdict()
    return {
        "name": d["name"],
        "time": d["time"],
        "mac": d["mac"],
        "stream": d["stream"],
        "rate_hz": float(d["rate"]),
        "firmware": d["fw"],
    }


def _local_time_text(epoch_s: float, utc_offset_min: int) -> str:
    t = datetime.fromtimestamp(
        round(epoch_s * 1000) / 1000, tz=timezone(timedelta(minutes=utc_offset_min))
    )
    return t.strftime(TIME_FMT)[:-3]


def metamotion_filename(
    name: str,
    start_epoch_s: float,
    mac: str,
    stream: str = "Euler Angles",
    rate_hz: float = 100.0,
    *,
    utc_offset_min: int = 0,
    firmware: str = "1.7.3",
) -> str:
    """The file name the MetaMotion apps give an export.

    Parameters
    ----------
    name : str
        Sensor name (drinklib reads the segment from it, e.g. ``"upperarm"``).
    start_epoch_s : float
        Unix time of the first sample, s (written as local time at ``utc_offset_min``).
    mac : str
        Board MAC address, ``"C8-4B-AA-97-50-05"`` style.
    stream : str
        ``"Euler Angles"`` or ``"Quaternion"``.
    rate_hz : float

    Returns
    -------
    str
        ``<name>_MetaWear_<local start time>_<mac>_<stream>_<rate>Hz_<firmware>.csv``, e.g.
        ``upperarm_MetaWear_2019-01-15T10.40.05.123_C8-4B-AA-97-50-05_Euler Angles_100.000Hz_``
        ``1.7.3.csv``.
    """
    return (
        f"{name}_MetaWear_{_local_time_text(start_epoch_s, utc_offset_min)}_{mac}_{stream}_"
        f"{rate_hz:.3f}Hz_{firmware}.csv"
    )


# --------------------------------------------------------------------------- writer


def _zone_text(utc_offset_min: int) -> str:
    sign = "-" if utc_offset_min < 0 else "+"
    h, m = divmod(abs(int(utc_offset_min)), 60)
    return f"{sign}{h:02d}:{m:02d}"


def _write_csv(path, epoch_s, names, values, variant, utc_offset_min):
    if variant not in VARIANTS:
        raise ValueError(f"variant {variant!r} not one of {VARIANTS}")
    epoch_s = np.asarray(epoch_s, dtype=float)
    zone = _zone_text(utc_offset_min)
    time_names = (
        ["epoc (ms)", f"timestamp ({zone})"]
        if variant == "ios"
        else ["epoch (ms)", f"time ({zone})"]
    ) + [ELAPSED_COLUMN]
    sep = ", " if variant == "spaced" else ","
    lines = [sep.join(time_names + list(names))]
    ms = np.round(epoch_s * 1000.0).astype(np.int64)
    elapsed = (ms - ms[0]) / 1000.0
    # Vectorised: a row-by-row datetime/format loop dominated synthesising the 300-trial protocol.
    epoch_text = (
        [f"{float(m):.5E}" for m in ms] if variant == "spreadsheet" else ms.astype(str).tolist()
    )
    local = (ms + utc_offset_min * 60_000).astype("datetime64[ms]")
    local_text = np.char.replace(np.datetime_as_string(local, unit="ms"), ":", ".").tolist()
    value_text = np.char.mod("%.3f", values)
    value_text[np.isnan(values)] = ""
    value_cells = [sep.join(row) for row in value_text.tolist()]
    lines += [
        sep.join((e, t, f"{el:.3f}", v))
        for e, t, el, v in zip(epoch_text, local_text, elapsed.tolist(), value_cells)
    ]
    atomic_write_text(path, "\n".join(lines) + "\n")


def write_metamotion_euler_csv(
    path, epoch_s, euler_deg, *, variant: str = "android", utc_offset_min: int = 0
) -> None:
    """Write an Euler-angle export exactly as the MetaMotion apps do (atomically).

    Parameters
    ----------
    path : str or Path
    epoch_s : ndarray, shape (N,)
        Unix time, s (written as integer ms; elapsed (s) counts from the first row).
    euler_deg : ndarray, shape (N, 3)
        ``[pitch, roll, heading]`` deg in the device ranges (yaw is written equal to heading,
        as the apps do). NaN is written as an empty cell (a dropped sample).
    variant : str
        One of :data:`VARIANTS`.
    utc_offset_min : int
        Zone of the local time column, minutes east of UTC.
    """
    e = np.asarray(euler_deg, dtype=float)
    heading = np.mod(np.round(e[:, 2], 3), 360.0)  # 359.9996 must not be written as 360.000
    values = np.column_stack([e[:, 0], e[:, 1], heading, heading])
    _write_csv(path, epoch_s, EULER_COLUMNS, values, variant, utc_offset_min)


def write_metamotion_quaternion_csv(
    path, epoch_s, quat_xyzw, *, variant: str = "android", utc_offset_min: int = 0
) -> None:
    """Write a quaternion export (columns ``w, x, y, z (number)``) as the apps do (atomically).

    Parameters
    ----------
    path : str or Path
    epoch_s : ndarray, shape (N,), Unix time, s
    quat_xyzw : ndarray, shape (N, 4), ``(x, y, z, w)`` sensor -> world
    variant, utc_offset_min : see :func:`write_metamotion_euler_csv`
    """
    q = np.asarray(quat_xyzw, dtype=float)
    _write_csv(path, epoch_s, QUAT_COLUMNS, q[:, [3, 0, 1, 2]], variant, utc_offset_min)
