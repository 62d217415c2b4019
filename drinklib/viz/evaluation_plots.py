"""Plots of an evaluation: generated vs true paths (static PNG and plotly 3D), training curves.

The numbers behind them come from :mod:`drinklib.learn.evaluate`; this module only draws.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import matplotlib
import numpy as np
import plotly.graph_objects as go
from matplotlib.colors import to_hex
from matplotlib.figure import Figure

from drinklib.conventions import DISCRIMINATOR_BAR, NODE_NAMES
from drinklib.fileio import atomic_write
from drinklib.prep.segmentation import mouth_frame
from drinklib.viz.style import layout_3d


def plot_trajectories(
    true: np.ndarray,
    preds: dict[str, np.ndarray],
    reach: np.ndarray,
    path,
    *,
    title: str,
    node: int = 3,
    max_trials: int = 3,
) -> Path:
    """Static PNG of generated vs true paths of one node (default: hand), 3D, a few trials.

    Parameters
    ----------
    true : ndarray (B, 120, V, 3), metres, body frame.
    preds : dict name -> ndarray (B, 120, V, 3).
    reach : ndarray (B, 30, V, 3), the observed input (drawn grey).
    path : str or Path
        Output PNG (written atomically).
    title : str
        Figure title (say "synthetic" for synthetic data).
    """
    n = min(max_trials, len(true))
    # A bare Figure (no pyplot): no global backend switch, nothing left open in a notebook.
    fig = Figure(figsize=(5 * n, 5))
    # the default cycle without its grey (#7f7f7f): grey and black are the reach and the truth
    colours = [
        c
        for c in map(to_hex, matplotlib.rcParams["axes.prop_cycle"].by_key()["color"])
        if c != "#7f7f7f"
    ] + ["#393b79", "#637939", "#843c39"]
    for i in range(n):
        ax = fig.add_subplot(1, n, i + 1, projection="3d")
        ax.plot(*reach[i, :, node].T, color="0.6", label="observed reach")
        ax.plot(*true[i, :, node].T, color="k", lw=2, label="true drink")
        for k, (name, p) in enumerate(preds.items()):
            ax.plot(*p[i, :, node].T, color=colours[k % len(colours)], label=name)
        ax.set_xlabel("x forward (m)")
        ax.set_ylabel("y left (m)")
        ax.set_zlabel("z up (m)")
        ax.set_title(f"trial {i + 1}, {NODE_NAMES[node]}")
        if i == 0:  # one legend, right of the panels (not over the first one)
            fig.legend(
                *ax.get_legend_handles_labels(),
                fontsize=8,
                loc="center left",
                bbox_to_anchor=(0.98, 0.5),
            )
    fig.suptitle(title)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    path = Path(path)
    with atomic_write(path, "wb") as f:
        f.write(buf.getvalue())
    return path


def loss_figure(run_dirs: dict):
    """Plotly figure of training / validation MPJPE (mm) per epoch from each run's ``log.csv``.

    Parameters
    ----------
    run_dirs : dict label -> run directory
    """
    fig = go.Figure()
    for label, run_dir in run_dirs.items():
        with open(Path(run_dir) / "log.csv", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        epoch = [int(r["epoch"]) for r in rows]
        for col, dash in (("train_loss_mm", "solid"), ("val_loss_mm", "dot")):
            fig.add_scatter(
                x=epoch,
                y=[float(r[col]) for r in rows],
                mode="lines",
                line={"dash": dash},
                name=f"{label} {col.split('_')[0]}",
            )
    fig.update_layout(
        xaxis_title="epoch",
        yaxis_title="MPJPE (mm)",
        yaxis_type="log",
        title="training curves (validation = held-out training participants)",
    )
    return fig


def trajectory_figure(
    true: np.ndarray, preds: dict, reach: np.ndarray, *, title: str, node: int = 3
):
    """Plotly 3D figure of one trial: observed reach, true drink and each method's drink.

    Parameters
    ----------
    true : ndarray (120, V, 3), metres, body frame.
    preds : dict name -> ndarray (120, V, 3).
    reach : ndarray (30, V, 3).
    title : str
        Say "synthetic" for synthetic data.
    node : int
        Node drawn (3 = hand); the true arm is drawn at its mouth event
        (:func:`drinklib.prep.segmentation.mouth_frame`).
    """
    fig = go.Figure()

    def line(p, name, **kw):
        fig.add_scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines", name=name, **kw)

    line(reach[:, node], "observed reach", line={"color": "grey", "width": 4})
    line(true[:, node], "true drink", line={"color": "black", "width": 6})
    for name, p in preds.items():
        line(p[:, node], name, line={"width": 3})
    top = int(mouth_frame(true[:, node]))
    line(
        true[top], "true arm at the mouth event", line={"color": "black", "width": 2, "dash": "dot"}
    )
    # One size for every 3D view in the notebooks (height, margins, axis titles, camera).
    return layout_3d(fig, title=title, frame="body frame (x forward, y left, z up)")


OTHER_COLOURS = (
    "#2ca02c",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
    "#ff7f0e",
    "#393b79",
    "#637939",
)
"""Colours of the other methods in :func:`tradeoff_figure` (none is a curve's colour)."""


def _merged_labels(x, y, weights, *, dx: float = 0.6, dy: float = 0.015) -> list[str]:
    """Text labels of a texture curve: a point within ``dx`` mm and ``dy`` of the last labelled
    one adds its weight to that label and gets none of its own."""
    labels, last = [], None
    for xi, yi, w in zip(x, y, weights):
        if last is not None and abs(xi - x[last]) < dx and abs(yi - y[last]) < dy:
            labels[last] += f", {w:g}"
            labels.append("")
        else:
            labels.append(f"{w:g}")
            last = len(labels) - 1
    return labels


def tradeoff_figure(result: dict, *, bar: float = DISCRIMINATOR_BAR) -> go.Figure:
    """Accuracy against naturalness: MPJPE (x) and discriminator balanced accuracy (y).

    Parameters
    ----------
    result : dict, a ``crossval.json`` (:func:`drinklib.studies.crossval.crossval`): the model's
        ``texture_tradeoff`` rows are drawn as a line labelled with their texture weight, the
        k-NN template's (``template_texture_tradeoff``) as a dotted one, every other method
        with a discriminator as one point, the model itself as a star.
    bar : the discriminator bar drawn dashed (0.5 = indistinguishable from human).

    Returns
    -------
    plotly Figure; lower-left is better on both axes.
    """
    fig = go.Figure()
    xs = _add_texture_curves(fig, result)
    xs += _add_other_methods(fig, result["baselines"].values())
    model = result["model"]
    xs.append(model["mpjpe_mm"])
    fig.add_trace(
        go.Scatter(
            x=[model["mpjpe_mm"]],
            y=[model["discriminator_balanced_accuracy"]],
            mode="markers",
            marker={"symbol": "star", "size": 16, "color": "#1f77b4"},
            name="model (reported)",
        )
    )
    fig.add_hline(
        y=bar,
        line_dash="dash",
        annotation_text=f"discriminator bar {bar:g}",
        annotation_position="bottom right",
    )
    label = "SYNTHETIC data: " if result["data"]["synthetic"] else "real UE-ADL: "
    span = max(xs) - min(xs) if xs else 1.0
    fig.update_layout(
        title=f"{label}accuracy against naturalness on held-out participants",
        xaxis={
            "title": "MPJPE on unseen participants, mm",
            "range": [min(xs, default=0) - 0.06 * span, max(xs, default=1) + 0.06 * span],
        },
        yaxis_title="human-vs-method discriminator, balanced accuracy",
        yaxis_range=[0.3, 1.05],
        height=650,
        margin={"l": 70, "r": 20, "t": 70, "b": 60},
    )
    return fig


TEXTURE_CURVES = (
    ("texture_tradeoff", "model weights, texture weight", "middle right", None, "#1f77b4"),
    (
        "template_texture_tradeoff",
        "k-NN template, texture weight (no learning)",
        "top right",
        "dot",
        "#d62728",
    ),
)
"""The curves of :func:`tradeoff_figure`: result key, name, label position, dash, colour."""
OTHER_SYMBOLS = (
    "circle",
    "square",
    "diamond",
    "triangle-up",
    "triangle-down",
    "cross",
    "x",
    "pentagon",
    "hexagon",
    "star-triangle-up",
)
"""Marker symbols of the other methods in :func:`tradeoff_figure`."""


def _add_texture_curves(fig: go.Figure, result: dict) -> list[float]:
    """The model's and the k-NN template's texture-weight curves; returns their MPJPEs (mm)."""
    # Weights whose points (nearly) coincide share one label ("0, 0.2"); the other methods are
    # named in the legend, not beside their points, so no label overlaps another.
    xs = []
    for key, name, where, dash, colour in TEXTURE_CURVES:
        if result.get(key):
            rows = result[key]["rows"]
            x = [r["mpjpe_mm"] for r in rows]
            y = [r["discriminator_balanced_accuracy"] for r in rows]
            xs += x
            fig.add_trace(
                go.Scatter(
                    x=x,
                    y=y,
                    mode="lines+markers+text",
                    text=_merged_labels(x, y, [r["texture"] for r in rows]),
                    textposition=where,
                    line={"dash": dash, "color": colour},
                    marker={"color": colour},
                    name=name,
                )
            )
    return xs


def _add_other_methods(fig: go.Figure, baselines) -> list[float]:
    """One point per other method with a discriminator, by MPJPE; returns their MPJPEs (mm)."""
    others = sorted(
        (e for e in baselines if e.get("discriminator_balanced_accuracy") is not None),
        key=lambda e: e["mpjpe_mm"],
    )
    for k, e in enumerate(others):
        fig.add_trace(
            go.Scatter(
                x=[e["mpjpe_mm"]],
                y=[e["discriminator_balanced_accuracy"]],
                mode="markers",
                name=e["name"],
                marker={
                    "size": 10,
                    "symbol": OTHER_SYMBOLS[k % len(OTHER_SYMBOLS)],
                    "color": OTHER_COLOURS[k % len(OTHER_COLOURS)],
                },
            )
        )
    return [e["mpjpe_mm"] for e in others]
