"""Speed and separation: the allowed speeds grow with the clearance to the user (issue 21,
item 5)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from drinklib.errors import SafetyError
from drinklib.robot.retarget import retarget, tool_point
from drinklib.robot.safety import SafetyLimits, check_trajectory
from drinklib.robot.scene import Scene
from drinklib.robot.separation import SeparationLaw, check_separation
from drinklib.robot.timing import (
    MAX_JOINT_JERK,
    servo_derivatives,
    servo_path,
    servo_sample_of,
    timed,
)
from drinklib.robot.ur5e import MAX_JOINT_ACCEL, UR5e

LAW = SeparationLaw()
LIMITS = SafetyLimits()


@pytest.mark.parametrize(
    "fn",
    [LAW.link_speed, LAW.accel, lambda d: LAW.tool_speed(d, LIMITS.face_radius, LIMITS.face_speed)],
)
def test_law_is_monotone_in_clearance(fn):
    d = np.linspace(-0.05, 1.0, 400)
    v = fn(d)
    assert np.all(np.diff(v) >= 0) and v[-1] > v[0]


@pytest.mark.parametrize(
    "r,want",
    [
        (0.0, LIMITS.face_speed),
        (0.05, LIMITS.face_speed),
        (LIMITS.face_radius, LIMITS.face_speed),
        (5.0, LAW.far_speed),
    ],
)
def test_tool_speed_is_the_face_speed_at_the_face_and_far_speed_far(r, want):
    assert float(LAW.tool_speed(r, LIMITS.face_radius, LIMITS.face_speed)) == pytest.approx(want)


@pytest.mark.parametrize(
    "d,speed,accel",
    [
        (0.0, LAW.near_speed, LAW.near_accel),
        (LAW.near_clearance, LAW.near_speed, LAW.near_accel),
        (LAW.far_clearance, None, LAW.far_accel),
        (2.0, LAW.far_speed, LAW.far_accel),
    ],
)
def test_link_speed_and_accel_at_the_ends(d, speed, accel):
    if speed is not None:
        assert float(LAW.link_speed(d)) == pytest.approx(speed)
    assert float(LAW.accel(d)) == pytest.approx(accel)
    assert LAW.near_accel == MAX_JOINT_ACCEL and LAW.far_accel > LAW.near_accel


@pytest.fixture(scope="module")
def robot():
    return UR5e()


@pytest.fixture(scope="module")
def motions(robot):
    """One toy motion (synthetic) to the default (centre-front grid) bottle, retimed with the law
    and with the old single bound (no law, acceleration at the near figure everywhere)."""
    from drinklib.prep.dataset import toy_dataset

    traj = toy_dataset(np.random.default_rng(3), 1, 2).joints.astype(float)[0]
    scene = Scene()
    new = retarget(traj, scene, robot=robot)
    old = retarget(
        traj,
        scene,
        robot=robot,
        limits=dataclasses.replace(LIMITS, separation=None, max_accel=MAX_JOINT_ACCEL),
    )
    return scene, new, old


def test_law_retiming_is_faster_and_passes_the_check(robot, motions):
    scene, new, old = motions
    assert new.trajectory.duration_s < 0.95 * old.trajectory.duration_s
    rep = check_trajectory(new.trajectory, scene, LIMITS, robot)
    assert rep.peak_face_speed <= LIMITS.face_speed


def test_tool_is_faster_far_from_the_face_than_the_face_cap(robot, motions):
    scene, new, _ = motions
    path = servo_path(new.trajectory)
    tool = tool_point(robot, path.q, scene.tcp_offset)[0]
    v = np.linalg.norm(np.gradient(tool, path.t, axis=0), axis=1)
    far = np.linalg.norm(tool - scene.mouth_xyz, axis=1) > LIMITS.face_radius + 0.1
    assert far.any() and v[far].max() > 1.2 * LIMITS.face_speed
    near = np.linalg.norm(tool - scene.mouth_xyz, axis=1) <= LIMITS.face_radius
    assert v[near].max() <= LIMITS.face_speed


def test_check_refuses_a_motion_too_fast_near_the_body(robot, motions):
    """The same path in half the time, every joint bound lifted: only the law can refuse it."""
    scene, new, _ = motions
    fast = dataclasses.replace(
        timed(new.trajectory.q, new.trajectory.t * 0.5), grasp_frame=new.grasp
    )
    loose = dataclasses.replace(LIMITS, max_speed=1e9, max_accel=1e9, max_jerk=1e9)
    path = servo_path(fast)
    a = servo_derivatives(path.q, path.dt)[1]
    with pytest.raises(SafetyError) as err:
        check_separation(
            path.q,
            path.t,
            scene,
            robot,
            LAW,
            loose.face_radius,
            loose.face_speed,
            a,
            accel_index=lambda row: servo_sample_of(row, len(path.t)),
        )
    assert "speed-and-separation bound" in str(err.value) and err.value.value > err.value.limit


def test_jerk_bound_follows_the_acceleration_bound():
    # The same shortest build-up of the full acceleration everywhere: 50 rad/s^3 at 2.5 rad/s^2.
    assert float(LAW.jerk(0.0)) == pytest.approx(MAX_JOINT_JERK)
    far = MAX_JOINT_JERK * LAW.far_accel / LAW.near_accel
    assert float(LAW.jerk(1.0)) == pytest.approx(far)
    d = np.linspace(-0.05, 1.0, 400)
    assert np.all(np.diff(LAW.jerk(d)) >= 0)


def test_check_refuses_a_streamed_jerk_above_the_law(robot, motions):
    """The motion's own streamed samples pass; its jerk tripled does not (accelerations as is)."""
    scene, new, _ = motions
    path = servo_path(new.trajectory)
    _, a, j = servo_derivatives(path.q, path.dt)
    args = (path.q, path.t, scene, robot, LAW, LIMITS.face_radius, LIMITS.face_speed, a)
    index = {"accel_index": lambda row: servo_sample_of(row, len(path.t))}
    assert check_separation(*args, **index, jerk=j)["jerk"] <= 1.0
    with pytest.raises(SafetyError, match="joint jerk .* above the speed-and-separation bound"):
        check_separation(*args, **index, jerk=3.0 * j)


def test_fast_tracked_points_and_reused_clearances_equal_the_direct_ones():
    """The planner's tracked points (one link FK) and the exporter's law clearances from the
    clearance check's body distances equal what law_clearance / capsule_points give."""
    from drinklib.robot.clearance import clearance
    from drinklib.robot.separation import (
        _tool_points,
        _tracked_points,
        capsule_points,
        law_clearance,
        law_clearance_from,
    )

    scene, robot = Scene(), UR5e()
    q = np.random.default_rng(3).uniform(-2.5, 2.5, (40, 6))
    direct = np.concatenate(
        [
            capsule_points(q, scene, robot).reshape(len(q), -1, 3),
            _tool_points(q, scene, robot)[:, None],
        ],
        axis=1,
    )
    np.testing.assert_allclose(_tracked_points(scene, robot)(q), direct, rtol=0, atol=1e-12)
    held = np.arange(len(q)) >= 15
    c = clearance(q, scene, robot, holding=held)
    want, got = law_clearance(q, scene, robot), law_clearance_from(q, scene, robot, c.body, held)
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])
    assert got[2] == want[2]


def test_tempo_gradient_is_numpy_gradient():
    from drinklib.robot.tempo import _gradient

    t = np.r_[np.arange(0.0, 1.0, 0.008), 1.0]
    f = np.random.default_rng(4).normal(size=(len(t), 5, 3))
    np.testing.assert_allclose(_gradient(f, t), np.gradient(f, t, axis=0), rtol=1e-12, atol=1e-9)
