"""Retargeting: landmark scaling, tilt, whole-trajectory IK, timing and the IK baselines.

Human input is drinklib.prep.dataset.toy_dataset (SYNTHETIC arm-like curves, not human data).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from drinklib.prep.dataset import toy_dataset
from drinklib.robot.ik_baselines import joint_space_baseline, task_space_baseline
from drinklib.robot.retarget import (
    HAND,
    WRIST,
    fit_landmark_scaling,
    keep_away,
    key_frames,
    lift_above,
    retarget,
    tilt_angles,
    yaw_rotation,
)
from drinklib.robot.safety import check_trajectory
from drinklib.robot.scene import Scene
from drinklib.robot.timing import (
    retime_within_limits,
    servo_path,
    time_parameterise,
    trapezoidal_profile,
)
from drinklib.signals import minimum_jerk

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def toy():
    return toy_dataset(np.random.default_rng(7), 2, 2).joints.astype(float)


@pytest.fixture(scope="module")
def result(robot, toy):
    return retarget(toy[0], Scene(), robot=robot)


def test_landmark_scaling_hits_both_landmarks_exactly():
    hb, hm = np.array([0.4, -0.1, -0.3]), np.array([0.1, 0.15, 0.2])
    rb, rm = np.array([0.35, 0.3, 0.08]), np.array([0.05, 0.5, 0.42])
    s = fit_landmark_scaling(hb, hm, rb, rm)
    assert s.exact_axes.all()
    np.testing.assert_allclose(s.apply(hb), rb, atol=1e-12)
    np.testing.assert_allclose(s.apply(hm), rm, atol=1e-12)
    np.testing.assert_allclose(s.scale, (rm - rb) / (hm - hb))


def test_landmark_scaling_fallback_axis_still_exact():
    # Human barely moves in y, robot moves 0.2 m: y takes the uniform scale + correction.
    hb, hm = np.array([0.4, 0.0, -0.3]), np.array([0.1, 0.01, 0.2])
    rb, rm = np.array([0.35, 0.3, 0.08]), np.array([0.05, 0.5, 0.42])
    s = fit_landmark_scaling(hb, hm, rb, rm)
    np.testing.assert_array_equal(s.exact_axes, [True, False, True])
    assert s.scale[1] == pytest.approx(np.linalg.norm(rm - rb) / np.linalg.norm(hm - hb))
    np.testing.assert_allclose(s.apply(hb), rb, atol=1e-12)
    np.testing.assert_allclose(s.apply(hm), rm, atol=1e-12)


def test_yaw_rotation_maps_forward():
    R = yaw_rotation(np.array([0.0, 1.0, 0.0]))
    np.testing.assert_allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(R @ [0, 0, 1], [0, 0, 1], atol=1e-12)


def test_key_frames_and_tilt(toy):
    grasp, mouth = key_frames(toy[0])
    assert grasp == 29
    z = toy[0, 29:, HAND, 2]
    assert 29 < mouth < 149 and z[mouth - 29] >= z.max() - 0.1 * (z.max() - 0.5 * (z[0] + z[-1]))
    tilt = tilt_angles(toy[0], grasp, mouth)
    assert tilt[: grasp + 1].max() < np.deg2rad(1.0)  # upright while reaching
    assert tilt[mouth] > np.deg2rad(20.0)  # tilted at the mouth
    assert tilt.max() <= np.deg2rad(45.0) + 1e-9
    with pytest.raises(ValueError, match="expected 150 or 120"):
        key_frames(toy[0, :100])


def test_soft_floors():
    z = np.linspace(-0.1, 0.2, 301)
    out = lift_above(z, 0.05, 0.02)
    assert out.min() == pytest.approx(0.05)
    np.testing.assert_array_equal(out[z >= 0.07], z[z >= 0.07])
    assert np.abs(np.diff(np.gradient(out, z))).max() < 0.1  # C1: no slope jump
    pts = np.array([[0.01, 0.0, 0.0], [0.2, 0.0, 0.0]])
    away = keep_away(pts, np.zeros(3), 0.05)
    assert np.linalg.norm(away[0]) >= 0.051 - 1e-12
    np.testing.assert_array_equal(away[1], pts[1])


def test_retarget_accuracy_timing_and_safety(result, robot):
    err_mm = result.pos_error_m * 1e3
    # The clearance barrier (issue 21) may move the tool off its target where the arm would pass
    # too close to the user (the detour); the landmarks are kept (below) and, with the body model
    # off, every frame is within 1 mm (tests/test_clearance.py).
    assert np.median(err_mm) < 0.5 and err_mm.max() < 10.0
    assert np.rad2deg(result.rot_error_rad).max() < 15.0
    assert result.ik_found.all()
    traj = result.trajectory
    assert traj.q.shape == (150, 6) and traj.duration_s >= 6.0
    assert np.abs(traj.qd).max() <= np.pi * 0.9 + 1e-9
    # The acceleration bound grows with the clearance to the user (drinklib.robot.separation).
    from drinklib.robot.separation import SeparationLaw, separation_accel

    bound = separation_accel(traj.q, Scene(), robot, SeparationLaw())
    assert np.all(np.abs(traj.qdd).max(axis=1) <= bound * 0.9 + 1e-9)
    scene = Scene()
    # landmarks: the scaled wrist hits bottle and mouth target exactly ...
    np.testing.assert_allclose(result.human_wrist_robot[result.grasp], scene.bottles[1], atol=1e-9)
    np.testing.assert_allclose(
        result.human_wrist_robot[result.mouth], scene.mouth_target, atol=1e-9
    )
    # ... and the tool point follows: at the bottle at the grasp, at the stand-off at the mouth
    np.testing.assert_allclose(result.tool_xyz[result.grasp], scene.bottles[1], atol=1e-3)
    assert np.linalg.norm(result.tool_xyz[result.mouth] - scene.mouth_target) < 3e-3
    # bottle upright (tool -y = world up) during the transport before the tilt starts
    up = -result.tool_rot[:, :, 1]
    assert up[result.grasp, 2] > np.cos(np.deg2rad(1.0))
    # ... and tilted toward the user (-user_forward = -x) at the mouth, by the target tilt
    assert -up[result.mouth, 0] == pytest.approx(np.sin(result.tilt[result.mouth]), abs=0.01)
    assert result.tilt[result.mouth] > np.deg2rad(20.0)
    report = check_trajectory(traj, scene, robot=robot)
    assert report.closest_to_mouth >= scene.mouth_standoff - 1e-3


def test_retarget_drink_only_and_bad_shape(robot, toy):
    res = retarget(toy[1, 30:], Scene(), robot=robot)
    assert res.grasp == 0 and res.trajectory.q.shape == (120, 6)
    assert res.pos_error_m.max() < 1e-3
    with pytest.raises(ValueError, match=r"expected \(N, 4, 3\)"):
        retarget(toy[1, :, :3], Scene(), robot=robot)


def test_trapezoidal_profile():
    t = np.linspace(0, 2.0, 2001)
    s, sd, sdd = trapezoidal_profile(t, 2.0, 0.25)
    assert s[0] == 0 and s[-1] == pytest.approx(1.0)
    v = 1.0 / (2.0 - 0.5)
    assert sd.max() == pytest.approx(v)
    np.testing.assert_allclose(sd[(t > 0.5) & (t < 1.5)], v)
    np.testing.assert_allclose(np.gradient(s, t), sd, atol=2e-3)
    assert set(np.round(np.unique(sdd), 6)) == {round(-v / 0.5, 6), 0.0, round(v / 0.5, 6)}
    with pytest.raises(ValueError):
        trapezoidal_profile(t, 2.0, 0.6)


def test_retime_within_limits_scales_time():
    q = np.outer(np.sin(np.linspace(0, np.pi, 50)), np.ones(6)) * 3.0
    fast = time_parameterise(q, 1.0)
    slow = retime_within_limits(fast, max_speed=1.0, max_accel=2.0, safety=1.0)
    assert np.abs(slow.qd).max() <= 1.0 + 1e-9
    assert np.abs(slow.qdd).max() <= 2.0 + 1e-9
    assert slow.duration_s > fast.duration_s
    assert retime_within_limits(slow, max_speed=10, max_accel=100, max_jerk=1e3) is slow


def test_retime_slows_the_streamed_tool_point_in_the_face_zone_not_only_the_frames():
    # A tool point that follows joints 0-2 and enters the face zone (radius 0.25 m round the
    # origin) between two coarse frames: the frames' tool speed misses the spline in between.
    tool_of = lambda q: q[:, :3]  # noqa: E731
    q = np.zeros((12, 6))
    q[:, 0] = np.r_[np.linspace(-1.0, -0.3, 6), np.linspace(0.3, 1.0, 6)]
    traj = time_parameterise(q, 3.0)
    face = dict(
        face_xyz=np.zeros(3),
        face_radius=0.25,
        face_speed=0.1,
        max_speed=10.0,
        max_accel=100.0,
        max_jerk=1e4,
        tool_xyz=tool_of(q),
    )

    def streamed_face_speed(t):
        path = servo_path(t)
        tool = tool_of(path.q)
        v = np.linalg.norm(np.gradient(tool, path.t, axis=0), axis=1)
        return v[np.linalg.norm(tool, axis=1) <= 0.25].max()

    frames_only = retime_within_limits(traj, **face)
    assert streamed_face_speed(frames_only) > 0.1  # what the old retiming streamed
    both = retime_within_limits(traj, **face, tool_of=tool_of)
    assert streamed_face_speed(both) <= 0.9 * 0.1 + 1e-9  # the safety factor holds streamed
    assert both.duration_s > frames_only.duration_s


def test_baselines_share_key_poses_and_duration(result, robot):
    scene = Scene()
    for make in (joint_space_baseline, task_space_baseline):
        b = make(result, scene, robot)
        np.testing.assert_array_equal(b.key_frames, [0, result.grasp, result.mouth, 149])
        assert b.trajectory.duration_s == pytest.approx(result.trajectory.duration_s)
        np.testing.assert_allclose(
            b.trajectory.t[b.key_frames], result.trajectory.t[b.key_frames], atol=1e-9
        )
        assert b.ik_found.all()
        np.testing.assert_allclose(
            b.tool_xyz[b.key_frames], result.target_xyz[b.key_frames], atol=1e-5
        )
    line = task_space_baseline(result, scene, robot)
    seg = line.tool_xyz[result.grasp : result.mouth + 1]
    a, c = seg[0], seg[-1]
    off = np.linalg.norm(np.cross(seg - a, (c - a) / np.linalg.norm(c - a)), axis=1)
    assert off.max() < 1e-5  # a straight line in task space
    joint = joint_space_baseline(result, scene, robot)
    qs = joint.trajectory.q[result.grasp : result.mouth + 1]
    u = (qs - qs[0]) / (qs[-1] - qs[0])
    np.testing.assert_allclose(u, np.repeat(u[:, :1], 6, axis=1), atol=1e-9)  # one profile


def test_minimum_jerk_profile_peaks_at_half_time():
    s, rate = minimum_jerk(np.linspace(0.0, 1.0, 101))
    assert np.argmax(np.gradient(s)) == 50 and np.argmax(rate) == 50
    np.testing.assert_allclose(np.gradient(s, 0.01)[1:-1], rate[1:-1], atol=1e-3)
    assert WRIST == 2


def _solver_problem(robot, toy):
    """Targets, warm start and clearance barrier of the toy drink's default-scene retarget."""
    from drinklib.robot import retarget as rt

    scene = Scene()
    traj = toy[0]
    grasp, mouth, _, scaled = rt._landmarks(traj, scene.bottles[1], scene)
    keep = rt._keepout(scene, scene.bottles[1], grasp)
    floor = scene.table_height + rt.SafetyLimits().table_margin + 0.03
    xyz, rot, _ = rt._tool_targets(traj, scaled, scene, scene.bottles[1], grasp, mouth, keep, floor)
    q0, _, barrier = rt._warm_start(robot, xyz, rot, scene, grasp, keep, rt.SafetyLimits())
    return scene, xyz, rot, q0, barrier


def _autograd_cost(robot, scene, xyz, rot, q0, barrier, q):
    """solve_trajectory's documented cost by torch autograd (the reference of trajcost)."""
    q = torch.as_tensor(q).clone().requires_grad_(True)
    tgt_p, tgt_R, q0 = (torch.as_tensor(v) for v in (xyz, rot, q0))
    lo, hi = torch.as_tensor(robot.lower + 0.05), torch.as_tensor(robot.upper - 0.05)
    links = robot.fk_links(q)
    T = links[:, -1]
    p = T[:, :3, 3] + scene.tcp_offset * T[:, :3, 2]
    cost = ((p - tgt_p) ** 2).sum() / 2e-4**2
    if barrier is None:
        cost = cost + ((T[:, :3, :3] - tgt_R) ** 2).sum() / 2e-3**2
    else:
        cost = cost + ((T[:, :3, 1] - tgt_R[:, :, 1]) ** 2).sum() / 2e-3**2
        cost = cost + 1e-3 * ((T[:, :3, :3] - tgt_R) ** 2).sum() / 2e-3**2 + barrier.cost(links)
    cost = cost + 1e-2 * (torch.diff(q, dim=0) ** 2).sum()
    cost = cost + 1e3 * (torch.diff(q, n=3, dim=0) ** 2).sum() + 1e-3 * ((q - q0) ** 2).sum()
    cost = cost + 1e9 * (torch.relu(q - hi) ** 2 + torch.relu(lo - q) ** 2).sum()
    cost.backward()
    return float(cost), q.grad.numpy()


@pytest.mark.parametrize("with_barrier", [True, False])
def test_trajectory_cost_gradient_matches_autograd(robot, toy, with_barrier):
    from drinklib.robot.trajcost import TrajectoryCost

    scene, xyz, rot, q0, barrier = _solver_problem(robot, toy)
    barrier = barrier if with_barrier else None
    assert barrier is None or barrier.n_watched > 0
    cost = TrajectoryCost(
        robot.link_fk,
        xyz,
        rot,
        q0,
        robot.lower + 0.05,
        robot.upper - 0.05,
        tcp_offset=scene.tcp_offset,
        pos_sigma=2e-4,
        rot_sigma=2e-3,
        vel_weight=1e-2,
        jerk_weight=1e3,
        anchor_weight=1e-3,
        barrier=barrier,
    )
    rng = np.random.default_rng(3)
    for scale in (0.0, 0.02, 0.1):
        q = q0 + scale * rng.standard_normal(q0.shape)
        value, grad = cost(q)
        want_value, want_grad = _autograd_cost(robot, scene, xyz, rot, q0, barrier, q)
        assert value == pytest.approx(want_value, rel=1e-10)
        assert np.abs(grad - want_grad).max() <= 1e-8 * np.abs(want_grad).max()


def test_numpy_lbfgs_follows_torch_lbfgs(robot, toy):
    from drinklib.robot import lbfgs
    from drinklib.robot.trajcost import TrajectoryCost

    scene, xyz, rot, q0, barrier = _solver_problem(robot, toy)
    cost = TrajectoryCost(
        robot.link_fk,
        xyz,
        rot,
        q0,
        robot.lower + 0.05,
        robot.upper - 0.05,
        tcp_offset=scene.tcp_offset,
        pos_sigma=2e-4,
        rot_sigma=2e-3,
        vel_weight=1e-2,
        jerk_weight=1e3,
        anchor_weight=1e-3,
        barrier=barrier,
    )
    qt = torch.tensor(q0.copy(), requires_grad=True)
    opt = torch.optim.LBFGS(
        [qt],
        lr=1.0,
        max_iter=10,
        history_size=10,
        tolerance_grad=1e-9,
        tolerance_change=1e-12,
        line_search_fn="strong_wolfe",
    )

    def closure():
        value, grad = cost(qt.detach().numpy())
        qt.grad = torch.from_numpy(grad)
        return torch.tensor(value)

    opt.step(closure)
    ours = lbfgs.minimize(
        cost, q0, max_iter=10, history_size=10, tolerance_grad=1e-9, tolerance_change=1e-12
    )
    assert cost(ours)[0] < 0.5 * cost(q0)[0]
    assert np.abs(ours - qt.detach().numpy()).max() < 1e-6


@pytest.mark.parametrize("order", [1, 2, 4, 5])
@pytest.mark.parametrize("n", [2, 5, 120, 150])
def test_tilt_filter_is_signals_lowpass(order, n):
    from drinklib.signals import lowpass, lowpass_1d

    x = np.cumsum(np.random.default_rng(n + order).normal(size=n))
    np.testing.assert_allclose(
        lowpass_1d(x, 1.0, 0.04, order), lowpass(x, 1.0, 0.04, order), atol=1e-9
    )
