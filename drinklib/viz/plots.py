"""Shared plotly figure builders (3D arm / trajectory views, speed profiles, tables).

Every builder returns a new ``plotly.graph_objects.Figure`` whose trace list has a fixed
structure for a given kind of input, so an interactive view can build the figure for the new
state and copy it into a ``FigureWidget`` in place with :func:`update_in_place` (no flicker, the
camera the user chose is kept). Builders take plain arrays: positions are ``(N, 3)`` metres in
the frame the caller names in ``frame`` (shown on the axes), times seconds, speeds m/s.
Anything synthetic must say so in ``title`` (the callers pass it).
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import plotly
import plotly.graph_objects as go
from plotly.offline import get_plotlyjs
from plotly.subplots import make_subplots
from scipy import stats

from drinklib.conventions import N_REACH, N_SAMPLES, NODE_NAMES
from drinklib.fileio import atomic_write, atomic_write_text

PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf")
ARM_COLOUR = "#444444"
POSE_COLOURS = ("#b8de29", "#35b779", "#26828e", "#3e4a89", "#440154", "#000000")
"""Skeleton colours in time order (light = early), so the poses of one motion read as a sequence."""


def pose_label(frame: int) -> str:
    """Name of a frame of a time-normalised reach + drink (150 samples): start, grasp, release,
    or the percentage of the drink."""
    if frame == 0:
        return "start"
    if frame == N_REACH - 1:
        return "grasp"
    if frame == N_SAMPLES - 1:
        return "release"
    if N_REACH <= frame < N_SAMPLES:
        return f"drink {100 * (frame - N_REACH + 1) / (N_SAMPLES - N_REACH):.0f} %"
    return f"frame {frame}"


def _pose_trace(points, frame: int, k: int, *, width: int) -> go.Scatter3d:
    colour = POSE_COLOURS[k % len(POSE_COLOURS)]
    return go.Scatter3d(
        **_xyz(points),
        mode="lines+markers",
        name=f"pose: {pose_label(frame)}",
        line={"color": colour, "width": width},
        marker={"size": 3, "color": colour},
    )


def _xyz(points) -> dict[str, np.ndarray]:
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    return {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2]}


HEIGHT_3D = 600
"""Pixel height of a 3D figure: a JupyterLab output cell of ~900 px width shows it whole."""
WIDTH_3D = 940
"""Pixel width of a 3D figure: fixed, so a wide output cell does not stretch the figure around a
scene that stays as small as its height allows (the cube is sized by the shorter side)."""
MARGIN_3D = {"l": 10, "r": 10, "t": 80, "b": 10}
CAMERA_EYE = {"x": 1.45, "y": -1.45, "z": 0.75}
"""Default 3D view: from in front of and to the right of the person (x forward, y left), close
enough that the cube fills the scene, far enough that its tick labels and axis titles stay
inside the figure (checked on PNG exports)."""


def scene_layout(frame: str, ranges: np.ndarray | None = None, *, camera_eye=None) -> dict:
    """A plotly ``scene`` for positions in metres: short axis titles (the frame is named in the
    figure's subtitle, see :func:`layout_3d`, so titles are not clipped), legible ticks, and
    ``aspectmode`` ``"cube"`` on fixed ``ranges`` ((2, 3) m, :func:`cube_ranges`) or ``"data"``."""
    axes = {}
    for i, axis in enumerate("xyz"):
        spec = {
            "title": {"text": f"{axis} (m)", "font": {"size": 15}},
            "tickfont": {"size": 12},
            "nticks": 5,
        }
        if ranges is not None:
            spec["range"] = [float(ranges[0, i]), float(ranges[1, i])]
        axes[f"{axis}axis"] = spec
    return {
        **axes,
        "aspectmode": "cube" if ranges is not None else "data",
        "camera": {"eye": camera_eye or CAMERA_EYE, "center": {"x": 0, "y": 0, "z": -0.08}},
    }


def _trace_points(fig: go.Figure) -> np.ndarray:
    """Every finite (x, y, z) of the figure's 3D traces, metres, (P, 3)."""
    parts = [
        np.column_stack([np.asarray(t.x, float), np.asarray(t.y, float), np.asarray(t.z, float)])
        for t in fig.data
        if getattr(t, "type", "") == "scatter3d" and t.x is not None
    ]
    p = np.concatenate(parts) if parts else np.zeros((0, 3))
    return p[np.isfinite(p).all(axis=1)]


def layout_3d(
    fig: go.Figure,
    *,
    title: str,
    frame: str,
    ranges: np.ndarray | None = None,
    height: int = HEIGHT_3D,
    width: int | None = WIDTH_3D,
    camera_eye=None,
) -> go.Figure:
    """Size and label a one-scene 3D figure for JupyterLab and PNG export (explicit size and
    margins, the frame as subtitle, the legend left of the scene); returns ``fig``. Without
    ``ranges`` the axes are a cube around every drawn point (:func:`cube_ranges`), so the view
    is undistorted and as large as the scene allows. ``width`` None: the container's width
    (e.g. two figures side by side in a widget box)."""
    if ranges is None and len(points := _trace_points(fig)):
        ranges = cube_ranges(points, margin=0.02)
    fig.update_layout(
        title={"text": title, "subtitle": {"text": f"{frame}, metres"}},
        scene=scene_layout(frame, ranges, camera_eye=camera_eye)
        | {"domain": {"x": [0.22, 1.0], "y": [0.0, 1.0]}},  # legend on the left
        height=height,
        width=width,
        margin=MARGIN_3D,
        legend={"x": 0, "y": 0.98, "bgcolor": "rgba(255,255,255,0.7)"},
    )
    return fig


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
    return go.Scatter3d(
        **_xyz(grid),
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
                **_xyz(bottle),
                mode="markers",
                name="bottle",
                marker={"size": 7, "color": PALETTE[2], "symbol": "diamond"},
            )
        )
    if mouth is not None:
        fig.add_trace(
            go.Scatter3d(
                **_xyz(mouth), mode="markers", name="mouth", marker={"size": 7, "color": PALETTE[3]}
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
            **_xyz(reach[:, hand]),
            mode="lines",
            name="reach (hand)",
            line={"color": PALETTE[0], "width": 5},
        )
    )
    fig.add_trace(
        go.Scatter3d(
            **_xyz(drink[:, hand]),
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
                **_xyz(path),
                mode="lines",
                name=name,
                line={"color": PALETTE[(4 + i) % len(PALETTE)], "width": 4, "dash": "dash"},
            )
        )
    return layout_3d(fig, title=title, frame=frame, ranges=ranges, width=width)


def _nested_widths(n: int, widest: float, thinnest: float) -> list[float]:
    """Line widths from wide (first path) to thin (last), so paths that coincide (a target and
    the tool point that tracks it) stay visible as nested lines."""
    return [widest] if n == 1 else list(np.linspace(widest, thinnest, n))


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
    widths = _nested_widths(len(paths), 10.0, 4.0)
    for i, (name, path) in enumerate(paths.items()):
        colour = PALETTE[i % len(PALETTE)]
        p = np.asarray(path, dtype=float)
        fig.add_trace(
            go.Scatter3d(
                **_xyz(p), mode="lines", name=name, line={"color": colour, "width": widths[i]}
            )
        )
    for i, (name, point) in enumerate((markers or {}).items()):
        fig.add_trace(
            go.Scatter3d(
                **_xyz(point),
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
            **_xyz(tool_path),
            mode="lines",
            name="tool path",
            line={"color": PALETTE[1], "width": 5},
        )
    )
    for i, k in enumerate(poses):
        fig.add_trace(_pose_trace(links[k], k, i, width=6))
    _add_landmarks(fig, grid, bottle, mouth)
    return layout_3d(fig, title=title, frame="robot base frame", ranges=ranges, width=width)


PLANES = {"sagittal": ("forward", "up"), "frontal": ("left", "up"), "top": ("forward", "left")}
"""Side projections of a person's space: axis names of each view."""


def _plane_basis(forward) -> dict[str, np.ndarray]:
    """Unit ``forward`` (horizontal part of the given direction), ``left`` and ``up`` (z) axes."""
    f = np.asarray(forward, dtype=float).copy()
    f[2] = 0.0
    f /= np.linalg.norm(f)
    up = np.array([0.0, 0.0, 1.0])
    return {"forward": f, "left": np.cross(up, f), "up": up}


def projections_figure(
    paths: Mapping[str, np.ndarray | Sequence[np.ndarray]],
    *,
    splits: Mapping[str, int | Sequence[int]] | None = None,
    markers: Mapping[str, np.ndarray] | None = None,
    forward=(1.0, 0.0, 0.0),
    planes: Sequence[str] = ("sagittal", "frontal"),
    frame: str = "body frame",
    title: str = "",
    note: str = "",
    height: int = 480,
) -> go.Figure:
    """2D side projections of 3D paths, one panel per plane, with hysteresis loops shaded.

    Where a 3D view hides the shape (is the way back different from the way out?), the sagittal
    (forward-up) and frontal (left-up) projections of the person show it directly.

    Parameters
    ----------
    paths : mapping name -> ndarray (N, 3) or sequence of them
        Paths in metres in ``frame``. A sequence draws several trials of one method in one
        colour under one legend entry.
    splits : mapping name -> int or sequence of int, optional
        The outbound/return split (the mouth event) per path: the loop between the outbound part
        ``p[:split + 1]`` and the return part ``p[split:]`` (closed by joining its ends) is
        shaded in the method's colour.
    markers : mapping name -> array_like (3,) or (M, 3), optional
        Labelled points (bottle, mouth, ...), metres.
    forward : array_like (3,)
        The person's forward direction in ``frame`` (only its horizontal part is used);
        ``left`` = up x forward, ``up`` = +z.
    planes : sequence of ``"sagittal"``, ``"frontal"``, ``"top"``
    frame, title : str
    note : str
        Appended to the subtitle (which names the frame), e.g. which trials are drawn.
    height : int, pixels

    Returns
    -------
    Figure with one column per plane; traces per plane, in order: for each path name, its shade
    loops (if a split is given) and its lines; then the markers.
    """
    basis = _plane_basis(forward)
    groups = {
        name: [np.asarray(p, float)]
        if np.asarray(p[0]).ndim == 1
        else [np.asarray(q, float) for q in p]
        for name, p in paths.items()
    }
    split_lists = {
        name: ([v] if np.ndim(v) == 0 else list(v)) for name, v in (splits or {}).items()
    }
    widths = _nested_widths(len(groups), 4.0, 1.8)
    fig = make_subplots(
        rows=1,
        cols=len(planes),
        horizontal_spacing=0.08,
        subplot_titles=[f"{plane} ({a} / {b})" for plane in planes for a, b in [PLANES[plane]]],
    )
    for c, plane in enumerate(planes, start=1):
        ax, ay = (basis[k] for k in PLANES[plane])
        for i, (name, group) in enumerate(groups.items()):
            colour = PALETTE[i % len(PALETTE)]
            for k, p in enumerate(group):
                if name in split_lists:
                    loop = np.concatenate([p, p[:1]])  # outbound + return, closed
                    fig.add_trace(
                        go.Scatter(
                            x=loop @ ax,
                            y=loop @ ay,
                            mode="none",
                            fill="toself",
                            fillcolor=colour,
                            opacity=0.15,
                            hoverinfo="skip",
                            showlegend=False,
                            legendgroup=name,
                        ),
                        row=1,
                        col=c,
                    )
                fig.add_trace(
                    go.Scatter(
                        x=p @ ax,
                        y=p @ ay,
                        mode="lines",
                        name=name,
                        legendgroup=name,
                        showlegend=(c == 1 and k == 0),
                        line={"color": colour, "width": widths[i]},
                    ),
                    row=1,
                    col=c,
                )
        for i, (name, point) in enumerate((markers or {}).items()):
            q = np.asarray(point, float).reshape(-1, 3)
            fig.add_trace(
                go.Scatter(
                    x=q @ ax,
                    y=q @ ay,
                    mode="markers",
                    name=name,
                    legendgroup=f"marker {name}",
                    showlegend=(c == 1),
                    marker={
                        "size": 11,
                        "color": "black",
                        "symbol": ("diamond", "star", "square")[i % 3],
                    },
                ),
                row=1,
                col=c,
            )
        a_name, b_name = PLANES[plane]
        fig.update_xaxes(title_text=f"{a_name} (m)", row=1, col=c)
        fig.update_yaxes(
            title_text=f"{b_name} (m)",
            scaleanchor=f"x{c if c > 1 else ''}",
            scaleratio=1,
            row=1,
            col=c,
        )
    shading = "; shaded: the loop between the way out and the way back" if split_lists else ""
    fig.update_layout(
        title={"text": title, "subtitle": {"text": f"{frame}, metres{shading}{note}"}},
        # room for the title, each subtitle line and the panel titles below them
        height=height,
        margin={"l": 60, "r": 10, "t": 120 + 26 * note.count("<br>"), "b": 50},
        legend={"orientation": "h", "y": -0.18},
    )
    return fig


def speed_figure(
    curves: Mapping[str, tuple[np.ndarray, np.ndarray]],
    *,
    limit: float | None = None,
    phase_edges: Sequence[float] = (),
    title: str = "",
    y_title: str = "speed (m/s)",
) -> go.Figure:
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
        fig.add_trace(
            go.Scatter(
                x=np.asarray(t, float),
                y=np.asarray(v, float),
                mode="lines",
                name=name,
                line={"color": PALETTE[i % len(PALETTE)]},
            )
        )
    if limit is not None:
        t_all = np.concatenate([np.asarray(t, float) for t, _ in curves.values()])
        fig.add_trace(
            go.Scatter(
                x=[t_all.min(), t_all.max()],
                y=[limit, limit],
                mode="lines",
                name="limit",
                line={"color": "black", "dash": "dash"},
            )
        )
    for edge in phase_edges:
        fig.add_vline(x=float(edge), line_dash="dot", line_color="grey")
    fig.update_layout(
        title=title,
        xaxis_title="time (s)",
        yaxis_title=y_title,
        margin={"l": 50, "r": 10, "t": 40, "b": 40},
    )
    return fig


def _limit_trace(t, value: float, *, name: str, colour: str, show: bool) -> go.Scatter:
    return go.Scatter(
        x=[float(t[0]), float(t[-1])],
        y=[value, value],
        mode="lines",
        name=name,
        legendgroup=name,
        showlegend=show,
        hoverinfo="name",
        line={"color": colour, "dash": "dash", "width": 1.5},
    )


def joint_trajectory_figure(
    t, q, qd, *, names: Sequence[str], lower, upper, speed_limit: float, title: str = ""
) -> go.Figure:
    """A robot joint trajectory: angles (top) and speeds (bottom) with their limits.

    Every joint has one colour in both panels and one legend entry (clicking it hides both of
    its traces). A position limit is drawn dashed in the colour of the one joint it belongs to
    (grey when several joints share it) and named in the legend, so a joint's trace crossing
    another joint's limit does not read as a violation.

    Parameters
    ----------
    t : ndarray (T,), seconds.
    q, qd : ndarray (T, J), joint angles (rad) and speeds (rad/s).
    names : sequence of str (J,), joint names.
    lower, upper : array_like (J,), position limits (rad).
    speed_limit : float, rad/s, the same for every joint (drawn at +-``speed_limit``).
    title : str

    Returns
    -------
    Figure with two rows: per joint its angle trace then its speed trace; then the limit lines.
    """
    t, q, qd = np.asarray(t, float), np.asarray(q, float), np.asarray(qd, float)
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    colours = [PALETTE[j % len(PALETTE)] for j in range(len(names))]
    fig = make_subplots(
        rows=2,
        cols=1,
        shared_xaxes=True,
        vertical_spacing=0.08,
        subplot_titles=("joint angles (rad)", "joint speeds (rad/s)"),
    )
    for j, name in enumerate(names):
        line = {"color": colours[j], "width": 2}
        fig.add_trace(go.Scatter(x=t, y=q[:, j], name=name, legendgroup=name, line=line), 1, 1)
        fig.add_trace(
            go.Scatter(x=t, y=qd[:, j], name=name, legendgroup=name, line=line, showlegend=False),
            2,
            1,
        )
    limits: dict[tuple[float, float], list[int]] = {}
    for j in range(len(names)):
        limits.setdefault((float(lower[j]), float(upper[j])), []).append(j)
    for (lo, hi), joints in limits.items():
        one = len(joints) == 1
        label = (
            f"{names[joints[0]]} limit" if one else f"limit of {len(joints)} joints"
        ) + f" ({np.degrees(lo):+.0f}° / {np.degrees(hi):+.0f}°)"
        colour = colours[joints[0]] if one else "#888888"
        for k, value in enumerate((lo, hi)):
            fig.add_trace(_limit_trace(t, value, name=label, colour=colour, show=k == 0), 1, 1)
    speed_name = f"speed limit (±{np.degrees(speed_limit):.0f}°/s, every joint)"
    for k, value in enumerate((speed_limit, -speed_limit)):
        fig.add_trace(_limit_trace(t, value, name=speed_name, colour="black", show=k == 0), 2, 1)
    fig.update_layout(
        height=600,
        title=title,
        legend={"tracegroupgap": 2},
        margin={"l": 60, "r": 10, "t": 80, "b": 50},
    )
    fig.update_xaxes(title_text="t (s)", row=2, col=1)
    return fig


def spread_figure(
    values: Mapping[str, Mapping[str, float]], *, y_title: str, title: str = "", height: int = 480
) -> go.Figure:
    """Per-group points (e.g. one per held-out participant) of each method, with the mean and
    its 95 % t-interval across groups.

    Parameters
    ----------
    values : mapping method -> mapping group -> value
        E.g. MPJPE (mm) per participant; methods are drawn left to right in this order.
    y_title, title : str
    height : int, pixels

    Returns
    -------
    Figure: per method one marker trace of the group values (hover names the group), then one
    trace of the means with the 95 % interval as error bars (and the value as text).
    """
    methods = list(values)
    fig = go.Figure()
    for k, method in enumerate(methods):
        groups = list(values[method])
        v = np.array([values[method][g] for g in groups], float)
        jitter = np.linspace(-0.15, 0.15, len(v)) if len(v) > 1 else np.zeros(1)
        fig.add_trace(
            go.Scatter(
                x=k + jitter,
                y=v,
                mode="markers",
                name=method,
                text=groups,
                hovertemplate="%{text}: %{y:.1f}<extra>" + method + "</extra>",
                marker={"size": 8, "color": PALETTE[k % len(PALETTE)], "opacity": 0.75},
                showlegend=False,
            )
        )
    means = np.array([np.mean(list(values[m].values())) for m in methods])
    half = np.array(
        [
            stats.t.ppf(0.975, len(values[m]) - 1)
            * np.std(list(values[m].values()), ddof=1)
            / np.sqrt(len(values[m]))
            if len(values[m]) > 1
            else 0.0
            for m in methods
        ]
    )
    fig.add_trace(
        go.Scatter(
            x=np.arange(len(methods)) + 0.3,
            y=means,
            mode="markers+text",
            name="mean, 95 % CI",
            text=[f"{m:.1f}" for m in means],
            textposition="middle right",
            error_y={
                "type": "data",
                "array": half,
                "visible": True,
                "thickness": 2,
                "width": 6,
                "color": "black",
            },
            marker={"symbol": "line-ew-open", "size": 18, "color": "black", "line": {"width": 3}},
        )
    )
    fig.update_layout(
        title=title,
        height=height,
        yaxis_title=y_title,
        xaxis={
            "tickmode": "array",
            "tickvals": list(range(len(methods))),
            "ticktext": [textwrap.fill(m, 14).replace("\n", "<br>") for m in methods],
            "range": [-0.6, len(methods) - 0.1],
        },
        margin={"l": 60, "r": 20, "t": 80, "b": 90},
        legend={"x": 1, "xanchor": "right"},
    )
    return fig


def p_value_text(p: float, *, digits: int = 2, floor: float = 1e-300) -> str:
    """A p-value as a reader should see it: ``digits`` significant figures (``0.034``,
    ``4.9e-04``), ``"< 1e-300"`` below ``floor`` (a p that underflowed to 0 is not 0), ``"-"`` for
    NaN (no test: e.g. two methods equal on every trial)."""
    if p is None or not np.isfinite(p):
        return "-"
    if p < floor:
        return f"< {floor:.0e}".replace("e-0", "e-")
    return f"{p:.{digits}g}" if p >= 1e-3 else f"{p:.{digits - 1}e}"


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
    fig = go.Figure(
        go.Table(
            header={"values": list(header), "align": "left", "fill_color": "#dddddd"},
            cells={"values": columns, "align": "left"},
        )
    )
    fig.update_layout(
        title=title, margin={"l": 10, "r": 10, "t": 40, "b": 10}, height=80 + 28 * (len(rows) + 1)
    )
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
        raise ValueError(
            "figure structure changed: "
            f"{[t.type for t in widget.data]} -> {[t.type for t in new.data]}"
        )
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


def write_figure(
    fig,
    figures_dir,
    stem: str,
    *,
    width: int = 900,
    height: int = 700,
    png: bool = True,
    scale: float = 2.0,
) -> tuple[Path | None, Path]:
    """Write a plotly figure as ``<stem>.png`` + ``<stem>.svg`` (kaleido) and ``<stem>.html``.

    All files are written atomically. The PNG is rendered at ``scale`` times the layout size
    (``2`` = print / high-DPI quality); the SVG is the vector version (3D WebGL scenes are
    embedded in it as an image, which is how plotly exports them). The HTML loads
    ``plotly.min.js`` from its own directory (:data:`PLOTLY_JS`, written there if missing or
    from another plotly version), so the figures open offline.

    Parameters
    ----------
    fig : plotly Figure
    figures_dir : directory (created)
    stem : file name without suffix
    width, height : layout size in CSS pixels (the PNG has ``scale`` times as many)
    png : also write the PNG and SVG (needs Chromium for kaleido)
    scale : PNG pixel density

    Returns
    -------
    (png path or None, html path); the SVG lies beside the PNG.
    """
    figures_dir = Path(figures_dir)
    png_path = None
    if png:
        png_path = figures_dir / f"{stem}.png"
        for path, options in (
            (png_path, {"format": "png", "scale": scale}),
            (figures_dir / f"{stem}.svg", {"format": "svg"}),
        ):
            data = fig.to_image(width=width, height=height, **options)
            with atomic_write(path, "wb") as f:
                f.write(data)
    bundle = figures_dir / PLOTLY_JS
    version_stamp = figures_dir / f"{PLOTLY_JS}.version"
    if (
        not bundle.is_file()
        or not version_stamp.is_file()
        or version_stamp.read_text().strip() != plotly.__version__
    ):
        atomic_write_text(bundle, get_plotlyjs())
        atomic_write_text(version_stamp, plotly.__version__ + "\n")
    html = figures_dir / f"{stem}.html"
    atomic_write_text(html, fig.to_html(include_plotlyjs=PLOTLY_JS, full_html=True))
    return png_path, html


def show_figure(fig, stem: str, export_dir=None) -> None:
    """Show ``fig`` in the notebook and, when ``export_dir`` is given, also write it there with
    :func:`write_figure` (PNG at 2x, SVG, HTML) at its layout height."""
    if export_dir is not None:
        write_figure(fig, export_dir, stem, width=1000, height=int(fig.layout.height or 600))
    fig.show()
