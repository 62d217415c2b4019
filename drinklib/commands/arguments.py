"""Argument types of the ``drinklib`` commands: every number a user types is checked here.

Each function is an ``argparse`` ``type=``: it turns the text into a value or raises
``argparse.ArgumentTypeError``, which argparse reports as one ``usage`` line plus
``drinklib COMMAND: error: argument --X: ...`` and exit code 2 (the exit code of a
:class:`~drinklib.errors.DataError`). ``nan``, ``inf`` and out-of-range values never reach the
library.
"""

from __future__ import annotations

import argparse
import math


def _number(text: str, kind=float):
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not {'an integer' if kind is int else 'a number'}"
        ) from None
    if kind is float and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite; expected a finite number")
    return value


def finite_float(text: str) -> float:
    """Any finite number (``nan`` / ``inf`` refused)."""
    return _number(text)


def positive_float(text: str) -> float:
    """A finite number > 0."""
    value = _number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text} is not > 0")
    return value


def nonnegative_int(text: str) -> int:
    """An integer >= 0 (seeds, indices)."""
    value = _number(text, int)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text} is negative; expected an integer >= 0")
    return value


def positive_int(text: str) -> int:
    """An integer >= 1 (counts)."""
    value = _number(text, int)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text} is not >= 1")
    return value


def job_count(text: str) -> int:
    """Parallel processes: an integer >= 1, or -1 for all cores (joblib's convention)."""
    value = _number(text, int)
    if value < 1 and value != -1:
        raise argparse.ArgumentTypeError(f"{text} is neither >= 1 nor -1 (all cores)")
    return value


def float_in(lo: float, hi: float, unit: str = ""):
    """Type: a finite number in ``[lo, hi]`` (``unit`` is only shown in the message)."""

    def parse(text: str) -> float:
        value = _number(text)
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(
                f"{text} is outside [{lo:g}, {hi:g}]{' ' + unit if unit else ''}"
            )
        return value

    parse.__name__ = f"number in [{lo:g}, {hi:g}]"
    return parse


def int_in(lo: int, hi: int):
    """Type: an integer in ``[lo, hi]``."""

    def parse(text: str) -> int:
        value = _number(text, int)
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{text} is outside {lo}..{hi}")
        return value

    parse.__name__ = f"integer in {lo}..{hi}"
    return parse


WORKSPACE_M = float_in(-2.0, 2.0, "m")
"""A coordinate in the robot base frame: the UR5e reaches 0.85 m, so beyond 2 m is a typo or a
unit mix-up (millimetres), refused before any solving."""
