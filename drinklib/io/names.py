"""Participant, trial and hand names as read from files: never a path.

A participant's name ends up in output names (a run folder per held-out participant, a figure
per trial), so a name read from ``session.json``, a recording's file name or a dataset NPZ's
``participant`` array must not be able to point anywhere: :func:`check_name` refuses path
separators, ``..``, NUL and other control characters where the name is read, on one line naming
the file and the field.
"""

from __future__ import annotations

import unicodedata

from drinklib.errors import DataError

MAX_NAME_LENGTH = 100
"""Characters; a longer participant / trial / hand name is a damaged field."""


def name_problem(value) -> str | None:
    """What makes ``value`` unusable as a name (in words), or None when it is a safe name: a
    non-empty string of at most :data:`MAX_NAME_LENGTH` characters without ``/``, ``\\``, ``..``,
    NUL or other control characters, and not ``.``."""
    if not isinstance(value, str):
        return f"{type(value).__name__} {value!r:.40}"
    if not value.strip():
        return "an empty name"
    if len(value) > MAX_NAME_LENGTH:
        return f"a name of {len(value)} characters"
    for bad, words in (("..", "'..'"), ("/", "a '/'"), ("\\", "a '\\'")):
        if bad in value:
            return f"{value!r:.60} holds {words} (a path, not a name)"
    if value == ".":
        return "'.' (a path, not a name)"
    control = next((c for c in value if unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp")), None)
    if control is not None:
        return f"{value!r:.60} holds the control character {control!r}"
    return None


def check_name(
    path, value, *, column: str, row: int | None = None, what: str = "a participant name"
) -> str:
    """``value`` if it is a safe name (:func:`name_problem`), else DataError naming ``path``, the
    ``column`` (field or key) and the ``row`` when known.

    Parameters
    ----------
    path : path
        The file the name was read from.
    value : object
        The name as read.
    column : str
        Where in the file: a JSON key, an NPZ array (``participant[3]``), ``file name``.
    row : int, optional
        1-based line, for text files.
    what : str
        What the name names, for the message's ``expected`` part.
    """
    problem = name_problem(value)
    if problem is not None:
        raise DataError(
            path,
            problem,
            column=column,
            row=row,
            expected=f"{what}, not a path (no '/', '\\', '..' or control characters, "
            f"at most {MAX_NAME_LENGTH} characters)",
        )
    return value
