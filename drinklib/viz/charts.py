"""2D charts: speed profiles, a robot joint trajectory with its limits, per-group spreads with
their 95 % interval, p-values as text, tables as figures."""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots
from scipy import stats

from drinklib.viz.style import PALETTE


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
    half = np.array([_t_half_width(list(values[m].values())) for m in methods])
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


def _t_half_width(v: list[float]) -> float:
    """Half-width of the 95 % t-interval of the mean of ``v`` (0 for a single value)."""
    if len(v) <= 1:
        return 0.0
    return stats.t.ppf(0.975, len(v) - 1) * np.std(v, ddof=1) / np.sqrt(len(v))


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
