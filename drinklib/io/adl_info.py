"""The UE-ADL participant sheet ``ADLinfo.xlsx``: one :class:`ParticipantInfo` per row
(:func:`read_adl_info`; also importable from :mod:`drinklib.io.ue_adl`).

The sheet gives age, gender, height, weight, handedness score, the four arm segment lengths, the
hand used first, the planned task order and notes; participants listed but not (yet) recorded
have only the planned protocol filled in.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import openpyxl

from drinklib.errors import DataError


@dataclass(frozen=True)
class ParticipantInfo:
    """One row of ``ADLinfo.xlsx``.

    Participants listed in the sheet but not (yet) recorded have ``None`` for every measured
    field; only ``hand_to_start`` and ``task_order`` (the planned protocol) are filled for them.

    Attributes
    ----------
    participant : str
    age : int or None
        Years.
    gender : str or None
    height_m : float or None
        Metres.
    weight_kg : float or None
    handedness_score : float or None
        As the sheet gives it (``HandednessScore``).
    segment_lengths_m : dict[str, float or None]
        Keys ``LUA``, ``LLA``, ``RUA``, ``RLA`` (left/right upper arm, lower arm), metres
        (the sheet stores millimetres).
    hand_to_start : str or None
        ``"R"`` or ``"L"``: the hand used first.
    task_order : tuple of str
        e.g. ``("Comb", "Across", "Forward", "Drink")``.
    notes : str or None
    """

    participant: str
    age: int | None
    gender: str | None
    height_m: float | None
    weight_kg: float | None
    handedness_score: float | None
    segment_lengths_m: dict[str, float | None]
    hand_to_start: str | None
    task_order: tuple[str, ...]
    notes: str | None = None

    def arm_lengths_m(self, hand: str) -> tuple[float | None, float | None]:
        """``(upper arm, lower arm)`` length of the ``"R"`` or ``"L"`` arm, metres (None if
        unknown)."""
        return self.segment_lengths_m[f"{hand}UA"], self.segment_lengths_m[f"{hand}LA"]


_INFO_COLUMNS = (
    "Participant",
    "Age",
    "Gender",
    "Height",
    "Weight",
    "HandednessScore",
    "LUA",
    "LLA",
    "RUA",
    "RLA",
    "HandtoStart",
)


def read_adl_info(path) -> dict[str, ParticipantInfo]:
    """Read ``ADLinfo.xlsx`` (first sheet): participant -> :class:`ParticipantInfo`.

    Header names are matched after stripping spaces (the sheet writes ``'Height '``).  Segment
    lengths are stored in millimetres and returned in metres; height is metres in the sheet.

    Raises
    ------
    DataError
        Unreadable workbook, a missing column, or a non-numeric / implausible value (row, column).
    """
    path = Path(path)
    rows = _sheet_rows(path)
    if not rows:
        raise DataError(path, "empty sheet", row=1, expected="a header row")
    header = [str(h).strip() if h is not None else "" for h in rows[0]]
    sheet = _Sheet(path, header, _columns(path, header))
    out = {}
    for r, row in enumerate(rows[1:], start=2):
        pid = row[sheet.col["Participant"]]
        if pid is None or not str(pid).strip():
            continue
        pid = str(pid).strip()
        out[pid] = sheet.participant(row, r, pid)
    return out


def _sheet_rows(path: Path) -> list[tuple]:
    """Every row of the workbook's first sheet, as values."""
    try:
        wb = openpyxl.load_workbook(path, read_only=True, data_only=True)
    except Exception as exc:  # openpyxl raises several unrelated types for a bad file
        raise DataError(
            path, f"cannot open as an xlsx workbook ({exc})", expected="ADLinfo.xlsx"
        ) from exc
    try:
        return list(wb.worksheets[0].iter_rows(values_only=True))
    finally:
        wb.close()


def _columns(path: Path, header: list[str]) -> dict[str, int]:
    """Column index of each of :data:`_INFO_COLUMNS` (a missing one is a DataError)."""
    col = {}
    for name in _INFO_COLUMNS:
        if name not in header:
            raise DataError(
                path,
                "column missing",
                row=1,
                column=name,
                expected=f"columns {', '.join(_INFO_COLUMNS)}",
            )
        col[name] = header.index(name)
    return col


@dataclass(frozen=True)
class _Sheet:
    """The sheet's header and column indices, to read its rows (``path`` is named in errors)."""

    path: Path
    header: list[str]
    col: dict[str, int]

    def number(self, row, r: int, name: str, lo: float, hi: float) -> float | None:
        """The number in column ``name`` of ``row`` (sheet row ``r``), None when empty; not a
        number or outside ``lo..hi`` is a DataError."""
        v = row[self.col[name]] if self.col[name] < len(row) else None
        if v is None or (isinstance(v, str) and not v.strip()):
            return None
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise DataError(
                self.path, f"non-numeric value {v!r}", row=r, column=name, expected="a number"
            ) from None
        if not lo <= v <= hi:
            raise DataError(
                self.path,
                f"value {v:g} out of range",
                row=r,
                column=name,
                expected=f"{lo:g}..{hi:g}",
            )
        return v

    def participant(self, row, r: int, pid: str) -> ParticipantInfo:
        """The :class:`ParticipantInfo` of participant ``pid``'s ``row`` (sheet row ``r``)."""
        header, col, number = self.header, self.col, self.number
        age = number(row, r, "Age", 1, 120)
        lengths = {k: number(row, r, k, 100, 700) for k in ("LUA", "LLA", "RUA", "RLA")}
        hand = row[col["HandtoStart"]]
        hand = str(hand).strip().upper() if hand is not None else None
        if hand not in (None, "R", "L"):
            raise DataError(
                self.path, f"hand {hand!r}", row=r, column="HandtoStart", expected="R or L"
            )
        task_cols = sorted(
            (h for h in header if re.fullmatch(r"Task\d+", h)), key=lambda h: int(h[4:])
        )
        notes_col = header.index("Notes") if "Notes" in header else None
        gender = row[col["Gender"]]
        return ParticipantInfo(
            participant=pid,
            age=None if age is None else int(age),
            gender=None if gender is None else str(gender).strip(),
            height_m=number(row, r, "Height", 0.5, 2.5),
            weight_kg=number(row, r, "Weight", 10, 300),
            handedness_score=number(row, r, "HandednessScore", -100, 100),
            segment_lengths_m={k: None if v is None else v / 1000.0 for k, v in lengths.items()},
            hand_to_start=hand,
            task_order=tuple(
                str(row[header.index(t)]).strip()
                for t in task_cols
                if header.index(t) < len(row) and row[header.index(t)] is not None
            ),
            notes=None
            if notes_col is None or notes_col >= len(row) or row[notes_col] is None
            else str(row[notes_col]),
        )
