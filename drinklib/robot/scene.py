"""The assistive-drinking scene around the UR5e, in the robot base frame (see ``ur5e``).

Default layout (a desk-mounted assistive arm beside a seated user, both facing +x): the
robot's base sits on the desk top (``table_height = 0``), the user sits to the robot's left
(+y) and faces +x like the robot; the 2-by-3 bottle grid (2 rows in depth x 3 columns across,
10 cm pitch, as in the paper's protocol, :mod:`drinklib.desk`) lies on the desk in front of the
user; the mouth is 42 cm above the desk. All lengths are metres, angles radians, frame = robot
base frame.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from drinklib.desk import DeskFrame
from drinklib.errors import DataError
from drinklib.fileio import atomic_write_text, read_json

DEFAULT_DESK = DeskFrame(origin=(0.35, 0.47, 0.08), forward=(1.0, 0.0, 0.0))
"""Desk frame of the default scene: grid centre 35 cm ahead of and 47 cm left of the robot base,
at the 8 cm grasp height (so its grid rows are the default ``bottle_grasp_xyz`` points)."""


def _default_grid() -> tuple[tuple[float, float, float], ...]:
    return tuple(tuple(float(v) for v in p) for p in DEFAULT_DESK.grid())


_SCENE_SHAPES = {
    "robot_base_xyz": (3,),
    "robot_base_yaw": (),
    "table_height": (),
    "table_extent": (4,),
    "bottle_grid": (6, 3),
    "bottle_height": (),
    "bottle_radius": (),
    "mouth": (3,),
    "user_forward": (3,),
    "mouth_standoff": (),
    "tcp_offset": (),
    "home_q": (6,),
    "body_size": (),
}
_SCENE_BOUND = 10.0
"""m / rad; no scene coordinate of a desk-mounted UR5e lies farther (millimetres given as
metres?)."""
_SCENE_RANGES = {
    "bottle_height": (0.01, 1.0),
    "bottle_radius": (0.005, 0.2),
    "mouth_standoff": (0.0, 0.5),
    "tcp_offset": (0.0, 0.5),
    "body_size": (0.6, 1.4),
}


@dataclass(frozen=True)
class Scene:
    """Geometry of the drinking task in the robot base frame.

    Attributes
    ----------
    robot_base_xyz, robot_base_yaw : pose of the robot base in the room (m, rad about z); the
        viewer places the whole scene with it. Every other field is in the robot base frame.
    table_height : desk-top height z (m).
    table_extent : (x_min, x_max, y_min, y_max) of the desk top (m).
    bottle_grid : (6, 3) tool grasp points (``bottle_grasp_xyz``) of the 2-by-3 bottle grid
        (m), index ``3 * row + column`` as :func:`drinklib.desk.grid_xy` (near row first,
        column 0 on the user's left); each is the grasp height above the desk.
    bottle_height, bottle_radius : bottle cylinder (m) for the viewer.
    mouth : (3,) the user's mouth (m).
    user_forward : (3,) unit vector, the direction the user faces (robot base frame).
    mouth_standoff : the tool point stays at least this far from the mouth (m); its target at
        the mouth is ``mouth + mouth_standoff * user_forward``.
    tcp_offset : tool point (grasp centre) distance from ``tool0`` along tool z (m), gripper
        length.
    home_q : (6,) rad, configuration whose IK branch the first frame is solved on.
    body_size : size factor of the user's body model (:mod:`drinklib.robot.body`; 1 = a large
        adult), 0.6..1.4.
    user_shoulder : (3,) m or None, the middle of the user's shoulder line; None: placed from the
        mouth and ``user_forward``.
    user_body : check the robot's clearance to the user's body (:mod:`drinklib.robot.clearance`).
    """

    robot_base_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    robot_base_yaw: float = 0.0
    table_height: float = 0.0
    table_extent: tuple[float, float, float, float] = (-0.30, 0.75, -0.35, 0.95)
    bottle_grid: tuple[tuple[float, float, float], ...] = field(default_factory=_default_grid)
    bottle_height: float = 0.20
    bottle_radius: float = 0.035
    mouth: tuple[float, float, float] = (0.05, 0.65, 0.42)
    user_forward: tuple[float, float, float] = (1.0, 0.0, 0.0)
    mouth_standoff: float = 0.05
    tcp_offset: float = 0.12
    home_q: tuple[float, ...] = (1.2, -1.9, 1.9, -1.6, -1.57, 0.0)
    body_size: float = 1.0
    user_shoulder: tuple[float, float, float] | None = None
    user_body: bool = True

    def __post_init__(self):
        # Types, shapes, finiteness and plausible ranges of every field (a scene JSON is user
        # input); whether the geometry is safe to serve is drinklib.robot.safety.check_scene.
        for name, shape in _SCENE_SHAPES.items():
            value = getattr(self, name)
            try:
                arr = np.asarray(value, dtype=float)
            except (TypeError, ValueError, OverflowError):
                raise ValueError(
                    f"{name} is {value!r:.60}; expected numbers of shape {shape}"
                ) from None
            if isinstance(value, bool) or any(
                isinstance(v, bool) for v in np.ravel(np.asarray(value, dtype=object))
            ):
                raise ValueError(f"{name} is {value!r}; expected numbers, not true/false")
            if arr.shape != shape:
                raise ValueError(f"{name} has shape {arr.shape}; expected {shape}")
            if not np.all(np.abs(arr) <= _SCENE_BOUND):
                raise ValueError(
                    f"{name} is {arr.tolist()}; expected finite values within "
                    f"+-{_SCENE_BOUND:g} (m, rad)"
                )
        if self.user_shoulder is not None:
            sh = np.asarray(self.user_shoulder, dtype=object)
            if (
                sh.shape != (3,)
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in sh)
                or not np.all(np.abs(sh.astype(float)) <= _SCENE_BOUND)
            ):
                raise ValueError(
                    f"user_shoulder is {self.user_shoulder!r:.60}; expected null or 3 numbers "
                    f"within +-{_SCENE_BOUND:g} m"
                )
        if not isinstance(self.user_body, bool):
            raise ValueError(f"user_body is {self.user_body!r:.40}; expected true or false")
        f = np.asarray(self.user_forward, dtype=float)
        if not np.isclose(np.linalg.norm(f), 1.0, atol=1e-6):
            raise ValueError(f"user_forward {self.user_forward} is not a unit 3-vector")
        for name, (lo, hi) in _SCENE_RANGES.items():
            if not lo <= getattr(self, name) <= hi:
                raise ValueError(f"{name} = {getattr(self, name)!r} m; expected {lo:g}..{hi:g} m")

    @property
    def bottles(self) -> np.ndarray:
        """(6, 3) float array, bottle grasp points (m)."""
        return np.asarray(self.bottle_grid, dtype=float)

    @property
    def desk(self) -> DeskFrame:
        """The desk frame (:mod:`drinklib.desk`) in the robot base frame: origin at the centre of
        ``bottle_grid`` (grasp height), x along the horizontal ``user_forward``."""
        return DeskFrame(
            origin=tuple(float(v) for v in self.bottles.mean(axis=0)), forward=self.user_forward
        )

    @property
    def mouth_xyz(self) -> np.ndarray:
        """(3,) float array, the mouth (m)."""
        return np.asarray(self.mouth, dtype=float)

    @property
    def mouth_target(self) -> np.ndarray:
        """(3,) the tool point's target at the mouth: stand-off in front of the face (m)."""
        return self.mouth_xyz + self.mouth_standoff * np.asarray(self.user_forward, dtype=float)

    def to_json(self, path) -> None:
        """Write the scene as JSON (atomic)."""
        atomic_write_text(path, json.dumps(asdict(self), indent=2) + "\n")

    @classmethod
    def from_json(cls, path) -> Scene:
        """Read a scene JSON; keys left out take the defaults.

        Raises
        ------
        DataError naming the file and the offending key.
        """
        path = Path(path)
        data = read_json(path, what="a UTF-8 JSON object with Scene fields")  # size, depth
        if not isinstance(data, dict):
            raise DataError(path, "top level is not an object", expected="a JSON object")
        known = {f.name for f in fields(cls)}
        for key in data:
            if key not in known:
                raise DataError(
                    path, f"unknown key {key!r}", column=key, expected=f"one of {sorted(known)}"
                )
        kwargs = {}
        for key, value in data.items():
            kwargs[key] = (
                tuple(tuple(v) if isinstance(v, list) else v for v in value)
                if isinstance(value, list)
                else value
            )
        try:
            return cls(**kwargs)
        except (TypeError, ValueError) as exc:
            raise DataError(path, str(exc), expected="valid Scene values") from exc
