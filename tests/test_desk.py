"""The one desk frame and grid (drinklib.desk) as synth, the robot scene and the app use it."""

from __future__ import annotations

import numpy as np
import pytest
from drinklib.desk import GRID_SPACING_M, DeskFrame, grid_xy
from drinklib.robot.scene import Scene
from drinklib.synth.participants import bottle_grid, desk_frame, sample_participant


def test_grid_numbering_near_row_first_left_column_first():
    g = grid_xy()
    assert g.shape == (6, 2)
    np.testing.assert_allclose(g.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(g[:3, 0], -GRID_SPACING_M / 2)  # near row
    np.testing.assert_allclose(g[3:, 0], +GRID_SPACING_M / 2)  # far row
    np.testing.assert_allclose(g[:3, 1], [GRID_SPACING_M, 0.0, -GRID_SPACING_M])  # left -> right


def test_synth_and_scene_number_the_grid_the_same_way():
    style = sample_participant(np.random.default_rng(3), "P01")
    body = desk_frame(style).to_desk(bottle_grid(style))
    scene = Scene()
    robot = scene.desk.to_desk(scene.bottles)
    np.testing.assert_allclose(body, grid_xy(), atol=1e-12)
    np.testing.assert_allclose(robot, grid_xy(), atol=1e-12)


@pytest.mark.parametrize("forward", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.6, -0.8, 0.0)])
def test_desk_frame_round_trip_and_left_is_z_cross_forward(forward):
    desk = DeskFrame(origin=(0.2, -0.1, 0.05), forward=forward)
    xy = np.array([[0.03, -0.07], [0.0, 0.1]])
    np.testing.assert_allclose(desk.to_desk(desk.to_host(xy)), xy, atol=1e-12)
    left = desk.vector_to_host([0.0, 1.0])
    np.testing.assert_allclose(left, np.cross([0, 0, 1.0], np.asarray(forward)), atol=1e-12)
    assert np.allclose(desk.to_host(xy)[:, 2], 0.05)


def test_desk_frame_rejects_vertical_forward():
    with pytest.raises(ValueError, match="horizontal forward"):
        DeskFrame(forward=(0.0, 0.0, 1.0))
