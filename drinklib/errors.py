"""The project's errors: bad input (:class:`DataError`, names the file and the place in it) and a
refused robot motion (:class:`SafetyError`, names the frame, the quantity and the limit).

The ``drinklib`` command maps them to one line on stderr and exit codes 2 and 3 (an ``OSError``,
e.g. a full disk, to 4)."""

from __future__ import annotations

from functools import partial
from pathlib import Path


class DataError(ValueError):
    """A file (or directory) does not hold what drinklib expects.

    The message reads ``<path>: <place>: <problem>; expected <expected>`` where the place lists
    whichever of sensor, marker, row, frame, column and key are known, so a user can open the file
    and find the spot.

    Parameters
    ----------
    path : str or Path
        The offending file or directory.
    problem : str
        What is wrong, in words.
    row : int, optional
        1-based line number in the file as a text editor shows it.
    column : str, optional
        Column header (or index) of the offending value (a table: CSV, C3D parameter).
    key : str, optional
        Key (dotted path, e.g. ``data.hash``) of the offending value in a JSON file.
    sensor, marker : str, optional
        IMU sensor / mocap marker concerned.
    frame : int, optional
        Sample index (mocap frame number or IMU sample) concerned.
    expected : str, optional
        What was expected instead.
    """

    def __init__(
        self,
        path,
        problem: str,
        *,
        row: int | None = None,
        column: str | None = None,
        sensor: str | None = None,
        marker: str | None = None,
        frame: int | None = None,
        expected: str | None = None,
        key: str | None = None,
    ):
        self.path = Path(path)
        self.problem = problem
        self.row, self.column, self.sensor, self.key = row, column, sensor, key
        self.marker, self.frame, self.expected = marker, frame, expected
        super().__init__(self._format())

    def __reduce__(self):
        # Rebuilt from the fields when pickled (a joblib worker's error reaching the parent):
        # the default would call DataError(message) and fail there.
        return (
            partial(
                DataError,
                row=self.row,
                column=self.column,
                sensor=self.sensor,
                marker=self.marker,
                frame=self.frame,
                expected=self.expected,
                key=self.key,
            ),
            (self.path, self.problem),
        )

    def _format(self) -> str:
        place = []
        if self.sensor is not None:
            place.append(f"sensor {self.sensor!r}")
        if self.marker is not None:
            place.append(f"marker {self.marker!r}")
        if self.row is not None:
            place.append(f"row {self.row}")
        if self.frame is not None:
            place.append(f"frame {self.frame}")
        if self.column is not None:
            place.append(f"column {self.column!r}")
        if self.key is not None:
            place.append(f"key {self.key!r}")
        text = f"{self.path}: "
        if place:
            text += ", ".join(place) + ": "
        text += self.problem
        if self.expected:
            text += f"; expected {self.expected}"
        return text


class SafetyError(ValueError):
    """A robot trajectory or scene breaks a safety limit; nothing is exported.

    Raised by :mod:`drinklib.robot.safety` (and :mod:`drinklib.robot.retarget`).

    Attributes
    ----------
    frame : int or None, index of the first offending frame (or streamed sample); t : its time (s)
    quantity : str, what was checked; value, limit : floats in SI units (None for a refusal that
        is not a single number against a bound)
    """

    def __init__(
        self,
        message: str,
        *,
        frame: int | None = None,
        t: float | None = None,
        quantity: str = "",
        value: float | None = None,
        limit: float | None = None,
        unit: str = "",
    ):
        self.frame, self.t, self.quantity = frame, t, quantity
        self.value, self.limit, self.unit = value, limit, unit
        super().__init__(message)

    def __reduce__(self):
        # As DataError: keep the fields across a process boundary.
        return (
            partial(
                SafetyError,
                frame=self.frame,
                t=self.t,
                quantity=self.quantity,
                value=self.value,
                limit=self.limit,
                unit=self.unit,
            ),
            (str(self),),
        )

    @classmethod
    def bound(
        cls,
        frame: int,
        t: float,
        quantity: str,
        value: float,
        limit: float,
        unit: str,
        relation: str,
        where: str = "frame",
    ) -> SafetyError:
        """``<where> <frame> (t = ..): <quantity> = <value> <relation> the limit <limit>``."""
        return cls(
            f"{where} {frame} (t = {t:.3f} s): {quantity} = {value:.4f} {unit} {relation} the "
            f"limit {limit:.4f} {unit}; trajectory refused",
            frame=frame,
            t=t,
            quantity=quantity,
            value=value,
            limit=limit,
            unit=unit,
        )
