"""3D views of one motion: the arm (hand paths, skeleton poses), named point paths, the UR5e.

Every builder returns a new figure whose trace order its docstring states, sized and labelled
by :func:`drinklib.viz.style.layout_3d`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import plotly.graph_objects as go

from drinklib.conventions import NODE_NAMES
from drinklib.viz.style import (
    PALETTE,
    POSE_COLOURS,
    WIDTH_3D,
    layout_3d,
    nested_widths,
    pose_label,
    xyz_kwargs,
)


def _pose_trace(points, frame: int, k: int, *, width: int) -> go.Scatter3d:
    colour = POSE_COLOURS[k % len(POSE_COLOURS)]
    return go.Scatter3d(
        **xyz_kwargs(points),
        mode="lines+markers",
        name=f"pose: {pose_label(frame)}",
        line={"color": colour, "width": width},
        marker={"size": 3, "color": colour},
    )


def _grid_trace(grid) -> go.Scatter3d:
    return go.Scatter3d(
        **xyz_kwargs(grid),
        mode="markers",
        name="bottle grid",
        marker={"size": 4, "color": PALETTE[2], "symbol": "square-open"},
    )


def _add_landmarks(fig, grid, bottle, mouth) -> None:
    """Bottle grid, bottle and mouth markers (each optional, (3,) or (K, 3) m) onto ``fig``."""
    if grid is not None:
        fig.add_trace(_grid_trace(grid))
    if bottle is not None:
        fig.add_trace(
            go.Scatter3d(
                **xyz_kwargs(bottle),
                mode="markers",
                name="bottle",
                marker={"size": 7, "color": PALETTE[2], "symbol": "diamond"},
            )
        )
    if mouth is not None:
        fig.add_trace(
            go.Scatter3d(
                **xyz_kwargs(mouth),
                mode="markers",
                name="mouth",
                marker={"size": 7, "color": PALETTE[3]},
            )
        )


def arm_figure(
    reach: np.ndarray,
    drink: np.ndarray,
    *,
    bottle=None,
    mouth=None,
    grid=None,
    extra_paths: Mapping[str, np.ndarray] | None = None,
    poses: Sequence[int] = (),
    frame: str = "body frame",
    title: str = "",
    ranges: np.ndarray | None = None,
    width: int | None = WIDTH_3D,
) -> go.Figure:
    """3D view of one arm motion: hand path of reach and drink, arm skeleton at chosen frames.

    Parameters
    ----------
    reach : ndarray (R, V, 3)
        Reach-to-grasp joints (``NODE_NAMES`` order), metres.
    drink : ndarray (D, V, 3)
        Drinking joints, metres, same frame.
    bottle, mouth : array_like (3,), optional
        Markers, metres.
    grid : array_like (G, 3), optional
        The bottle grid positions, metres, drawn as open squares.
    extra_paths : mapping name -> ndarray (M, 3), optional
        Further point paths (e.g. a baseline's tool path), metres, drawn dashed.
    poses : sequence of int
        Frame indices into ``concatenate([reach, drink])`` at which the skeleton is drawn, each
        in its own colour (light = early) and named in the legend (:func:`pose_label`).
    frame : str
        Name of the coordinate frame, shown on the axes.
    title : str
    ranges : ndarray (2, 3), optional
        Fixed axis ranges (see :func:`cube_ranges`); default: a cube around the data.
    width : int or None, pixels (None: the container's width; :func:`layout_3d`).

    Returns
    -------
    Figure with traces, in order: reach hand path, drink hand path, one skeleton per pose,
    grid (if given), bottle (if given), mouth (if given), each extra path.
    """
    motion = np.concatenate([np.asarray(reach, float), np.asarray(drink, float)])
    hand = len(NODE_NAMES) - 1
    fig = go.Figure()
    fig.add_trace(
        go.Scatter3d(
            **xyz_kwargs(reach[:, hand]),
            mode="lines",
            name="reach (hand)",
            line={"color": PALETTE[0], "width": 5},
        )
    )
    fig.add_trace(
        go.Scatter3d(
            **xyz_kwargs(drink[:, hand]),
            mode="lines",
            name="drink (hand)",
            line={"color": PALETTE[1], "width": 5},
        )
    )
    for i, k in enumerate(poses):
        fig.add_trace(_pose_trace(motion[k], k, i, width=4))
    _add_landmarks(fig, grid, bottle, mouth)
    for i, (name, path) in enumerate((extra_paths or {}).items()):
        fig.add_trace(
            go.Scatter3d(
                **xyz_kwargs(path),
                mode="lines",
                name=name,
                line={"color": PALETTE[(4 + i) % len(PALETTE)], "width": 4, "dash": "dash"},
            )
        )
    return layout_3d(fig, title=title, frame=frame, ranges=ranges, width=width)


def paths_figure(
    paths: Mapping[str, np.ndarray],
    *,
    markers: Mapping[str, np.ndarray] | None = None,
    frame: str = "robot base frame",
    title: str = "",
    ranges: np.ndarray | None = None,
) -> go.Figure:
    """3D view of named point paths (e.g. GNN vs joint-space IK tool paths, Lee & Spiers Fig. 3).

    Parameters
    ----------
    paths : mapping name -> ndarray (N_i, 3)
        Paths in metres, all in ``frame``; each path's start is marked with a circle.
    markers : mapping name -> array_like (3,) or (M, 3), optional
        Labelled points (bottle, mouth, ...), metres.
    frame, title, ranges : see :func:`arm_figure`.

    Returns
    -------
    Figure with one line trace per path (the first widest, so coinciding paths stay visible),
    then one marker trace per marker entry.
    """
    fig = go.Figure()
    widths = nested_widths(len(paths), 10.0, 4.0)
    for i, (name, path) in enumerate(paths.items()):
        colour = PALETTE[i % len(PALETTE)]
        p = np.asarray(path, dtype=float)
        fig.add_trace(
            go.Scatter3d(
                **xyz_kwargs(p), mode="lines", name=name, line={"color": colour, "width": widths[i]}
            )
        )
    for i, (name, point) in enumerate((markers or {}).items()):
        fig.add_trace(
            go.Scatter3d(
                **xyz_kwargs(point),
                mode="markers",
                name=name,
                marker={"size": 6, "color": PALETTE[(i + 2) % len(PALETTE)], "symbol": "diamond"},
            )
        )
    return layout_3d(fig, title=title, frame=frame, ranges=ranges)


def robot_figure(
    links: np.ndarray,
    tool_path: np.ndarray,
    *,
    poses: Sequence[int] = (),
    bottle=None,
    mouth=None,
    grid=None,
    title: str = "",
    ranges: np.ndarray | None = None,
    width: int | None = WIDTH_3D,
) -> go.Figure:
    """3D view of a UR5e motion: tool path and the link chain at chosen frames.

    Parameters
    ----------
    links : ndarray (N, L, 3)
        Link-frame origins from the base to the tool, per frame, metres, robot base frame.
    tool_path : ndarray (N, 3)
        Tool-point path, metres, robot base frame.
    poses : sequence of int
        Frames at which the link chain is drawn (coloured and named as in :func:`arm_figure`).
    bottle, mouth : array_like (3,), optional
    grid : array_like (G, 3), optional
        Bottle grid positions, metres.
    title, ranges, width : see :func:`arm_figure`.

    Returns
    -------
    Figure with traces, in order: tool path, one chain per pose, grid, bottle, mouth (each of
    the last three if given).
    """
    links = np.asarray(links, dtype=float)
    fig = go.Figure()
    fig.add_trace(
        go.Scatter3d(
            **xyz_kwargs(tool_path),
            mode="lines",
            name="tool path",
            line={"color": PALETTE[1], "width": 5},
        )
    )
    for i, k in enumerate(poses):
        fig.add_trace(_pose_trace(links[k], k, i, width=6))
    _add_landmarks(fig, grid, bottle, mouth)
    return layout_3d(fig, title=title, frame="robot base frame", ranges=ranges, width=width)
