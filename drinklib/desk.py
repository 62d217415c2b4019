"""The desk frame and the paper's 2-by-3 bottle grid: the one definition synth, robot and app use.

Desk frame
----------
Metres on the desk top, origin at the centre of the bottle grid, ``x`` forward (away from the
user, the direction the user faces), ``y`` to the user's left; it is 2-D (the desk top). A
:class:`DeskFrame` places it in a 3-D host frame: the body frame of a (synthetic) participant
(:func:`drinklib.synth.participants.bottle_grid`) or the robot base frame
(:attr:`drinklib.robot.scene.Scene.desk`). The same desk position therefore keeps its place
relative to the user on both sides.

The grid
--------
Lee & Spiers' protocol: 2 rows (depth) x 3 columns (across), :data:`GRID_SPACING_M` apart. Index
``3 * row + column``: row 0 the near row (``x = -0.05``), row 1 the far row (``x = +0.05``);
column 0 the user's left (``y = +0.10``), 1 the centre, 2 the user's right (``y = -0.10``).

Which "bottle" is which (names used across drinklib)
----------------------------------------------------
* ``bottle_desk_xy`` -- the bottle's position on the desk, desk frame, (2,) m (the app's sliders,
  ``drinklib retarget --bottle`` after mapping from the robot base frame);
* ``bottle_base_xyz`` -- centre of the bottle's base on the desk in a host frame (synth);
* ``grasp_hand_xyz`` -- the hand node at the grasp, body frame: the dataset's ``bottle`` array and
  the landmark generator's "bottle" input (:mod:`drinklib.learn.landmarks`);
* ``bottle_grasp_xyz`` -- the robot tool point at the grasp, robot base frame (the scene's
  ``bottle_grid`` rows, ``grasp height`` above the desk).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRID_ROWS = 2
GRID_COLUMNS = 3
GRID_SPACING_M = 0.10
"""Distance between neighbouring bottle positions, along x (rows) and y (columns), m."""


def grid_xy() -> np.ndarray:
    """The six grid positions in the desk frame.

    Returns
    -------
    ndarray (6, 2), metres, desk frame; index ``3 * row + column`` (module docstring).
    """
    rows = (np.arange(GRID_ROWS) - (GRID_ROWS - 1) / 2) * GRID_SPACING_M
    cols = -(np.arange(GRID_COLUMNS) - (GRID_COLUMNS - 1) / 2) * GRID_SPACING_M
    return np.array([[x, y] for x in rows for y in cols])


@dataclass(frozen=True)
class DeskFrame:
    """The desk frame placed in a host frame (body frame or robot base frame).

    Attributes
    ----------
    origin : tuple (3,)
        Grid centre in the host frame, m; its ``z`` is the height the desk points are put at
        (the desk top for bottle bases, the grasp height for robot grasp points).
    forward : tuple (3,)
        The desk's ``x`` axis (the user's forward) in the host frame; only its horizontal part
        is used. The desk ``y`` axis is ``z x forward`` (the user's left).
    """

    origin: tuple = (0.0, 0.0, 0.0)
    forward: tuple = (1.0, 0.0, 0.0)

    def __post_init__(self):
        o = np.asarray(self.origin, dtype=float)
        f = np.asarray(self.forward, dtype=float)
        if o.shape != (3,) or f.shape != (3,) or np.linalg.norm(f[:2]) < 1e-9:
            raise ValueError(
                f"DeskFrame origin {self.origin} / forward {self.forward}: expected "
                "3-vectors with a horizontal forward direction"
            )

    @property
    def rotation(self) -> np.ndarray:
        """(2, 2) desk xy -> host xy rotation (columns: desk x and y axes in the host frame)."""
        f = np.asarray(self.forward, dtype=float)[:2]
        f = f / np.linalg.norm(f)
        return np.array([[f[0], -f[1]], [f[1], f[0]]])

    def to_host(self, desk_xy) -> np.ndarray:
        """Desk-frame positions (..., 2) m -> host-frame points (..., 3) m, at the origin's z."""
        xy = np.asarray(desk_xy, dtype=float)
        host = xy @ self.rotation.T + np.asarray(self.origin, float)[:2]
        z = np.full(host.shape[:-1] + (1,), float(self.origin[2]))
        return np.concatenate([host, z], axis=-1)

    def to_desk(self, host_xyz) -> np.ndarray:
        """Host-frame points (..., 3) m -> desk-frame positions (..., 2) m (height dropped)."""
        p = np.asarray(host_xyz, dtype=float)[..., :2] - np.asarray(self.origin, float)[:2]
        return p @ self.rotation

    def vector_to_host(self, desk_vec) -> np.ndarray:
        """A desk-frame displacement (..., 2) m -> host-frame displacement (..., 3) m (z = 0)."""
        v = np.asarray(desk_vec, dtype=float) @ self.rotation.T
        return np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], axis=-1)

    def vector_to_desk(self, host_vec) -> np.ndarray:
        """A host-frame displacement (..., 3) m -> desk axes (..., 3) m (x fwd, y left, z up)."""
        v = np.asarray(host_vec, dtype=float)
        return np.concatenate([v[..., :2] @ self.rotation, v[..., 2:]], axis=-1)

    def grid(self) -> np.ndarray:
        """(6, 3) the grid positions in the host frame, m, index as :func:`grid_xy`."""
        return self.to_host(grid_xy())
