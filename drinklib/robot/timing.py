"""Time parameterisation of joint paths, the streamed servo path, and the trapezoidal profile.

A joint path of N frames is given a real duration by placing the frames uniformly in time;
frame velocities and accelerations are second-order finite differences (``numpy.gradient``,
which handles uneven spacing). What the robot is sent is not the frames but the **servo path**
(:func:`servo_path`): a clamped cubic spline through the frames (the robot starts and ends at
rest) sampled every :data:`SERVO_DT` s; its speed, acceleration and jerk are the successive
differences of those samples as the controller follows them (:func:`servo_derivatives`).
:func:`retime_within_limits` stretches time until the frames *and* the servo path keep the bounds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from drinklib.robot.ur5e import MAX_JOINT_ACCEL, MAX_JOINT_SPEED

SERVO_DT = 0.008
"""s, the UR e-Series controller period (125 Hz): one ``servoj`` set-point per period."""

MAX_JOINT_JERK = 50.0
"""rad/s^3, jerk bound of the streamed servo path. Not a UR5e datasheet figure (UR publishes no
joint-jerk limit): 20x the acceleration bound per second, i.e. the full acceleration is built up
over at least 0.05 s (6 servo periods), never stepped within one period. With the body model, the
speed-and-separation law raises it with its acceleration bound by the same rule
(:meth:`drinklib.robot.separation.SeparationLaw.jerk`)."""

BASELINE_ACCEL_FRACTION = 0.25
"""Share of each key-frame segment of the paper's IK baselines spent accelerating (and as much
decelerating): :func:`trapezoidal_profile`'s ``accel_fraction``."""

REST_PAD = 3
"""Samples of rest held before and after the servo path when differencing it: the robot is still
before the first set-point and after the last, so starting and stopping count as motion."""

REST_SPEED = 8e-4
"""rad/s (0.05 deg/s, 6.4 microrad per 8 ms period), the fastest the first and the last step of
the servo path may move (every joint): the robot leaves the start and reaches the end at rest.
The clamped spline's end velocity is 0, but with end acceleration ``a`` its last ``dt`` step
still moves at about ``a dt / 2``. Not scaled by ``safety`` (a target, not a hardware bound)."""


@dataclass(frozen=True)
class JointTrajectory:
    """A timed joint trajectory.

    Attributes
    ----------
    t : (N,) s, strictly increasing, starting at 0 (uniform unless retimed near the face)
    q : (N, 6) rad
    qd : (N, 6) rad/s
    qdd : (N, 6) rad/s^2
    grasp_frame : index of the frame at which the bottle is grasped (held from then on); None: the
        trajectory carries no bottle (the clearance check leaves the bottle capsule out). Set by
        :func:`drinklib.robot.retarget.retarget`; lost by re-timing (:func:`timed`).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    grasp_frame: int | None = None

    @property
    def grasp_s(self) -> float:
        """s, when the bottle is grasped (inf when the trajectory carries no bottle)."""
        return float("inf") if self.grasp_frame is None else float(self.t[self.grasp_frame])

    @property
    def duration_s(self) -> float:
        return float(self.t[-1])


def timed(q: np.ndarray, t: np.ndarray) -> JointTrajectory:
    """Joint path ``q`` (N, 6) rad at strictly increasing times ``t`` (N,) s (any spacing)."""
    q, t = np.asarray(q, dtype=float), np.asarray(t, dtype=float)
    if q.ndim != 2 or q.shape[0] < 3 or t.shape != (q.shape[0],):
        raise ValueError(f"q has shape {q.shape}, t {t.shape}; expected (N >= 3, 6) and (N,)")
    if not np.all(np.diff(t) > 0):
        raise ValueError("t is not strictly increasing")
    qd = np.gradient(q, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    return JointTrajectory(t=t - t[0], q=q, qd=qd, qdd=qdd)


def time_parameterise(q: np.ndarray, duration_s: float) -> JointTrajectory:
    """Spread the N frames of ``q`` (N, 6) rad uniformly over ``duration_s`` seconds."""
    if not duration_s > 0:
        raise ValueError(f"duration_s = {duration_s}; expected > 0 s")
    return timed(q, np.linspace(0.0, duration_s, np.asarray(q).shape[0]))


def _face_stretch(
    traj: JointTrajectory,
    tool_xyz: np.ndarray,
    face_xyz: np.ndarray,
    face_radius: float,
    limit: float,
    taper: int,
) -> np.ndarray:
    """Per-interval time-stretch factors (N-1,) >= 1 that bring the tool under ``limit``
    inside the face zone, tapered over ``taper`` intervals so the slow-down is gradual."""
    dt = np.diff(traj.t)
    v = np.linalg.norm(np.gradient(tool_xyz, traj.t, axis=0), axis=1)
    near = np.linalg.norm(tool_xyz - face_xyz, axis=1) <= face_radius
    k_frame = np.where(near, np.maximum(v / limit, 1.0), 1.0)
    return dt * _taper(np.maximum(k_frame[:-1], k_frame[1:]), taper)


@dataclass(frozen=True)
class ServoPath:
    """The set-points streamed to the robot, one per servo period.

    Attributes
    ----------
    t : (M,) s, ``0, dt, 2 dt, ...``, the last one the trajectory's duration.
    q : (M, 6) rad, the clamped cubic spline through the frames sampled at ``t``.
    dt : s, the servo period.
    """

    t: np.ndarray
    q: np.ndarray
    dt: float


def servo_path(traj: JointTrajectory, dt: float = SERVO_DT) -> ServoPath:
    """Sample the clamped cubic spline through ``traj``'s frames every ``dt`` seconds.

    The spline passes through every frame, is C2 (continuous acceleration) and has zero velocity
    at both ends (the robot starts from rest after the approach ``movej`` and stops at the end).
    The last sample is the last frame: a duration that is no multiple of ``dt`` gets one final,
    shorter step (:func:`retime_within_limits` returns durations on the ``dt`` grid).
    """
    spline = CubicSpline(traj.t, traj.q, axis=0, bc_type="clamped")
    ts = np.arange(0.0, traj.duration_s + 1e-9, dt)
    if traj.duration_s - ts[-1] > 1e-9:
        ts = np.r_[ts, traj.duration_s]
    return ServoPath(t=ts, q=spline(ts), dt=float(dt))


def servo_derivatives(q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Speed, acceleration and jerk of set-points ``q`` (M, 6) rad streamed every ``dt`` s.

    The set-points are padded with :data:`REST_PAD` copies of the first and last one (rest before
    and after), then differenced: ``v = dq / dt``, ``a = d^2 q / dt^2``, ``j = d^3 q / dt^3``.

    Returns
    -------
    v, a, j : (M + 2 REST_PAD - 1, 6), (M + 2 REST_PAD - 2, 6), (M + 2 REST_PAD - 3, 6); row ``i``
        of each belongs to set-point ``i - REST_PAD + 1`` (clipped to 0..M-1), see
        :func:`servo_sample_of`.
    """
    q = np.asarray(q, dtype=float)
    pad = np.concatenate(
        [np.repeat(q[:1], REST_PAD, axis=0), q, np.repeat(q[-1:], REST_PAD, axis=0)]
    )
    return (
        np.diff(pad, axis=0) / dt,
        np.diff(pad, 2, axis=0) / dt**2,
        np.diff(pad, 3, axis=0) / dt**3,
    )


def servo_sample_of(row: int, n_samples: int) -> int:
    """The set-point index a row of :func:`servo_derivatives` output belongs to."""
    return int(min(max(row - REST_PAD + 1, 0), n_samples - 1))


def _interval_factors(frame_t: np.ndarray, at_t: np.ndarray, ratio: np.ndarray) -> np.ndarray:
    """Per-interval stretch factors (N-1,) of frames at ``frame_t`` (N,) s: each interval gets
    the largest ``ratio`` (K,) of the streamed samples at ``at_t`` (K,) s inside it, at least 1."""
    k = np.ones(len(frame_t) - 1)
    np.maximum.at(k, np.clip(np.searchsorted(frame_t, at_t) - 1, 0, len(k) - 1), ratio)
    return k


def _frame_bound_at(frame_t: np.ndarray, at_t: np.ndarray, bound) -> np.ndarray:
    """A per-frame bound (N, ...) at times ``at_t`` (K,) s: the smaller of the two frames
    bracketing each time (K, ...); a scalar ``bound`` is returned as is."""
    if np.ndim(bound) == 0:
        return bound
    i = np.clip(np.searchsorted(frame_t, at_t) - 1, 0, len(frame_t) - 2)
    return np.minimum(bound[i], bound[i + 1])


def _servo_excess(
    traj: JointTrajectory, max_speed: float, max_accel, max_jerk: float, rest_speed: float
) -> tuple[np.ndarray, float]:
    """Per-interval stretch factors (N-1,) that bring the servo path under the bounds locally,
    and the uniform factor that would do it globally (1 when everything holds). ``max_accel``:
    rad/s^2, a scalar or one bound per frame (N,)."""
    # Checked as it will be streamed: on the servo grid (a shorter final step would understate
    # the end's speed, acceleration and jerk, all differenced over one full period).
    traj = on_servo_grid(traj)
    path = servo_path(traj)
    v, a, j = servo_derivatives(path.q, path.dt)
    rows_t = path.t[[servo_sample_of(row, len(path.t)) for row in range(len(a))]]
    ratios = [
        np.abs(v).max(axis=1) / max_speed,
        np.sqrt(np.abs(a).max(axis=1) / _frame_bound_at(traj.t, rows_t, max_accel)),
        np.cbrt(np.abs(j).max(axis=1) / max_jerk),
    ]
    k_interval = np.ones(len(traj.t) - 1)
    for r in ratios:
        rows = np.flatnonzero(r > 1.0)
        at = path.t[[servo_sample_of(row, len(path.t)) for row in rows]]
        k_interval = np.maximum(k_interval, _interval_factors(traj.t, at, r[rows]))
    # Leaving and reaching rest: the end steps move at ~ a dt / 2, and a stretch k of the end
    # intervals scales the spline's end acceleration a by 1 / k^2.
    end_steps = np.abs(path.q[[1, -1]] - path.q[[0, -2]]).max(axis=1) / np.diff(path.t)[[0, -1]]
    r_end = np.sqrt(end_steps / rest_speed)
    k_interval[0], k_interval[-1] = max(k_interval[0], r_end[0]), max(k_interval[-1], r_end[1])
    return k_interval, max(1.0, float(r_end.max()), max(float(r.max()) for r in ratios))


def _streamed_face_excess(
    traj: JointTrajectory, tool_of, face_xyz: np.ndarray, face_radius: float, limit: float
) -> tuple[np.ndarray, float]:
    """Per-interval stretch factors (N-1,) that bring the *streamed* tool point under ``limit``
    m/s inside the face zone, and the uniform factor that would do it (1 when it holds).

    The frames' tool speed (:func:`_face_stretch`) misses the spline between two frames and a
    zone entered between frames; ``tool_of`` maps set-points (M, 6) rad to tool points (M, 3) m.
    """
    path = servo_path(on_servo_grid(traj))
    tool = tool_of(path.q)
    v = np.linalg.norm(np.gradient(tool, path.t, axis=0), axis=1)
    near = np.linalg.norm(tool - face_xyz, axis=1) <= face_radius
    ratio = np.where(near, v / limit, 1.0)
    over = np.flatnonzero(ratio > 1.0)
    return _interval_factors(traj.t, path.t[over], ratio[over]), max(1.0, float(ratio.max()))


def _taper(k: np.ndarray, taper: int) -> np.ndarray:
    """Widen stretch factors over ``taper`` intervals each side so the slow-down is gradual."""
    if taper <= 0:
        return k
    pad = np.pad(k, taper, mode="edge")
    return np.array([pad[i : i + 2 * taper + 1].max() for i in range(len(k))])


def _retime_with_caps(
    traj, caps, limits: tuple, safety: float, face, tool_xyz, dt: float
) -> JointTrajectory:
    """:func:`retime_within_limits` with the law's bounds ``caps``: planned from scratch by
    :func:`drinklib.robot.tempo.plan_within_limits`; ``limits`` are (speed, acceleration, jerk,
    rest speed), ``safety`` already applied."""
    from drinklib.robot.tempo import StreamBounds, plan_within_limits

    bounds = StreamBounds(
        max_speed=limits[0],
        accel=np.minimum(safety * np.asarray(caps.accel, float), limits[1]),
        max_jerk=limits[2] * np.asarray(caps.jerk_scale, float),
        rest_speed=limits[3],
        point_scale=safety,
        face=face,
        tool_xyz=tool_xyz,
    )
    return on_servo_grid(plan_within_limits(traj.q, caps, bounds), dt)


def retime_within_limits(
    traj: JointTrajectory,
    *,
    max_speed: float = MAX_JOINT_SPEED,
    max_accel: float = MAX_JOINT_ACCEL,
    max_jerk: float = MAX_JOINT_JERK,
    safety: float = 0.9,
    tool_xyz: np.ndarray | None = None,
    face_xyz: np.ndarray | None = None,
    face_radius: float = 0.0,
    face_speed: float = np.inf,
    tool_of=None,
    taper: int = 5,
    max_rounds: int = 12,
    dt: float = SERVO_DT,
    caps=None,
) -> JointTrajectory:
    """Slow ``traj`` down (never speed it up) until the bounds hold with a ``safety`` factor.

    Each round: (1) the whole trajectory is stretched uniformly (speed scales with 1/k,
    acceleration with 1/k^2) for the frame bounds ``max_speed`` rad/s and ``max_accel`` rad/s^2;
    (2) inside the face zone (``tool_xyz`` (N, 3) m within ``face_radius`` m of ``face_xyz``)
    time is stretched locally so the tool point moves at most ``safety * face_speed`` m/s, at
    the frames and, with ``tool_of`` (set-points (M, 6) rad -> tool points (M, 3) m), along the
    streamed path too (the spline between frames, a zone entered between frames);
    (3) where the streamed servo path (:func:`servo_path`) breaks the speed, acceleration or
    jerk bound (``max_jerk`` rad/s^3; typically where the robot starts or stops), or its first or
    last step moves faster than :data:`REST_SPEED`, the intervals concerned are stretched
    locally. Local stretches are widened by ``taper`` intervals each side.
    Rounds repeat until nothing changes (central differences couple neighbouring intervals);
    whatever still breaks a bound after ``max_rounds`` is removed by one uniform stretch. The
    uniform stretch comes first so that intervals already slowed for the face are not slowed
    again by a later uniform factor. The duration is finally rounded up to the ``dt`` grid.

    With ``caps`` (:class:`drinklib.robot.separation.SpeedCaps`: per-frame acceleration bounds
    and speed bounds of tracked points, the speed-and-separation law) the rounds above are not
    used: the path is planned from scratch (faster or slower than ``traj``) by
    :func:`drinklib.robot.tempo.plan_within_limits`, which holds the frames and the streamed path
    to the same bounds (the acceleration bound per frame, at most ``max_accel``) and the tracked
    points to ``safety`` times theirs; ``taper`` and ``max_rounds`` do not apply.

    Returns
    -------
    JointTrajectory with the same q (N, 6) rad and new t (N,) s.
    """
    use_face = tool_xyz is not None and face_xyz is not None and np.isfinite(face_speed)
    face = (tool_of, face_xyz, face_radius, safety * face_speed) if use_face else None
    limits = (safety * max_speed, safety * max_accel, safety * max_jerk, REST_SPEED)
    if caps is not None:
        return _retime_with_caps(
            traj, caps, limits, safety, face, tool_xyz if use_face else None, dt
        )
    for _ in range(max_rounds):
        traj, changed = _retime_round(traj, limits, face, tool_xyz, taper)
        if not changed:
            break
    _, k = _servo_excess(traj, *limits)
    k = max(
        k,
        np.abs(traj.qd).max() / limits[0],
        float(np.sqrt((np.abs(traj.qdd).max(axis=1) / limits[1]).max())),
    )
    if face is not None and tool_of is not None:
        k = max(k, _streamed_face_excess(traj, *face)[1])
    if k > 1.0 + 1e-9:
        traj = timed(traj.q, traj.t * k)
    return on_servo_grid(traj, dt)


def _stretched(traj: JointTrajectory, k_interval: np.ndarray, taper: int) -> JointTrajectory:
    """``traj`` with each interval ``i`` made ``k_interval[i]`` times longer (tapered)."""
    return timed(traj.q, np.r_[0.0, np.cumsum(np.diff(traj.t) * _taper(k_interval, taper))])


def _retime_round(
    traj: JointTrajectory, limits: tuple, face, tool_xyz, taper: int
) -> tuple[JointTrajectory, bool]:
    """One round of :func:`retime_within_limits` without ``caps``, steps (1)-(3); ``face`` is
    None or (tool_of, face_xyz, face_radius, safety * face_speed). Returns (traj, changed)."""
    changed = False
    k = max(
        1.0,
        np.abs(traj.qd).max() / limits[0],
        float(np.sqrt(np.abs(traj.qdd).max() / limits[1])),
    )
    if k > 1.0 + 1e-9:
        traj, changed = timed(traj.q, traj.t * k), True
    if face is not None:
        step = _face_stretch(traj, tool_xyz, face[1], face[2], face[3], taper)
        if not np.allclose(step, np.diff(traj.t)):
            traj, changed = timed(traj.q, np.r_[0.0, np.cumsum(step)]), True
    k_interval, _ = _servo_excess(traj, *limits)
    if (k_interval > 1.0 + 1e-9).any():
        traj, changed = _stretched(traj, k_interval, taper), True
    # The streamed tool point needs forward kinematics of every set-point: checked only once
    # the cheaper bounds hold, so once or twice per motion rather than every round.
    if not changed and face is not None and face[0] is not None:
        k_face = _streamed_face_excess(traj, *face)[0]
        if (k_face > 1.0 + 1e-9).any():
            traj, changed = _stretched(traj, k_face, taper), True
    return traj, changed


@dataclass(frozen=True)
class MoveJSegment:
    """One ``movej(q, a=accel, v=speed, r=0)`` of the exported program: rest to rest.

    Attributes
    ----------
    q : (6,) rad, the waypoint moved to.
    accel : rad/s^2 and speed : rad/s of the leading axis (the joint that moves furthest), as
        URScript's ``movej`` takes them; the other joints follow in proportion.
    duration_s : s, the trapezoid's duration (accelerate, cruise, decelerate).
    """

    q: np.ndarray
    accel: float
    speed: float
    duration_s: float


def movej_segments(
    traj: JointTrajectory,
    stride: int,
    *,
    max_speed: float = MAX_JOINT_SPEED,
    max_accel: float = MAX_JOINT_ACCEL,
    safety: float = 0.9,
) -> list[MoveJSegment]:
    """The rest-to-rest ``movej`` moves through every ``stride``-th frame (and the last).

    Each move keeps the frames' time between its waypoints when a trapezoid with acceleration
    ``safety * max_accel`` can do it, and otherwise takes the shortest trapezoid (speed at most
    ``safety * max_speed``): with blend radius 0 the robot stops at every waypoint, so a move
    timed only by ``t=`` would imply accelerations above the bound. The leading joint never
    moves faster than ``safety`` times the frames' speed over the segment (so the face slow zone
    keeps holding),
    which can make a move longer than its frames. Waypoints the robot is already at are dropped.
    """
    idx = np.unique(np.r_[np.arange(0, len(traj.t), stride), len(traj.t) - 1])
    A, V = safety * max_accel, safety * max_speed
    out = []
    for a, b in zip(idx[:-1], idx[1:]):
        step = np.abs(traj.q[b] - traj.q[a])
        delta, lead = float(step.max()), int(np.argmax(step))
        if delta < 1e-9:
            continue
        # Never faster than the frames themselves move the leading joint there: the frames were
        # slowed for the face zone, and a straight joint line at the same speed stays as slow.
        # (times ``safety``: a joint-space line does not move the tool exactly as the frames do.)
        cap = min(V, safety * float(np.abs(traj.qd[a : b + 1, lead]).max()))
        want = float(traj.t[b] - traj.t[a])
        if A * want * want >= 4.0 * delta:
            v = min(cap, (A * want - np.sqrt(A * A * want * want - 4.0 * A * delta)) / 2.0)
        else:
            v = min(cap, np.sqrt(delta * A))
        out.append(
            MoveJSegment(q=traj.q[b].copy(), accel=A, speed=float(v), duration_s=delta / v + v / A)
        )
    return out


def movej_path(
    q_start: np.ndarray, segments: list[MoveJSegment], dt: float = SERVO_DT
) -> ServoPath:
    """Where the robot is every ``dt`` s while it executes ``segments`` from ``q_start`` (6,) rad:
    each segment a joint-space straight line timed by its leading axis' trapezoid
    (:func:`trapezoidal_profile`); the last sample is the final waypoint.

    Returns
    -------
    ServoPath with q (M, 6) rad at t (M,) s, uniform every ``dt``.
    """
    starts = np.cumsum([0.0] + [seg.duration_s for seg in segments])
    ts = np.arange(0.0, starts[-1] + dt - 1e-9, dt)
    q = np.repeat(np.asarray(q_start, float)[None], len(ts), axis=0)
    prev = np.asarray(q_start, float)
    for k, seg in enumerate(segments):
        inside = ts > starts[k] - 1e-12
        s, _, _ = trapezoidal_profile(
            ts[inside] - starts[k],
            seg.duration_s,
            # A triangular move (speed sqrt(delta * accel)) is 0.5 up to rounding.
            accel_fraction=min(0.5, (seg.speed / seg.accel) / seg.duration_s),
        )
        q[inside] = prev + s[:, None] * (seg.q - prev)
        prev = seg.q
    return ServoPath(t=ts, q=q, dt=float(dt))


def grid_times(t: np.ndarray, dt: float = SERVO_DT) -> np.ndarray:
    """Frame times ``t`` (N,) s from 0 stretched uniformly (by less than one period) to a duration
    on the ``dt`` grid; ``t`` itself when it already ends on the grid."""
    periods = np.ceil(t[-1] / dt - 1e-6)
    if abs(periods * dt - t[-1]) < 1e-9:
        return t
    return t * (periods * dt / t[-1])


def on_servo_grid(traj: JointTrajectory, dt: float = SERVO_DT) -> JointTrajectory:
    """``traj`` stretched uniformly (by less than one period) to a duration on the ``dt`` grid
    (:func:`grid_times`)."""
    t = grid_times(traj.t, dt)
    return traj if t is traj.t else timed(traj.q, t)


def stretch_to(traj: JointTrajectory, duration_s: float) -> JointTrajectory:
    """``traj`` stretched uniformly to ``duration_s`` s (>= its duration: slower is always safe)."""
    if duration_s < traj.duration_s - 1e-9:
        raise ValueError(f"cannot shorten a {traj.duration_s:.3f} s trajectory to {duration_s} s")
    return timed(traj.q, traj.t * (duration_s / traj.duration_s))


def trapezoidal_profile(
    t: np.ndarray, duration_s: float, accel_fraction: float = 0.25
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trapezoidal velocity profile of a path parameter s: 0 -> 1 over ``duration_s``.

    Three phases: constant acceleration for ``ta = accel_fraction * T``, cruise at
    ``v = 1 / (T - ta)``, constant deceleration for the last ``ta`` (symmetric, so
    ``accel_fraction <= 0.5``; 0.5 is the triangular profile). Acceleration magnitude
    ``a = v / ta``.

    Parameters
    ----------
    t : (M,) s, times (clipped to [0, T]).
    duration_s : T, s.
    accel_fraction : ta / T.

    Returns
    -------
    s, sd, sdd : (M,) arrays, the path parameter (unitless), its rate (1/s) and
        acceleration (1/s^2).
    """
    if not 0.0 < accel_fraction <= 0.5:
        raise ValueError(f"accel_fraction = {accel_fraction}; expected in (0, 0.5]")
    T = float(duration_s)
    ta = accel_fraction * T
    v = 1.0 / (T - ta)
    a = v / ta
    t = np.clip(np.asarray(t, dtype=float), 0.0, T)
    s = np.where(
        t < ta,
        0.5 * a * t**2,
        np.where(t <= T - ta, 0.5 * a * ta**2 + v * (t - ta), 1.0 - 0.5 * a * (T - t) ** 2),
    )
    sd = np.where(t < ta, a * t, np.where(t <= T - ta, v, a * (T - t)))
    sdd = np.where(t < ta, a, np.where(t <= T - ta, 0.0, -a))
    return s, sd, sdd


def key_frame_parameter(
    n: int, key_frames, accel_fraction: float = BASELINE_ACCEL_FRACTION
) -> tuple[np.ndarray, np.ndarray]:
    """Segment and trapezoidal path parameter of every frame of a motion through key frames.

    The motion of ``n`` frames passes through key poses at the frames ``key_frames``; each
    segment between consecutive keys is timed by :func:`trapezoidal_profile` over its own
    frame count (the paper's IK baselines: every segment starts and stops at rest).

    Parameters
    ----------
    n : int, frames.
    key_frames : sequence of K int, strictly increasing from 0 to ``n - 1``.
    accel_fraction : see :func:`trapezoidal_profile`.

    Returns
    -------
    segment : (n,) int in [0, K - 2], the segment each frame lies on (a key frame other than
        the last starts its segment).
    s : (n,) float in [0, 1], the path parameter along that segment.
    """
    keys = np.asarray(key_frames, dtype=int)
    if (
        keys.ndim != 1
        or len(keys) < 2
        or keys[0] != 0
        or keys[-1] != n - 1
        or np.any(np.diff(keys) <= 0)
    ):
        raise ValueError(f"key frames {keys.tolist()} must increase from 0 to {n - 1}")
    segment = np.clip(np.searchsorted(keys, np.arange(n), side="right") - 1, 0, len(keys) - 2)
    s = np.zeros(n)
    for k in range(len(keys) - 1):
        idx = np.arange(keys[k], keys[k + 1] + 1)
        s[idx] = trapezoidal_profile(idx - keys[k], float(keys[k + 1] - keys[k]), accel_fraction)[0]
    return segment, s


def interpolate_key_frames(
    key_values, key_frames, n: int, accel_fraction: float = BASELINE_ACCEL_FRACTION
) -> np.ndarray:
    """Straight lines between key values, each segment timed by :func:`trapezoidal_profile`.

    The one interpolation of the paper's baselines: joint angles (the joint-space IK baselines
    of the UR5e and of the human arm) or points (the task-space straight lines).

    Parameters
    ----------
    key_values : (K, ...) array, the values at the key frames (rad, m, ...).
    key_frames : sequence of K int, strictly increasing from 0 to ``n - 1``.
    n : int, frames.
    accel_fraction : see :func:`trapezoidal_profile`.

    Returns
    -------
    (n, ...) array, same unit as ``key_values``; equal to ``key_values[k]`` at ``key_frames[k]``.
    """
    v = np.asarray(key_values, dtype=float)
    if len(v) != len(key_frames):
        raise ValueError(f"{len(v)} key values for {len(key_frames)} key frames")
    segment, s = key_frame_parameter(n, key_frames, accel_fraction)
    s = s.reshape(-1, *([1] * (v.ndim - 1)))
    return v[segment] + s * (v[segment + 1] - v[segment])
