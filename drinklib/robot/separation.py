"""Speed and separation (ISO/TS 15066 style): allowed speeds grow with the clearance to the user.

One speed law (:class:`SeparationLaw`), used by the retiming (:mod:`drinklib.robot.timing`, via
:func:`separation_caps`) and by the safety check (:func:`check_separation`, called from
:func:`drinklib.robot.safety.check_trajectory`):

* **link speed**: every end point of every moving robot capsule (:mod:`drinklib.robot.volumes`)
  moves at most
  ``v(d) = clip(near_speed + (d - near_clearance) / stop_time, near_speed, far_speed)`` m/s,
  ``d`` the capsule's clearance to the user's body (:mod:`drinklib.robot.clearance`). The
  slope ``1 / stop_time`` is speed and separation monitoring's rule: the robot must be able to stop
  within the separation it has left. The gripper, the fingers and the bottle are measured without
  the head (they bring the drink to the mouth; near it the face zone below bounds them).
* **tool speed**: the tool point moves at most ``face_speed`` m/s within ``face_radius`` m of the
  mouth (the face slow zone of :class:`drinklib.robot.safety.SafetyLimits`), and beyond it
  ``face_speed + (r - face_radius) / stop_time`` up to ``far_speed``, ``r`` its distance to the
  mouth.
* **joint acceleration**: every joint at most ``near_accel`` rad/s^2 while the smallest capsule
  clearance is at most ``near_clearance``, rising linearly with it to ``far_accel`` at
  ``far_clearance`` and beyond.
* **joint jerk** (streamed path): ``max_jerk`` (:data:`drinklib.robot.timing.MAX_JOINT_JERK`) at
  ``near_accel`` and in proportion to the acceleration bound beyond: the full acceleration is
  built up over the same shortest time everywhere.
* joint speed: the UR5e's 180 deg/s everywhere (the link speeds above do the slowing).

The figures and their sources are in ``docs/body_and_clearance.md`` ("Speed and separation").
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from drinklib.errors import SafetyError
from drinklib.robot.body import user_body
from drinklib.robot.clearance import ClearanceLimits, body_distances_np
from drinklib.robot.scene import Scene
from drinklib.robot.timing import MAX_JOINT_JERK
from drinklib.robot.ur5e import LINK_FRAMES, MAX_JOINT_ACCEL
from drinklib.robot.volumes import capsules_from_links_np, robot_capsule_set

FAR_JOINT_ACCEL = 5.0
"""rad/s^2, the joint acceleration bound far from the user (:class:`SeparationLaw`'s ``far_accel``);
not a UR figure (UR publishes none), see ``docs/body_and_clearance.md``."""
MOUTH_TOOLS = ("gripper",) + ClearanceLimits().mouth_tools
"""Capsules whose clearance for the link-speed law leaves the head out (the face zone bounds
them)."""


@dataclass(frozen=True)
class SeparationLaw:
    """Clearance-dependent speed and acceleration bounds (module docstring); SI units.

    Attributes
    ----------
    near_clearance : m, at or below it links move at ``near_speed`` and joints accelerate at
        ``near_accel``.
    far_clearance : m, at or beyond it joints may accelerate at ``far_accel``.
    near_speed, far_speed : m/s, link and tool point speed near the body / far from it.
    stop_time : s, slope of the speed law: each ``stop_time * 1 m/s`` of extra clearance allows
        1 m/s more.
    near_accel, far_accel : rad/s^2, joint acceleration bound near / far from the body.
    margin : m taken off the frames' clearance when the retiming plans (the streamed spline
        between two frames may pass a little closer than either).
    """

    near_clearance: float = 0.05
    far_clearance: float = 0.10
    near_speed: float = 0.25
    far_speed: float = 1.0
    stop_time: float = 0.15
    near_accel: float = MAX_JOINT_ACCEL
    far_accel: float = FAR_JOINT_ACCEL
    margin: float = 0.01

    def link_speed(self, d) -> np.ndarray:
        """m/s allowed for a capsule with clearance ``d`` (any shape, m) to the body."""
        v = self.near_speed + (np.asarray(d, float) - self.near_clearance) / self.stop_time
        return np.clip(v, self.near_speed, self.far_speed)

    def tool_speed(self, r, face_radius: float, face_speed: float) -> np.ndarray:
        """m/s allowed for the tool point at distance ``r`` (any shape, m) from the mouth."""
        v = face_speed + (np.asarray(r, float) - face_radius) / self.stop_time
        return np.clip(v, face_speed, max(face_speed, self.far_speed))

    def accel(self, d) -> np.ndarray:
        """rad/s^2 allowed on every joint at a smallest capsule clearance ``d`` (any shape, m)."""
        x = np.clip(
            (np.asarray(d, float) - self.near_clearance)
            / (self.far_clearance - self.near_clearance),
            0.0,
            1.0,
        )
        return self.near_accel + x * (self.far_accel - self.near_accel)

    def jerk(self, d, max_jerk: float = MAX_JOINT_JERK) -> np.ndarray:
        """rad/s^3 allowed on every joint at a smallest capsule clearance ``d`` (any shape, m):
        ``max_jerk`` at ``near_accel``, in proportion to :meth:`accel` beyond (the same shortest
        build-up time of the full acceleration, ``near_accel / max_jerk``, everywhere)."""
        return max_jerk * self.accel(d) / self.near_accel


def law_clearance(
    q: np.ndarray, scene: Scene, robot
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Per-capsule clearance the law uses, and the capsule end points, at ``q`` (M, 6) rad.

    The held bottle is always included (conservative: it only lowers clearances).

    Returns
    -------
    d : (M, L) m, each moving capsule's clearance to the nearest body part (head left out for
        :data:`MOUTH_TOOLS`).
    points : (M, L, 2, 3) m, the capsules' end points (robot base frame).
    names : (L,) the capsule names.
    """
    caps, body = robot_capsule_set(scene, holding=True), user_body(scene)
    a, b = capsules_from_links_np(robot.fk_links_np(np.atleast_2d(q)), caps)
    return _law_of(body_distances_np(a, b, caps, body), a, b, caps, body)


def law_clearance_from(
    q: np.ndarray, scene: Scene, robot, body_d: np.ndarray, held: np.ndarray
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """:func:`law_clearance` of ``q`` (M, 6) rad from the body distances ``body_d`` (M, L, K) m
    the clearance check already has (:func:`drinklib.robot.clearance.clearance`, whose bottle
    distances are inf where ``held`` (M,) is False: only those are computed again)."""
    caps, body = robot_capsule_set(scene, holding=True), user_body(scene)
    a, b = capsules_from_links_np(robot.fk_links_np(np.atleast_2d(q)), caps)
    d_body = np.array(body_d, dtype=float, copy=True)
    off = ~np.asarray(held, dtype=bool)
    if "bottle" in caps.names and off.any():
        k = [caps.index("bottle")]
        one = dataclasses.replace(
            caps, names=("bottle",), frame=caps.frame[k], a=caps.a[k], b=caps.b[k], r=caps.r[k]
        )
        d_body[off, k[0]] = body_distances_np(a[off][:, k], b[off][:, k], one, body)[:, 0]
    return _law_of(d_body, a, b, caps, body)


def _law_of(d_body, a, b, caps, body) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """:func:`law_clearance` from every capsule's body distances (M, L, K) and end points."""
    head = np.array(body.names) == "head"
    tools = np.isin(caps.names, MOUTH_TOOLS)
    d_body = np.where((tools[:, None] & head[None])[None], np.inf, d_body)
    moving = np.array([n != "base" for n in caps.names])
    pts = np.stack([a, b], axis=2)
    return d_body.min(axis=2)[:, moving], pts[:, moving], tuple(np.array(caps.names)[moving])


def capsule_points(q: np.ndarray, scene: Scene, robot) -> np.ndarray:
    """(M, L, 2, 3) m, the end points of the moving capsules of :func:`law_clearance` (same order)
    at configurations ``q`` (M, 6) rad, without the clearances."""
    caps = robot_capsule_set(scene, holding=True)
    a, b = capsules_from_links_np(robot.fk_links_np(np.atleast_2d(q)), caps)
    moving = np.array([n != "base" for n in caps.names])
    return np.stack([a, b], axis=2)[:, moving]


def separation_accel(q: np.ndarray, scene: Scene, robot, law: SeparationLaw) -> np.ndarray:
    """(M,) rad/s^2, the law's joint acceleration bound at configurations ``q`` (M, 6) rad."""
    return law.accel(law_clearance(q, scene, robot)[0].min(axis=1))


@dataclass(frozen=True)
class SpeedCaps:
    """Per-frame bounds of one joint path for :func:`drinklib.robot.timing.retime_within_limits`.

    Attributes
    ----------
    accel : (N,) rad/s^2, the joint acceleration bound at each frame.
    point_speed : (N, P) m/s, the speed bound of each tracked point at each frame.
    points_of : maps set-points (M, 6) rad to the tracked points (M, P, 3) m.
    jerk_scale : (N,) the law's jerk bound at each frame over the near-body one
        (:meth:`SeparationLaw.jerk`), i.e. ``accel / near_accel``.
    """

    accel: np.ndarray
    point_speed: np.ndarray
    points_of: object
    jerk_scale: np.ndarray | float = 1.0


def separation_caps(
    q: np.ndarray, scene: Scene, robot, law: SeparationLaw, face_radius: float, face_speed: float
) -> SpeedCaps:
    """The law's bounds (:class:`SpeedCaps`) at the frames ``q`` (N, 6) rad; tracked points: every
    moving capsule's two end points, then the tool point. Clearances less ``law.margin``."""
    d, _, _ = law_clearance(q, scene, robot)
    d = d - law.margin
    tool = _tool_points(q, scene, robot)
    r = np.linalg.norm(tool - scene.mouth_xyz, axis=1) - law.margin
    caps = np.concatenate(
        [
            np.repeat(law.link_speed(d), 2, axis=1),
            law.tool_speed(r, face_radius, face_speed)[:, None],
        ],
        axis=1,
    )

    accel = law.accel(d.min(axis=1))
    return SpeedCaps(
        accel=accel,
        point_speed=caps,
        points_of=_tracked_points(scene, robot),
        jerk_scale=accel / law.near_accel,
    )


def _tracked_points(scene: Scene, robot):
    """The map of set-points (M, 6) rad to the tracked points (M, P, 3) m of
    :func:`separation_caps` (:func:`capsule_points` flattened, then the tool point), from one link
    FK per call: each link frame's points as one (3M, 4) @ (4, n) product."""
    caps = robot_capsule_set(scene, holding=True)
    moving = np.array([n != "base" for n in caps.names])
    frame = np.r_[np.repeat(caps.frame[moving], 2), LINK_FRAMES.index("tool0")]
    local = np.concatenate(
        [
            np.stack([caps.a[moving], caps.b[moving]], axis=1).reshape(-1, 3),
            [[0.0, 0.0, scene.tcp_offset]],
        ]
    )
    if (frame < 0).any():  # a moving capsule in the base frame: the general path

        def points_of(qs):
            pts = capsule_points(qs, scene, robot)
            return np.concatenate(
                [pts.reshape(len(qs), -1, 3), _tool_points(qs, scene, robot)[:, None]], axis=1
            )

        return points_of
    homog = np.c_[local, np.ones(len(local))]
    groups = [(f, np.flatnonzero(frame == f)) for f in np.unique(frame)]
    order = np.argsort(np.concatenate([idx for _, idx in groups]))

    def points_of(qs):
        links = robot.fk_links_np(np.atleast_2d(qs))
        m = len(links)
        parts = [
            (links[:, f, :3, :].reshape(3 * m, 4) @ homog[idx].T).reshape(m, 3, -1)
            for f, idx in groups
        ]
        return np.ascontiguousarray(np.concatenate(parts, axis=2)[:, :, order].transpose(0, 2, 1))

    return points_of


def _tool_points(q, scene: Scene, robot) -> np.ndarray:
    T = robot.fk_np(np.atleast_2d(q))
    return T[:, :3, 3] + scene.tcp_offset * T[:, :3, 2]


def check_separation(
    q: np.ndarray,
    t: np.ndarray,
    scene: Scene,
    robot,
    law: SeparationLaw,
    face_radius: float,
    face_speed: float,
    accel: np.ndarray,
    where: str = "streamed sample",
    accel_index=lambda i: i,
    *,
    jerk: np.ndarray | None = None,
    max_jerk: float = MAX_JOINT_JERK,
    clear: tuple | None = None,
) -> dict[str, float]:
    """Refuse (SafetyError) the first sample of ``q`` (M, 6) rad at ``t`` (M,) s whose capsule or
    tool point moves faster than the law allows, or whose joint acceleration ``accel`` (K, 6)
    rad/s^2 (row ``i`` belongs to sample ``accel_index(i)``) or jerk ``jerk`` (K', 6) rad/s^3 (same
    row mapping; None: not checked) exceeds the law's bound at that sample (the jerk's:
    :meth:`SeparationLaw.jerk` with ``max_jerk`` at the near-body acceleration). ``clear``: the
    :func:`law_clearance` of ``q`` when the caller has it (:func:`law_clearance_from`).

    Returns the largest ratio of speed to its bound (``link``, ``tool``), of acceleration
    (``accel``) and of jerk (``jerk``, with ``jerk`` given).
    """
    d, pts, names = law_clearance(q, scene, robot) if clear is None else clear
    tool = _tool_points(q, scene, robot)
    v_pts = np.linalg.norm(np.gradient(pts, t, axis=0), axis=-1).max(axis=2)
    v_tool = np.linalg.norm(np.gradient(tool, t, axis=0), axis=1)
    r = np.linalg.norm(tool - scene.mouth_xyz, axis=1)
    d_min = d.min(axis=1)
    checks = [
        ("link", v_pts, law.link_speed(d), "m/s"),
        ("tool", v_tool[:, None], law.tool_speed(r, face_radius, face_speed)[:, None], "m/s"),
    ]
    for key, arr, bound, unit in (
        ("accel", accel, law.accel(d_min), "rad/s^2"),
        ("jerk", jerk, law.jerk(d_min, max_jerk), "rad/s^3"),
    ):
        if arr is not None:
            rows = np.array([accel_index(i) for i in range(len(arr))], dtype=int)
            checks.append((key, np.abs(arr).max(axis=1, keepdims=True), bound[rows, None], unit))
    out = {}
    for key, val, lim, unit in checks:
        ratio = val / lim
        out[key] = float(ratio.max())
        bad = ratio > 1.0 + 1e-9
        if bad.any():
            row = int(np.flatnonzero(bad.any(axis=1))[0])
            k = int(np.argmax(ratio[row]))
            i = row if key in ("link", "tool") else accel_index(row)
            what = _what(key, names[k], d[i, k], d_min[i], r[i])
            _refuse(where, i, t[i], what, val[row, k], lim[row, k], unit)
    return out


def _what(key: str, name: str, d: float, d_min: float, r: float) -> str:
    """The quantity a :func:`check_separation` refusal names."""
    if key == "link":
        return f"speed of {name!r} ({d:.3f} m from the body)"
    if key == "tool":
        return f"tool speed ({r:.3f} m from the mouth)"
    what = "joint acceleration" if key == "accel" else "joint jerk"
    return f"{what} ({d_min:.3f} m from the body)"


def _refuse(where: str, i: int, t: float, what: str, val: float, lim: float, unit: str) -> None:
    val, lim = float(val), float(lim)
    raise SafetyError(
        f"{where} {i} (t = {t:.3f} s): {what} is {val:.4f} {unit}, above the "
        f"speed-and-separation bound {lim:.4f} {unit}; trajectory refused",
        frame=i,
        t=float(t),
        quantity=what,
        value=val,
        limit=lim,
        unit=unit,
    )
