"""2D side projections of 3D paths (sagittal, frontal, top), hysteresis loops shaded."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from drinklib.viz.style import PALETTE, nested_widths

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
    groups = _path_groups(paths)
    split_lists = {
        name: ([v] if np.ndim(v) == 0 else list(v)) for name, v in (splits or {}).items()
    }
    fig = make_subplots(
        rows=1,
        cols=len(planes),
        horizontal_spacing=0.08,
        subplot_titles=[f"{plane} ({a} / {b})" for plane in planes for a, b in [PLANES[plane]]],
    )
    widths = nested_widths(len(groups), 4.0, 1.8)
    for c, plane in enumerate(planes, start=1):
        axes = tuple(basis[k] for k in PLANES[plane])
        for i, (name, group) in enumerate(groups.items()):
            style = {"colour": PALETTE[i % len(PALETTE)], "width": widths[i]}
            for k, p in enumerate(group):
                shaded, legend = name in split_lists, c == 1 and k == 0
                for trace in _path_traces(p, axes, name, shaded=shaded, legend=legend, **style):
                    fig.add_trace(trace, row=1, col=c)
        for trace in _marker_traces(markers or {}, axes, legend=c == 1):
            fig.add_trace(trace, row=1, col=c)
        _plane_axes(fig, plane, c)
    shading = "; shaded: the loop between the way out and the way back" if split_lists else ""
    fig.update_layout(
        title={"text": title, "subtitle": {"text": f"{frame}, metres{shading}{note}"}},
        # room for the title, each subtitle line and the panel titles below them
        height=height,
        margin={"l": 60, "r": 10, "t": 120 + 26 * note.count("<br>"), "b": 50},
        legend={"orientation": "h", "y": -0.18},
    )
    return fig


def _path_groups(paths) -> dict[str, list[np.ndarray]]:
    """Each name's paths as a list of (N, 3) arrays (a single path becomes a list of one)."""
    return {
        name: [np.asarray(p, float)]
        if np.asarray(p[0]).ndim == 1
        else [np.asarray(q, float) for q in p]
        for name, p in paths.items()
    }


def _path_traces(
    p, axes, name: str, *, shaded: bool, legend: bool, colour: str, width: float
) -> list[go.Scatter]:
    """One path projected on ``axes`` (two unit vectors): its shaded loop (outbound + return,
    closed) when ``shaded``, then its line (in the legend when ``legend``)."""
    ax, ay = axes
    traces = []
    if shaded:
        loop = np.concatenate([p, p[:1]])  # outbound + return, closed
        traces.append(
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
            )
        )
    traces.append(
        go.Scatter(
            x=p @ ax,
            y=p @ ay,
            mode="lines",
            name=name,
            legendgroup=name,
            showlegend=legend,
            line={"color": colour, "width": width},
        )
    )
    return traces


def _marker_traces(markers, axes, *, legend: bool) -> list[go.Scatter]:
    """The labelled points projected on ``axes``, black, one symbol each."""
    ax, ay = axes
    traces = []
    for i, (name, point) in enumerate(markers.items()):
        q = np.asarray(point, float).reshape(-1, 3)
        traces.append(
            go.Scatter(
                x=q @ ax,
                y=q @ ay,
                mode="markers",
                name=name,
                legendgroup=f"marker {name}",
                showlegend=legend,
                marker={
                    "size": 11,
                    "color": "black",
                    "symbol": ("diamond", "star", "square")[i % 3],
                },
            )
        )
    return traces


def _plane_axes(fig: go.Figure, plane: str, col: int) -> None:
    """Axis titles of one panel, metres, and equal scales (a path's shape is not squashed)."""
    a_name, b_name = PLANES[plane]
    fig.update_xaxes(title_text=f"{a_name} (m)", row=1, col=col)
    fig.update_yaxes(
        title_text=f"{b_name} (m)",
        scaleanchor=f"x{col if col > 1 else ''}",
        scaleratio=1,
        row=1,
        col=col,
    )
