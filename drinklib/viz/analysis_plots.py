"""Figures of the analysis stage: the paper's Fig. 3 and the latent-space figures (plotly).

* :func:`fig3_figure` -- the GNN drinking path vs the joint-space IK trapezoid path in 3D
  (:mod:`drinklib.analysis.drink_paths`), written with :func:`drinklib.viz.plots.write_figure`.
* :func:`latent_figure` -- 2-D projections of encoder latents (:mod:`drinklib.analysis.latent`),
  one colouring per dropdown entry.
* :func:`adjacency_figure` -- heatmaps of the learned spatial and temporal adjacencies
  (:func:`drinklib.analysis.latent.adjacency_summary`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import plotly.graph_objects as go
from plotly.colors import qualitative
from plotly.subplots import make_subplots

from drinklib.conventions import NODE_NAMES
from drinklib.viz.style import cube_ranges
from drinklib.viz.views3d import paths_figure


def fig3_figure(
    gnn_path: np.ndarray,
    ik_path: np.ndarray,
    *,
    markers: Mapping | None = None,
    frame: str,
    title: str,
    extra: Mapping[str, np.ndarray] | None = None,
):
    """The paper's Fig. 3: the GNN drinking path vs the joint-space IK trapezoid path, in 3D.

    Parameters
    ----------
    gnn_path, ik_path : ndarray (N, 3), metres, both in ``frame``.
    markers : mapping name -> (3,), optional (bottle, mouth).
    frame : str, the frame's name (axes titles).
    title : str (say SYNTHETIC where the data are).
    extra : further named paths, optional (e.g. the human demonstration).

    Returns
    -------
    plotly Figure (:func:`drinklib.viz.plots.paths_figure`, cube axes).
    """
    paths = {
        "GNN": np.asarray(gnn_path, float),
        "joint-space IK (trapezoid)": np.asarray(ik_path, float),
        **{k: np.asarray(v, float) for k, v in (extra or {}).items()},
    }
    ranges = cube_ranges(*paths.values(), margin=0.02)
    return paths_figure(paths, markers=markers, frame=frame, title=title, ranges=ranges)


LATENT_HEIGHT = 620
"""Pixel height of a latent scatter: room for the dropdown and title above a near-square panel."""


def latent_figure(
    coords: np.ndarray,
    colourings: dict[str, np.ndarray],
    *,
    title: str,
    hover: np.ndarray | None = None,
    axis_names: tuple[str, str] = ("1", "2"),
) -> go.Figure:
    """Scatter of 2-D latent coordinates with a dropdown choosing the colouring.

    Categorical colourings (strings, bools, few integers) get one trace per value (legend
    toggles them); a float colouring gets one trace with a colour bar.

    Parameters
    ----------
    coords : ndarray (N, 2)
    colourings : mapping name -> ndarray (N,)
        E.g. participant, bottle x (m), hand, phase.
    title : str (say 'SYNTHETIC' where the data are).
    hover : ndarray of str (N,), optional, text per point (e.g. trial id).
    axis_names : axis labels.

    Returns
    -------
    Figure; the first colouring is visible.
    """
    coords = np.asarray(coords, dtype=float)
    fig = go.Figure()
    groups = []
    for name, values in colourings.items():
        values = np.asarray(values)
        first = len(fig.data)
        visible = not groups
        if values.dtype.kind == "f":
            fig.add_trace(_float_colouring(coords, values, name, hover=hover, visible=visible))
        else:
            for trace in _class_colouring(coords, values, name, hover=hover, visible=visible):
                fig.add_trace(trace)
        groups.append((name, first, len(fig.data)))
    buttons = _colouring_buttons(groups, len(fig.data), title)
    # The dropdown sits in the top margin, left of the plot area and below the title, so it
    # covers neither; equal axis scales keep a 2-D embedding's shape (no squashed panel).
    fig.update_layout(
        title={"text": f"{title} -- coloured by {groups[0][0]}", "y": 0.97, "yanchor": "top"},
        xaxis_title=axis_names[0],
        yaxis={"title": axis_names[1], "scaleanchor": "x", "scaleratio": 1},
        height=LATENT_HEIGHT,
        margin={"t": 110, "l": 60, "r": 20, "b": 50},
        updatemenus=[
            {
                "buttons": buttons,
                "x": 0.1,
                "y": 1.02,
                "xanchor": "left",
                "yanchor": "bottom",
                "showactive": True,
            }
        ],
        annotations=[
            {
                "text": "colour by:",
                "x": 0.0,
                "y": 1.045,
                "xref": "paper",
                "yref": "paper",
                "xanchor": "left",
                "yanchor": "bottom",
                "showarrow": False,
            }
        ],
    )
    return fig


def _colouring_buttons(groups: list[tuple[str, int, int]], n: int, title: str) -> list[dict]:
    """One dropdown button per colouring ``(name, first trace, end trace)``: shows its traces
    of the ``n`` and names it in the title."""
    buttons = []
    for name, lo, hi in groups:
        mask = [lo <= i < hi for i in range(n)]
        buttons.append(
            {
                "label": name,
                "method": "update",
                "args": [{"visible": mask}, {"title": f"{title} -- coloured by {name}"}],
            }
        )
    return buttons


def _float_colouring(coords, values, name: str, *, hover, visible: bool) -> go.Scattergl:
    """One trace of every point coloured by a float value, with a colour bar."""
    return go.Scattergl(
        x=coords[:, 0],
        y=coords[:, 1],
        mode="markers",
        name=name,
        text=hover,
        visible=visible,
        marker={
            "color": values,
            "colorscale": "Viridis",
            "showscale": True,
            "size": 6,
            "colorbar": {"title": name},
        },
    )


def _class_colouring(coords, values, name: str, *, hover, visible: bool) -> list[go.Scattergl]:
    """One trace per class of a categorical colouring, each in its own colour."""
    classes = np.unique(values.astype(str))
    # one colour per class: plotly's default cycle repeats after 10 (12 participants)
    colours = qualitative.D3 if len(classes) <= 10 else qualitative.Dark24
    traces = []
    for k, value in enumerate(classes):
        mask = values.astype(str) == value
        traces.append(
            go.Scattergl(
                x=coords[mask, 0],
                y=coords[mask, 1],
                mode="markers",
                name=f"{name}: {value}",
                visible=visible,
                text=None if hover is None else np.asarray(hover)[mask],
                marker={"size": 7, "color": colours[k % len(colours)]},
            )
        )
    return traces


def adjacency_figure(summary: list[dict], *, node_names=NODE_NAMES, title: str) -> go.Figure:
    """Heatmaps: per layer the mean |A| over frames (V x V) and mean |B| over joints (T x T).

    Parameters
    ----------
    summary : output of :func:`adjacency_summary`.
    node_names : sequence of str (V,)
    title : str

    Returns
    -------
    Figure with ``len(summary)`` rows and 2 columns of heatmaps.
    """
    rows = len(summary)
    fig = make_subplots(
        rows=rows,
        cols=2,
        subplot_titles=[
            text
            for s in summary
            for text in (
                f"layer {s['layer']}: spatial mean |A| (source -> target)",
                f"layer {s['layer']}: temporal mean |B| (input t -> output q)",
            )
        ],
        horizontal_spacing=0.17,
        vertical_spacing=0.06,
    )
    for r, s in enumerate(summary, start=1):
        fig.add_trace(
            go.Heatmap(
                z=s["spatial_mean_abs"],
                x=list(node_names),
                y=list(node_names),
                colorscale="Viridis",
            ),
            row=r,
            col=1,
        )
        fig.add_trace(go.Heatmap(z=s["temporal_mean_abs"], colorscale="Viridis"), row=r, col=2)
        fig.update_yaxes(autorange="reversed", row=r, col=1)
        fig.update_yaxes(autorange="reversed", title_text="t", row=r, col=2)
        fig.update_xaxes(title_text="q", row=r, col=2)
    # Each heatmap has its own scale (layers differ by orders of magnitude): one colour bar
    # beside each panel, as tall as the panel.
    for k, trace in enumerate(fig.data):
        axis = "" if k == 0 else str(k + 1)
        xd, yd = fig.layout[f"xaxis{axis}"].domain, fig.layout[f"yaxis{axis}"].domain
        trace.colorbar = {
            "x": xd[1] + 0.01,
            "xanchor": "left",
            "y": (yd[0] + yd[1]) / 2,
            "len": yd[1] - yd[0],
            "thickness": 12,
            "title": {"text": "|A|" if k % 2 == 0 else "|B|"},
        }
    fig.update_layout(title=title, height=320 * rows, width=900, margin={"r": 70})
    return fig
