"""Human drinking trajectory -> UR5e joint trajectory.

Paper step (Lee & Spiers, Methods): "we map and linearly scale the human wrist 3D
trajectory to the robot arm's end-effector workspace, safely reaching the user's mouth".

1. **Landmark scaling** (:func:`fit_landmark_scaling`). The human body frame (x forward,
   y left, z up, origin at the shoulder; :mod:`drinklib.conventions`) is turned by the yaw
   that maps body +x onto the scene's ``user_forward``, then scaled per axis and shifted so
   that the human wrist at the grasp lands on the robot bottle grasp point and the wrist at
   the mouth lands on the robot mouth target (mouth + stand-off). Each axis' scale is the
   ratio of the robot and human landmark displacements along that axis; an axis along which
   the human barely moves (< ``min_delta``) or whose ratio is negative or outside
   ``scale_range`` takes the uniform scale ``|robot delta| / |human delta|`` instead, and the
   mouth residual this leaves is blended in with the weight
   ``w = clip(1 - |p - m_h| / |b_h - m_h|, 0, 1)`` (0 at the bottle, 1 at the mouth), so both
   landmarks are always hit exactly. Two safety-motivated deformations follow: heights below
   the desk top + margin + clearance are lifted with a C1 soft floor (:func:`lift_above`; the
   human hand may start in the lap) and points inside the mouth stand-off are pushed out
   radially (:func:`keep_away`).
2. **Orientation targets** (:func:`orientation_targets`). The gripper holds the bottle from
   the robot's side: tool z (approach) is horizontal, from the robot base toward the bottle;
   the bottle axis is world up. The bottle stays upright on the way to the mouth and tilts at
   the mouth as the human hand does: the tilt angle is the angle between the human hand
   vector (wrist -> hand) and its value at the grasp, gated by a smoothstep of the hand's
   distance to the human mouth landmark (1 within ``tilt_inner``, 0 beyond ``tilt_outer``)
   and capped at ``max_tilt``, then zero-phase low-passed (a wrist cannot follow a gate that
   opens within a few frames); the bottle top tilts toward the user (about up x -forward).
3. **Whole-trajectory IK** (:func:`solve_trajectory`). Warm start: closed-form IK of every
   frame (:meth:`UR5e.ik_track`), frame 0 on the branch nearest ``scene.home_q`` among those
   whose link frames clear the desk, each later frame on the in-limits branch nearest the
   previous frame. Then all frames' joint angles are optimised jointly with L-BFGS
   (:mod:`drinklib.robot.lbfgs`) on a cost with an analytic gradient
   (:mod:`drinklib.robot.trajcost`, FK of :mod:`drinklib.robot.fk`): position and orientation
   error, joint velocity and jerk (third difference) smoothness, a joint-limit barrier, and a
   self-consistency term that keeps each frame on its warm-start IK branch.
4. **Timing** (:mod:`drinklib.robot.timing`): the shortest timing within the UR5e speed
   (180 deg/s), acceleration and streamed-jerk bounds, the face slow zone and (with the user's
   body in the scene) the speed-and-separation law of :mod:`drinklib.robot.separation`; a requested
   ``duration_s`` is honoured exactly by stretching it uniformly (slower is always within the
   bounds) and refused when it is shorter than that minimum.

The scene is checked before any solving (:func:`drinklib.robot.safety.check_scene`) and the
result after it: a tool that misses the requested bottle or mouth target by more than
:data:`TARGET_TOLERANCE_M` (a target moved by the soft floor or the stand-off push, or a
configuration clipped at a joint limit) is refused as out of reach, never exported as if it
had got there.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from drinklib.conventions import N_DRINK, N_REACH, N_SAMPLES, NODE_NAMES
from drinklib.errors import SafetyError
from drinklib.prep.segmentation import mouth_frame
from drinklib.robot.body import user_body
from drinklib.robot.clearance import ClearanceLimits
from drinklib.robot.keepout import ClearanceBarrier, choose_branch, push_out_of_body
from drinklib.robot.safety import SafetyLimits, check_scene, joint_accel_bound
from drinklib.robot.scene import Scene
from drinklib.robot.separation import separation_caps
from drinklib.robot.timing import (
    JointTrajectory,
    on_servo_grid,
    retime_within_limits,
    stretch_to,
    time_parameterise,
)
from drinklib.robot.trajcost import solve_trajectory, tool0_targets, tool_point
from drinklib.robot.ur5e import UR5e
from drinklib.robot.volumes import FINGER_THICKNESS_M, grasp_height, robot_capsule_set
from drinklib.signals import lowpass_1d

WRIST, HAND = NODE_NAMES.index("wrist"), NODE_NAMES.index("hand")
UP = np.array([0.0, 0.0, 1.0])
TARGET_TOLERANCE_M = 0.005
"""m; the tool point must come this close to the requested bottle grasp point and mouth target.
The stand-off push moves the mouth landmark by under 2 mm and the solver's error is ~0.01 mm,
so anything farther is a target the robot did not reach."""
MAX_TURN_DEG = 70.0
"""deg, the most the approach turns about the bottle axis toward the face
(:func:`approach_directions`)."""
NOMINAL_DURATION_S = 1.0
"""s; the frames are first spread over this (fast) duration, then slowed to the bounds."""


@dataclass(frozen=True)
class LandmarkScaling:
    """Affine human body frame -> robot base frame map, fitted on two landmarks.

    ``robot = offset + rotation @ (scale * human) + w(human) * correction`` (see module
    docstring for ``w``).

    Attributes
    ----------
    rotation : (3, 3) yaw rotation, body frame -> robot base frame.
    scale : (3,) per-axis scale of the rotated human coordinates (unitless).
    offset : (3,) m.
    correction : (3,) m, mouth residual left by fallback axes (zero when all axes are exact).
    human_bottle, human_mouth : (3,) m, body frame landmarks (wrist at grasp / at mouth).
    exact_axes : (3,) bool, axes whose scale was fitted from the landmarks.
    """

    rotation: np.ndarray
    scale: np.ndarray
    offset: np.ndarray
    correction: np.ndarray
    human_bottle: np.ndarray
    human_mouth: np.ndarray
    exact_axes: np.ndarray

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Map (..., 3) body-frame points (m) into the robot base frame (m)."""
        p = np.asarray(points, dtype=float)
        span = np.linalg.norm(self.human_bottle - self.human_mouth)
        w = np.clip(1.0 - np.linalg.norm(p - self.human_mouth, axis=-1) / span, 0.0, 1.0)
        return self.offset + (self.scale * p) @ self.rotation.T + w[..., None] * self.correction


def yaw_rotation(forward: np.ndarray) -> np.ndarray:
    """(3, 3) rotation about z that maps body +x onto the horizontal part of ``forward``."""
    f = np.asarray(forward, dtype=float).copy()
    f[2] = 0.0
    f /= np.linalg.norm(f)
    return np.array([[f[0], -f[1], 0.0], [f[1], f[0], 0.0], [0.0, 0.0, 1.0]])


def fit_landmark_scaling(
    human_bottle,
    human_mouth,
    robot_bottle,
    robot_mouth,
    *,
    forward=(1.0, 0.0, 0.0),
    min_delta: float = 0.03,
    scale_range: tuple[float, float] = (0.2, 5.0),
) -> LandmarkScaling:
    """Fit :class:`LandmarkScaling` (module docstring, step 1).

    Parameters
    ----------
    human_bottle, human_mouth : (3,) m, body frame (wrist at grasp / at the mouth).
    robot_bottle, robot_mouth : (3,) m, robot base frame (bottle grasp point / mouth target
        including the stand-off).
    forward : (3,) the user's facing direction in the robot base frame.
    """
    hb, hm = np.asarray(human_bottle, float), np.asarray(human_mouth, float)
    rb, rm = np.asarray(robot_bottle, float), np.asarray(robot_mouth, float)
    R = yaw_rotation(np.asarray(forward, float))
    dh = R @ (hm - hb)
    dr = rm - rb
    if np.linalg.norm(dh) < min_delta:
        raise ValueError(
            f"human bottle and mouth landmarks are {np.linalg.norm(dh):.3f} m "
            f"apart; expected at least {min_delta} m"
        )
    uniform = np.linalg.norm(dr) / np.linalg.norm(dh)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = dr / dh
    exact = (np.abs(dh) >= min_delta) & (ratio >= scale_range[0]) & (ratio <= scale_range[1])
    scale = np.where(exact, ratio, uniform)
    offset = rb - scale * (R @ hb)
    correction = rm - (offset + scale * (R @ hm))
    return LandmarkScaling(
        rotation=R,
        scale=scale,
        offset=offset,
        correction=correction,
        human_bottle=hb,
        human_mouth=hm,
        exact_axes=exact,
    )


def key_frames(traj: np.ndarray) -> tuple[int, int]:
    """Grasp and mouth frame indices of a human drinking trajectory.

    Parameters
    ----------
    traj : (150, 4, 3) reach + drink or (120, 4, 3) drink only (m, body frame).

    Returns
    -------
    grasp : ``N_REACH - 1`` for 150 frames (end of the reach), 0 for 120.
    mouth : the mouth event of the hand node (:func:`drinklib.prep.segmentation.mouth_frame`).
    """
    n = traj.shape[0]
    if n == N_SAMPLES:
        grasp = N_REACH - 1
    elif n == N_DRINK:
        grasp = 0
    else:
        raise ValueError(f"trajectory has {n} frames; expected {N_SAMPLES} or {N_DRINK}")
    return grasp, int(mouth_frame(traj[:, HAND]))


def tilt_angles(
    traj: np.ndarray,
    grasp: int,
    mouth: int,
    *,
    tilt_inner: float = 0.05,
    tilt_outer: float = 0.20,
    max_tilt: float = np.deg2rad(45.0),
    cutoff_per_frame: float = 0.04,
) -> np.ndarray:
    """Bottle tilt per frame from the human hand vector (module docstring, step 2).

    Parameters
    ----------
    traj : (N, 4, 3) m, body frame.
    grasp, mouth : frame indices from :func:`key_frames`.

    Returns
    -------
    (N,) rad, >= 0.
    """
    h = traj[:, HAND] - traj[:, WRIST]
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    angle = np.arccos(np.clip(h @ h[grasp], -1.0, 1.0))
    dist = np.linalg.norm(traj[:, HAND] - traj[mouth, HAND], axis=1)
    x = np.clip((tilt_outer - dist) / (tilt_outer - tilt_inner), 0.0, 1.0)
    gate = x * x * (3.0 - 2.0 * x)
    tilt = np.minimum(angle, max_tilt) * gate
    # The gate opens within a few frames when the hand arrives fast; a wrist cannot follow
    # that, so the tilt is low-passed (zero-phase, drinklib.signals.lowpass's filter without the
    # scipy.signal import) to periods of at least 1 / cutoff frames.
    return np.clip(lowpass_1d(tilt, 1.0, cutoff_per_frame), 0.0, max_tilt)


def lift_above(z: np.ndarray, floor: float, width: float = 0.02) -> np.ndarray:
    """C1 soft floor: heights (any shape, m) above ``floor + width`` pass unchanged, lower ones
    are blended quadratically onto ``floor`` (reached at ``floor - width`` and below)."""
    z = np.asarray(z, dtype=float)
    u = np.clip(z - floor + width, 0.0, 2 * width)
    return np.where(z >= floor + width, z, floor + u * u / (4 * width))


def orientation_targets(tilt: np.ndarray, approach: np.ndarray, forward: np.ndarray) -> np.ndarray:
    """Tool orientations: horizontal approach, bottle upright, tilted toward the user.

    Parameters
    ----------
    tilt : (N,) rad.
    approach : (3,) or (N, 3) horizontal unit vector(s), tool z (robot base frame).
    forward : (3,) the user's facing direction; the bottle top tilts toward ``-forward``.

    Returns
    -------
    (N, 3, 3) rotation matrices tool -> robot base frame. Tool -y is the bottle axis.
    """
    z = np.broadcast_to(np.asarray(approach, float), (len(tilt), 3))
    y = np.broadcast_to(-UP, z.shape)
    x = np.cross(y, z)
    R0 = np.stack([x, y, z], axis=-1)
    toward_user = -np.asarray(forward, float)
    toward_user[2] = 0.0
    axis = np.cross(UP, toward_user / np.linalg.norm(toward_user))
    tilts = Rotation.from_rotvec(np.asarray(tilt)[:, None] * axis[None])
    return tilts.as_matrix() @ R0


@dataclass(frozen=True)
class RetargetResult:
    """Output of :func:`retarget`.

    Attributes
    ----------
    trajectory : the timed UR5e joint trajectory (N frames).
    target_xyz : (N, 3) m, tool point targets (robot base frame).
    target_rot : (N, 3, 3) tool orientation targets.
    tool_xyz, tool_rot : achieved tool point / orientation (FK).
    pos_error_m : (N,) m; rot_error_rad : (N,) rad.
    tilt : (N,) rad; grasp, mouth : key frame indices; scaling : the landmark map.
    human_wrist_robot : (N, 3) m, the landmark-scaled human wrist path before the soft floor
        and the stand-off push (``target_xyz`` is it after them).
    ik_found : (N,) bool, analytic IK had a solution for the warm start.
    solve_time_s : wall time of warm start + optimisation.
    """

    trajectory: JointTrajectory
    target_xyz: np.ndarray
    target_rot: np.ndarray
    tool_xyz: np.ndarray
    tool_rot: np.ndarray
    pos_error_m: np.ndarray
    rot_error_rad: np.ndarray
    tilt: np.ndarray
    grasp: int
    mouth: int
    scaling: LandmarkScaling
    human_wrist_robot: np.ndarray
    ik_found: np.ndarray
    solve_time_s: float


def keep_away(
    xyz: np.ndarray, centre: np.ndarray, radius: float, width: float = 0.004
) -> np.ndarray:
    """Push points (N, 3) m radially out of a sphere: distances to ``centre`` below
    ``radius + 1 mm + width`` are softly floored (:func:`lift_above`) at ``radius + 1 mm``, so
    the scaled path never cuts into the mouth stand-off even where the human wrist came closer
    than at the mouth landmark; the landmark itself moves out by under 2 mm."""
    d = xyz - centre
    r = np.linalg.norm(d, axis=1, keepdims=True)
    r_new = lift_above(r, radius + 1e-3, width)
    return centre + d * (r_new / np.maximum(r, 1e-12))


def approach_directions(
    xyz: np.ndarray,
    bottle: np.ndarray,
    scene: Scene,
    grasp: int,
    *,
    turn: bool = True,
    max_turn: float = np.deg2rad(MAX_TURN_DEG),
) -> np.ndarray:
    """(N, 3) horizontal unit tool z (approach) per frame: from the robot base toward the bottle at
    the grasp (and before it); with ``turn``, turned about the bottle axis as the tool nears the
    mouth (smoothstep of the progress from the bottle to the mouth target) toward facing the user
    (``-user_forward`` plus half the base -> mouth direction), so the gripper body and the wrist
    stay in front of the face rather than beside the cheek and shoulder; by at most ``max_turn``
    rad (the wrist-2 angle changes by about as much: a larger turn runs into the wrist
    singularity, where wrist 1 and 3 would have to spin)."""
    grasp_dir = np.array([bottle[0], bottle[1], 0.0]) / np.hypot(bottle[0], bottle[1])
    if not turn:
        return np.broadcast_to(grasp_dir, (len(xyz), 3)).copy()
    f = np.asarray(scene.user_forward, float).copy()
    f[2] = 0.0
    f /= np.linalg.norm(f)
    m = scene.mouth_target
    to_mouth = np.array([m[0], m[1], 0.0]) / max(np.hypot(m[0], m[1]), 1e-9)
    mouth_dir = 0.5 * to_mouth - f
    mouth_dir /= max(np.linalg.norm(mouth_dir), 1e-9)
    span = max(float(np.linalg.norm(bottle - m)), 1e-9)
    x = np.clip(1.0 - np.linalg.norm(xyz - m, axis=1) / span, 0.0, 1.0)
    w = x * x * (3.0 - 2.0 * x)
    w[: grasp + 1] = 0.0
    a0, a1 = np.arctan2(grasp_dir[1], grasp_dir[0]), np.arctan2(mouth_dir[1], mouth_dir[0])
    turn = np.clip(np.angle(np.exp(1j * (a1 - a0))), -max_turn, max_turn)
    yaw = a0 + w * turn
    return np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=1)


def retarget(
    traj: np.ndarray,
    scene: Scene,
    *,
    bottle: np.ndarray | None = None,
    robot: UR5e | None = None,
    duration_s: float | None = None,
    pace_s: float | None = None,
    max_iter: int = 10,
    limits: SafetyLimits = SafetyLimits(),
    floor_clearance: float = 0.03,
    **solver_kwargs,
) -> RetargetResult:
    """Retarget one human drinking trajectory onto the UR5e (module docstring).

    Parameters
    ----------
    traj : (150, 4, 3) or (120, 4, 3) m, human body frame, ``NODE_NAMES`` order.
    scene : robot-side geometry (robot base frame).
    bottle : (3,) m, robot bottle grasp point; default the centre-front grid bottle.
    duration_s : s, the duration of the motion; None: the shortest within the limits.
        A requested duration is honoured exactly (rounded up to the 8 ms servo grid).
    pace_s : s, optional, without ``duration_s``: the person's own duration (a personalised
        motion's reach + drink), kept where the limits allow, else the shortest within them.
    limits : speed/acceleration bounds and face slow zone the timing is stretched to meet.
    floor_clearance : m; scaled targets lower than ``table_height + table_margin +
        floor_clearance`` are lifted with :func:`lift_above` (the human hand may start below
        the desk top, e.g. in the lap; the robot must not).
    solver_kwargs : forwarded to :func:`solve_trajectory`.

    Raises
    ------
    ValueError
        A trajectory that is not (150|120, 4, 3) finite metres, or whose wrist does not move
        between the grasp and the mouth (a constant trajectory).
    drinklib.robot.safety.SafetyError
        The scene (:func:`drinklib.robot.safety.check_scene`), a target the tool misses by more
        than :data:`TARGET_TOLERANCE_M` (out of reach, with the distance), or a ``duration_s``
        shorter than the limits allow.
    """
    traj = _checked(traj)
    robot = robot or UR5e()
    rb = scene.bottles[1] if bottle is None else np.asarray(bottle, dtype=float)
    check_scene(scene, rb, limits=limits, floor_clearance=floor_clearance)
    start = time.perf_counter()
    grasp, mouth, scaling, scaled = _landmarks(traj, rb, scene)
    keep = _keepout(scene, rb, grasp) if scene.user_body else None
    floor = scene.table_height + limits.table_margin + floor_clearance
    xyz, rot, tilt = _tool_targets(traj, scaled, scene, rb, grasp, mouth, keep, floor)
    q_init, found, barrier = _warm_start(robot, xyz, rot, scene, grasp, keep, limits)
    q = solve_trajectory(
        robot,
        xyz,
        rot,
        q_init,
        tcp_offset=scene.tcp_offset,
        max_iter=max_iter,
        barrier=barrier,
        **solver_kwargs,
    )
    solve_time = time.perf_counter() - start
    tool_xyz, tool_rot = tool_point(robot, q, scene.tcp_offset)
    _check_targets(tool_xyz, grasp, mouth, rb, scene)
    traj_t = _timed(q, tool_xyz, robot, scene, limits, duration_s, pace_s)
    return RetargetResult(
        trajectory=dataclasses.replace(traj_t, grasp_frame=grasp),
        target_xyz=xyz,
        target_rot=rot,
        tool_xyz=tool_xyz,
        tool_rot=tool_rot,
        pos_error_m=np.linalg.norm(tool_xyz - xyz, axis=1),
        rot_error_rad=_rotation_error(rot, tool_rot),
        tilt=tilt,
        grasp=grasp,
        mouth=mouth,
        scaling=scaling,
        human_wrist_robot=scaled,
        ik_found=found,
        solve_time_s=solve_time,
    )


def _rotation_error(rot: np.ndarray, tool_rot: np.ndarray) -> np.ndarray:
    """(N,) rad, the angle between target and achieved tool orientations (N, 3, 3)."""
    rel = np.einsum("nji,njk->nik", rot, tool_rot)
    return np.linalg.norm(Rotation.from_matrix(rel).as_rotvec(), axis=1)


def _landmarks(traj: np.ndarray, bottle: np.ndarray, scene: Scene):
    """Grasp and mouth frames, the landmark scaling and the scaled wrist path (N, 3) m."""
    grasp, mouth = key_frames(traj)
    scaling = fit_landmark_scaling(
        traj[grasp, WRIST],
        traj[mouth, WRIST],
        bottle,
        scene.mouth_target,
        forward=scene.user_forward,
    )
    return grasp, mouth, scaling, scaling.apply(traj[:, WRIST])


def _checked(traj) -> np.ndarray:
    """``traj`` as a float array (N, 4, 3) of finite metres, else ValueError."""
    traj = np.asarray(traj, dtype=float)
    if traj.ndim != 3 or traj.shape[1:] != (len(NODE_NAMES), 3):
        raise ValueError(f"trajectory has shape {traj.shape}; expected (N, 4, 3)")
    if not np.all(np.isfinite(traj)):
        raise ValueError("trajectory has non-finite positions; expected finite metres")
    return traj


def _timed(q, tool_xyz, robot: UR5e, scene: Scene, limits: SafetyLimits, duration_s, pace_s):
    """The timed trajectory of joint path q (N, 6) rad (module docstring, step 4): the shortest
    within ``limits``, or ``duration_s`` / ``pace_s`` as :func:`retarget` documents them."""
    caps = None
    if limits.separation is not None and scene.user_body:
        caps = separation_caps(
            q, scene, robot, limits.separation, limits.face_radius, limits.face_speed
        )
    traj_t = retime_within_limits(
        time_parameterise(q, NOMINAL_DURATION_S),
        max_speed=limits.max_speed,
        max_accel=joint_accel_bound(limits, scene),
        max_jerk=limits.max_jerk,
        tool_xyz=tool_xyz,
        face_xyz=scene.mouth_xyz,
        face_radius=limits.face_radius,
        face_speed=limits.face_speed,
        tool_of=lambda qs: tool_point(robot, qs, scene.tcp_offset)[0],
        caps=caps,
    )
    if duration_s is None and pace_s is not None:
        duration_s = max(float(pace_s), traj_t.duration_s)
    if duration_s is not None:
        wanted = on_servo_grid(stretch_to(traj_t, max(duration_s, traj_t.duration_s)))
        if duration_s < traj_t.duration_s - 1e-9:
            raise SafetyError(
                f"a duration of {duration_s:g} s is shorter than the {traj_t.duration_s:.2f} s "
                "this motion needs within the joint speed, acceleration and jerk bounds and "
                "the face slow zone; refused (ask for at least that, or leave the duration "
                "out for the shortest)",
                quantity="duration",
                value=float(duration_s),
                limit=traj_t.duration_s,
                unit="s",
            )
        traj_t = wanted
    return traj_t


def _tool_targets(traj, scaled, scene: Scene, bottle, grasp: int, mouth: int, keep, floor: float):
    """Tool point targets (N, 3) m, orientations (N, 3, 3) and tilt (N,) rad from the scaled wrist
    path (module docstring, steps 1-2; with ``keep``, the keep-out of
    :mod:`drinklib.robot.keepout`)."""
    xyz = scaled.copy()
    xyz[:, 2] = lift_above(xyz[:, 2], floor)
    if keep is not None:
        # The fingers keep the desk clearance; the held bottle is put down, never pushed in.
        xyz[:, 2] = lift_above(xyz[:, 2], scene.table_height + finger_floor(scene), width=0.005)
        xyz[grasp:, 2] = np.maximum(xyz[grasp:, 2], scene.table_height + grasp_height(scene) + 1e-3)
        xyz = push_out_of_body(xyz, keep[1], scene, grasp)
    xyz = keep_away(xyz, scene.mouth_xyz, scene.mouth_standoff)
    approach = approach_directions(xyz, bottle, scene, grasp, turn=keep is not None)
    tilt = tilt_angles(traj, grasp, mouth)
    return xyz, orientation_targets(tilt, approach, np.asarray(scene.user_forward, float)), tilt


def _warm_start(robot: UR5e, xyz, rot, scene: Scene, grasp: int, keep, limits: SafetyLimits):
    """Warm start q (N, 6) rad, IK found (N,) and the clearance barrier (None without ``keep``)."""
    T_tool0 = tool0_targets(xyz, rot, scene.tcp_offset)
    q0 = choose_branch(robot, T_tool0, scene, *keep) if keep is not None else None
    if q0 is None:
        q0 = robot.ik_nearest(
            T_tool0[:1],
            np.asarray(scene.home_q),
            min_link_z=scene.table_height + limits.table_margin,
        )[0][0]
    q_init, found = robot.ik_track(T_tool0, q0)
    barrier = None
    if keep is not None:
        barrier = ClearanceBarrier(
            robot, keep[0], keep[1], scene, q_init, np.arange(len(xyz)) >= grasp
        )
    return q_init, found, barrier


def finger_floor(scene: Scene) -> float:
    """m above the desk the tool point keeps so the finger capsule keeps the desk clearance
    (:mod:`drinklib.robot.volumes`, :class:`drinklib.robot.clearance.ClearanceLimits`)."""
    return scene.bottle_radius + FINGER_THICKNESS_M + ClearanceLimits().desk


def _keepout(scene: Scene, bottle: np.ndarray, grasp: int):
    """The robot capsules and the user's body of ``scene`` (:mod:`drinklib.robot.keepout`)."""
    return robot_capsule_set(scene), user_body(scene)


def _check_targets(
    tool_xyz: np.ndarray, grasp: int, mouth: int, bottle: np.ndarray, scene: Scene
) -> None:
    """Refuse a solution whose tool point (N, 3) m misses the requested bottle grasp point or
    mouth target by more than :data:`TARGET_TOLERANCE_M` at the grasp / mouth frame."""
    for name, frame, target in (
        ("bottle grasp point", grasp, bottle),
        ("mouth target", mouth, scene.mouth_target),
    ):
        miss = float(np.linalg.norm(tool_xyz[frame] - target))
        if miss > TARGET_TOLERANCE_M:
            raise SafetyError(
                f"frame {frame}: the {name} {np.round(target, 4).tolist()} m is out of reach: "
                f"the tool gets no closer than {miss:.4f} m (tolerance {TARGET_TOLERANCE_M:.3f} m; "
                "the target "
                "would have been moved or a joint clipped at its limit); refused",
                frame=frame,
                quantity=f"distance to the {name}",
                value=miss,
                limit=TARGET_TOLERANCE_M,
                unit="m",
            )
