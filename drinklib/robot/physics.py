"""Independent physics check of a UR5e joint trajectory in MuJoCo.

drinklib plans and checks its robot motion with its own kinematics (:mod:`drinklib.robot.ur5e`,
the airo-models URDF) and its own capsule geometry (:mod:`drinklib.robot.volumes`). This module
re-checks an exported trajectory with a second, separately written model: a MuJoCo MJCF of the
UR5e built here from UR's published figures, with the gripper and a full bottle as payload.

Model (robot base frame = UR ``Base`` = MuJoCo world; metres, kilograms, seconds, radians)
------------------------------------------------------------------------------------------
* Kinematics: UR's DH table (:data:`drinklib.robot.ur5e.DH_D`, ``DH_A``, ``DH_ALPHA``), one
  MuJoCo body per DH frame, so ``tool0`` is body 6's frame.
* Link masses and centres of mass: UR's "DH Parameters for calculations of kinematics and
  dynamics" page (e-Series, UR5e rows), in the DH link frames (:data:`LINK_MASSES`,
  :data:`LINK_COMS`).
* Link inertia tensors (about the centre of mass, DH-frame axes): UR's ROS 2 description
  (``Universal_Robots_ROS2_Description``, ``config/ur5e/physical_parameters.yaml``), which UR
  publishes for the same model (its page calls the UR5e inertias negligible and lists none).
* Joint torque limits: 150 N m (base, shoulder, elbow), 28 N m (wrists), from the same
  description's ``config/ur5e/joint_limits.yaml`` (citing UR's "Max. joint torques" article).
* Payload (:class:`Payload`): gripper and bottle, rigid on the flange; masses are assumptions
  stated in ``docs/physics_check.md``.
* Collision geometry: the capsules of :mod:`drinklib.robot.volumes` (robot links, gripper,
  fingers, bottle) and of :mod:`drinklib.robot.body` (the user), the desk top as a plane, all
  without contact (the check measures distances, it does not simulate touching).

The check (:func:`physics_check`) on set-points ``q`` (T, 6) rad at times ``t`` (T,) s
--------------------------------------------------------------------------------------
(a) **Tracking**: the set-points are played through a joint position servo (the clamped cubic
    through them as reference, as the robot's servo interpolates between set-points) with a
    computed-torque PID inner loop every :data:`SIM_DT` s, whose inverse dynamics know the arm
    and the gripper only -- not the bottle's mass (it changes while the user drinks), which the
    simulated plant carries. Torques are clipped to the limits. The simulated tool point is
    compared with drinklib's own FK of the set-points.
(b) **Torques**: ``mj_inverse`` of the full model (arm, gripper, full bottle) on the set-points,
    their velocities and accelerations by central differences on the servo grid (rest before the
    first and after the last), against the torque limits.
(c) **Distances**: ``mj_geomDistance`` between every robot capsule and every body part, the desk
    and the non-adjacent robot capsules, against :func:`drinklib.robot.clearance.clearance` of the
    same samples.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from drinklib.robot.physics_geoms import (  # noqa: F401 (re-exported: physics' public API)
    DIST_MAX_M,
    collision_geoms,
    dh_from_link_frames,
    mujoco_distances,
)
from drinklib.robot.ur5e import DH_A, DH_ALPHA, DH_D, JOINT_NAMES, N_JOINTS

LINK_MASSES = (3.761, 8.058, 2.846, 1.37, 1.3, 0.365)
"""kg, UR5e links 1..6 (UR's DH-parameters page, e-Series)."""
LINK_COMS = (
    (0.0, -0.02561, 0.00193),
    (0.2125, 0.0, 0.11336),
    (0.15, 0.0, 0.0265),
    (0.0, -0.0018, 0.01634),
    (0.0, 0.0018, 0.01634),
    (0.0, 0.0, -0.001159),
)
"""m, centre of mass of links 1..6 in their DH frames (UR's DH-parameters page)."""
LINK_INERTIAS = (
    (0.00700210, 0.00648091, 0.00657286, 0.00000073, -0.00001053, 0.00049994),
    (0.01505885, 0.33388086, 0.33247207, -0.00005400, 0.00000563, -0.00000181),
    (0.00399632, 0.07879254, 0.07848510, -0.00001365, 0.00137272, -0.00000660),
    (0.00165491, 0.00135962, 0.00126279, -0.00000282, -0.00000438, 0.00010157),
    (0.00135617, 0.00127827, 0.00096614, -0.00000274, 0.00000444, -0.00005048),
    (0.00018694, 0.00018908, 0.00025756, 0.00000006, -0.00000017, -0.00000092),
)
"""kg m^2, (ixx, iyy, izz, ixy, ixz, iyz) of links 1..6 about their centres of mass
(UR's ROS 2 description, ``physical_parameters.yaml``; MuJoCo ``fullinertia`` order)."""
TORQUE_LIMITS = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
"""N m, UR5e joint torque limits (UR ROS 2 description ``joint_limits.yaml`` ``max_effort``)."""
SIM_DT = 0.001
"""s, MuJoCo time step of the servo inner loop (8 steps per 8 ms set-point)."""
SERVO_BANDWIDTH_HZ = 10.0
"""Hz, the computed-torque servo's PID error dynamics have a triple pole at -2 pi times this."""
SETTLE_S = 1.0
"""s the simulated arm holds the first set-point before the stream starts (at rest, as after
the approach ``movej``), so the servo's integral term has taken up the unmodelled bottle."""
TRACKING_LIMIT_M = 1e-3
"""m, largest tool-point tracking error the check accepts."""
DISTANCE_TOLERANCE_M = 5e-3
"""m, largest |MuJoCo distance - drinklib clearance| the check accepts."""


@dataclass(frozen=True)
class Payload:
    """What the flange carries, rigidly: a gripper and the held bottle (masses: assumptions
    stated in ``docs/physics_check.md``).

    Attributes
    ----------
    gripper_mass : kg; a solid cylinder of ``gripper_radius`` m from the flange out to
        ``gripper_length`` m along tool z (centre of mass half-way).
    bottle_mass : kg, bottle and content (full); a solid cylinder of the scene's bottle radius and
        height centred on the bottle capsule of :func:`drinklib.robot.volumes.tool_capsules`
        (its axis tool y).
    """

    gripper_mass: float = 1.0
    gripper_radius: float = 0.045
    gripper_length: float = 0.12
    bottle_mass: float = 0.55

    def __post_init__(self):
        for name in ("gripper_mass", "bottle_mass"):
            if not 0.0 <= getattr(self, name) <= 5.0:
                raise ValueError(
                    f"{name} = {getattr(self, name)!r} kg; expected 0..5 kg (UR5e payload)"
                )
        for name in ("gripper_radius", "gripper_length"):
            if not 0.0 < getattr(self, name) <= 0.5:
                raise ValueError(f"{name} = {getattr(self, name)!r} m; expected 0..0.5 m")


def dh_body_placement(i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """MJCF placement of DH link ``i`` (0-based) in its parent's frame at zero joint angle.

    Standard DH: frame i = frame i-1 . Rz(theta) Tz(d) Tx(a) Rx(alpha); joint i turns about
    z_{i-1} through the origin of frame i-1. Expressed in body i's own frame (as MJCF wants
    the joint), that axis is ``Rx(alpha)^T e_z`` through ``-Rx(alpha)^T (a, 0, d)``.

    Returns
    -------
    pos (3,) m, quat (4,) scalar-first (MuJoCo order), joint_pos (3,) m, joint_axis (3,)
    """
    rx = Rotation.from_euler("x", DH_ALPHA[i])
    offset = np.array([DH_A[i], 0.0, DH_D[i]])
    x, y, z, w = rx.as_quat()
    R_t = rx.as_matrix().T
    return offset, np.array([w, x, y, z]), -R_t @ offset, R_t @ np.array([0.0, 0.0, 1.0])


def _vec(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.ravel(v))


def _cylinder_inertia(mass: float, radius: float, length: float) -> tuple[float, float]:
    """(about a diameter, about the axis) kg m^2 of a solid cylinder, through its centre."""
    return mass * (3 * radius**2 + length**2) / 12.0, 0.5 * mass * radius**2


def _payload_xml(payload: Payload, scene, with_bottle: bool) -> str:
    """Inertial-only child bodies of ``tool0``: the gripper and (``with_bottle``) the bottle."""
    from drinklib.robot.volumes import tool_capsules

    parts = []
    if payload.gripper_mass > 0:
        across, axial = _cylinder_inertia(
            payload.gripper_mass, payload.gripper_radius, payload.gripper_length
        )
        parts.append(
            f'<body name="gripper_mass" pos="0 0 {payload.gripper_length / 2:.9g}">'
            f'<inertial pos="0 0 0" mass="{payload.gripper_mass:.9g}" '
            f'diaginertia="{_vec((across, across, axial))}"/></body>'
        )
    if with_bottle and payload.bottle_mass > 0:
        _, _, a, b, _ = next(row for row in tool_capsules(scene) if row[0] == "bottle")
        across, axial = _cylinder_inertia(
            payload.bottle_mass, scene.bottle_radius, scene.bottle_height
        )
        parts.append(
            f'<body name="bottle_mass" pos="{_vec((np.add(a, b)) / 2)}">'
            f'<inertial pos="0 0 0" mass="{payload.bottle_mass:.9g}" '
            f'diaginertia="{_vec((across, axial, across))}"/></body>'
        )
    return "".join(parts)


def arm_xml(
    scene, payload: Payload = Payload(), *, with_bottle: bool = True, geoms: bool = True, robot=None
) -> str:
    """MJCF text of the UR5e (DH bodies, UR's masses, inertias and torque limits) and payload.

    Parameters
    ----------
    scene : :class:`drinklib.robot.scene.Scene`: tool offset (site ``tcp`` at the tool point, site
        ``tool0`` at the flange), bottle, desk height, the user's body.
    payload : gripper and bottle masses.
    with_bottle : include the bottle's mass (the servo controller's model leaves it out).
    geoms : include the collision geometry of :func:`collision_geoms` (``robot`` builds it).
    """
    link_geoms, world_geoms = collision_geoms(scene, robot) if geoms else ({}, "")
    opened = []
    for i in range(N_JOINTS):
        pos, quat, jpos, jaxis = dh_body_placement(i)
        extra = (
            (
                '<site name="tool0" pos="0 0 0"/>'
                f'<site name="tcp" pos="0 0 {scene.tcp_offset:.9g}"/>'
                + _payload_xml(payload, scene, with_bottle)
            )
            if i == N_JOINTS - 1
            else ""
        )
        opened.append(
            f'<body name="link{i + 1}" pos="{_vec(pos)}" quat="{_vec(quat)}">'
            f'<joint name="{JOINT_NAMES[i]}" type="hinge" pos="{_vec(jpos)}" axis="{_vec(jaxis)}" '
            f'range="{-2 * math.pi:.9g} {2 * math.pi:.9g}"/>'
            f'<inertial pos="{_vec(LINK_COMS[i])}" mass="{LINK_MASSES[i]:.9g}" '
            f'fullinertia="{_vec(LINK_INERTIAS[i])}"/>' + link_geoms.get(i + 1, "") + extra
        )
    motors = "".join(
        f'<motor name="{n}" joint="{n}" gear="1" ctrllimited="true" '
        f'ctrlrange="{-lim:.9g} {lim:.9g}"/>'
        for n, lim in zip(JOINT_NAMES, TORQUE_LIMITS)
    )
    return (
        f'<mujoco model="drinklib_ur5e"><compiler angle="radian" autolimits="true"/>'
        f'<option timestep="{SIM_DT:.9g}" gravity="0 0 -9.81" integrator="RK4">'
        f'<flag contact="disable"/></option>'
        f"<worldbody>{world_geoms}{''.join(opened)}{'</body>' * N_JOINTS}</worldbody>"
        f"<actuator>{motors}</actuator></mujoco>"
    )


def build_model(xml: str):
    """Compile MJCF text into a ``mujoco.MjModel`` (headless; no GL)."""
    # Lazy: only the physics check needs MuJoCo, not `import drinklib.robot`.
    import mujoco

    return mujoco.MjModel.from_xml_string(xml)


def mujoco_fk(model, q: np.ndarray, site: str = "tool0") -> np.ndarray:
    """Pose of ``site`` for each configuration.

    Parameters
    ----------
    model : ``mujoco.MjModel`` from :func:`arm_xml`.
    q : (B, 6) rad.

    Returns
    -------
    (B, 4, 4) homogeneous transforms in the robot base frame, metres.
    """
    import mujoco

    q = np.atleast_2d(np.asarray(q, dtype=float))
    data = mujoco.MjData(model)
    sid = model.site(site).id
    out = np.tile(np.eye(4), (len(q), 1, 1))
    for k, qk in enumerate(q):
        data.qpos[:] = qk
        mujoco.mj_kinematics(model, data)
        out[k, :3, :3] = data.site_xmat[sid].reshape(3, 3)
        out[k, :3, 3] = data.site_xpos[sid]
    return out


def servo_states(t: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint velocity and acceleration of set-points by central differences on their grid.

    Three-point differences for uneven spacing (the servo path's last step may be shorter);
    the robot rests one step before the first and one after the last set-point.

    Parameters
    ----------
    t : (T,) s, strictly increasing; q : (T, 6) rad.

    Returns
    -------
    qd (T, 6) rad/s, qdd (T, 6) rad/s^2
    """
    dt = np.diff(t)
    h = np.r_[dt[0], dt, dt[-1]]
    pad = np.concatenate([q[:1], q, q[-1:]])
    h1, h2 = h[:-1, None], h[1:, None]
    back, fwd = (pad[1:-1] - pad[:-2]) / h1, (pad[2:] - pad[1:-1]) / h2
    qd = (h2 * back + h1 * fwd) / (h1 + h2)
    qdd = 2.0 * (fwd - back) / (h1 + h2)
    return qd, qdd


def inverse_dynamics(model, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """Joint torques that realise (q, qd, qdd) on ``model`` (``mj_inverse``, no contacts).

    Parameters
    ----------
    q, qd, qdd : (T, 6) rad, rad/s, rad/s^2.

    Returns
    -------
    (T, 6) N m, joint order :data:`drinklib.robot.ur5e.JOINT_NAMES`.
    """
    import mujoco

    data = mujoco.MjData(model)
    tau = np.zeros_like(np.asarray(q, dtype=float))
    for k in range(len(tau)):
        data.qpos[:], data.qvel[:], data.qacc[:] = q[k], qd[k], qdd[k]
        mujoco.mj_inverse(model, data)
        tau[k] = data.qfrc_inverse
    return tau


@dataclass(frozen=True)
class TrackingRun:
    """A servo playback in MuJoCo.

    Attributes
    ----------
    tcp : (T, 3) m, simulated tool point at each set-point's time (robot base frame).
    q : (T, 6) rad, simulated joint angles there.
    saturated_steps : int, inner-loop steps where a torque was clipped at its limit.
    """

    tcp: np.ndarray
    q: np.ndarray
    saturated_steps: int


def _servo_gains(bandwidth_hz: float) -> tuple[float, float, float]:
    """(kp 1/s^2, kd 1/s, ki 1/s^3) placing the PID error dynamics' three poles at -2 pi f."""
    wn = 2 * math.pi * bandwidth_hz
    return 3 * wn * wn, 3 * wn, wn**3


def simulate_tracking(
    plant,
    controller,
    t: np.ndarray,
    q: np.ndarray,
    bandwidth_hz: float = SERVO_BANDWIDTH_HZ,
    settle_s: float = SETTLE_S,
) -> TrackingRun:
    """Play set-points ``q`` (T, 6) rad at times ``t`` (T,) s on ``plant`` (module docstring, a).

    The servo: every :data:`SIM_DT` the joint-space acceleration ``qdd* + kp e + kd e' + ki int e``
    (e = reference - simulated angles; reference = the clamped cubic through the set-points) is
    turned into torques by ``controller``'s inverse dynamics, clipped to :data:`TORQUE_LIMITS`,
    and held over the step. ``controller`` is the plant without the bottle (both from
    :func:`arm_xml` for the same scene), so the integral term carries the unknown
    load. The arm first holds ``q[0]`` for ``settle_s`` s, as it rests after the approach move.
    """
    import mujoco

    t = np.asarray(t, dtype=float) - t[0]
    ref = CubicSpline(t, q, axis=0, bc_type="clamped")
    h = plant.opt.timestep
    n_settle, n_steps = int(round(settle_s / h)), int(round(t[-1] / h))
    times = np.clip(np.arange(-n_settle, n_steps) * h, 0.0, None)
    q_ref, qd_ref, qdd_ref = ref(times), ref(times, 1), ref(times, 2)
    qd_ref[:n_settle] = qdd_ref[:n_settle] = 0.0
    record = n_settle + np.clip(np.round(t / h).astype(int), 0, n_steps)
    kp, kd, ki = _servo_gains(bandwidth_hz)
    limits = np.asarray(TORQUE_LIMITS)
    data, ctrl = mujoco.MjData(plant), mujoco.MjData(controller)
    data.qpos[:] = q[0]
    qs, integral = np.zeros((len(t), N_JOINTS)), np.zeros(N_JOINTS)
    saturated, k = 0, 0
    for step in range(n_settle + n_steps + 1):
        while k < len(t) and record[k] == step:
            qs[k] = data.qpos
            k += 1
        if step == n_settle + n_steps:
            break
        err = q_ref[step] - data.qpos
        integral += err * h
        ctrl.qpos[:], ctrl.qvel[:] = data.qpos, data.qvel
        ctrl.qacc[:] = qdd_ref[step] + kp * err + kd * (qd_ref[step] - data.qvel) + ki * integral
        mujoco.mj_inverse(controller, ctrl)
        tau = ctrl.qfrc_inverse
        saturated += int(np.any(np.abs(tau) > limits))
        data.ctrl[:] = np.clip(tau, -limits, limits)
        mujoco.mj_step(plant, data)
    return TrackingRun(tcp=mujoco_fk(plant, qs, "tcp")[:, :3, 3], q=qs, saturated_steps=saturated)


SERVO_HEADER = ["t", "q1", "q2", "q3", "q4", "q5", "q6"]
"""Header of an export's ``*_servo.csv`` (:mod:`drinklib.robot.export`): s, rad."""


def read_servo_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """The set-points of an export's ``*_servo.csv``.

    Returns
    -------
    t : (T,) s, strictly increasing; q : (T, 6) rad.

    Raises
    ------
    drinklib.errors.DataError naming the file, the row and what was expected.
    """
    import csv
    from pathlib import Path

    from drinklib.errors import DataError

    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(
            path, f"cannot read ({type(exc).__name__}: {exc})", expected="an export's *_servo.csv"
        ) from None
    if not rows or rows[0] != SERVO_HEADER:
        raise DataError(
            path, f"header {rows[0] if rows else 'missing'}", row=1, expected=",".join(SERVO_HEADER)
        )
    values = np.full((len(rows) - 1, 7), np.nan)
    for i, r in enumerate(rows[1:]):
        with contextlib.suppress(ValueError):
            values[i] = [float(v) for v in r] if len(r) == 7 else np.nan
        if not np.all(np.isfinite(values[i])):
            raise DataError(
                path, f"row {r!r:.80}", row=i + 2, expected="7 finite numbers t,q1..q6 (s, rad)"
            )
    if len(values) < 4:
        raise DataError(path, f"{len(values)} set-points", expected="at least 4 rows")
    back = np.flatnonzero(np.diff(values[:, 0]) <= 0)
    if len(back):
        raise DataError(
            path,
            f"t = {values[back[0] + 1, 0]!r} s after {values[back[0], 0]!r} s",
            row=int(back[0]) + 3,
            column="t",
            expected="t strictly increasing",
        )
    return values[:, 0], values[:, 1:]


@dataclass(frozen=True)
class PhysicsResult:
    """What :func:`physics_check` measured (SI units) and its verdict.

    Attributes
    ----------
    samples : T, set-points checked; duration_s : their time span.
    max_tracking_error_m : largest simulated-minus-planned tool point distance.
    saturated_steps : inner-loop steps (of :data:`SIM_DT`) with a torque clipped at its limit.
    peak_torque : (6,) N m, largest |inverse-dynamics torque| per joint (full payload).
    torque_ratio : (6,) peak_torque / :data:`TORQUE_LIMITS`.
    max_distance_disagreement_m : largest |MuJoCo distance - drinklib clearance| over every
        compared pair and sample (nan when none was compared); distance_pairs : pairs per sample.
    reasons : one line per failed criterion; empty when the check passes.
    """

    samples: int
    duration_s: float
    max_tracking_error_m: float
    saturated_steps: int
    peak_torque: np.ndarray
    torque_ratio: np.ndarray
    max_distance_disagreement_m: float
    distance_pairs: int
    reasons: tuple[str, ...] = field(default=())

    @property
    def ok(self) -> bool:
        return not self.reasons

    def summary(self) -> str:
        """One line: the three measurements and the verdict."""
        ratios = ", ".join(f"{r:.2f}" for r in self.torque_ratio)
        return (
            f"physics check (MuJoCo, {self.samples} set-points, {self.duration_s:.2f} s): tracking "
            f"max {self.max_tracking_error_m * 1e3:.3f} mm, |torque|/limit per joint [{ratios}], "
            f"distance disagreement max {self.max_distance_disagreement_m * 1e3:.4f} mm over "
            f"{self.distance_pairs} pairs; "
            f"{'pass' if self.ok else 'FAIL: ' + '; '.join(self.reasons)}"
        )


def _distance_pairs(scene, robot, q: np.ndarray, holding: np.ndarray):
    """drinklib's clearance of ``q`` as (geom pair names, (M, P) m), the absent bottle as nan."""
    from drinklib.robot.clearance import clearance

    c = clearance(q, scene, robot, holding=holding)
    L, K = len(c.robot_names), len(c.body_names)
    pairs = [
        (f"robot:{c.robot_names[i]}", f"body:{c.body_names[k]}") for i in range(L) for k in range(K)
    ]
    pairs += [(f"robot:{n}", "desk") for n in c.robot_names]
    pairs += [(f"robot:{c.robot_names[i]}", f"robot:{c.robot_names[j]}") for i, j in c.pairs]
    ours = np.concatenate([c.body.reshape(len(q), -1), c.desk, c.self_], axis=1)
    return pairs, np.where(np.isfinite(ours), ours, np.nan)


def _check_inputs(t: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t, q = np.asarray(t, dtype=float), np.asarray(q, dtype=float)
    if t.ndim != 1 or len(t) < 4 or q.shape != (len(t), N_JOINTS):
        raise ValueError(f"t has shape {t.shape}, q {q.shape}; expected (T >= 4,) and (T, 6)")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q)) and np.all(np.diff(t) > 0)):
        raise ValueError("t and q must be finite and t strictly increasing")
    return t, q


def physics_check(
    t: np.ndarray,
    q: np.ndarray,
    scene,
    *,
    grasp_s: float = 0.0,
    payload: Payload = Payload(),
    robot=None,
    distance_stride: int = 1,
) -> PhysicsResult:
    """Re-check set-points in MuJoCo (module docstring: tracking, torques, distances).

    Parameters
    ----------
    t : (T,) s, strictly increasing (the 8 ms servo grid of an export's ``*_servo.csv``).
    q : (T, 6) rad, the set-points.
    scene : the export's :class:`drinklib.robot.scene.Scene`.
    grasp_s : s, from when the bottle is in the gripper (its distances are compared from then
        on; its mass counts throughout, the heavier case).
    payload : gripper and bottle masses.
    robot : a :class:`drinklib.robot.ur5e.UR5e` (built if None): drinklib's FK and clearance.
    distance_stride : compare distances on every this-many-th set-point (1 = all).
    """
    from drinklib.robot.retarget import tool_point
    from drinklib.robot.ur5e import UR5e

    t, q = _check_inputs(t, q)
    robot = robot or UR5e()
    plant = build_model(arm_xml(scene, payload, robot=robot))
    controller = build_model(arm_xml(scene, payload, with_bottle=False, geoms=False))
    run = simulate_tracking(plant, controller, t, q)
    planned, _ = tool_point(robot, q, scene.tcp_offset)
    err = np.linalg.norm(run.tcp - planned, axis=1)
    tau = inverse_dynamics(plant, q, *servo_states(t, q))
    peak = np.abs(tau).max(axis=0)
    ratio = peak / np.asarray(TORQUE_LIMITS)
    qs, ts = q[::distance_stride], t[::distance_stride]
    pairs, ours = _distance_pairs(scene, robot, qs, ts >= grasp_s - 1e-9)
    gap = np.abs(mujoco_distances(plant, qs, pairs) - ours)
    worst = np.nanmax(gap) if np.isfinite(gap).any() else float("nan")
    reasons = []
    k = int(np.argmax(err))
    if err[k] > TRACKING_LIMIT_M:
        reasons.append(
            f"tool point tracking error {err[k] * 1e3:.3f} mm at set-point {k} (t = {t[k]:.3f} s) "
            f"exceeds {TRACKING_LIMIT_M * 1e3:g} mm"
        )
    if run.saturated_steps:
        reasons.append(
            f"a joint torque was clipped at its limit in {run.saturated_steps} servo steps"
        )
    for j in np.flatnonzero(ratio > 1.0):
        k = int(np.argmax(np.abs(tau[:, j])))
        reasons.append(
            f"{JOINT_NAMES[j]} needs {peak[j]:.1f} N m at set-point {k} (t = {t[k]:.3f} s), "
            f"above its {TORQUE_LIMITS[j]:g} N m limit"
        )
    if worst > DISTANCE_TOLERANCE_M:
        k, p = np.unravel_index(int(np.nanargmax(gap)), gap.shape)
        reasons.append(
            f"MuJoCo and drinklib distances of {pairs[p][0]} to {pairs[p][1]} differ by "
            f"{worst * 1e3:.2f} mm at set-point {k * distance_stride}"
        )
    return PhysicsResult(
        samples=len(t),
        duration_s=float(t[-1] - t[0]),
        max_tracking_error_m=float(err.max()),
        saturated_steps=run.saturated_steps,
        peak_torque=peak,
        torque_ratio=ratio,
        max_distance_disagreement_m=float(worst),
        distance_pairs=len(pairs),
        reasons=tuple(reasons),
    )
