"""The interactive bottle app without a browser: state, readouts, view wiring, update time."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from drinklib.synth import protocol as synth
from drinklib.app.bottle_app import (DESK_X_RANGE_M, N_REACH, BottleApp, BottleView, desk_grid,
                                  median_update_time, participant_style, readouts_html)

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def app():
    return BottleApp(None)


def test_desk_grid_is_the_papers_2_by_3_grid():
    grid = desk_grid()
    assert grid.shape == (6, 2)
    np.testing.assert_allclose(grid[:, 0], [-0.05] * 3 + [0.05] * 3)
    np.testing.assert_allclose(grid[:3, 1], [0.10, 0.0, -0.10])
    np.testing.assert_allclose(grid.mean(axis=0), 0.0, atol=1e-12)


def test_grid_positions_land_on_the_synthetic_protocol_grid(app):
    for style in (0, 3):
        nominal = synth.bottle_grid(participant_style(style))
        placed = np.array([app.human_bottle(xy, style) for xy in desk_grid()])
        np.testing.assert_allclose(placed, nominal, atol=1e-12)


def test_robot_bottle_keeps_its_place_relative_to_the_grid(app):
    centre = app.scene.bottles.mean(axis=0)
    np.testing.assert_allclose(app.robot_bottle((0.0, 0.0)), centre, atol=1e-12)
    # user faces +x in the default scene: desk x -> base x, desk y -> base y
    np.testing.assert_allclose(app.robot_bottle((0.05, -0.10)) - centre, [0.05, -0.10, 0.0],
                               atol=1e-12)


def test_human_side_changes_with_the_bottle_and_handles_unseen_positions(app):
    a = app.update((0.0, 0.0), robot=False)
    b = app.update((0.05, -0.10), robot=False)     # a grid position
    unseen = app.update((0.012, 0.137), robot=False)  # between and beyond grid positions
    for s in (a, b, unseen):
        assert s.human.reach.shape == (30, 4, 3) and s.human.drink.shape == (120, 4, 3)
        assert np.isfinite(s.human.drink).all()
        assert s.robot is None and s.readouts()["robot"] == "retargeting..."
    # the reach ends at the bottle: hand at the grasp within the synth stand-off + grasp height
    for s in (a, b, unseen):
        grasp_hand = s.human.reach[-1, 3]
        horizontal = np.linalg.norm(grasp_hand[:2] - s.human.bottle_xyz[:2])
        assert horizontal == pytest.approx(synth.GRASP_STANDOFF_M, abs=0.02)
        assert grasp_hand[2] - s.human.bottle_xyz[2] == pytest.approx(synth.GRASP_HEIGHT_M, abs=0.02)
    assert np.linalg.norm(b.human.bottle_xyz - a.human.bottle_xyz) == pytest.approx(
        np.hypot(0.05, 0.10), abs=1e-9)
    assert not np.allclose(a.human.reach, unseen.human.reach)
    assert a.readouts()["bottle (desk frame)"] == "x = +0.000 m, y = +0.000 m"
    assert unseen.readouts()["bottle (desk frame)"] == "x = +0.012 m, y = +0.137 m"
    # the same input gives the same state (fixed reach seed): dragging back restores the view
    again = app.update((0.0, 0.0), robot=False)
    np.testing.assert_array_equal(again.human.drink, a.human.drink)
    # the time base is the synthetic trial's: monotonic, reach then drink
    assert np.all(np.diff(a.human.time_s) > 0)
    assert a.human.time_s[N_REACH - 1] > 0.3


def test_style_changes_the_reach(app):
    a = app.update((0.0, 0.0), style=0, robot=False)
    b = app.update((0.0, 0.0), style=1, robot=False)
    assert np.abs(a.human.reach - b.human.reach).max() > 0.01
    with pytest.raises(ValueError, match="style index -1"):
        participant_style(-1)


def test_without_a_model_the_state_says_no_model(app):
    state = app.update((0.0, 0.0), robot=False)
    assert state.generator_label.startswith("NO MODEL")
    assert "SYNTHETIC" in state.readouts()["generator"]


def test_robot_side_reports_a_verdict_and_follows_the_mouth(app):
    state = app.update((0.0, 0.0))
    r = state.robot
    assert r is not None and r.verdict.split(":")[0] in ("SAFE", "REFUSED")
    assert r.safe == r.verdict.startswith("SAFE")
    assert (r.safety is not None) == r.safe
    n = len(r.retarget.trajectory.t)
    assert r.links.shape == (n, 8, 3) and r.tool_speed.shape == (n,)
    np.testing.assert_allclose(r.links[:, 0], 0.0)
    # the tool reaches the bottle at the grasp frame and the stand-off target at the mouth
    tool = r.retarget.tool_xyz
    assert np.linalg.norm(tool[r.retarget.grasp] - r.bottle_xyz) < 0.03
    moved = app.update((0.0, 0.0), mouth_xyz=state.mouth_xyz + [0.0, 0.0, 0.05])
    assert moved.robot.mouth_xyz[2] == pytest.approx(state.mouth_xyz[2] + 0.05)
    assert moved.readouts()["safety verdict"].split(":")[0] in ("SAFE", "REFUSED")
    assert moved.robot.retarget.tool_xyz[:, 2].max() > tool[:, 2].max() + 0.02
    for key in ("robot bottle (base frame)", "robot duration", "max tool tracking error",
                "safety verdict"):
        assert key in state.readouts()


def test_readouts_html_escapes_and_tags_each_value():
    html = readouts_html({"a <b>": "x & y"})
    assert 'data-key="a &lt;b&gt;"' in html and "x &amp; y" in html


def test_view_updates_readouts_and_figures_in_place(app, tmp_path):
    view = BottleView(app, debounce_s=None, export_dir=tmp_path / "export")
    first = view.readouts.value
    bottle_trace = [t for t in view.human_fig.data if t.name == "bottle"][0]
    x0 = bottle_trace.x[0]
    view.sliders["bottle y"].value = -0.10
    expected = app.update((0.0, -0.10))
    assert view.readouts.value == readouts_html(expected.readouts())
    assert view.readouts.value != first
    assert bottle_trace.x[0] == pytest.approx(x0)
    assert [t for t in view.human_fig.data if t.name == "bottle"][0].y[0] == pytest.approx(
        expected.human.bottle_xyz[1])
    np.testing.assert_allclose(view.robot_fig.data[0].x, expected.robot.retarget.tool_xyz[:, 0])
    files = view.export()
    if expected.robot.safe:
        assert files is not None and files.joints_csv.is_file()
        rows = files.joints_csv.read_text().splitlines()
        assert rows[0].split(",")[0] == "t" and len(rows) == 1 + len(expected.robot.retarget.trajectory.t)
    else:
        assert files is None and "export refused" in view.status.value
        assert not (tmp_path / "export").exists() or not any((tmp_path / "export").iterdir())


def test_update_is_fast_enough_to_drag(app):
    app.update((0.0, 0.0), robot=False)
    median = median_update_time(app, 20)
    print(f"median human-side update: {1000 * median:.1f} ms")
    assert median < 0.2
    assert DESK_X_RANGE_M[0] < -0.05 and DESK_X_RANGE_M[1] > 0.05


def test_debounced_robot_update_follows_the_last_change(app):
    import time

    view = BottleView(app, debounce_s=0.05)
    view.sliders["bottle x"].value = 0.02
    view.sliders["bottle x"].value = -0.04      # supersedes the first before its timer fires
    assert view.state.robot is None
    assert "retargeting..." in view.readouts.value
    deadline = time.monotonic() + 30
    while "safety verdict" not in view.readouts.value and time.monotonic() < deadline:
        time.sleep(0.05)
    assert view.state.robot is not None, "debounced robot update never ran"
    np.testing.assert_allclose(view.state.bottle_xy, [-0.04, 0.0])
    np.testing.assert_allclose(view.state.robot.bottle_xyz, app.robot_bottle((-0.04, 0.0)))
    assert view.readouts.value == readouts_html(app.update((-0.04, 0.0)).readouts())


def test_a_trained_run_generates_the_drink(tmp_path_factory, app):
    from drinklib.app.figures import default_run

    run_dir, _ = default_run(tmp_path_factory.mktemp("tiny_run"), smoke=True)
    model_app = BottleApp(run_dir)
    assert model_app.generator_label == f"ar-stsgcn model, run {run_dir}"
    a = model_app.update((0.0, 0.0), robot=False)
    b = model_app.update((0.05, 0.10), robot=False)
    reference = app.update((0.0, 0.0), robot=False)
    np.testing.assert_array_equal(a.human.reach, reference.human.reach)   # same heuristic
    expected = model_app.run.generate(a.human.reach)
    np.testing.assert_allclose(a.human.drink, expected, atol=1e-12)
    assert np.abs(a.human.drink - reference.human.drink).max() > 1e-3
    assert np.abs(a.human.drink - b.human.drink).max() > 1e-4
    assert a.readouts()["mouth approach (body frame)"] != b.readouts()["mouth approach (body frame)"]
    assert a.readouts()["generator"].startswith("ar-stsgcn")
