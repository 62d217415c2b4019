"""The interactive bottle app without a browser: state, readouts, view wiring, update time."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import plotly.graph_objects as go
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
from drinklib.app.bottle_inputs import input_fields
from drinklib.app.bottle_view import (
    BottleView,
    human_figure,
    readouts_html,
    robot_figure,
    speed_figure,
)
from drinklib.app.bottle_widgets import SHARED_KEY, publishing_esm
from drinklib.app.workflows import default_landmark_run
from drinklib.cli import main
from drinklib.desk import grid_xy
from drinklib.learn.landmark_train import POPULATION
from drinklib.robot.export import export_names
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
    view = BottleView(app, (0.0, 0.0), debounce_s=None, export_dir=tmp_path / "export")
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
    view = BottleView(app, (0.0, 0.0), debounce_s=None, export_dir=out)
    first = view.export()
    view.sliders["bottle x"].value = 0.05
    second = view.export()
    assert first is not None and second is not None, view.status.value
    assert first.joints_csv != second.joints_csv
    assert first.joints_csv.is_file() and second.joints_csv.is_file()
    assert second.joints_csv.name.startswith("drink_x0.050_y0.000_mouth")
    assert second.joints_csv.name == f"{export_stem(view.state)}_joints.csv"
    assert str(out) in view.status.value
    # the status names every file of the set (export_names: all the export writes)
    for role in export_names():
        written = getattr(second, role)
        assert written.is_file() and written.name in view.status.value, role
    assert sorted(p.name for p in out.glob(f"{export_stem(view.state)}*")) == sorted(
        getattr(second, role).name for role in export_names()
    )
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
    # The app opens on the command's default bottle, and both give the same motion for it.
    state = app.update(app.default_bottle)
    files = app.export(state, tmp_path / "app")
    rc = main(["retarget", "--run", str(app.run.run_dir), "--out", str(tmp_path / "cli")])
    assert rc == 0, capsys.readouterr().err
    cli = np.loadtxt(tmp_path / "cli" / "drink_joints.csv", delimiter=",", skiprows=1)
    ours = np.loadtxt(files.joints_csv, delimiter=",", skiprows=1)
    assert cli.shape == ours.shape
    np.testing.assert_allclose(cli, ours, atol=1e-9)
    for servo_csv in (files.servo_csv, tmp_path / "cli" / "drink_servo.csv"):
        first, last = _end_step_speeds(servo_csv)
        print(f"{servo_csv.name}: first step {first:.2e} rad/s, last step {last:.2e} rad/s")
        assert first <= REST_SPEED * (1 + 1e-6) and last <= REST_SPEED * (1 + 1e-6)
    assert REST_SPEED < 1e-3  # issue 13: "ends still moving" means above 1e-3 rad/s


def _cli_bottle_desk_xy(app, cli_args: str) -> np.ndarray:
    """Where ``drinklib retarget`` puts the ``--bottle X Y`` of ``cli_args`` (desk frame, m)."""
    words = cli_args.split()
    i = words.index("--bottle")
    x, y = float(words[i + 1]), float(words[i + 2])
    return app.scene.desk.to_desk(np.array([x, y, app.scene.bottles[0, 2]]))


def test_the_app_gives_the_cli_arguments_of_its_bottle_in_the_base_frame(app):
    default = app.update(app.default_bottle, robot=False)
    assert default.cli_args.startswith("--bottle ")
    np.testing.assert_allclose(app.scene.desk.to_host(default.bottle_desk_xy), app.scene.bottles[1])
    moved = app.update((0.03, -0.02), participant=app.participants[1], robot=False)
    np.testing.assert_allclose(_cli_bottle_desk_xy(app, moved.cli_args), [0.03, -0.02], atol=5e-4)
    assert f"--participant {app.participants[1]}" in moved.cli_args
    mouth = [float(v) for v in moved.cli_args.split("--mouth ")[1].split()[:3]]
    np.testing.assert_allclose(mouth, app.scene.mouth_xyz, atol=5e-4)
    assert moved.readouts()["same motion from the CLI"].endswith(moved.cli_args)
    # the base frame is not the desk frame: the numbers differ from the slider values
    assert abs(_cli_bottle_desk_xy(app, moved.cli_args)[0] - float(moved.cli_args.split()[1])) > 0.1


def test_typed_values_are_refused_when_out_of_range_or_not_numbers(app):
    view = BottleView(app, (0.0, 0.0), debounce_s=None)
    shown = view.state
    for text, why in (("0.5", "out of range"), ("abc", "not a number"), ("nan", "not a finite")):
        view.entries["bottle x"].value = text
        message = view.input_message.value
        assert "bottle x" in message and why in message, message
        assert "allowed -0.120 to +0.120 m, desk frame" in message, message
        assert view.sliders["bottle x"].value == 0.0  # not clamped to the range end
        assert view.entries["bottle x"].value == "+0.000"  # the kept value shown again
        assert view.state is shown  # nothing recomputed
    view.entries["mouth z"].value = "-3"
    assert "mouth z" in view.input_message.value and "robot base frame" in view.input_message.value
    view.entries["bottle x"].value = " 0.034 "
    assert view.input_message.value == ""
    assert view.sliders["bottle x"].value == pytest.approx(0.034)
    np.testing.assert_allclose(view.state.bottle_desk_xy, [0.034, 0.0])
    view.sliders["bottle y"].value = 0.05  # a slider move updates its entry box
    assert view.entries["bottle y"].value == "+0.050"


def test_inputs_name_their_frame_and_range(app):
    fields = input_fields(app.scene)
    assert fields["bottle x"].label == "bottle x (desk, m)"
    assert fields["mouth z"].label == "mouth z (base, m)"
    assert fields["bottle y"].parse("0.18") == 0.18 and fields["bottle y"].parse("-0.1804") == -0.18
    with pytest.raises(ValueError, match=r"bottle y: 0.181 m is out of range \(allowed -0.180"):
        fields["bottle y"].parse("0.181")
    with pytest.raises(ValueError, match="bottle y: '' is not a number"):
        fields["bottle y"].parse("")
    view = BottleView(app, (0.0, 0.0), debounce_s=None)
    assert view.sliders["bottle x"].description == "bottle x (desk, m)"
    assert not view.sliders["bottle x"].readout  # typed values go through the checked entry box
    assert not any(view.sliders[k].continuous_update for k in fields)


def _assert_shows(fig, built):
    """The FigureWidget ``fig`` draws what the freshly built figure ``built`` draws."""
    assert [t.type for t in fig.data] == [t.type for t in built.data]
    for ours, fresh in zip(fig.data, built.data):
        assert ours.name == fresh.name
        for key in ("x", "y", "z"):
            if key in fresh and fresh[key] is not None:
                np.testing.assert_allclose(np.asarray(ours[key], float), fresh[key], atol=1e-12)
    assert fig.layout.title.text == built.layout.title.text
    for axis in ("xaxis", "yaxis", "zaxis"):
        if built.layout.scene[axis].range is not None:
            np.testing.assert_allclose(fig.layout.scene[axis].range, built.layout.scene[axis].range)
    assert [s.x0 for s in fig.layout.shapes] == pytest.approx([s.x0 for s in built.layout.shapes])


def test_in_place_updates_draw_what_a_rebuilt_figure_draws(app):
    view = BottleView(app, (0.0, 0.0), debounce_s=None)
    for change in (
        ("bottle x", 0.05),
        ("mouth z", app.scene.mouth_xyz[2] + 0.05),
        ("participant", app.participants[1]),
        ("bottle y", -0.12),
    ):
        view.sliders[change[0]].value = change[1]
        _assert_shows(view.human_fig, human_figure(app, view.state))
        _assert_shows(view.robot_fig, robot_figure(app, view.state))
        _assert_shows(view.speed_fig, speed_figure(view.state))


def test_a_bottle_change_sends_only_what_depends_on_it(app):
    view = BottleView(app, (0.0, 0.0), debounce_s=1000.0)  # the robot side never comes
    human, robot, speed = view._updaters
    view.sliders["bottle x"].value = 0.02
    view.sliders["bottle x"].value = 0.04
    # human: hand paths, poses, bottle; not the grid, the mouth, the title or the ranges
    n = len(view.human_fig.data)
    assert {0, 1, n - 2} <= set(human.changed_traces)  # reach and drink paths, bottle
    assert n - 3 not in human.changed_traces and n - 1 not in human.changed_traces  # grid, mouth
    assert human.changes <= 3 * len(human.changed_traces)  # x, y, z only: no layout change
    # robot (placeholder while retargeting): the bottle marker only, no title, no ranges
    assert robot.changed_traces == [len(view.robot_fig.data) - 2] and robot.changes <= 3
    assert speed.changed_traces == [0]  # the human curve; the robot one stays a placeholder
    view._timer.cancel()
    t = time.perf_counter()
    view.sliders["bottle x"].value = 0.06
    print(f"human-side slider change incl. figures: {1000 * (time.perf_counter() - t):.1f} ms")


def test_the_view_stores_plotlys_widget_bundle_once(app):
    view = BottleView(app, (0.0, 0.0), debounce_s=None)
    bundle = len(str(go.FigureWidget._esm))
    sizes = [len(f.get_state()["_esm"]) for f in (view.human_fig, view.robot_fig, view.speed_fig)]
    assert max(sizes) < 1000, sizes  # the shown figures borrow the bundle
    assert len(view._bundle.get_state()["_esm"]) < bundle + 1000  # one copy, in a hidden figure
    assert SHARED_KEY in view._bundle.get_state()["_esm"]
    assert publishing_esm("const a = 1; export { a as default };").endswith(
        f'"{SHARED_KEY}"] = a;\n'
    )
    assert publishing_esm("const a = 1; export { a };") is None  # -> plain FigureWidgets
