"""The bottle app's inputs: their frames, ranges, default bottle, typed-value checks and the
``drinklib retarget`` arguments that give the same motion (no browser).

Frames
------
* bottle x, y -- the bottle on the desk, **desk frame** (:mod:`drinklib.desk`: origin at the
  grid centre, x forward, y to the user's left), m;
* mouth x, y, z -- the user's mouth, **robot base frame**, m.

``drinklib retarget --bottle X Y`` takes the bottle in the robot base frame instead:
:func:`retarget_arguments` gives the base-frame numbers of the bottle the app shows
(``scene.desk.to_host``, the inverse of the command's ``scene.desk.to_desk``).

Default bottle
--------------
:func:`default_bottle_desk_xy` is the command's default, ``scene.bottles[1]`` (the grid's near
row, centre column), mapped into the desk frame: the app opens on the bottle the command uses
without ``--bottle``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drinklib.learn.landmark_train import POPULATION

DESK_X_RANGE_M = (-0.12, 0.12)
DESK_Y_RANGE_M = (-0.18, 0.18)
"""Slider ranges of the desk frame (grid +- 7-8 cm beyond its outer positions), m."""
MOUTH_RANGE_M = 0.15
"""The mouth sliders reach this far (m) either side of the scene's mouth, per axis."""
PERSON_BLIND = "person-blind"
"""The style choice of the run's own motion (no demonstrations, no sampled style)."""
DEFAULT_BOTTLE_INDEX = 1
"""Row of ``Scene.bottles`` that ``drinklib retarget`` uses without ``--bottle``."""


@dataclass(frozen=True)
class NumberField:
    """One numeric input: its name, frame and allowed range (m)."""

    name: str
    frame: str
    lo: float
    hi: float

    @property
    def label(self) -> str:
        """Slider label naming the frame, e.g. ``bottle x (desk, m)``."""
        return f"{self.name} ({self.frame.removesuffix(' frame').split()[-1]}, m)"

    def allowed(self) -> str:
        return f"allowed {self.lo:+.3f} to {self.hi:+.3f} m, {self.frame}"

    def parse(self, text) -> float:
        """``text`` as a value in range, else ValueError with one line naming the field and
        the allowed range (never clamped: an out-of-range or non-numeric value is refused)."""
        raw = str(text).strip()
        try:
            value = float(raw)
        except ValueError:
            raise ValueError(f"{self.name}: {raw!r} is not a number ({self.allowed()})") from None
        if not math.isfinite(value):
            raise ValueError(f"{self.name}: {raw!r} is not a finite number ({self.allowed()})")
        # Half a display step of slack: the range ends shown to 3 decimals are accepted.
        if not self.lo - 5e-4 <= value <= self.hi + 5e-4:
            raise ValueError(f"{self.name}: {value:g} m is out of range ({self.allowed()})")
        return min(max(value, self.lo), self.hi)


def input_fields(scene) -> dict[str, NumberField]:
    """The app's numeric inputs (bottle x, y; mouth x, y, z) for ``scene``."""
    mouth = np.asarray(scene.mouth_xyz, float)
    fields = {
        "bottle x": NumberField("bottle x", "desk frame", *DESK_X_RANGE_M),
        "bottle y": NumberField("bottle y", "desk frame", *DESK_Y_RANGE_M),
    }
    for axis, m in zip("xyz", mouth):
        lo, hi = round(m - MOUTH_RANGE_M, 6), round(m + MOUTH_RANGE_M, 6)
        fields[f"mouth {axis}"] = NumberField(f"mouth {axis}", "robot base frame", lo, hi)
    return fields


def default_bottle_desk_xy(scene) -> np.ndarray:
    """(2,) desk frame, m: ``drinklib retarget``'s default bottle (module docstring)."""
    xy = scene.desk.to_desk(scene.bottles[DEFAULT_BOTTLE_INDEX])
    return np.round(xy, 9) + 0.0  # no -0.000 readout from a rounding residue


def retarget_arguments(scene, state) -> str:
    """The ``drinklib retarget --run RUN`` arguments that give ``state``'s motion: ``--bottle``
    in the robot base frame, ``--mouth``, and ``--participant`` / ``--style-seed`` when set."""
    bottle = scene.desk.to_host(state.bottle_desk_xy)
    args = ["--bottle", *(_num(v) for v in bottle[:2])]
    args += ["--mouth", *(_num(v) for v in state.mouth_xyz)]
    if state.participant != POPULATION:
        args += ["--participant", state.participant]
    if state.style.startswith("sampled style "):
        args += ["--style-seed", state.style.removeprefix("sampled style ")]
    elif state.style != PERSON_BLIND:
        args += ["--demos", "<the same recordings>"]
    return " ".join(args)


def _num(v) -> str:
    return f"{round(float(v), 3) + 0.0:.3f}"
