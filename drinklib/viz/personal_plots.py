"""The K-shot personalisation figure: error against the number of demonstrations."""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

PANELS = (
    ("reach", "drink from the reach (reach runs)", ("model", "knn template")),
    ("landmarks", "whole motion from landmarks", ("generator", "warped mean")),
)
COLOURS = {
    "naive": "#7f7f7f",
    "personalised": "#d62728",
    "shrunk naive": "#9467bd",
    "model": "#1f77b4",
    "knn template": "#2ca02c",
    "generator": "#1f77b4",
    "warped mean": "#2ca02c",
}


def _mean_se(per_participant: dict) -> tuple[float, float]:
    v = np.array(list(per_participant.values()), dtype=float)
    return float(v.mean()), float(v.std(ddof=1) / np.sqrt(len(v))) if len(v) > 1 else 0.0


def error_vs_k_figure(summary: dict) -> go.Figure:
    """MPJPE (mm, mean over held-out participants, +- 1 SE) against K, per task.

    ``summary``: the ``shots.json`` of :func:`drinklib.studies.shots.shots_study`.
    """
    label = "SYNTHETIC" if summary["synthetic"] else "real UE-ADL"
    fig = make_subplots(
        rows=1, cols=2, subplot_titles=[p[1] for p in PANELS], horizontal_spacing=0.1
    )
    for col, (task, _, blind) in enumerate(PANELS, start=1):
        block = summary["errors"][task]["by_k"]
        for method in blind + ("naive", "shrunk naive", "personalised"):
            ks = [int(k) for k, row in block.items() if method in row["per_participant"]]
            stats = [_mean_se(block[str(k)]["per_participant"][method]) for k in ks]
            if not ks:
                continue
            fig.add_trace(
                go.Scatter(
                    x=ks,
                    y=[s[0] for s in stats],
                    name=method,
                    legendgroup=method,
                    showlegend=col == 1,
                    mode="lines+markers",
                    line={"color": COLOURS[method], "dash": "dot" if method in blind else "solid"},
                    error_y={"type": "data", "array": [s[1] for s in stats], "visible": True},
                ),
                row=1,
                col=col,
            )
        oracle = summary["errors"][task]["oracle_mean"]
        fig.add_hline(
            y=oracle,
            line_dash="dash",
            line_color="black",
            row=1,
            col=col,
            annotation_text="oracle: all other trials",
            annotation_position="top right",
        )
        fig.update_xaxes(title_text="K demonstrations of the same arm", dtick=1, row=1, col=col)
        fig.update_yaxes(title_text="MPJPE, mm", rangemode="tozero", row=1, col=col)
    fig.update_layout(
        title=f"Personalisation on held-out participants ({label}; "
        f"{summary['participants']} people, {summary['folds']} folds x "
        f"{summary['seeds']} seeds, {summary['draws']} draws)",
        font={"size": 14},
        margin={"t": 90},
        legend={"orientation": "h", "y": -0.2},
    )
    return fig
