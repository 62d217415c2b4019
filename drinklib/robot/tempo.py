"""Jerk-aware time-optimal timing of a joint path under the speed-and-separation law.

:func:`plan_within_limits` is what :func:`drinklib.robot.timing.retime_within_limits` does when it
is given the law's per-frame bounds (:class:`drinklib.robot.separation.SpeedCaps`). The path
``q`` (N, 6) rad is parameterised by the frame index ``s``; its derivatives ``q'``, ``q''``,
``q'''`` come from the cubic spline through the frames in ``s`` (:func:`path_derivatives`). The
path speed ``ds/dt`` is planned per frame (:func:`planned_profile`):

1. a ceiling from every static bound (:func:`speed_ceiling`): joint speed ``|q'| ds/dt``, each
   tracked point's speed, joint acceleration on the curvature alone ``|q''| (ds/dt)^2`` and joint
   jerk on the path's third derivative alone ``|q'''| (ds/dt)^3`` (acceleration and
   jerk bounds per frame, from the law's clearance);
2. a forward pass accelerating and a backward pass decelerating as hard as every joint's
   acceleration bound allows (``q'' (ds/dt)^2 + q' d2s/dt2``), from rest to rest;
3. a windowed minimum then a windowed mean over :data:`SMOOTH_WINDOW_S` **seconds** (not frames):
   the path acceleration then changes over at least that long, which is what keeps the jerk of
   the starts and stops bounded; each mean is over minima of windows that hold the frame itself,
   so the result never exceeds the ceiling.

What the robot is sent is the clamped cubic spline through the timed frames sampled every 8 ms
(:func:`drinklib.robot.timing.servo_path`); :func:`plan_within_limits` checks that streamed path
(joint speed, acceleration, jerk, the rest at both ends, every tracked point's speed, the tool
point in the face zone) and the frames, lowers the ceiling at the frames around every sample that
breaks a bound by the square root (:data:`STEP_POWER`) of the excess (a speed factor: power 1 of
the ratio for speeds, 1/2 for accelerations, 1/3 for jerk) and plans again, until everything
holds. The rounds check the tracked points on every :data:`POINT_STRIDE`-th set-point only; a
plan they pass is checked on every set-point before it is returned. The ceiling only ever goes
down; what still breaks a bound after :data:`PLAN_ROUNDS` is removed by one uniform stretch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from drinklib.robot.timing import (
    MAX_JOINT_JERK,
    REST_PAD,
    JointTrajectory,
    grid_times,
    on_servo_grid,
    servo_derivatives,
    servo_path,
    timed,
)

SMOOTH_WINDOW_S = 0.06
"""s, the width of the windowed minimum and mean that smooth the planned path speed; a little over
the shortest time the jerk rule lets a joint build its full acceleration up in
(:meth:`drinklib.robot.separation.SeparationLaw.jerk`: ``near_accel / MAX_JOINT_JERK``) plus one
servo period. (Wider windows slow every start and stop; what the window leaves, the re-planning
rounds of :func:`plan_within_limits` remove.)"""

SMOOTH_PASSES = 2
"""Times the minimum-then-mean smoothing is applied (two: a triangular rather than a box kernel,
so the jerk changes gradually too)."""

PLAN_ROUNDS = 24
"""Most plan-check rounds of :func:`plan_within_limits`."""

STEP_POWER = 0.5
"""Each round lowers the ceiling around an offending sample by this power of its excess (speed
factor): neighbouring samples share frames, so a full step slows them more than they need, and
the ceiling never comes back up."""

OVERSHOOT = 1.02
"""... times this, so that a round moves a sample under its bound rather than to just above it
(a sample that still breaks it is lowered again the next round: a larger overshoot takes fewer
rounds and gives a slightly slower plan)."""

POINT_STRIDE = 2
"""The plan-check rounds of :func:`plan_within_limits` check the tracked points' speeds on every
this-many-th streamed set-point (their forward kinematics is most of a round; a speed changes
little from one set-point to the next); a plan that passes is checked again on every set-point
before it is returned, and planned on if that finds more."""


@dataclass(frozen=True)
class PathDerivatives:
    """Derivatives of a joint path in its frame index ``s`` (cubic spline through the frames).

    Attributes
    ----------
    qs : (N, 6) rad per frame; qss : (N, 6) rad per frame^2, at the frames.
    q3 : (N,) rad per frame^3, the largest ``|q'''|`` over the joints and the two intervals
        beside each frame.
    """

    qs: np.ndarray
    qss: np.ndarray
    q3: np.ndarray


def path_derivatives(q: np.ndarray) -> PathDerivatives:
    """:class:`PathDerivatives` of ``q`` (N, 6) rad."""
    s = np.arange(len(q), dtype=float)
    spline = CubicSpline(s, q, axis=0)
    q3 = np.abs(6.0 * spline.c[0]).max(axis=1)
    return PathDerivatives(
        qs=spline(s, 1),
        qss=spline(s, 2),
        q3=np.maximum(np.r_[q3[:1], q3], np.r_[q3, q3[-1:]]),
    )


def speed_ceiling(
    q: np.ndarray,
    caps,
    der: PathDerivatives,
    accel: np.ndarray,
    max_speed: float,
    max_jerk,
    safety: float,
) -> np.ndarray:
    """(N,) frames per second, the fastest path speed each frame's static bounds allow: joint speed
    ``max_speed``, the tracked points' speed bounds ``safety * caps.point_speed``, joint
    acceleration ``accel`` (N,) on the curvature alone and joint jerk ``max_jerk`` on ``q'''``
    alone (``accel``, ``max_speed``, ``max_jerk`` already times the safety factor)."""
    pts = np.gradient(caps.points_of(q), axis=0)
    eps = 1e-12
    return np.minimum.reduce(
        [
            max_speed / (np.abs(der.qs).max(axis=1) + eps),
            (safety * caps.point_speed / (np.linalg.norm(pts, axis=-1) + eps)).min(axis=1),
            np.sqrt(accel / (np.abs(der.qss).max(axis=1) + eps)),
            np.cbrt(max_jerk / (der.q3 + eps)),
        ]
    )


def _accel_coefficients(der: PathDerivatives, accel: np.ndarray) -> list:
    """Per frame, the pairs ``(c, r) = (accel / |q'|, q'' / q')`` of its moving joints (a list of
    N lists): at path speed squared ``u`` joint ``j`` accelerates at ``q''_j u + q'_j d2s/dt2``
    (rad per frame, per frame^2), which stays within ``accel`` for path accelerations between
    ``max_j(-c_j - r_j u)`` and ``min_j(c_j - r_j u)``; a joint that does not move bounds nothing
    (left out)."""
    qs, qss = der.qs, der.qss
    moving = np.abs(qs) > 1e-9
    safe = np.where(moving, qs, 1.0)
    c = (np.asarray(accel, float)[:, None] / np.abs(safe)).tolist()
    r = (qss / safe).tolist()
    return [
        [(cj, rj) for cj, rj, m in zip(ci, ri, mi) if m]
        for ci, ri, mi in zip(c, r, moving.tolist())
    ]


def _accel_passes(
    sd: np.ndarray, der: PathDerivatives, accel: np.ndarray, coef: list | None = None
) -> np.ndarray:
    """Path speed (N,) under the ceiling ``sd`` (N,) reachable from rest and stopping at rest with
    every joint within ``accel`` (N,) rad/s^2 (forward, then backward pass on ``u = (ds/dt)^2``,
    :func:`_accel_coefficients`, or ``coef``: what it returns for ``der`` and ``accel``)."""
    cr = _accel_coefficients(der, accel) if coef is None else coef
    inf = float("inf")
    u = (np.minimum(sd, 1e9) ** 2).tolist()
    u[0] = min(u[0], 2.0 * max(min([cj for cj, _ in cr[0]], default=inf), 0.0))
    u[-1] = min(u[-1], 2.0 * max(min([cj for cj, _ in cr[-1]], default=inf), 0.0))
    for i in range(1, len(u)):
        up = u[i - 1]
        hi = min([cj - rj * up for cj, rj in cr[i - 1]], default=inf)
        u[i] = min(u[i], max(up + 2.0 * hi, 0.0))
    for i in range(len(u) - 2, -1, -1):
        un = u[i + 1]
        lo = max([-cj - rj * un for cj, rj in cr[i + 1]], default=-inf)
        u[i] = min(u[i], max(un - 2.0 * lo, 0.0))
    return np.sqrt(u)


def frame_times(sd: np.ndarray) -> np.ndarray:
    """(N,) s, the frame times of path speeds ``sd`` (N,) frames/s (each interval at the mean of
    its two ends' speeds)."""
    sd = np.maximum(sd, 1e-3)
    return np.r_[0.0, np.cumsum(2.0 / (sd[:-1] + sd[1:]))]


def _time_smooth(sd: np.ndarray, window_s: float, passes: int = SMOOTH_PASSES) -> np.ndarray:
    """Windowed minimum then time-weighted windowed mean of ``sd`` (N,), windows of ``window_s``
    seconds around each frame (never above ``sd``: the windows are symmetric)."""
    for _ in range(passes):
        t = frame_times(sd)
        lo = np.searchsorted(t, t - window_s / 2, side="left")
        hi = np.searchsorted(t, t + window_s / 2, side="right")
        idx = lo[:, None] + np.arange((hi - lo).max())
        inside = idx < hi[:, None]
        idx = np.minimum(idx, len(sd) - 1)
        low = np.where(inside, sd[idx], np.inf).min(axis=1)
        w = np.where(inside, np.gradient(t)[idx], 0.0)
        sd = (low[idx] * w).sum(axis=1) / w.sum(axis=1)
    return sd


def _plan(
    ceiling: np.ndarray,
    der: PathDerivatives,
    accel: np.ndarray,
    window_s: float,
    coef: list | None = None,
):
    """The planned path speed (N,) frames/s under ``ceiling`` (module docstring, steps 2-3;
    ``coef``: :func:`_accel_coefficients` of ``der`` and ``accel`` when the caller has them)."""
    return _time_smooth(_accel_passes(ceiling, der, accel, coef), window_s)


def planned_profile(
    q: np.ndarray,
    caps,
    max_speed: float,
    safety: float = 0.9,
    *,
    max_jerk: float = MAX_JOINT_JERK,
    window_s: float = SMOOTH_WINDOW_S,
) -> JointTrajectory:
    """The planned timing (module docstring, steps 1-3) of ``q`` (N, 6) rad within ``caps``
    (:class:`drinklib.robot.separation.SpeedCaps`), joint speed ``max_speed`` rad/s and jerk
    ``max_jerk`` rad/s^3 near the body (times ``caps.jerk_scale``), all times ``safety``; the
    streamed path is not checked (that is :func:`plan_within_limits`)."""
    der = path_derivatives(q)
    accel = safety * np.asarray(caps.accel, float)
    jerk = safety * max_jerk * np.asarray(caps.jerk_scale, float)
    ceiling = speed_ceiling(q, caps, der, accel, safety * max_speed, jerk, safety)
    return timed(q, frame_times(_plan(ceiling, der, accel, window_s)))


@dataclass(frozen=True)
class StreamBounds:
    """What :func:`plan_within_limits` holds the frames and the streamed path to (SI units, the
    safety factor already applied).

    Attributes
    ----------
    max_speed : rad/s; accel : (N,) rad/s^2 per frame; max_jerk : rad/s^3, scalar or (N,) per
        frame (streamed path).
    rest_speed : rad/s, the first and last streamed step (:data:`drinklib.robot.timing.REST_SPEED`).
    point_scale : the tracked points' speed bounds are ``point_scale * caps.point_speed``.
    face : None, or (tool_of, face_xyz, face_radius, face_speed): ``tool_of`` maps set-points
        (M, 6) rad to tool points (M, 3) m, which move at most ``face_speed`` m/s within
        ``face_radius`` m of ``face_xyz``.
    tool_xyz : (N, 3) m, the frames' tool points (face zone at the frames), or None.
    """

    max_speed: float
    accel: np.ndarray
    max_jerk: float | np.ndarray
    rest_speed: float
    point_scale: float
    face: tuple | None = None
    tool_xyz: np.ndarray | None = None


def _bracket(frame_t: np.ndarray, at_t: np.ndarray) -> np.ndarray:
    """(K,) the frame interval (its first frame) holding each time of ``at_t`` (K,) s."""
    return np.clip(np.searchsorted(frame_t, at_t) - 1, 0, len(frame_t) - 2)


def _frame_need(traj: JointTrajectory, b: StreamBounds) -> np.ndarray:
    """(N,) the speed factors the frames need: joint speed, acceleration, face zone."""
    need = np.maximum(
        np.abs(traj.qd).max(axis=1) / b.max_speed,
        np.sqrt(np.abs(traj.qdd).max(axis=1) / b.accel),
    )
    if b.face is not None and b.tool_xyz is not None:
        _, face_xyz, radius, face_speed = b.face
        v = np.linalg.norm(np.gradient(b.tool_xyz, traj.t, axis=0), axis=1)
        near = np.linalg.norm(b.tool_xyz - face_xyz, axis=1) <= radius
        need = np.maximum(need, np.where(near, v / face_speed, 1.0))
    return np.maximum(need, 1.0)


def _gradient(f: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``np.gradient(f, t, axis=0)`` (second order inside, first order at the ends) for ``f``
    (M, ...) at times ``t`` (M,), without its general-purpose overhead."""
    dx = np.diff(t).reshape((-1,) + (1,) * (f.ndim - 1))
    dx1, dx2 = dx[:-1], dx[1:]
    out = np.empty_like(f)
    out[1:-1] = (
        -dx2 / (dx1 * (dx1 + dx2)) * f[:-2]
        + (dx2 - dx1) / (dx1 * dx2) * f[1:-1]
        + dx1 / (dx2 * (dx1 + dx2)) * f[2:]
    )
    out[0] = (f[1] - f[0]) / dx[0]
    out[-1] = (f[-1] - f[-2]) / dx[-1]
    return out


def _per_sample(ratio: np.ndarray, m: int) -> np.ndarray:
    """(m,) the largest of the rows ``ratio`` of :func:`drinklib.robot.timing.servo_derivatives`
    output that belong to each of the ``m`` set-points (``servo_sample_of``: row ``i`` to
    set-point ``i - REST_PAD + 1``, clipped to 0..m-1)."""
    lead = REST_PAD - 1
    out = ratio[lead : lead + m].copy()
    out[0] = ratio[: lead + 1].max()
    out[-1] = ratio[lead + m - 1 :].max()
    return out


def _to_frames(need: np.ndarray, interval: np.ndarray, factor: np.ndarray) -> None:
    """Raise ``need`` (N,) at both frames of each set-point's interval ``interval`` (M,)
    (non-decreasing) to the largest ``factor`` (M,) in it."""
    starts = np.flatnonzero(np.r_[True, interval[1:] != interval[:-1]])
    top = np.maximum.reduceat(factor, starts)
    k = interval[starts]
    need[k] = np.maximum(need[k], top)
    need[k + 1] = np.maximum(need[k + 1], top)


def _stream_need(
    traj: JointTrajectory, caps, b: StreamBounds, tool_is_last: bool = False, stride: int = 1
) -> np.ndarray:
    """(N,) the speed factors the frames around every streamed sample that breaks a bound need
    (``tool_is_last``: the face zone's tool point is the last tracked point of ``caps``). Each
    set-point's factor is the largest over the bounds (a speed factor: the ratio to the bound to
    the power 1 for speeds, 1/2 for accelerations, 1/3 for jerk); both frames of its interval
    need at least that."""
    need = np.ones(len(traj.t))
    path = servo_path(traj)
    m = len(path.t)
    interval = _bracket(traj.t, path.t)
    factor = np.ones(m)
    v, a, j = servo_derivatives(path.q, path.dt)
    for arr, lim, power in ((v, b.max_speed, 1.0), (a, b.accel, 0.5), (j, b.max_jerk, 1.0 / 3.0)):
        if np.ndim(lim):
            lim = np.minimum(lim[interval], lim[interval + 1])
        ratio = _per_sample(np.abs(arr).max(axis=1), m) / lim
        np.maximum(factor, ratio**power, out=factor)
    steps = np.abs(path.q[[1, -1]] - path.q[[0, -2]]).max(axis=1) / np.diff(path.t)[[0, -1]]
    r_end = np.sqrt(steps / b.rest_speed)
    need[:2] = np.maximum(need[:2], r_end[0])
    need[-2:] = np.maximum(need[-2:], r_end[1])
    # The tracked points on every ``stride``-th set-point (and the last): their speeds change
    # little between neighbouring set-points, forward kinematics of every one is most of a round.
    at = np.r_[np.arange(0, m - 1, stride), m - 1] if stride > 1 else np.arange(m)
    pts = caps.points_of(path.q[at])
    iv = interval[at]
    lim = b.point_scale * np.minimum(caps.point_speed[iv], caps.point_speed[iv + 1])
    g = _gradient(pts, path.t[at])
    v_pts = np.sqrt(np.einsum("mpk,mpk->mp", g, g))
    ratio = (v_pts / lim).max(axis=1)
    if b.face is not None and b.face[0] is not None:
        tool_of, face_xyz, radius, face_speed = b.face
        if tool_is_last:
            tool, v_tool = pts[:, -1], v_pts[:, -1]
        else:
            tool = tool_of(path.q[at])
            v_tool = np.linalg.norm(_gradient(tool, path.t[at]), axis=1)
        near = np.linalg.norm(tool - face_xyz, axis=1) <= radius
        np.maximum(ratio, np.where(near, v_tool / face_speed, 0.0), out=ratio)
    factor[at] = np.maximum(factor[at], ratio)
    _to_frames(need, interval, factor)
    return need


def plan_within_limits(
    q: np.ndarray,
    caps,
    b: StreamBounds,
    *,
    rounds: int = PLAN_ROUNDS,
    window_s: float = SMOOTH_WINDOW_S,
    stride: int = POINT_STRIDE,
) -> JointTrajectory:
    """Plan ``q`` (N, 6) rad within ``caps`` (:class:`drinklib.robot.separation.SpeedCaps`) and
    ``b`` (module docstring), on the servo grid; after ``rounds`` it returns the last plan, which
    may still break a bound, stretched uniformly by the excess (on every set-point). The rounds
    check the tracked points on every ``stride``-th set-point (:data:`POINT_STRIDE`); what is
    returned within ``rounds`` passed the check on every set-point.
    """
    der = path_derivatives(q)
    coef = _accel_coefficients(der, b.accel)
    ceiling = speed_ceiling(q, caps, der, b.accel, b.max_speed, b.max_jerk, b.point_scale)
    # The face zone's tool point is usually the last tracked point: then it is not computed twice.
    last = b.face is not None and b.face[0] is not None
    last = last and np.allclose(b.face[0](q), caps.points_of(q)[:, -1], rtol=0.0, atol=1e-12)
    for _ in range(rounds):
        sd = _plan(ceiling, der, b.accel, window_s, coef)
        traj = timed(q, grid_times(frame_times(sd)))  # on_servo_grid(timed(...)), one timing
        frame = _frame_need(traj, b)
        need = np.maximum(frame, _stream_need(traj, caps, b, last, stride))
        if stride > 1 and need.max() <= 1.0 + 1e-9:
            need = np.maximum(frame, _stream_need(traj, caps, b, last))
        if need.max() <= 1.0 + 1e-9:
            return traj
        # Lowered from the speed the plan reached there (the ceiling may be far above it).
        over = need > 1.0 + 1e-9
        ceiling[over] = sd[over] / (need[over] ** STEP_POWER * OVERSHOOT)
    if stride > 1:
        need = np.maximum(_frame_need(traj, b), _stream_need(traj, caps, b, last))
    # Speeds scale with 1 / k, accelerations with 1 / k^2, jerk with 1 / k^3: ``need`` is in k.
    return on_servo_grid(timed(q, traj.t * float(need.max())))
