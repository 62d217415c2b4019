"""The independent MuJoCo check (drinklib.robot.physics): the model against drinklib's own FK,
volumes and a hand sum of UR's masses, and the check itself on short SYNTHETIC joint moves
(minimum-jerk moves from the scene's home configuration, not retargeted human motion)."""

from __future__ import annotations

import numpy as np
import pytest
from drinklib.errors import DataError
from drinklib.robot import physics
from drinklib.robot.retarget import tool_point
from drinklib.robot.scene import Scene
from drinklib.robot.timing import SERVO_DT
from drinklib.robot.ur5e import DH_A, DH_ALPHA, DH_D, _dh_matrix
from drinklib.robot.volumes import robot_capsule_set, robot_capsules_world, tool_capsules

mujoco = pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def robot():
    from drinklib.robot.ur5e import UR5e

    return UR5e()


@pytest.fixture(scope="module")
def plant(robot):
    return physics.build_model(physics.arm_xml(Scene(), robot=robot))


def _min_jerk_move(duration_s: float, delta) -> tuple[np.ndarray, np.ndarray]:
    """SYNTHETIC: home_q -> home_q + delta (rad) in a minimum-jerk profile on the 8 ms grid."""
    t = np.arange(0.0, duration_s + 1e-9, SERVO_DT)
    s = t / t[-1]
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    return t, np.asarray(Scene().home_q) + shape[:, None] * np.asarray(delta)


def test_mujoco_fk_matches_drinklib_ur5e(plant, robot):
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (200, 6))
    ours = robot.fk_np(q)
    theirs = physics.mujoco_fk(plant, q, "tool0")
    assert np.abs(theirs[:, :3, 3] - ours[:, :3, 3]).max() < 1e-4  # < 0.1 mm
    assert np.abs(theirs[:, :3, :3] - ours[:, :3, :3]).max() < 1e-5
    tcp, _ = tool_point(robot, q, Scene().tcp_offset)
    assert np.abs(physics.mujoco_fk(plant, q, "tcp")[:, :3, 3] - tcp).max() < 1e-4


def test_collision_capsules_sit_where_drinklib_puts_them(plant, robot):
    q = np.random.default_rng(1).uniform(-np.pi, np.pi, (20, 6))
    a, b, r = robot_capsules_world(q, Scene(), robot)
    names = robot_capsule_set(Scene()).names
    ids = [plant.geom(f"robot:{n}").id for n in names]
    data = mujoco.MjData(plant)
    for k, qk in enumerate(q):
        data.qpos[:] = qk
        mujoco.mj_kinematics(plant, data)
        for j, g in enumerate(ids):
            capsule = plant.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE
            half = plant.geom_size[g, 1] if capsule else 0.0
            ends = data.geom_xpos[g] + np.outer(
                [-half, half], data.geom_xmat[g].reshape(3, 3)[:, 2]
            )
            want = np.stack([a[k, j], b[k, j]])
            assert min(np.abs(ends - want).max(), np.abs(ends[::-1] - want).max()) < 1e-6, names[j]
            assert plant.geom_size[g, 0] == pytest.approx(r[j])


def _hand_gravity_torques(q: np.ndarray, scene: Scene, payload: physics.Payload) -> np.ndarray:
    """Holding torques from UR's masses and centres of mass summed by hand over DH frames."""
    frames, T = [np.eye(4)], np.eye(4)
    for i in range(6):
        T = T @ _dh_matrix(np.array([q[i]]), DH_D[i], DH_A[i], DH_ALPHA[i])[0]
        frames.append(T)
    masses = [
        (frames[i + 1], np.asarray(physics.LINK_COMS[i]), physics.LINK_MASSES[i]) for i in range(6)
    ]
    bottle = next(row for row in tool_capsules(scene) if row[0] == "bottle")
    masses += [
        (frames[6], np.array([0.0, 0.0, payload.gripper_length / 2]), payload.gripper_mass),
        (frames[6], (np.add(bottle[2], bottle[3])) / 2, payload.bottle_mass),
    ]
    tau = np.zeros(6)
    for j in range(6):
        axis, origin = frames[j][:3, 2], frames[j][:3, 3]
        for body, (F, com, m) in enumerate(masses):
            if min(body, 5) >= j:
                c = F[:3, :3] @ com + F[:3, 3]
                tau[j] -= axis @ np.cross(c - origin, m * np.array([0.0, 0.0, -9.81]))
    return tau


def test_gravity_torques_match_a_hand_sum_of_urs_masses(plant):
    q = np.random.default_rng(2).uniform(-np.pi, np.pi, (5, 6))
    zero = np.zeros_like(q)
    tau = physics.inverse_dynamics(plant, q, zero, zero)
    want = np.stack([_hand_gravity_torques(qk, Scene(), physics.Payload()) for qk in q])
    np.testing.assert_allclose(tau, want, atol=1e-9)
    assert np.abs(want[:, 1]).max() > 10.0  # the shoulder really carries the arm


@pytest.mark.parametrize(
    "t", [np.arange(0.0, 1.0, 0.008), np.r_[np.arange(0.0, 1.0, 0.008), 0.995]]
)
def test_servo_states_are_exact_on_a_parabola(t):
    q = np.repeat((3.0 * t**2 - t)[:, None], 6, axis=1)
    qd, qdd = physics.servo_states(t, q)
    np.testing.assert_allclose(qd[1:-1], (6.0 * t - 1.0)[1:-1, None].repeat(6, 1), atol=1e-9)
    np.testing.assert_allclose(qdd[1:-1], 6.0, atol=1e-6)


@pytest.mark.timeout(120)
@pytest.mark.parametrize(
    "duration_s, ok, words",
    [
        (2.0, True, ()),
        (0.12, False, ("shoulder_lift_joint needs", "clipped at its limit", "tracking error")),
    ],
)
def test_check_on_a_short_move(robot, duration_s, ok, words):
    t, q = _min_jerk_move(duration_s, [0.3, 0.4, -0.4, 0.3, 0.2, 0.5])
    res = physics.physics_check(t, q, Scene(), robot=robot)
    assert res.ok is ok, res.summary()
    assert res.samples == len(t) and res.torque_ratio.shape == (6,)
    assert res.max_distance_disagreement_m < physics.DISTANCE_TOLERANCE_M
    if ok:
        assert res.max_tracking_error_m < physics.TRACKING_LIMIT_M
        assert res.torque_ratio.max() < 1.0 and res.saturated_steps == 0
    for w in words:
        assert any(w in r for r in res.reasons), (w, res.reasons)
    assert ("pass" if ok else "FAIL") in res.summary()
    if ok:  # the same set-points on a clock that does not start at 0
        later = physics.physics_check(t + 5.0, q, Scene(), robot=robot, distance_stride=25)
        assert later.max_tracking_error_m == pytest.approx(res.max_tracking_error_m, abs=1e-9)


def test_a_distance_disagreement_fails_the_check(robot, monkeypatch):
    real = physics._distance_pairs
    monkeypatch.setattr(
        physics, "_distance_pairs", lambda *a: (lambda p, d: (p, d + 0.006))(*real(*a))
    )
    t, q = _min_jerk_move(0.5, [0.05, 0.05, 0.0, 0.0, 0.0, 0.0])
    res = physics.physics_check(t, q, Scene(), robot=robot, distance_stride=10)
    assert not res.ok
    assert res.max_distance_disagreement_m == pytest.approx(0.006, abs=1e-5)
    assert any("differ by 6.00 mm" in r for r in res.reasons)


@pytest.mark.parametrize(
    "text, where",
    [
        ("x,q1,q2,q3,q4,q5,q6\n", "header"),
        ("t,q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0,0\n0.008,0,0,0,zero,0,0\n", "row 3"),
        ("t,q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n", "row 2"),
        ("t,q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0,nan\n", "row 2"),
        (
            "t,q1,q2,q3,q4,q5,q6\n"
            + "".join(f"{v},0,0,0,0,0,0\n" for v in (0, 0.008, 0.008, 0.016)),
            "row 4",
        ),
        ("t,q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0,0\n", "1 set-points"),
    ],
)
def test_read_servo_csv_refuses_bad_files(tmp_path, text, where):
    path = tmp_path / "drink_servo.csv"
    path.write_text(text)
    with pytest.raises(DataError) as err:
        physics.read_servo_csv(path)
    assert str(path) in str(err.value) and where in str(err.value)


@pytest.fixture
def short_retarget(robot, tmp_path, monkeypatch):
    """``drinklib retarget`` with its solver replaced by a SYNTHETIC 2 s joint move (the CLI wiring
    of --physics-check, not the retargeting, is under test); returns the --traj argument."""
    from types import SimpleNamespace

    from drinklib.commands import retarget as command
    from drinklib.prep.dataset import toy_dataset
    from drinklib.robot.timing import timed

    t, q = _min_jerk_move(2.0, [0.1, 0.1, -0.1, 0.1, 0.1, 0.1])

    def fake(human, scene, **_):
        xyz, _ = tool_point(robot, q, scene.tcp_offset)
        return SimpleNamespace(
            trajectory=timed(q, t),
            target_xyz=xyz,
            tool_xyz=xyz,
            pos_error_m=np.zeros(len(t)),
            tilt=np.zeros(len(t)),
            solve_time_s=0.0,
        )

    monkeypatch.setattr(command, "retarget", fake)
    path = tmp_path / "toy_synthetic.npz"
    np.savez(path, joints=toy_dataset(np.random.default_rng(7), 1, 1).joints[0].astype(float))
    return str(path)


@pytest.mark.timeout(180)
@pytest.mark.parametrize("limit_scale, rc", [(1.0, 0), (0.05, 3)])
def test_retarget_physics_check_cli(short_retarget, tmp_path, capsys, monkeypatch, limit_scale, rc):
    from drinklib.cli import main

    monkeypatch.setattr(
        physics, "TORQUE_LIMITS", tuple(v * limit_scale for v in physics.TORQUE_LIMITS)
    )
    out = tmp_path / "out"
    assert main(["retarget", "--traj", short_retarget, "--physics-check", "--out", str(out)]) == rc
    text = capsys.readouterr()
    assert "physics check (MuJoCo, 251 set-points, 2.00 s)" in text.out
    if rc == 0:
        assert "pass" in text.out and (out / "drink_servo.csv").exists()
    else:
        (line,) = text.err.strip().splitlines()
        assert "MuJoCo physics check failed" in line and "shoulder_lift_joint needs" in line
        assert not (out / "drink_servo.csv").exists() and not (out / "drink.script").exists()
