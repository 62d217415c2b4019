"""UR5e model: URDF parsing, FK against UR's DH table, Jacobian, analytic IK."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from drinklib.robot.ur5e import (
    JOINT_NAMES,
    LINK_FRAMES,
    MAX_JOINT_ACCEL,
    dh_forward_kinematics,
    urdf_path,
    urdf_text,
    wrap_to_pi,
)

torch.set_num_threads(1)


def test_urdf_is_read_in_place_and_cleaned():
    raw = urdf_path().read_text()
    assert "drake:" in raw
    assert "drake:" not in urdf_text()
    assert pytest.approx(2.5) == MAX_JOINT_ACCEL


def test_joint_names_and_limits(robot):
    assert robot.chain.get_joint_parameter_names() == list(JOINT_NAMES)
    np.testing.assert_allclose(robot.upper, [2 * np.pi] * 2 + [np.pi] + [2 * np.pi] * 3)
    np.testing.assert_allclose(robot.lower, -robot.upper)


def test_fk_matches_published_dh_table(robot, rng):
    q = rng.uniform(-np.pi, np.pi, (500, 6))
    T = robot.fk_np(q)
    D = dh_forward_kinematics(q)
    assert np.abs(T[:, :3, 3] - D[:, :3, 3]).max() < 1e-4
    assert np.abs(T[:, :3, :3] - D[:, :3, :3]).max() < 1e-5


def test_fk_known_pose_zero_configuration(robot):
    # q = 0: arm stretched along base -x (UR Base frame), flange pointing down-ish sideways.
    T = robot.fk_np(np.zeros((1, 6)))[0]
    np.testing.assert_allclose(
        T[:3, 3], [-0.425 - 0.3922, -(0.1333 + 0.0996), 0.1625 - 0.0997], atol=1e-6
    )


def test_base_frame_is_ur_base_not_base_link(robot):
    q = np.zeros((1, 6))
    raw = robot.chain.forward_kinematics(torch.as_tensor(q)).get_matrix().numpy()[0]
    ours = robot.fk_np(q)[0]
    # pytorch-kinematics parses URDF origins in float32 (about 1e-7 m off); drinklib in float64.
    np.testing.assert_allclose(ours[:2, 3], -raw[:2, 3], atol=1e-6)
    np.testing.assert_allclose(ours[2, 3], raw[2, 3], atol=1e-6)


def test_serial_fk_matches_pytorch_kinematics(robot, rng):
    """drinklib.robot.fk (hand-written, float64 URDF parse) against pytorch-kinematics' generic
    chain, whose URDF origins are rounded to float32 (hence 1e-6, not 1e-9), and torch against
    NumPy to rounding."""
    q = rng.uniform(-2 * np.pi, 2 * np.pi, (300, 6))
    qt = torch.as_tensor(q)
    ref_links = robot.fk_links_reference(qt).numpy()
    np.testing.assert_allclose(robot.fk_links_np(q), ref_links, atol=1e-6)
    np.testing.assert_allclose(robot.fk_np(q), robot.fk_reference(qt).numpy(), atol=1e-6)
    np.testing.assert_allclose(robot.fk_links(qt).numpy(), robot.fk_links_np(q), atol=1e-12)
    np.testing.assert_allclose(robot.fk(qt).numpy(), robot.fk_np(q), atol=1e-12)
    # The float32 rounding is the whole difference: a chain built from pytorch-kinematics' own
    # (rounded) offsets agrees to 1e-9.
    from drinklib.robot.fk import SerialFK, UrdfJoint

    joints = [
        UrdfJoint(
            name=f.joint.name or f.name,
            kind=f.joint.joint_type,
            parent="",
            child=f.name,
            origin=f.joint.offset.get_matrix()[0].numpy()
            if f.joint.offset is not None
            else np.eye(4),
            axis=f.joint.axis.numpy(),
            lower=0.0,
            upper=0.0,
        )
        for f in robot.chain._serial_frames[1:]
    ]
    pk_fk = SerialFK(joints, LINK_FRAMES, robot._base_T.numpy())
    np.testing.assert_allclose(pk_fk.links_np(q), ref_links, atol=1e-9)


def test_serial_fk_gradient_matches_pytorch_kinematics(robot, rng):
    qt = torch.as_tensor(rng.uniform(-3, 3, (50, 6)))
    w = torch.as_tensor(rng.standard_normal((50, 7, 4, 4)))
    grads = []
    for fk in (robot.fk_links, robot.fk_links_reference):
        q = qt.clone().requires_grad_(True)
        (fk(q) * w).sum().backward()
        grads.append(q.grad.numpy())
    np.testing.assert_allclose(grads[0], grads[1], atol=1e-5)


def test_jacobian_matches_finite_differences(robot, rng):
    q = rng.uniform(-np.pi, np.pi, (20, 6))
    J = robot.jacobian(torch.as_tensor(q)).numpy()
    eps = 1e-6
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = eps
        Tp, Tm = robot.fk_np(q + dq), robot.fk_np(q - dq)
        dp = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * eps)
        dR = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * eps)
        W = dR @ np.transpose(robot.fk_np(q)[:, :3, :3], (0, 2, 1))
        w = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
        np.testing.assert_allclose(J[:, :3, i], dp, atol=1e-5)
        np.testing.assert_allclose(J[:, 3:, i], w, atol=1e-5)


def test_fk_links_frames(robot, rng):
    q = rng.uniform(-1, 1, (4, 6))
    L = robot.fk_links_np(q)
    assert L.shape == (4, len(LINK_FRAMES), 4, 4)
    np.testing.assert_allclose(L[:, -1], robot.fk_np(q), atol=1e-12)
    np.testing.assert_allclose(L[:, 0, :3, 3], np.tile([0, 0, 0.1625], (4, 1)), atol=1e-6)


def test_analytic_ik_round_trip(robot, rng):
    q = rng.uniform(-np.pi, np.pi, (300, 6))
    T = dh_forward_kinematics(q)
    sol = robot.ik_all(T)
    assert sol.q.shape == (300, 8, 6)
    assert sol.valid.any(axis=1).all()
    # The original configuration is one of the branches.
    diff = np.abs(wrap_to_pi(sol.q - q[:, None])).max(axis=-1)
    assert (np.where(sol.valid, diff, np.inf).min(axis=1) < 1e-6).mean() > 0.98
    qn, found = robot.ik_nearest(T, q)
    assert found.all()
    err = np.linalg.norm(dh_forward_kinematics(qn)[:, :3, 3] - T[:, :3, 3], axis=1)
    assert err.max() < 1e-6


def test_ik_unreachable_pose_reports_not_found(robot):
    T = np.eye(4)[None].copy()
    T[0, :3, 3] = [2.0, 0.0, 0.3]
    sol = robot.ik_all(T)
    assert not sol.valid.any()
    q, found = robot.ik_nearest(T, np.zeros(6))
    assert not found[0]
    np.testing.assert_array_equal(q[0], np.zeros(6))


def test_ik_track_is_continuous(robot):
    t = np.linspace(0, 1, 60)
    q_path = np.column_stack(
        [0.5 + t, -1.5 + 0.3 * t, 1.5 - 0.2 * t, -1.2 + t, 1.2 + 0 * t, 0.3 * t]
    )
    q, found = robot.ik_track(dh_forward_kinematics(q_path), q_path[0])
    assert found.all()
    np.testing.assert_allclose(q, q_path, atol=1e-6)
