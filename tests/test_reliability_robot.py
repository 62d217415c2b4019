"""Robot requests: bad numbers, bad scenes, unsafe or altered targets and impossible durations are
refused with one line and the right exit code; what is exported is what was checked, on the
streamed path (issue 12, items 1 and 2). Human trajectories are SYNTHETIC (toy dataset)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch
from drinklib.cli import main
from drinklib.errors import SafetyError
from drinklib.prep.dataset import toy_dataset
from drinklib.robot.export import export_trajectory
from drinklib.robot.retarget import retarget
from drinklib.robot.safety import SafetyLimits, check_scene, check_trajectory
from drinklib.robot.scene import Scene
from drinklib.robot.separation import FAR_JOINT_ACCEL, SeparationLaw, separation_accel
from drinklib.robot.timing import (
    MAX_JOINT_JERK,
    movej_path,
    movej_segments,
    servo_derivatives,
    servo_path,
    servo_sample_of,
    time_parameterise,
)
from drinklib.robot.ur5e import MAX_JOINT_ACCEL, MAX_JOINT_SPEED

torch.set_num_threads(1)
EXPORT_NAMES = (
    "drink_joints.csv",
    "drink_tool.csv",
    "drink_servo.csv",
    "drink.script",
    "drink_rtde_play.py",
    "retarget.npz",
)


@pytest.fixture(scope="module")
def human(tmp_path_factory):
    """One SYNTHETIC toy drinking trajectory (150, 4, 3) saved as an NPZ."""
    joints = toy_dataset(np.random.default_rng(3), 1, 2).joints.astype(float)
    path = tmp_path_factory.mktemp("human") / "human.npz"
    np.savez(path, joints=joints[0])
    return joints[0], path


@pytest.fixture(scope="module")
def result(human, robot):
    return retarget(human[0], Scene(), robot=robot)


def _cli(args, capsys):
    """Run the CLI; return (exit code, stderr). Argparse errors exit through SystemExit."""
    try:
        code = main(args)
    except SystemExit as exc:
        code = exc.code
    captured = capsys.readouterr()
    return code, captured.err


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--bottle", "nan", "nan"], "argument --bottle: 'nan' is not finite"),
        (["--bottle", "inf", "0"], "argument --bottle: 'inf' is not finite"),
        (["--bottle", "400", "320"], "argument --bottle: 400 is outside [-2, 2] m"),
        (["--mouth", "nan", "nan", "nan"], "argument --mouth: 'nan' is not finite"),
        (["--duration", "0"], "argument --duration: 0 is outside [0.1, 600] s"),
        (["--duration", "-5"], "argument --duration: -5 is outside"),
        (["--duration", "nan"], "argument --duration: 'nan' is not finite"),
        (["--index", "-1"], "argument --index: -1 is negative"),
    ],
)
def test_bad_numbers_one_line_exit_2(human, tmp_path, capsys, extra, message):
    code, err = _cli(["retarget", "--traj", str(human[1]), "--out", str(tmp_path), *extra], capsys)
    assert code == 2 and message in err and "Traceback" not in err
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    "scene, message",
    [
        ({"mouth": [0.1, "x", 0.4]}, "scene.json"),
        ({"mouth": [0.1, 0.5]}, "scene.json"),
        ({"bottle_grid": [[0, 0, 0]]}, "bottle_grid has shape (1, 3)"),
        ({"table_height": "low"}, "scene.json"),
        ({"mouth_standoff": float("nan")}, "scene.json"),
        ({"user_forward": [0, 0, 0]}, "user_forward"),
        ([1, 2, 3], "top level is not an object"),
    ],
)
def test_bad_scene_json_exit_2(human, tmp_path, capsys, scene, message):
    (tmp_path / "scene.json").write_text(json.dumps(scene))
    code, err = _cli(
        [
            "retarget",
            "--traj",
            str(human[1]),
            "--scene",
            str(tmp_path / "scene.json"),
            "--out",
            str(tmp_path / "out"),
        ],
        capsys,
    )
    assert code == 2 and message in err and err.count("\n") == 1, err


@pytest.mark.parametrize(
    "joints, message",
    [
        (np.zeros((0, 150, 4, 3)), "'joints' is empty"),
        (np.ones((150, 4, 3)) * 0.3, "a drinking motion: the wrist moves"),
        (np.ones((150, 4, 3)) * 300.0, "millimetres?"),
    ],
)
def test_unusable_trajectory_exit_2(tmp_path, capsys, joints, message):
    np.savez(tmp_path / "t.npz", joints=joints)
    code, err = _cli(
        ["retarget", "--traj", str(tmp_path / "t.npz"), "--out", str(tmp_path / "o")], capsys
    )
    assert code == 2 and message in err and err.count("\n") == 1, err


def test_pickled_or_damaged_npz_exit_2(tmp_path, capsys):
    np.save(tmp_path / "obj.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    (tmp_path / "obj.npz").write_bytes((tmp_path / "obj.npy").read_bytes())
    (tmp_path / "cut.npz").write_bytes(b"PK\x03\x04garbage")
    for name in ("obj.npz", "cut.npz"):
        code, err = _cli(
            ["retarget", "--traj", str(tmp_path / name), "--out", str(tmp_path / "o")], capsys
        )
        assert code == 2 and "cannot read NPZ" in err, err


def _export_once(human, out, capsys):
    code, _ = _cli(["retarget", "--traj", str(human[1]), "--out", str(out)], capsys)
    assert code == 0
    assert all((out / n).is_file() for n in EXPORT_NAMES)


@pytest.mark.parametrize(
    "scene_change, bottle, message",
    [
        ({"table_height": 0.2}, None, "below the lowest target height"),  # bottles below the table
        ({}, ["0.40", "0.32", "--scene-bottle-z", "-0.05"], None),
        (
            {"mouth_standoff": 0.0},
            None,
            "mouth stand-off 0.0000 m is shorter than the cup radius 0.0350 m",
        ),
        ({"mouth": (0.05, 0.65, -0.1)}, None, "is not above the table"),
        ({}, ["1.5", "0.2"], "is out of reach: 1.5"),
    ],
)
def test_refusal_exit_3_and_removes_earlier_export(
    human, tmp_path, capsys, scene_change, bottle, message
):
    out = tmp_path / "out"
    _export_once(human, out, capsys)
    scene = dataclasses.replace(Scene(), **scene_change)
    if bottle and "--scene-bottle-z" in bottle:  # the grid itself placed below the desk top
        grid = tuple((x, y, -0.05) for x, y, _ in scene.bottle_grid)
        scene, bottle, message = (
            dataclasses.replace(scene, bottle_grid=grid),
            None,
            "grasp point z = -0.0500 m",
        )
    scene.to_json(tmp_path / "scene.json")
    args = [
        "retarget",
        "--traj",
        str(human[1]),
        "--scene",
        str(tmp_path / "scene.json"),
        "--out",
        str(out),
    ]
    if bottle:
        args += ["--bottle", *bottle]
    code, err = _cli(args, capsys)
    assert code == 3 and message in err and err.count("\n") == 1, err
    assert not any((out / n).exists() for n in EXPORT_NAMES)


def test_out_of_reach_names_distance():
    with pytest.raises(
        SafetyError,
        match=r"bottle at \[1.2, 1.2, 0.08\] m is out of reach: 1.6\d\d m "
        r"from the shoulder joint.*reaches at most 1.\d\d\d m",
    ):
        check_scene(Scene(), np.array([1.2, 1.2, 0.08]))


def test_unreached_target_is_refused_not_exported(human, robot):
    # Inside the crude reach bound but behind the robot's own column: the tool cannot get there
    # with the horizontal grasp, so the solution misses the bottle -> "out of reach", not 0.06 mm.
    scene = Scene()
    with pytest.raises(
        SafetyError,
        match=r"frame \d+: the (bottle grasp point|mouth target) .* is out of reach: "
        r"the tool gets no closer than",
    ):
        retarget(human[0], scene, bottle=np.array([0.02, 0.02, 0.08]), robot=robot)


def test_duration_refused_or_honoured(human, robot, result):
    with pytest.raises(
        SafetyError,
        match=rf"a duration of 0.5 s is shorter than the {result.trajectory.duration_s:.2f} s",
    ):
        retarget(human[0], Scene(), robot=robot, duration_s=0.5)
    slow = retarget(human[0], Scene(), robot=robot, duration_s=40.0)
    assert slow.trajectory.duration_s == pytest.approx(40.0)
    assert result.trajectory.duration_s < 40.0


def test_cli_duration_half_second_refused(human, tmp_path, capsys):
    code, err = _cli(
        ["retarget", "--traj", str(human[1]), "--duration", "0.5", "--out", str(tmp_path)], capsys
    )
    assert code == 3 and "a duration of 0.5 s is shorter" in err


def test_streamed_servo_path_within_bounds(result, robot):
    # The acceleration and jerk bounds are the speed-and-separation law's at each streamed sample
    # (2.5 rad/s^2 and 50 rad/s^3 near the body, up to 5.0 and 100 from 10 cm): rows of ``a`` and
    # ``j`` belong to set-points by servo_sample_of.
    path = servo_path(result.trajectory)
    v, a, j = servo_derivatives(path.q, path.dt)
    law = SeparationLaw()
    bound = separation_accel(path.q, Scene(), robot, law)
    rows_a = [servo_sample_of(row, len(path.t)) for row in range(len(a))]
    rows_j = [servo_sample_of(row, len(path.t)) for row in range(len(j))]
    assert np.abs(v).max() <= MAX_JOINT_SPEED and np.all(np.abs(a).max(axis=1) <= bound[rows_a])
    jerk_bound = MAX_JOINT_JERK * bound / law.near_accel
    assert np.all(np.abs(j).max(axis=1) <= jerk_bound[rows_j])
    assert np.abs(a).max() <= FAR_JOINT_ACCEL and np.abs(j).max() <= 2 * MAX_JOINT_JERK
    np.testing.assert_allclose(np.diff(path.t), 0.008, atol=1e-9)


def test_streamed_acceleration_is_checked_not_the_smoothed_one(result, robot):
    # The same frames in half the time: the frames' np.gradient accelerations are 4x, which the
    # frame check sees; a loose frame bound must still be caught on the streamed path.
    fast = time_parameterise(result.trajectory.q, result.trajectory.duration_s / 2)
    # The speed-and-separation law off: its acceleration bound would refuse the frames first.
    limits = SafetyLimits(max_accel=1e9, max_speed=1e9, face_speed=1e9, separation=None)
    err = pytest.raises(SafetyError, check_trajectory, fast, Scene(), limits, robot).value
    assert "streamed sample" in str(err) and "jerk (streamed)" in str(err)


def test_movej_program_stays_within_bounds(result, robot, tmp_path):
    segments = movej_segments(result.trajectory, 10)
    assert all(s.accel <= MAX_JOINT_ACCEL and s.speed <= MAX_JOINT_SPEED for s in segments)
    path = movej_path(result.trajectory.q[0], segments)
    v, a, _ = servo_derivatives(path.q, path.dt)
    assert np.abs(a).max() <= MAX_JOINT_ACCEL + 1e-9 and np.abs(v).max() <= MAX_JOINT_SPEED
    files = export_trajectory(tmp_path, result.trajectory, Scene(), robot=robot, mode="movej")
    script = files.urscript.read_text()
    assert (
        script.count(", r=0)") == len(segments)
        and "t=" not in script.split("def drinklib_drink")[1]
    )


def test_export_is_one_set(result, robot, tmp_path):
    files = export_trajectory(tmp_path, result.trajectory, Scene(), robot=robot)
    servo = np.loadtxt(files.servo_csv, delimiter=",", skiprows=1)
    script_q = [
        line for line in files.urscript.read_text().splitlines() if line.startswith("  servoj(")
    ]
    assert len(script_q) == len(servo) - 1  # the script streams exactly the servo CSV's set-points
    first = np.array(json.loads(script_q[0].split("(", 1)[1].split("]", 1)[0] + "]"))
    np.testing.assert_allclose(first, servo[1, 1:], atol=1e-6)
