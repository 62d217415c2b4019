"""The exported ``*_rtde_play.py`` re-checks everything it would send and refuses (exit 2, one
line, nothing sent) what the exporter would refuse (issue 12, item 3). Each case is a crafted CSV
played in dry-run mode in a subprocess. The trajectory is SYNTHETIC (toy dataset, retargeted)."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest
import torch
from drinklib.prep.dataset import toy_dataset
from drinklib.robot.export import export_trajectory
from drinklib.robot.retarget import retarget
from drinklib.robot.scene import Scene

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def exported(robot, tmp_path_factory):
    joints = toy_dataset(np.random.default_rng(3), 1, 2).joints.astype(float)
    result = retarget(joints[0], Scene(), robot=robot)
    return export_trajectory(
        tmp_path_factory.mktemp("export"), result.trajectory, Scene(), robot=robot
    )


def _play(script, csv=None):
    args = [sys.executable, str(script)] + (["--csv", str(csv)] if csv else [])
    return subprocess.run(args, capture_output=True, text=True, timeout=60)


def _craft(exported, tmp_path, change):
    header, *rows = exported.servo_csv.read_text().splitlines()
    data = [r.split(",") for r in rows]
    header = change(header, data) or header
    path = tmp_path / "crafted.csv"
    path.write_text("\n".join([header] + [",".join(r) for r in data]) + "\n")
    return path


def _set(row, col, value):
    def change(header, data):
        data[row][col] = value

    return change


def _add(row, col, delta, rows_after=False):
    def change(header, data):
        for r in data[row:] if rows_after else [data[row]]:
            r[col] = repr(float(r[col]) + delta)

    return change


def test_exported_csv_plays(exported):
    run = _play(exported.rtde_script)
    assert run.returncode == 0, run.stderr
    n = len(exported.servo_csv.read_text().splitlines()) - 2
    assert run.stdout.startswith("DRY RUN") and run.stdout.count("\nservoJ") == n


def _all_nan(header, data):
    for r in data:
        r[1:] = ["nan"] * 6


def _backwards(header, data):
    data[40][0], data[41][0] = data[41][0], data[40][0]


def _uneven(header, data):
    for r in data[30:]:
        r[0] = repr(float(r[0]) + 0.004)


def _accel_only(header, data):
    # A 1 mrad step held from row 200 on: speed 0.125 rad/s (fine), acceleration 15.6 rad/s^2.
    for r in data[200:]:
        r[3] = repr(float(r[3]) + 0.001)


CASES = {
    "all NaN": (_all_nan, r"row 2: joint q1 is nan; expected a finite number"),
    "one inf": (_set(10, 4, "inf"), r"row 12: joint q4 is inf"),
    "not a number": (_set(10, 2, "abc"), r"row 12: not a number"),
    "100 rad on one joint": (
        _add(300, 2, 100.0, rows_after=True),
        r"row \d+: joint q2 = \S+ rad outside the limits",
    ),
    "2 rad jump": (
        _add(300, 1, 2.0, rows_after=True),
        r"row 302: joint q1 too fast: speed 2\d\d\.\d+ rad/s",
    ),
    "acceleration only": (
        _accel_only,
        # 15.6 rad/s^2 from the step plus the motion's own acceleration there (up to 5 rad/s^2)
        r"row 20\d: joint q3 acceleration 1\d\.\d+ rad/s\^2 exceeds 5\.0000",
    ),
    "time goes back": (_backwards, r"row 42: t = .* expected 0\.320000 s"),
    "uneven time": (_uneven, r"row 32: t = "),
    "short row": (lambda h, d: (d[5].pop(), None)[1], r"row 7: 6 fields; expected 7"),
    "wrong header": (lambda h, d: "t,q1,q2,q3,q4,q5", r"row 1: header"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_player_refuses_and_sends_nothing(exported, tmp_path, case):
    change, message = CASES[case]
    run = _play(exported.rtde_script, _craft(exported, tmp_path, change))
    assert run.returncode == 2, (case, run.stdout[:200], run.stderr)
    assert "servoJ" not in run.stdout and run.stdout == ""
    assert run.stderr.count("\n") == 1 and "refusing to play, nothing sent" in run.stderr
    assert re.search(message, run.stderr), run.stderr


def test_empty_and_missing_files_refused(exported, tmp_path):
    (tmp_path / "empty.csv").write_text("")
    for csv in (tmp_path / "empty.csv", tmp_path / "missing.csv"):
        run = _play(exported.rtde_script, csv)
        assert run.returncode == 2 and "refusing to play" in run.stderr and run.stdout == ""


def test_player_limits_are_the_exporters(exported):
    # The player cannot know the clearance: it re-checks the speed-and-separation law's far bound
    # (SafetyLimits.max_accel, 5.0 rad/s^2), the largest the exporter allows anywhere; the law
    # itself was checked on every streamed sample before the files were written.
    text = exported.rtde_script.read_text()
    assert (
        "MAX_SPEED = 3.14159" in text and "MAX_ACCEL = 5.0" in text and "SERVO_DT = 0.008" in text
    )
    assert "JOINT_LOWER = [" in text and "JOINT_UPPER = [" in text
