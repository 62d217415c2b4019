"""Shared plotly figure builders (3D arm / trajectory views, speed profiles, tables).

Every builder returns a new ``plotly.graph_objects.Figure`` whose trace list has a fixed
structure for a given kind of input, so an interactive view can build the figure for the new
state and copy it into a ``FigureWidget`` in place with :func:`update_in_place` (no flicker, the
camera the user chose is kept). Builders take plain arrays: positions are ``(N, 3)`` metres in
the frame the caller names in ``frame`` (shown on the axes), times seconds, speeds m/s.
Anything synthetic must say so in ``title`` (the callers pass it).

This module gathers them under one name; they live in

* :mod:`drinklib.viz.style` -- colours, 3D figure size, scene axes, cube ranges;
* :mod:`drinklib.viz.views3d` -- the arm, named paths and the UR5e in 3D;
* :mod:`drinklib.viz.projections` -- 2D side projections with hysteresis loops;
* :mod:`drinklib.viz.charts` -- speed profiles, joint trajectories, spreads, tables;
* :mod:`drinklib.viz.export` -- PNG / SVG / offline HTML writing, in-place widget updates.
"""

from __future__ import annotations

from drinklib.viz.charts import (
    joint_trajectory_figure,
    p_value_text,
    speed_figure,
    spread_figure,
    table_figure,
)
from drinklib.viz.export import PLOTLY_JS, show_figure, update_in_place, write_figure
from drinklib.viz.projections import PLANES, projections_figure
from drinklib.viz.style import (
    ARM_COLOUR,
    CAMERA_EYE,
    HEIGHT_3D,
    MARGIN_3D,
    PALETTE,
    POSE_COLOURS,
    WIDTH_3D,
    cube_ranges,
    layout_3d,
    pose_label,
    scene_layout,
)
from drinklib.viz.views3d import arm_figure, paths_figure, robot_figure

__all__ = [
    "ARM_COLOUR",
    "CAMERA_EYE",
    "HEIGHT_3D",
    "MARGIN_3D",
    "PALETTE",
    "PLANES",
    "PLOTLY_JS",
    "POSE_COLOURS",
    "WIDTH_3D",
    "arm_figure",
    "cube_ranges",
    "joint_trajectory_figure",
    "layout_3d",
    "p_value_text",
    "paths_figure",
    "pose_label",
    "projections_figure",
    "robot_figure",
    "scene_layout",
    "show_figure",
    "speed_figure",
    "spread_figure",
    "table_figure",
    "update_in_place",
    "write_figure",
]
