"""Safety checks a UR5e trajectory (and its scene) must pass before drinklib exports it.

:func:`check_scene` refuses (raises :class:`SafetyError`), before any solving, a scene whose
bottle grasp point lies below the lowest height the tool may go (the target would have to be
lifted), whose mouth stand-off is shorter than the cup radius, whose mouth is not above the
table, or whose bottle or mouth target is out of the arm's reach (with the distance).

:func:`check_trajectory` refuses a trajectory whose frames **or whose streamed path** (what the
robot is sent: the servo path of :func:`drinklib.robot.timing.servo_path` every 8 ms for
``servoj``, the sampled rest-to-rest trapezoids of :func:`drinklib.robot.timing.movej_path` for
``movej``)

* leave the joint position limits or are not finite,
* exceed the joint speed bound (UR5e: 180 deg/s) or the acceleration bound (``max_accel``, far
  from the user :data:`drinklib.robot.separation.FAR_JOINT_ACCEL`; with the user's body in the
  scene lowered near it by the speed-and-separation law, without it the law's near-body figure
  :data:`drinklib.robot.ur5e.MAX_JOINT_ACCEL` everywhere), or (servo path only: ``movej``
  profiles are the controller's own) the jerk bound :data:`drinklib.robot.timing.MAX_JOINT_JERK`
  (raised with the law's acceleration bound, by the same rule, where the law allows more),
* (``scene.user_body``, streamed path) move a robot capsule or the tool point faster than the
  speed-and-separation law allows at its clearance
  (:func:`drinklib.robot.separation.check_separation`),
* put any moving link frame or the tool point below ``table_height + table_margin``,
* bring the tool point closer to the mouth than the scene's stand-off (minus a 1 mm
  numerical tolerance),
* move the tool point faster than ``face_speed`` inside ``face_radius`` of the mouth (slow
  approach near the face),
* (``scene.user_body``) bring any robot volume closer to the user's body, the desk or another
  non-adjacent link than :class:`drinklib.robot.clearance.ClearanceLimits` allows (capsules of
  :mod:`drinklib.robot.volumes` against :mod:`drinklib.robot.body`; the bottle from the
  trajectory's ``grasp_frame`` on, not at all when it has none).

The error names the first offending frame (or streamed sample), its time, the quantity, the
value and the limit. Link frames are checked as points (no mesh volumes): keep ``table_margin``
above the link radius you care about.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drinklib.errors import SafetyError
from drinklib.robot.scene import Scene
from drinklib.robot.separation import (
    FAR_JOINT_ACCEL,
    MOUTH_TOOLS,
    SeparationLaw,
    check_separation,
    law_clearance_from,
    separation_accel,
)
from drinklib.robot.timing import (
    MAX_JOINT_JERK,
    JointTrajectory,
    ServoPath,
    servo_derivatives,
    servo_path,
    servo_sample_of,
)
from drinklib.robot.ur5e import DH_A, DH_D, JOINT_NAMES, LINK_FRAMES, MAX_JOINT_SPEED, UR5e

STANDOFF_TOLERANCE_M = 1e-3
SPARSE_FROM = 400
"""Paths of this many samples or more get the sparse clearance
(:func:`drinklib.robot.clearance.check_clearance_of`, the same verdicts); fewer (the frames), whose
anchors lie far apart in time, the exact one (as fast there)."""
ARM_SPAN_M = abs(DH_A[1]) + abs(DH_A[2])
"""m, shoulder joint -> wrist centre at full stretch (upper arm + forearm, UR5e DH)."""


@dataclass(frozen=True)
class SafetyLimits:
    """Limits :func:`check_trajectory` enforces (SI units; None = the robot's own).

    Attributes
    ----------
    max_speed : rad/s; max_accel : rad/s^2; max_jerk : rad/s^3 (streamed servo path; with the law
        on and the body in the scene, the bound at the law's near acceleration, raised with it:
        :meth:`drinklib.robot.separation.SeparationLaw.jerk`)
    table_margin : m above the table top every link frame and the tool point must stay.
    face_radius : m around the mouth inside which ``face_speed`` (m/s, tool point) applies.
    separation : the speed-and-separation law (:mod:`drinklib.robot.separation`) checked on the
        streamed path when ``scene.user_body`` is on; it lowers ``max_accel`` (the bound far from
        the user) near the body and bounds link and tool speeds by their clearance. None: off.
    """

    max_speed: float = MAX_JOINT_SPEED
    max_accel: float = FAR_JOINT_ACCEL
    max_jerk: float = MAX_JOINT_JERK
    table_margin: float = 0.02
    face_radius: float = 0.15
    face_speed: float = 0.10
    separation: SeparationLaw | None = SeparationLaw()


@dataclass(frozen=True)
class SafetyReport:
    """Margins of a trajectory that passed (all SI units).

    Attributes
    ----------
    peak_speed : rad/s; peak_accel : rad/s^2; peak_jerk : rad/s^3 (streamed path; NaN for movej,
    whose profile the controller makes); lowest_z : m (link frames and tool point); closest_to_mouth
    : m (tool point); peak_face_speed : m/s inside the face radius (0 if the tool never enters it).
    Speeds and accelerations are the larger of the frames' and the streamed path's.
    body_clearance, gripper_head_clearance, tool_clearance (fingers and bottle to every part but
    the head), desk_clearance, self_clearance : m, the smallest on the streamed path
    (:func:`drinklib.robot.clearance.margins`; NaN when ``scene.user_body`` is off).
    """

    peak_speed: float
    peak_accel: float
    lowest_z: float
    closest_to_mouth: float
    peak_face_speed: float
    peak_jerk: float = float("nan")
    body_clearance: float = float("nan")
    tool_clearance: float = float("nan")
    desk_clearance: float = float("nan")
    self_clearance: float = float("nan")
    gripper_head_clearance: float = float("nan")


class _PosesOnce:
    """``robot`` whose NumPy FK (:meth:`fk_np`, :meth:`fk_links_np`) remembers the last
    configurations it posed (same shape and bytes; a copy is returned): :func:`check_trajectory`
    poses the frames and the streamed path in several checks, each once."""

    def __init__(self, robot: UR5e):
        self._robot, self._memo = robot, {}

    def __getattr__(self, name):
        return getattr(self._robot, name)

    def fk_np(self, q: np.ndarray) -> np.ndarray:
        return self._last("tool", q, self._robot.fk_np)

    def fk_links_np(self, q: np.ndarray) -> np.ndarray:
        return self._last("links", q, self._robot.fk_links_np)

    def _last(self, kind: str, q, fk) -> np.ndarray:
        q = np.atleast_2d(np.asarray(q, dtype=float))
        key = (q.shape, q.tobytes())
        hit = self._memo.get(kind)
        if hit is None or hit[0] != key:
            hit = self._memo[kind] = (key, fk(q))
        return hit[1].copy()


def joint_accel_bound(limits: SafetyLimits, scene: Scene) -> float:
    """rad/s^2, the acceleration bound of every sample: ``limits.max_accel``, or without the user's
    body in the scene (nowhere is known to be far from the person) the law's ``near_accel``."""
    if limits.separation is None or scene.user_body:
        return limits.max_accel
    return min(limits.max_accel, limits.separation.near_accel)


def _first(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


def check_scene(
    scene: Scene,
    bottle: np.ndarray,
    *,
    limits: SafetyLimits = SafetyLimits(),
    floor_clearance: float = 0.03,
) -> None:
    """Refuse a scene that cannot be served without altering a target (module docstring).

    Parameters
    ----------
    scene : the scene (robot base frame).
    bottle : (3,) m, the requested bottle grasp point (robot base frame).
    floor_clearance : m, as :func:`drinklib.robot.retarget.retarget`: targets below
        ``table_height + table_margin + floor_clearance`` would be lifted.

    Raises
    ------
    SafetyError naming the target, its value and the bound.
    """
    bottle = np.asarray(bottle, dtype=float)
    if bottle.shape != (3,) or not np.all(np.isfinite(bottle)):
        raise SafetyError(
            f"bottle grasp point {bottle.tolist()} is not a finite 3-vector (m); refused"
        )
    lowest = scene.table_height + limits.table_margin + floor_clearance
    if bottle[2] < lowest - 1e-9:
        raise SafetyError(
            f"bottle grasp point z = {bottle[2]:.4f} m is below the lowest target height "
            f"{lowest:.4f} m "
            f"(table {scene.table_height:.4f} + margin {limits.table_margin:.3f} + clearance "
            f"{floor_clearance:.3f} m): the bottle must stand on or above the table; refused",
            quantity="bottle height",
            value=float(bottle[2]),
            limit=lowest,
            unit="m",
        )
    if scene.mouth_standoff < scene.bottle_radius:
        raise SafetyError(
            f"mouth stand-off {scene.mouth_standoff:.4f} m is shorter than the cup radius "
            f"{scene.bottle_radius:.4f} m: the cup would hit the face; refused",
            quantity="mouth stand-off",
            value=scene.mouth_standoff,
            limit=scene.bottle_radius,
            unit="m",
        )
    mouth_floor = scene.table_height + limits.table_margin + floor_clearance
    if scene.mouth_xyz[2] < mouth_floor:
        raise SafetyError(
            f"mouth z = {scene.mouth_xyz[2]:.4f} m is not above the table (lowest target height "
            f"{mouth_floor:.4f} m); refused",
            quantity="mouth height",
            value=float(scene.mouth_xyz[2]),
            limit=mouth_floor,
            unit="m",
        )
    for name, target in (("bottle", bottle), ("mouth target", scene.mouth_target)):
        # The wrist centre lies within tcp_offset + the flange offset d6 of the tool point; the
        # shoulder joint sits d1 above the base. Farther than the arm span plus those offsets (and
        # the shoulder's lateral offset d4) no joint configuration can reach it.
        shoulder = np.array([0.0, 0.0, DH_D[0]])
        reach = np.hypot(ARM_SPAN_M, DH_D[3]) + scene.tcp_offset + DH_D[5] + DH_D[4]
        dist = float(np.linalg.norm(target - shoulder))
        if dist > reach:
            raise SafetyError(
                f"{name} at {np.round(target, 4).tolist()} m is out of reach: {dist:.3f} m "
                "from the "
                f"shoulder joint, the UR5e with a {scene.tcp_offset:.3f} m tool reaches at most "
                f"{reach:.3f} m; refused",
                quantity=f"{name} distance",
                value=dist,
                limit=reach,
                unit="m",
            )


def _check_joints(q: np.ndarray, t: np.ndarray, robot: UR5e, where: str) -> None:
    if not np.all(np.isfinite(q)):
        i = _first(~np.isfinite(q).all(axis=1))
        raise SafetyError.bound(
            i, t[i], "joint angle (not finite)", float("nan"), 0.0, "rad", "breaks", where
        )
    for j, name in enumerate(JOINT_NAMES):
        lo, hi = robot.lower[j], robot.upper[j]
        bad = (q[:, j] < lo) | (q[:, j] > hi)
        if bad.any():
            i = _first(bad)
            below = q[i, j] < lo
            raise SafetyError.bound(
                i,
                t[i],
                f"joint {name!r} position",
                q[i, j],
                lo if below else hi,
                "rad",
                "is below" if below else "exceeds",
                where,
            )


def _check_rates(arrays, t: np.ndarray, where: str, to_index=lambda i: i) -> None:
    """Each (array (R, 6), what, limit: scalar or one per row (R,), unit)."""
    for arr, what, lim, unit in arrays:
        lim = np.broadcast_to(np.asarray(lim, dtype=float), (len(arr),))
        over = np.abs(arr) > lim[:, None]
        if over.any():
            row = _first(over.any(axis=1))
            j = int(np.argmax(np.abs(arr[row])))
            i = to_index(row)
            raise SafetyError.bound(
                i,
                t[i],
                f"joint {JOINT_NAMES[j]!r} {what}",
                abs(arr[row, j]),
                float(lim[row]),
                unit,
                "exceeds",
                where,
            )


def _check_geometry(
    q: np.ndarray, t: np.ndarray, scene: Scene, limits: SafetyLimits, robot: UR5e, where: str
) -> tuple[float, float, float]:
    """Table clearance, mouth stand-off and face slow zone; returns (lowest z, closest, face
    speed)."""
    links = robot.fk_links_np(q)
    tool = links[:, -1, :3, 3] + scene.tcp_offset * links[:, -1, :3, 2]
    z = np.concatenate([links[:, :, 2, 3], tool[:, None, 2]], axis=1)
    floor = scene.table_height + limits.table_margin
    low = z < floor
    if low.any():
        i = _first(low.any(axis=1))
        k = int(np.argmin(z[i]))
        name = (LINK_FRAMES + ("tool point",))[k]
        raise SafetyError.bound(
            i, t[i], f"height of {name!r}", z[i, k], floor, "m", "is below", where
        )
    dist = np.linalg.norm(tool - scene.mouth_xyz, axis=1)
    min_dist = scene.mouth_standoff - STANDOFF_TOLERANCE_M
    close = dist < min_dist
    if close.any():
        i = _first(close)
        raise SafetyError.bound(
            i, t[i], "tool point distance to the mouth", dist[i], min_dist, "m", "is below", where
        )
    v = np.linalg.norm(np.gradient(tool, t, axis=0), axis=1)
    near = dist <= limits.face_radius
    fast = near & (v > limits.face_speed)
    if fast.any():
        i = _first(fast)
        raise SafetyError.bound(
            i,
            t[i],
            f"tool speed within {limits.face_radius:.3f} m of the mouth",
            v[i],
            limits.face_speed,
            "m/s",
            "exceeds",
            where,
        )
    return float(z.min()), float(dist.min()), float(v[near].max()) if near.any() else 0.0


def _holding(t: np.ndarray, grasp_s: float) -> np.ndarray:
    """(M,) bool, whether the gripper holds the bottle at times ``t`` (M,) s (from the grasp)."""
    return t >= grasp_s - 1e-9


def _check_clearance(
    q: np.ndarray,
    t: np.ndarray,
    grasp_s: float,
    scene: Scene,
    robot: UR5e,
    where: str,
    to_index=lambda i: i,
):
    """Volumes against the user's body, the desk and each other
    (:mod:`drinklib.robot.clearance`): the margins, and the
    :class:`~drinklib.robot.clearance.Clearance` they came from (None without the user's body),
    whose body distances also give the law's clearance
    (:func:`drinklib.robot.separation.law_clearance_from`)."""
    from drinklib.robot.clearance import check_clearance, check_clearance_of, clearance

    if not scene.user_body:
        nan = {k: float("nan") for k in ("body", "gripper_head", "mouth_tools", "desk", "self")}
        return nan, None
    held = _holding(t, grasp_s)
    if len(q) < SPARSE_FROM:
        c = clearance(q, scene, robot, holding=held)
    else:  # exact where a distance can change the verdict, the margins or the law's clearances
        c = check_clearance_of(q, scene, robot, held, MOUTH_TOOLS)
    tool = robot.fk_np(q)
    tool_z = tool[:, 2, 3] + scene.tcp_offset * tool[:, 2, 2]
    return check_clearance(c, t, tool_z, scene, where=where, to_index=to_index), c


def _check_streamed(
    path: ServoPath,
    grasp_s: float,
    scene: Scene,
    limits: SafetyLimits,
    robot: UR5e,
    max_accel: float,
    streamed_jerk: bool,
):
    """The streamed half of :func:`check_trajectory`; returns the streamed speed, acceleration and
    jerk (:func:`drinklib.robot.timing.servo_derivatives`), (lowest z, closest, face speed) and
    the clearances."""
    where = "streamed sample"
    _check_joints(path.q, path.t, robot, where)
    v, a, j = servo_derivatives(path.q, path.dt)
    rates = [
        (v, "speed (streamed)", limits.max_speed, "rad/s"),
        (a, "acceleration (streamed)", max_accel, "rad/s^2"),
    ]
    law = limits.separation if scene.user_body else None
    if streamed_jerk:
        # With the law, the bound far from the body; the law's own at each sample is checked below.
        top = 1.0 if law is None else law.far_accel / law.near_accel
        rates.append((j, "jerk (streamed)", top * limits.max_jerk, "rad/s^3"))
    _check_rates(rates, path.t, where, lambda row: servo_sample_of(row, len(path.t)))
    geometry = _check_geometry(path.q, path.t, scene, limits, robot, where)
    clear, c = _check_clearance(path.q, path.t, grasp_s, scene, robot, where)
    if law is not None:
        held = _holding(path.t, grasp_s)
        check_separation(
            path.q,
            path.t,
            scene,
            robot,
            law,
            limits.face_radius,
            limits.face_speed,
            a,
            where,
            lambda row: servo_sample_of(row, len(path.t)),
            jerk=j if streamed_jerk else None,
            max_jerk=limits.max_jerk,
            clear=law_clearance_from(path.q, scene, robot, c.body, held),
        )
    return v, a, j, geometry, clear


def check_trajectory(
    traj: JointTrajectory,
    scene: Scene,
    limits: SafetyLimits = SafetyLimits(),
    robot: UR5e | None = None,
    *,
    streamed: ServoPath | None = None,
    streamed_jerk: bool = True,
) -> SafetyReport:
    """Refuse an unsafe trajectory (module docstring); return its margins otherwise.

    The frames are checked first (errors name ``frame i``), then the streamed path (errors name
    ``streamed sample i``).

    Parameters
    ----------
    traj : N frames, q (N, 6) rad with their time stamps t (N,) s.
    scene : table, mouth, stand-off and tool offset (robot base frame).
    streamed : what the robot is sent, q (M, 6) rad every ``dt`` s; default the ``servoj`` path
        :func:`drinklib.robot.timing.servo_path` of ``traj``. Pass
        :func:`drinklib.robot.timing.movej_path` for a ``movej`` program.
    streamed_jerk : check the jerk bound on the streamed path (``servoj``; a ``movej`` profile's
        jerk is the controller's and is not checked).

    Raises
    ------
    SafetyError naming the frame or sample, the quantity, the value and the limit.
    """
    robot = _PosesOnce(robot or UR5e())
    q, t = traj.q, traj.t
    max_accel = joint_accel_bound(limits, scene)
    frame_accel = max_accel
    if limits.separation is not None and scene.user_body:
        frame_accel = np.minimum(max_accel, separation_accel(q, scene, robot, limits.separation))
    _check_joints(q, t, robot, "frame")
    _check_rates(
        (
            (traj.qd, "speed", limits.max_speed, "rad/s"),
            (traj.qdd, "acceleration", frame_accel, "rad/s^2"),
        ),
        t,
        "frame",
    )
    lowest, closest, face = _check_geometry(q, t, scene, limits, robot, "frame")
    _check_clearance(q, t, traj.grasp_s, scene, robot, "frame")

    path = servo_path(traj) if streamed is None else streamed
    v, a, j, (s_lowest, s_closest, s_face), clear = _check_streamed(
        path, traj.grasp_s, scene, limits, robot, max_accel, streamed_jerk
    )
    return SafetyReport(
        peak_speed=float(max(np.abs(traj.qd).max(), np.abs(v).max())),
        peak_accel=float(max(np.abs(traj.qdd).max(), np.abs(a).max())),
        lowest_z=min(lowest, s_lowest),
        closest_to_mouth=min(closest, s_closest),
        peak_face_speed=max(face, s_face),
        peak_jerk=float(np.abs(j).max()) if streamed_jerk else float("nan"),
        body_clearance=clear["body"],
        tool_clearance=clear["mouth_tools"],
        desk_clearance=clear["desk"],
        self_clearance=clear["self"],
        gripper_head_clearance=clear["gripper_head"],
    )
