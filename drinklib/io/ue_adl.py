"""UE-ADL database readers: Vicon Nexus trajectory CSVs, trial discovery (``ADLinfo.xlsx``:
:mod:`drinklib.io.adl_info`, re-exported here).

The UE-ADL upper-limb database (Huang et al., San Francisco State University, MIT licence) holds
raw Vicon marker trajectories at 100 Hz in millimetres, one CSV per trial, named
``ADLxxx/ADLxxxD{R,L}{n}.csv`` for the drinking task (``...angles.csv`` are the authors' processed
joint angles and are not trajectory files).

A Vicon Nexus ``Trajectories`` export looks like (the first line starts with a UTF-8 BOM)::

    Trajectories
    100
    ,,ADL001:RSHO1,,,ADL001:RSHO2,,,...
    Frame,Sub Frame,X,Y,Z,X,Y,Z,...
    ,,mm,mm,mm,mm,mm,mm,...
    1,0,127.093002,-276.935394,354.727570,...

Empty fields are missing samples (occluded markers).  The section ends at the first blank line.
The lab frame of these recordings has Z up (hands rest on the table at z ~ 0.06 m, shoulders at
z ~ 0.35 m), which :mod:`drinklib.reconstruct.mocap` relies on.
"""

from __future__ import annotations

import io
import os
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from drinklib.errors import DataError
from drinklib.fileio import existing_directory, find_files
from drinklib.io.adl_info import ParticipantInfo as ParticipantInfo
from drinklib.io.adl_info import read_adl_info as read_adl_info
from drinklib.io.mocap_trial import (
    MAX_GAP_S,
    MocapTrial,
    check_marker_positions,
    check_rate,
    fill_required_gaps,
    required_markers,
)
from drinklib.io.names import check_name

_UNIT_SCALE = {"mm": 1e-3, "m": 1.0}
TASK_LETTERS = {"drink": "D", "comb": "C"}
"""Task -> the letter UE-ADL trial names carry before the hand (``ADL003DR2``, ``ADL003CL1``)."""

_TRIAL_NAME = re.compile(
    rf"^(?P<participant>.+?)(?P<task>[{''.join(TASK_LETTERS.values())}])(?P<hand>[RL])"
    r"(?P<trial>\d+)\.(csv|c3d)$",
    re.IGNORECASE,
)
_STATIC_NAME = re.compile(r"^(?P<participant>.+?)_static\.(csv|c3d)$", re.IGNORECASE)
_AXES = ("X", "Y", "Z")


def parse_trial_name(path) -> tuple[str, str, int, str] | None:
    """``(participant, hand, trial, task)`` from a name like ``ADL003DL2.csv`` (task ``"drink"``) or
    ``ADL003CR1.csv`` (``"comb"``), ``.csv`` or ``.c3d``; None if it does not match."""
    m = _TRIAL_NAME.match(Path(path).name)
    if m is None or m.group("participant").lower().endswith("angles"):
        return None
    task = next(t for t, letter in TASK_LETTERS.items() if letter == m.group("task").upper())
    return m.group("participant"), m.group("hand").upper(), int(m.group("trial")), task


def trial_identity(
    path: Path,
    participant: str | None,
    hand: str | None,
    trial: int | None,
    *,
    suffix: str = ".csv",
) -> tuple[str, str, int, str]:
    """``(participant, hand, trial, task)`` of a trajectory file: from its UE-ADL style name
    (:func:`parse_trial_name`) unless given (explicit values win); task ``"drink"`` for a name
    that does not match. ``hand`` comes back upper-case.

    Raises
    ------
    DataError
        The identity cannot be told (``suffix`` is the file type the message's example names), the
        participant is not a safe name (:func:`drinklib.io.names.check_name`), or the hand is not
        ``"R"``/``"L"``.
    """
    parsed = parse_trial_name(path)
    task = "drink"
    explicit = participant is not None
    if parsed is not None:
        participant = participant or parsed[0]
        hand = hand or parsed[1]
        trial = parsed[2] if trial is None else trial
        task = parsed[3]
    if participant is None or hand is None or trial is None:
        raise DataError(
            path,
            "cannot tell participant, hand and trial from the file name",
            expected=f"a name like ADL003DR2{suffix}, or participant=, hand=, trial= passed",
        )
    check_name(path, participant, column="participant" if explicit else "file name")
    hand = hand.upper()
    if hand not in ("R", "L"):
        raise DataError(path, f"hand {hand!r}", expected="'R' or 'L'")
    return participant, hand, trial, task


def read_vicon_csv(
    path,
    *,
    participant: str | None = None,
    hand: str | None = None,
    trial: int | None = None,
    required: tuple[str, ...] | None = None,
    max_gap_s: float = MAX_GAP_S,
) -> MocapTrial:
    """Read a Vicon Nexus ``Trajectories`` CSV export.

    Parameters
    ----------
    path : str or Path
        The CSV.  ``participant``, ``hand`` and ``trial`` come from a name ``ADLxxxD{R,L}{n}.csv``
        unless passed explicitly (needed for other names; explicit values win).
    participant, hand, trial : optional
        Trial identity; ``hand`` is ``"R"`` or ``"L"``.
    required : tuple of str, optional
        Markers that must be present and complete after gap filling; default
        :func:`required_markers` of the hand.  Other markers are returned as read (NaN gaps).
    max_gap_s : float
        Longest gap of a required marker that is filled, seconds.  Interior gaps are filled by
        PCHIP (:func:`drinklib.signals.fill_gaps`); a gap at either end of at most this length is
        held at the nearest recorded sample.

    Returns
    -------
    MocapTrial
        Positions in metres, Vicon lab frame.

    Raises
    ------
    DataError
        Missing section/rate/header rows, unit other than mm/m, a truncated file (header only or
        a short row), a non-numeric value (row, column), frame numbers that are not consecutive
        (row), a position beyond :data:`drinklib.io.mocap_trial.MAX_COORDINATE_M`, a missing
        required marker, or a required marker gap longer than ``max_gap_s`` (marker and frame
        range).
    """
    path = Path(path)
    participant, hand, trial, task = trial_identity(path, participant, hand, trial)
    lines = _read_lines(path)
    header = _read_header(path, lines)
    data_lines = _data_lines(path, lines, header.first_data, header.n_cols)
    values = _parse_numbers(path, data_lines, header.first_data, header.n_cols, header.names)
    frame = _frame_numbers(path, values[:, 0], header.first_data)

    xyz = values[:, 2:] * np.asarray(header.scales)
    check_marker_positions(path, xyz, header.names, frame, first_row=header.first_data + 1)
    markers = {name: xyz[:, 3 * k : 3 * k + 3] for k, name in enumerate(header.names)}

    required = required_markers(hand) if required is None else tuple(required)
    missing = next((name for name in required if name not in markers), None)
    if missing is not None:
        raise DataError(
            path,
            "required marker not in the file",
            marker=missing,
            row=header.names_i + 1,
            expected=f"all of {', '.join(required)}",
        )
    filled = fill_required_gaps(path, markers, frame, header.rate_hz, required, max_gap_s)
    return MocapTrial(
        path=path,
        participant=participant,
        hand=hand,
        trial=int(trial),
        rate_hz=header.rate_hz,
        frame=frame,
        markers=markers,
        filled=filled,
        task=task,
    )


@dataclass(frozen=True)
class _Header:
    """The header rows of a Vicon ``Trajectories`` section (line indices 0-based)."""

    rate_hz: float
    names: list[str]  # marker names without the subject prefix
    scales: list[float]  # metres per unit, one per X/Y/Z column
    n_cols: int
    names_i: int  # line of the marker-name row
    first_data: int  # line of the first frame row


def _read_lines(path: Path) -> list[str]:
    """The file's lines (UTF-8, BOM dropped); DataError for unreadable, non-UTF-8 or binary
    files."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataError(
            path, f"not UTF-8 text ({exc.reason})", expected="a Vicon Nexus CSV export"
        ) from None
    except OSError as exc:
        raise DataError(
            path, f"cannot read file ({exc.strerror})", expected="a Vicon Nexus CSV export"
        ) from None
    if "\x00" in text:
        raise DataError(
            path,
            "NUL byte (binary file?)",
            row=text[: text.index("\x00")].count("\n") + 1,
            expected="a Vicon Nexus CSV export",
        )
    return text.splitlines()


def _read_header(path: Path, lines: list[str]) -> _Header:
    """Section start, rate, marker-name, axis and unit rows (rows named as a text editor shows
    them)."""
    start = next(
        (i for i, line in enumerate(lines) if line.strip().strip(",") == "Trajectories"), None
    )
    if start is None:
        raise DataError(
            path, "no 'Trajectories' section", expected="a Vicon Nexus trajectory export"
        )
    if len(lines) < start + 5:
        raise DataError(
            path,
            "file ends inside the header",
            row=len(lines),
            expected="rate, marker-name, axis and unit rows after 'Trajectories'",
        )
    rate_i, names_i, axes_i, units_i = start + 1, start + 2, start + 3, start + 4

    rate_field = lines[rate_i].split(",")[0].strip()
    try:
        rate_hz = float(rate_field)
    except ValueError:
        rate_hz = float("nan")
    check_rate(path, rate_hz, repr(rate_field), row=rate_i + 1)
    names = _marker_names(
        path, lines[names_i].split(","), lines[axes_i].split(","), names_i, axes_i
    )
    scales = _unit_scales(path, lines[units_i].split(","), names, units_i)
    return _Header(
        rate_hz=rate_hz,
        names=names,
        scales=scales,
        n_cols=len(lines[axes_i].split(",")),
        names_i=names_i,
        first_data=units_i + 1,
    )


def _marker_names(
    path: Path, name_fields: list[str], axis_fields: list[str], names_i: int, axes_i: int
) -> list[str]:
    """Marker names (subject prefix dropped) from the name row, checked against the axis row."""
    n_cols = len(axis_fields)
    if axis_fields[:2] != ["Frame", "Sub Frame"] or (n_cols - 2) % 3:
        raise DataError(
            path,
            f"axis row begins {','.join(axis_fields[:3])!r} with {n_cols} fields",
            row=axes_i + 1,
            expected="'Frame,Sub Frame' then X,Y,Z per marker",
        )
    names = []
    for k in range((n_cols - 2) // 3):
        j = 2 + 3 * k
        label = name_fields[j].strip() if j < len(name_fields) else ""
        if not label:
            raise DataError(
                path,
                "marker name missing",
                row=names_i + 1,
                column=str(j + 1),
                expected="a marker name above every X column",
            )
        names.append(label.split(":")[-1])
        if axis_fields[j : j + 3] != list(_AXES):
            raise DataError(
                path,
                f"axes {axis_fields[j : j + 3]}",
                row=axes_i + 1,
                marker=names[-1],
                expected="X,Y,Z",
            )
    return names


def _unit_scales(path: Path, unit_fields: list[str], names: list[str], units_i: int) -> list[float]:
    """Metres per unit for every X/Y/Z column of the unit row (mm or m)."""
    scales = []
    for k, name in enumerate(names):
        for a in range(3):
            j = 2 + 3 * k + a
            unit = unit_fields[j].strip() if j < len(unit_fields) else ""
            if unit not in _UNIT_SCALE:
                raise DataError(
                    path,
                    f"unit {unit!r}",
                    row=units_i + 1,
                    marker=name,
                    column=_AXES[a],
                    expected="mm or m",
                )
            scales.append(_UNIT_SCALE[unit])
    return scales


def _data_lines(path: Path, lines: list[str], first_data: int, n_cols: int) -> list[str]:
    """The frame rows up to the blank line that ends the section, each with ``n_cols`` fields."""
    data_lines = []
    for line in lines[first_data:]:
        if not line.strip():
            break
        data_lines.append(line)
    # A blank line ends the section; more frame rows after it mean a damaged file, not a new
    # section.
    after = next(
        (i for i in range(first_data + len(data_lines), len(lines)) if lines[i].strip()), None
    )
    if after is not None and re.match(r"^\s*\d", lines[after]):
        raise DataError(
            path,
            "blank line inside the frame rows",
            row=first_data + len(data_lines) + 1,
            expected="one row per frame up to the end of the section",
        )
    if not data_lines:
        raise DataError(
            path, "no data rows after the header", row=first_data, expected="one row per frame"
        )
    for i, line in enumerate(data_lines):
        if line.count(",") != n_cols - 1:
            raise DataError(
                path,
                f"{line.count(',') + 1} fields (truncated row?)",
                row=first_data + i + 1,
                expected=f"{n_cols} fields",
            )
    return data_lines


def _frame_numbers(path: Path, frame_col: np.ndarray, first_data: int) -> np.ndarray:
    """(N,) int frame numbers; DataError for a missing one or a step other than +1 (row named)."""
    if np.isnan(frame_col).any():
        i = int(np.flatnonzero(np.isnan(frame_col))[0])
        raise DataError(
            path,
            "frame number missing",
            row=first_data + i + 1,
            column="Frame",
            expected="an integer frame number",
        )
    steps = np.diff(frame_col)
    bad = np.flatnonzero(steps != 1)
    if bad.size:
        i = int(bad[0]) + 1
        kind = (
            "duplicated"
            if steps[bad[0]] == 0
            else ("decreasing" if steps[bad[0]] < 0 else "skipped")
        )
        raise DataError(
            path,
            f"frame number {frame_col[i]:g} after {frame_col[i - 1]:g} ({kind})",
            row=first_data + i + 1,
            column="Frame",
            expected=f"consecutive frame numbers ({frame_col[i - 1] + 1:g})",
        )
    return frame_col.astype(int)


def _parse_numbers(
    path: Path, data_lines: list[str], first_data: int, n_cols: int, names: list[str]
) -> np.ndarray:
    """(rows, n_cols) float array; empty fields -> NaN; a non-numeric field -> DataError (row,
    column)."""
    try:
        table = pd.read_csv(
            io.StringIO("\n".join(data_lines)),
            header=None,
            names=range(n_cols),
            dtype=float,
            na_values=[""],
            keep_default_na=False,
            engine="c",
        )
        return table.to_numpy()
    except ValueError:
        pass
    for i, line in enumerate(data_lines):
        for j, text in enumerate(line.split(",")):
            if text.strip() == "":
                continue
            try:
                float(text)
            except ValueError:
                column = (
                    ("Frame", "Sub Frame")[j]
                    if j < 2
                    else f"{names[(j - 2) // 3]} {_AXES[(j - 2) % 3]}"
                )
                raise DataError(
                    path,
                    f"non-numeric value {text!r}",
                    row=first_data + i + 1,
                    column=f"{column} (field {j + 1})",
                    expected="a number or an empty field",
                ) from None
    raise DataError(
        path,
        "data rows could not be parsed as numbers",
        row=first_data + 1,
        expected="comma-separated numbers",
    )


def find_trials(root, task: str = "drink", suffix: str = ".csv") -> list[Path]:
    """Every trajectory file of ``task`` (:data:`TASK_LETTERS`) under ``root``, sorted.

    ``suffix`` is ``.csv`` (Vicon CSV exports) or ``.c3d``.

    Matches ``*D{R,L}<n>.csv`` (drinking) or ``*C{R,L}<n>.csv`` (combing hair) at any depth (any
    number of participants and trials) and skips the processed ``...angles.csv`` files.

    Raises
    ------
    DataError
        ``root`` is not a directory.
    """
    root = existing_directory(root, "the UE-ADL data folder")
    if task not in TASK_LETTERS:
        raise ValueError(f"unknown task {task!r}; expected one of {tuple(TASK_LETTERS)}")
    # find_files, not rglob: a symlinked participant folder must be read, not silently skipped.
    return [
        p
        for p in find_files(root, f"*{suffix}")
        if (parsed := parse_trial_name(p)) is not None and parsed[3] == task
    ]


def static_trial_participant(path) -> str | None:
    """The participant of a static-trial name ``<participant>_static.csv`` (or ``.c3d``); None
    otherwise."""
    m = _STATIC_NAME.match(Path(path).name)
    return m.group("participant") if m else None


def find_static_trial(directory, participant: str, suffix: str = ".csv") -> Path | None:
    """The static calibration trial ``<participant>_static<suffix>`` in ``directory`` (any case);
    None if absent."""
    directory = Path(directory)
    if not directory.is_dir():
        return None
    return next(
        (
            p
            for p in sorted(directory.iterdir())
            if p.suffix.lower() == suffix
            and (static_trial_participant(p) or "").lower() == participant.lower()
        ),
        None,
    )


def read_static_trial(path, participant: str | None = None) -> MocapTrial:
    """Read a static calibration trial (``ADLxxx_static.csv``): every marker as recorded (NaN gaps).

    Returns
    -------
    MocapTrial
        ``task="static"``, ``hand="RL"`` (both arms), ``trial=0``; positions in metres, lab frame.

    Raises
    ------
    DataError
        The file problems :func:`read_vicon_csv` reports, or a name that is not
        ``<participant>_static.csv`` when ``participant`` is not given.
    """
    path = Path(path)
    participant = participant or static_trial_participant(path)
    if participant is None:
        raise DataError(
            path,
            "cannot tell the participant from the file name",
            expected="a name like ADL003_static.csv, or participant= passed",
        )
    trial = read_vicon_csv(path, participant=participant, hand="R", trial=0, required=())
    return replace(trial, hand="RL", task="static")


DATA_ENV = "DRINKLIB_DATA"
"""Environment variable naming the UE-ADL folder itself (the one holding ``ADLinfo.xlsx``)."""
SHARED_ENV = "DRINKLIB_SHARED"
"""Environment variable naming the folder *above* ``data/ue-adl`` (default: ``../shared`` beside
the repository, the layout of the project's own machines); kept for the test set-up."""
GET_DATA_HINT = (
    "get it with `make data` (clones the public MiaH-kin/UE_ADLdatabase into "
    "data/ue-adl) or set DRINKLIB_DATA to your UE-ADL folder"
)
_REPO = Path(__file__).resolve().parents[2]


def ue_adl_search_path() -> list[Path]:
    """The places :func:`find_ue_adl_root` looks for the UE-ADL database, in order.

    1. ``$DRINKLIB_DATA`` (the UE-ADL folder itself): when set, the only place (a wrong setting
       is reported rather than silently replaced by another copy);
    2. ``data/ue-adl`` in the repository (where ``make data`` clones it);
    3. ``$DRINKLIB_SHARED/data/ue-adl``, by default ``../shared/data/ue-adl`` beside the repository.
    """
    if os.environ.get(DATA_ENV):
        return [Path(os.environ[DATA_ENV]).expanduser()]
    shared = Path(os.environ.get(SHARED_ENV) or _REPO.parent / "shared").expanduser()
    return [_REPO / "data" / "ue-adl", shared / "data" / "ue-adl"]


def find_ue_adl_root() -> Path | None:
    """The first folder of :func:`ue_adl_search_path` that holds ``ADLinfo.xlsx``; None if none
    does."""
    return next((p for p in ue_adl_search_path() if (p / "ADLinfo.xlsx").is_file()), None)
