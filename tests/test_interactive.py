"""The interactive bottle app without a browser: state, readouts, view wiring, update time."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest
import torch
from drinklib.app.bottle_app import (
    DESK_X_RANGE_M,
    N_REACH,
    BottleApp,
    export_stem,
    generate_for_scene,
    median_update_time,
)
from drinklib.app.bottle_view import BottleView, readouts_html, speed_figure
from drinklib.app.workflows import default_landmark_run
from drinklib.cli import main
from drinklib.desk import grid_xy
from drinklib.learn.landmark_train import POPULATION
from drinklib.robot.scene import Scene
from drinklib.robot.timing import REST_SPEED

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    run_dir, _ = default_landmark_run(tmp_path_factory.mktemp("landmark_run"), smoke=True)
    return BottleApp(run_dir)


def test_robot_grasp_point_keeps_its_place_relative_to_the_grid(app):
    state = app.update((0.0, 0.0))
    centre = app.scene.bottles.mean(axis=0)
    np.testing.assert_allclose(state.robot.bottle_grasp_xyz, centre, atol=1e-12)
    # user faces +x in the default scene: desk x -> base x, desk y -> base y
    moved = app.update((0.05, -0.10))
    np.testing.assert_allclose(
        moved.robot.bottle_grasp_xyz - centre, [0.05, -0.10, 0.0], atol=1e-12
    )
    np.testing.assert_allclose(app.scene.desk.to_host(grid_xy()), app.scene.bottles, atol=1e-12)


def test_the_generator_is_given_the_slider_landmarks(app):
    a = app.update((0.0, 0.0), robot=False)
    b = app.update((0.05, -0.10), robot=False)  # a grid position
    unseen = app.update((0.012, 0.137), robot=False)  # between and beyond grid positions
    profile = app.run.profile_landmarks(POPULATION)
    np.testing.assert_allclose(a.human.landmarks.grasp[0], profile.grasp[0])
    np.testing.assert_allclose(
        b.human.landmarks.grasp[0] - a.human.landmarks.grasp[0], [0.05, -0.10, 0.0], atol=1e-12
    )
    for s in (a, b, unseen):
        assert s.human.reach.shape == (30, 4, 3) and s.human.drink.shape == (120, 4, 3)
        assert np.isfinite(s.human.drink).all()
        assert s.robot is None and s.readouts()["robot"] == "retargeting..."
        np.testing.assert_allclose(s.human.landmarks.start, profile.start)
        np.testing.assert_allclose(s.human.landmarks.lengths, profile.lengths)
    assert np.abs(a.human.reach - unseen.human.reach).max() > 1e-3
    assert unseen.readouts()["bottle (desk frame)"] == "x = +0.012 m, y = +0.137 m"
    again = app.update((0.0, 0.0), robot=False)
    np.testing.assert_array_equal(again.human.drink, a.human.drink)
    # the time base comes from the generated durations: monotonic, reach then drink
    assert np.all(np.diff(a.human.time_s) > 0)
    assert a.human.time_s[N_REACH - 1] > 0.1


def test_the_mouth_slider_moves_the_mouth_landmark_in_the_desk_axes(app):
    a = app.update((0.0, 0.0), robot=False)
    up = app.update((0.0, 0.0), mouth_xyz=app.scene.mouth_xyz + [0.0, 0.0, 0.05], robot=False)
    np.testing.assert_allclose(
        up.human.landmarks.mouth[0] - a.human.landmarks.mouth[0], [0.0, 0.0, 0.05], atol=1e-12
    )
    assert np.abs(up.human.drink - a.human.drink).max() > 1e-3


def test_participant_choice_sets_rest_and_segment_lengths(app):
    names = app.participants
    assert names[0] == POPULATION and len(names) >= 3
    a = app.update((0.0, 0.0), participant=names[1], robot=False)
    b = app.update((0.0, 0.0), participant=names[2], robot=False)
    assert not np.allclose(a.human.landmarks.lengths, b.human.landmarks.lengths)
    assert np.abs(a.human.reach - b.human.reach).max() > 1e-3
    with pytest.raises(KeyError, match="not among the run's"):
        app.update((0.0, 0.0), participant="nobody", robot=False)


def test_the_app_says_what_the_generator_is_given(app):
    label = app.update((0.0, 0.0), robot=False).readouts()["generator"]
    assert label.startswith("landmarks (") and "SYNTHETIC" in label
    assert "start, grasp, mouth and segment lengths only" in label


def test_the_app_shows_what_generate_for_scene_returns(app):
    state = app.update((0.03, -0.02), robot=False)
    motion, time_s, _ = generate_for_scene(app.run, app.scene, POPULATION, (0.03, -0.02))
    np.testing.assert_array_equal(np.concatenate([state.human.reach, state.human.drink]), motion)
    np.testing.assert_array_equal(state.human.time_s, time_s)


def test_robot_side_reports_a_verdict_and_follows_the_mouth(app):
    state = app.update((0.0, 0.0))
    r = state.robot
    assert r is not None and r.verdict.split(":")[0] in ("SAFE", "REFUSED")
    assert r.safe == r.verdict.startswith("SAFE")
    assert (r.safety is not None) == r.safe
    n = len(r.retarget.trajectory.t)
    assert r.links.shape == (n, 8, 3) and r.tool_speed.shape == (n,)
    np.testing.assert_allclose(r.links[:, 0], 0.0)
    tool = r.retarget.tool_xyz
    assert np.linalg.norm(tool[r.retarget.grasp] - r.bottle_grasp_xyz) < 0.03
    moved = app.update((0.0, 0.0), mouth_xyz=state.mouth_xyz + [0.0, 0.0, 0.05])
    assert moved.robot.mouth_xyz[2] == pytest.approx(state.mouth_xyz[2] + 0.05)
    assert moved.robot.retarget.tool_xyz[:, 2].max() > tool[:, 2].max() + 0.02
    for key in (
        "robot bottle grasp (base frame)",
        "robot duration",
        "max tool tracking error",
        "safety verdict",
    ):
        assert key in state.readouts()


def test_readouts_html_escapes_and_tags_each_value():
    html = readouts_html({"a <b>": "x & y"})
    assert 'data-key="a &lt;b&gt;"' in html and "x &amp; y" in html


def test_view_updates_readouts_and_figures_in_place(app, tmp_path):
    view = BottleView(app, debounce_s=None, export_dir=tmp_path / "export")
    first = view.readouts.value
    view.sliders["bottle y"].value = -0.10
    expected = app.update((0.0, -0.10))
    assert view.readouts.value == readouts_html(expected.readouts())
    assert view.readouts.value != first
    assert [t for t in view.human_fig.data if t.name == "bottle"][0].y[0] == pytest.approx(
        expected.human.grasp_hand_xyz[1]
    )
    np.testing.assert_allclose(view.robot_fig.data[0].x, expected.robot.retarget.tool_xyz[:, 0])
    files = view.export()
    if expected.robot.safe:
        assert files is not None and files.joints_csv.is_file()
        rows = files.joints_csv.read_text().splitlines()
        assert rows[0].split(",")[0] == "t"
        assert len(rows) == 1 + len(expected.robot.retarget.trajectory.t)
    else:
        assert files is None and "export refused" in view.status.value
        assert not (tmp_path / "export").exists() or not any((tmp_path / "export").iterdir())


def test_update_is_fast_enough_to_drag(app):
    app.update((0.0, 0.0), robot=False)
    median = median_update_time(app, 20)
    print(f"median human-side update: {1000 * median:.1f} ms")
    assert median < 0.2  # the < 100 ms target is measured by benchmarks/bench_app.py
    assert DESK_X_RANGE_M[0] < -0.05 and DESK_X_RANGE_M[1] > 0.05


def test_debounced_robot_update_follows_the_last_change(app):
    view = BottleView(app, debounce_s=0.05)
    view.sliders["bottle x"].value = 0.02
    view.sliders["bottle x"].value = -0.04  # supersedes the first before its timer fires
    assert view.state.robot is None
    assert "retargeting..." in view.readouts.value
    deadline = time.monotonic() + 30
    while "safety verdict" not in view.readouts.value and time.monotonic() < deadline:
        time.sleep(0.05)
    assert view.state.robot is not None, "debounced robot update never ran"
    np.testing.assert_allclose(view.state.bottle_desk_xy, [-0.04, 0.0])
    np.testing.assert_allclose(
        view.state.robot.bottle_grasp_xyz, app.scene.desk.to_host((-0.04, 0.0))
    )
    assert view.readouts.value == readouts_html(app.update((-0.04, 0.0)).readouts())


def test_export_status_clears_when_the_state_changes(app, tmp_path):
    # A scene with a low mouth: at the mouth z slider's minimum (0.07 m) the robot cannot reach
    # the mouth target while keeping clear of the user's body, a refusal reachable from the
    # sliders.
    low = BottleApp(app.run, Scene(mouth=(0.05, 0.65, 0.22)))
    view = BottleView(low, debounce_s=None, export_dir=tmp_path / "export")
    assert view.state.robot.safe, view.state.robot.verdict
    view.sliders["mouth z"].value = view.sliders["mouth z"].min
    assert view.state.robot.verdict.startswith("REFUSED"), view.state.robot.verdict
    assert view.export() is None and "export refused" in view.status.value
    # refused: the speed plot keeps the human time axis (no robot curve drawn)
    t_end = view.state.human.time_s[-1]
    assert max(np.max(t.x) for t in view.speed_fig.data) == pytest.approx(t_end)
    view.sliders["mouth z"].value = 0.22
    assert view.state.robot.safe, view.state.robot.verdict
    assert view.status.value == ""
    assert view.export() is not None and view.status.value.startswith("exported to ")


def test_refused_speed_plot_keeps_the_human_time_axis(app):
    state = app.update((0.0, 0.0))
    assert state.robot.safe, state.robot.verdict
    safe = speed_figure(state)
    robot_t_end = state.robot.retarget.trajectory.duration_s
    assert robot_t_end > state.human.time_s[-1] + 1.0  # what would rescale the plot
    assert max(np.max(t.x) for t in safe.data) == pytest.approx(robot_t_end)
    # The same trajectory refused by the trajectory check (as the app does when
    # check_trajectory raises: retarget kept, safe False, no report).
    refused = dataclasses.replace(
        state,
        robot=dataclasses.replace(
            state.robot,
            safe=False,
            safety=None,
            verdict="REFUSED: tool point too fast near the face",
        ),
    )
    fig = speed_figure(refused)
    assert [t.type for t in fig.data] == [t.type for t in safe.data]  # updatable in place
    assert max(np.max(t.x) for t in fig.data) == pytest.approx(state.human.time_s[-1])
    assert "REFUSED" in fig.layout.title.text and "refused" in fig.data[1].name


def test_each_export_gets_its_own_name_and_says_where(app, tmp_path):
    out = tmp_path / "export"
    view = BottleView(app, debounce_s=None, export_dir=out)
    first = view.export()
    view.sliders["bottle x"].value = 0.05
    second = view.export()
    assert first is not None and second is not None, view.status.value
    assert first.joints_csv != second.joints_csv
    assert first.joints_csv.is_file() and second.joints_csv.is_file()
    assert second.joints_csv.name.startswith("drink_x0.050_y0.000_mouth")
    assert second.joints_csv.name == f"{export_stem(view.state)}_joints.csv"
    assert str(out) in view.status.value and second.urscript.name in view.status.value
    # deterministic: the same inputs again replace their own set, not another one
    view.sliders["bottle x"].value = 0.0
    again = view.export()
    assert again.joints_csv == first.joints_csv
    assert len(list(out.glob("*_joints.csv"))) == 2
    state = app.update((-0.0, 0.1), participant=app.participants[1], robot=False)
    assert export_stem(state) == (
        "drink_x0.000_y0.100_mouth"
        + "_".join(f"{v:.3f}" for v in app.scene.mouth_xyz)
        + f"_{app.participants[1]}"
    )


def _end_step_speeds(servo_csv) -> tuple[float, float]:
    """Largest joint speed (rad/s) of the first and of the last step of a servo CSV."""
    rows = np.loadtxt(servo_csv, delimiter=",", skiprows=1)
    first = np.abs(rows[1, 1:] - rows[0, 1:]).max() / (rows[1, 0] - rows[0, 0])
    last = np.abs(rows[-1, 1:] - rows[-2, 1:]).max() / (rows[-1, 0] - rows[-2, 0])
    return float(first), float(last)


def test_exported_motion_starts_and_ends_at_rest(app, tmp_path, capsys):
    state = app.update((0.0, 0.0))
    files = app.export(state, tmp_path / "app")
    rc = main(["retarget", "--run", str(app.run.run_dir), "--out", str(tmp_path / "cli")])
    assert rc == 0, capsys.readouterr().err
    for servo_csv in (files.servo_csv, tmp_path / "cli" / "drink_servo.csv"):
        first, last = _end_step_speeds(servo_csv)
        print(f"{servo_csv.name}: first step {first:.2e} rad/s, last step {last:.2e} rad/s")
        assert first <= REST_SPEED * (1 + 1e-6) and last <= REST_SPEED * (1 + 1e-6)
    assert REST_SPEED < 1e-3  # issue 13: "ends still moving" means above 1e-3 rad/s
