"""Shared plotly figure builders (3D arm / trajectory views, speed profiles, tables).

Every builder returns a new ``plotly.graph_objects.Figure`` whose trace list has a fixed
structure for a given kind of input, so an interactive view can build the figure for the new
state and copy it into a ``FigureWidget`` in place with :func:`update_in_place` (no flicker, the
camera the user chose is kept). Builders take plain arrays: positions are ``(N, 3)`` metres in
the frame the caller names in ``frame`` (shown on the axes), times seconds, speeds m/s.
Anything synthetic must say so in ``title`` (the callers pass it).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import plotly.graph_objects as go

from drinklib.conventions import NODE_NAMES
from drinklib.fileio import atomic_write, atomic_write_text

PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf")
ARM_COLOUR = "#444444"


def _xyz(points) -> dict[str, np.ndarray]:
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    return {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2]}


def _scene_layout(frame: str, ranges: np.ndarray | None) -> dict:
    axes = {}
    for i, axis in enumerate("xyz"):
        spec = {"title": f"{axis} (m, {frame})"}
        if ranges is not None:
            spec["range"] = [float(ranges[0, i]), float(ranges[1, i])]
        axes[f"{axis}axis"] = spec
    return {**axes, "aspectmode": "cube" if ranges is not None else "data"}


def cube_ranges(*point_sets, margin: float = 0.05) -> np.ndarray:
    """Equal-length axis ranges around all points (so 3D views are not distorted).

    Parameters
    ----------
    *point_sets : array_like (..., 3), metres
    margin : float
        Extra metres on every side.

    Returns
    -------
    ndarray (2, 3): lower and upper bound per axis, metres; every axis spans the same length.
    """
    p = np.concatenate([np.asarray(s, dtype=float).reshape(-1, 3) for s in point_sets])
    p = p[np.isfinite(p).all(axis=1)]
    centre = (p.min(axis=0) + p.max(axis=0)) / 2
    half = (p.max(axis=0) - p.min(axis=0)).max() / 2 + margin
    return np.stack([centre - half, centre + half])


def _grid_trace(grid) -> go.Scatter3d:
    return go.Scatter3d(**_xyz(grid), mode="markers", name="bottle grid",
                        marker={"size": 4, "color": PALETTE[2], "symbol": "square-open"})


def _add_landmarks(fig, grid, bottle, mouth) -> None:
    """Bottle grid, bottle and mouth markers (each optional, (3,) or (K, 3) m) onto ``fig``."""
    if grid is not None:
        fig.add_trace(_grid_trace(grid))
    if bottle is not None:
        fig.add_trace(go.Scatter3d(**_xyz(bottle), mode="markers", name="bottle",
                                   marker={"size": 7, "color": PALETTE[2], "symbol": "diamond"}))
    if mouth is not None:
        fig.add_trace(go.Scatter3d(**_xyz(mouth), mode="markers", name="mouth",
                                   marker={"size": 7, "color": PALETTE[3]}))


def arm_figure(reach: np.ndarray, drink: np.ndarray, *, bottle=None, mouth=None, grid=None,
               extra_paths: Mapping[str, np.ndarray] | None = None, poses: Sequence[int] = (),
               frame: str = "body frame", title: str = "", ranges: np.ndarray | None = None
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
        Frame indices into ``concatenate([reach, drink])`` at which the skeleton is drawn.
    frame : str
        Name of the coordinate frame, shown on the axes.
    title : str
    ranges : ndarray (2, 3), optional
        Fixed axis ranges (see :func:`cube_ranges`); default: fit the data.

    Returns
    -------
    Figure with traces, in order: reach hand path, drink hand path, one skeleton per pose,
    grid (if given), bottle (if given), mouth (if given), each extra path.
    """
    motion = np.concatenate([np.asarray(reach, float), np.asarray(drink, float)])
    hand = len(NODE_NAMES) - 1
    fig = go.Figure()
    fig.add_trace(go.Scatter3d(**_xyz(reach[:, hand]), mode="lines", name="reach (hand)",
                               line={"color": PALETTE[0], "width": 5}))
    fig.add_trace(go.Scatter3d(**_xyz(drink[:, hand]), mode="lines", name="drink (hand)",
                               line={"color": PALETTE[1], "width": 5}))
    for k in poses:
        fig.add_trace(go.Scatter3d(**_xyz(motion[k]), mode="lines+markers",
                                   name=f"arm, frame {k}", showlegend=False,
                                   line={"color": ARM_COLOUR, "width": 4},
                                   marker={"size": 3, "color": ARM_COLOUR}))
    _add_landmarks(fig, grid, bottle, mouth)
    for i, (name, path) in enumerate((extra_paths or {}).items()):
        fig.add_trace(go.Scatter3d(**_xyz(path), mode="lines", name=name,
                                   line={"color": PALETTE[(4 + i) % len(PALETTE)], "width": 4,
                                         "dash": "dash"}))
    fig.update_layout(title=title, scene=_scene_layout(frame, ranges),
                      margin={"l": 0, "r": 0, "t": 40, "b": 0}, legend={"x": 0, "y": 1})
    return fig


def paths_figure(paths: Mapping[str, np.ndarray], *, markers: Mapping[str, np.ndarray] | None = None,
                 frame: str = "robot base frame", title: str = "",
                 ranges: np.ndarray | None = None) -> go.Figure:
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
    Figure with one line trace per path, then one marker trace per marker entry.
    """
    fig = go.Figure()
    for i, (name, path) in enumerate(paths.items()):
        colour = PALETTE[i % len(PALETTE)]
        p = np.asarray(path, dtype=float)
        fig.add_trace(go.Scatter3d(**_xyz(p), mode="lines", name=name,
                                   line={"color": colour, "width": 5}))
    for i, (name, point) in enumerate((markers or {}).items()):
        fig.add_trace(go.Scatter3d(**_xyz(point), mode="markers", name=name,
                                   marker={"size": 6, "color": PALETTE[(i + 2) % len(PALETTE)],
                                           "symbol": "diamond"}))
    fig.update_layout(title=title, scene=_scene_layout(frame, ranges),
                      margin={"l": 0, "r": 0, "t": 40, "b": 0}, legend={"x": 0, "y": 1})
    return fig


def robot_figure(links: np.ndarray, tool_path: np.ndarray, *, poses: Sequence[int] = (),
                 bottle=None, mouth=None, grid=None, title: str = "",
                 ranges: np.ndarray | None = None) -> go.Figure:
    """3D view of a UR5e motion: tool path and the link chain at chosen frames.

    Parameters
    ----------
    links : ndarray (N, L, 3)
        Link-frame origins from the base to the tool, per frame, metres, robot base frame.
    tool_path : ndarray (N, 3)
        Tool-point path, metres, robot base frame.
    poses : sequence of int
        Frames at which the link chain is drawn.
    bottle, mouth : array_like (3,), optional
    grid : array_like (G, 3), optional
        Bottle grid positions, metres.
    title, ranges : see :func:`arm_figure`.

    Returns
    -------
    Figure with traces, in order: tool path, one chain per pose, grid, bottle, mouth (each of
    the last three if given).
    """
    links = np.asarray(links, dtype=float)
    fig = go.Figure()
    fig.add_trace(go.Scatter3d(**_xyz(tool_path), mode="lines", name="tool path",
                               line={"color": PALETTE[1], "width": 5}))
    for k in poses:
        fig.add_trace(go.Scatter3d(**_xyz(links[k]), mode="lines+markers", showlegend=False,
                                   name=f"UR5e, frame {k}", line={"color": ARM_COLOUR, "width": 6},
                                   marker={"size": 3, "color": ARM_COLOUR}))
    _add_landmarks(fig, grid, bottle, mouth)
    fig.update_layout(title=title, scene=_scene_layout("robot base frame", ranges),
                      margin={"l": 0, "r": 0, "t": 40, "b": 0}, legend={"x": 0, "y": 1})
    return fig


def speed_figure(curves: Mapping[str, tuple[np.ndarray, np.ndarray]], *, limit: float | None = None,
                 phase_edges: Sequence[float] = (), title: str = "",
                 y_title: str = "speed (m/s)") -> go.Figure:
    """Speed profiles against time.

    Parameters
    ----------
    curves : mapping name -> (t (N,), speed (N,))
        Seconds and speed in the unit ``y_title`` states.
    limit : float, optional
        A speed limit drawn as a horizontal dashed line (same unit).
    phase_edges : sequence of float
        Times (s) of phase boundaries, drawn as vertical dotted lines.
    title, y_title : str

    Returns
    -------
    Figure with one line trace per curve, then the limit line if given.
    """
    fig = go.Figure()
    for i, (name, (t, v)) in enumerate(curves.items()):
        fig.add_trace(go.Scatter(x=np.asarray(t, float), y=np.asarray(v, float), mode="lines",
                                 name=name, line={"color": PALETTE[i % len(PALETTE)]}))
    if limit is not None:
        t_all = np.concatenate([np.asarray(t, float) for t, _ in curves.values()])
        fig.add_trace(go.Scatter(x=[t_all.min(), t_all.max()], y=[limit, limit], mode="lines",
                                 name="limit", line={"color": "black", "dash": "dash"}))
    for edge in phase_edges:
        fig.add_vline(x=float(edge), line_dash="dot", line_color="grey")
    fig.update_layout(title=title, xaxis_title="time (s)", yaxis_title=y_title,
                      margin={"l": 50, "r": 10, "t": 40, "b": 40})
    return fig


def table_figure(header: Sequence[str], rows: Sequence[Sequence], *, title: str = "") -> go.Figure:
    """A table as a figure (for PNG export of result / shape tables).

    Parameters
    ----------
    header : sequence of str
        Column names.
    rows : sequence of row sequences
        Cell values, already formatted as the reader should see them.
    title : str

    Returns
    -------
    Figure with a single ``go.Table`` trace.
    """
    columns = [[str(row[i]) for row in rows] for i in range(len(header))]
    fig = go.Figure(go.Table(header={"values": list(header), "align": "left",
                                     "fill_color": "#dddddd"},
                             cells={"values": columns, "align": "left"}))
    fig.update_layout(title=title, margin={"l": 10, "r": 10, "t": 40, "b": 10},
                      height=80 + 28 * (len(rows) + 1))
    return fig


def update_in_place(widget: go.Figure, new: go.Figure) -> None:
    """Copy the data of ``new`` into ``widget`` (a FigureWidget of the same trace structure).

    Only trace data, the title and the axis ranges change, in one batched message, so the
    browser keeps the camera the user chose.

    Raises
    ------
    ValueError
        If the trace structure differs (number or types of traces).
    """
    if [t.type for t in widget.data] != [t.type for t in new.data]:
        raise ValueError("figure structure changed: "
                         f"{[t.type for t in widget.data]} -> {[t.type for t in new.data]}")
    with widget.batch_update():
        for old, fresh in zip(widget.data, new.data):
            for key in ("x", "y", "z", "name"):
                if key in fresh and fresh[key] is not None:
                    old[key] = fresh[key]
            if fresh.type == "table":
                old.cells.values = fresh.cells.values
        widget.layout.title = new.layout.title
        for axis in ("xaxis", "yaxis", "zaxis"):
            if new.layout.scene[axis].range is not None:
                widget.layout.scene[axis].range = new.layout.scene[axis].range


PLOTLY_JS = "plotly.min.js"
"""The plotly.js bundle written once beside the HTML figures, which load it by relative path
(offline, and one 4.8 MB copy instead of one per figure)."""


def write_figure(fig, figures_dir, stem: str, *, width: int = 900, height: int = 700,
                 png: bool = True) -> tuple[Path | None, Path]:
    """Write a plotly figure as ``<stem>.png`` (kaleido) and ``<stem>.html`` (both atomically).

    The HTML loads ``plotly.min.js`` from its own directory (:data:`PLOTLY_JS`, written there if
    missing or from another plotly version), so the figures open offline.

    Parameters
    ----------
    fig : plotly Figure
    figures_dir : directory (created)
    stem : file name without suffix
    width, height : PNG size, pixels
    png : also write the PNG

    Returns
    -------
    (png path or None, html path)
    """
    import plotly
    from plotly.offline import get_plotlyjs

    figures_dir = Path(figures_dir)
    png_path = None
    if png:
        png_path = figures_dir / f"{stem}.png"
        data = fig.to_image(format="png", width=width, height=height)
        with atomic_write(png_path, "wb") as f:
            f.write(data)
    bundle = figures_dir / PLOTLY_JS
    version_stamp = figures_dir / f"{PLOTLY_JS}.version"
    if not bundle.is_file() or not version_stamp.is_file() \
            or version_stamp.read_text().strip() != plotly.__version__:
        atomic_write_text(bundle, get_plotlyjs())
        atomic_write_text(version_stamp, plotly.__version__ + "\n")
    html = figures_dir / f"{stem}.html"
    atomic_write_text(html, fig.to_html(include_plotlyjs=PLOTLY_JS, full_html=True))
    return png_path, html
