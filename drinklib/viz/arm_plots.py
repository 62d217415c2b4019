"""Plotly figure builders for the preprocessing views (notebook 01).

IMU Euler angles through the cleaning steps, the reconstructed arm as an animation, the phase
split of a hand speed profile with its 30 + 120 + 30 sample mapping, real-vs-synthetic hand paths
and speed profiles, the calibration ranges of
:func:`drinklib.analysis.reference_ranges.human_reference_ranges`, and the batch-preprocessing
report; the animation lives in :mod:`drinklib.viz.animation` (re-exported here). The general
3D / speed / table builders live in :mod:`drinklib.viz.plots` and are reused here (e.g.
per-joint error curves are :func:`drinklib.viz.plots.speed_figure` with
``y_title="error (mm)"``).

Builders take plain arrays and return a new ``plotly.graph_objects.Figure`` whose trace order
each docstring states. Positions are metres in the frame named by ``frame``, times seconds,
speeds m/s, Euler angles degrees (the MetaMotion file format's unit). Anything synthetic must
say so in ``title`` (the callers pass it).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from drinklib.conventions import EVENT_NAMES, N_DRINK, N_REACH, N_RETURN
from drinklib.errors import DataError
from drinklib.prep.segmentation import HAND, Events, detect_events, hand_speed, time_normalise
from drinklib.viz.animation import arm_animation_figure
from drinklib.viz.charts import table_figure
from drinklib.viz.style import ARM_COLOUR, HEIGHT_3D, PALETTE, cube_ranges, scene_layout

__all__ = [
    "EULER_NAMES",
    "JUMP_DEG",
    "PHASE_COLOURS",
    "arm_animation_figure",
    "euler_figure",
    "euler_jumps",
    "hand_paths_figure",
    "moving_part",
    "normalised_source_indices",
    "phase_split_figure",
    "reference_ranges_figure",
    "report_figure",
    "speed_profiles_figure",
]

EULER_NAMES = ("pitch", "roll", "heading")
"""Column order of MetaMotion Euler arrays ``[pitch, roll, heading]`` (deg)."""

JUMP_DEG = 90.0
"""A change of an Euler angle by more than this between two samples (10 ms at 100 Hz) is no arm
motion: it is a wrap (heading 360 -> 0, pitch +-180) or a gimbal-lock branch flip."""

PHASE_COLOURS = {"reach": PALETTE[0], "drink": PALETTE[1], "return": PALETTE[2]}


def euler_jumps(euler_deg, threshold_deg: float = JUMP_DEG) -> np.ndarray:
    """Samples where an Euler angle jumps (wrap or branch flip), per angle.

    Parameters
    ----------
    euler_deg : array_like, shape (N, 3)
        ``[pitch, roll, heading]`` deg.
    threshold_deg : float
        Smallest sample-to-sample change counted as a jump, deg.

    Returns
    -------
    ndarray of bool, shape (N, 3)
        True at the sample *after* each jump.
    """
    e = np.asarray(euler_deg, dtype=float).reshape(-1, 3)
    out = np.zeros(e.shape, dtype=bool)
    out[1:] = np.abs(np.diff(e, axis=0)) > threshold_deg
    return out


def euler_figure(
    stages: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]],
    *,
    title: str = "",
    threshold_deg: float = JUMP_DEG,
) -> go.Figure:
    """Euler angles of each sensor through the cleaning stages, one panel per sensor and angle.

    Parameters
    ----------
    stages : mapping stage name -> mapping sensor -> (t (N,), euler (N, 3))
        E.g. ``{"raw (as logged)": ..., "unwrapped": ..., "unwrapped + low-pass": ...}``; time in
        seconds, ``[pitch, roll, heading]`` in degrees. Every stage must hold the sensors of the
        first stage; each stage may have its own time base.
    title : str
    threshold_deg : float
        Jumps (see :func:`euler_jumps`) of the *first* stage are marked with crosses.

    Returns
    -------
    Figure, ``len(sensors)`` rows x 3 columns (pitch, roll, heading). Traces, in order: for each
    sensor row, for each angle column, one line per stage, then one marker trace of the first
    stage's jumps (named ``"jump (|Δ| > 90°)"``, possibly empty).
    """
    names = list(stages)
    sensors = list(stages[names[0]])
    fig = make_subplots(
        rows=len(sensors),
        cols=3,
        shared_xaxes=True,
        vertical_spacing=0.06,
        horizontal_spacing=0.06,
        subplot_titles=[f"{s} {a}" for s in sensors for a in EULER_NAMES],
    )
    jump_name = f"jump (|Δ| > {threshold_deg:g}°)"
    widths = [1.0] + [2.0] * (len(names) - 1)
    for r, sensor in enumerate(sensors, start=1):
        first_t, first_e = (np.asarray(x, dtype=float) for x in stages[names[0]][sensor])
        jumps = euler_jumps(first_e, threshold_deg)
        for c in range(3):
            for i, stage in enumerate(names):
                t, e = (np.asarray(x, dtype=float) for x in stages[stage][sensor])
                fig.add_trace(
                    go.Scatter(
                        x=t,
                        y=e[:, c],
                        mode="lines",
                        name=stage,
                        legendgroup=stage,
                        showlegend=(r == 1 and c == 0),
                        line={
                            "color": PALETTE[i % len(PALETTE)],
                            "width": widths[i],
                            "dash": "solid" if i != 1 else "dash",
                        },
                    ),
                    row=r,
                    col=c + 1,
                )
            k = np.flatnonzero(jumps[:, c])
            fig.add_trace(
                go.Scatter(
                    x=first_t[k],
                    y=first_e[k, c],
                    mode="markers",
                    name=jump_name,
                    legendgroup="jump",
                    showlegend=(r == 1 and c == 0),
                    marker={"symbol": "x", "size": 8, "color": "black"},
                ),
                row=r,
                col=c + 1,
            )
        fig.update_yaxes(title_text="deg", row=r, col=1)
    for c in range(1, 4):
        fig.update_xaxes(title_text="time (s)", row=len(sensors), col=c)
    fig.update_layout(
        title=title, height=260 * len(sensors) + 80, margin={"l": 50, "r": 10, "t": 80, "b": 40}
    )
    return fig


def normalised_source_indices(events: Events) -> dict[str, np.ndarray]:
    """Fractional source-sample index of every time-normalised sample, per phase.

    Obtained by running :func:`drinklib.prep.segmentation.time_normalise` on the sample-index ramp
    itself, so the mapping shown is exactly the one the dataset uses.

    Parameters
    ----------
    events : Events
        Sample indices at the source rate.

    Returns
    -------
    dict
        ``reach`` (30,), ``drink`` (120,), ``return`` (30,): fractional source-sample indices.
    """
    ramp = np.arange(events.offset + 1, dtype=float)
    main, back = time_normalise(np.repeat(ramp[:, None, None], 3, axis=2), events)
    idx = main[:, 0, 0]
    return {
        "reach": idx[:N_REACH],
        "drink": idx[N_REACH : N_REACH + N_DRINK],
        "return": back[:N_RETURN, 0, 0],
    }


def phase_split_figure(time_s, speed, events: Events, *, title: str = "") -> go.Figure:
    """Hand speed profile with the five events and the 30 + 120 + 30 time normalisation.

    Parameters
    ----------
    time_s : array_like, shape (N,)
        Seconds, uniform.
    speed : array_like, shape (N,)
        Hand speed, m/s (e.g. :func:`drinklib.prep.segmentation.hand_speed`).
    events : Events
        Sample indices into ``speed``.
    title : str

    Returns
    -------
    Figure with two rows. Top: speed against time, phases shaded, one dotted line and one
    annotation per event (``EVENT_NAMES``) at its time, and the normalised samples as dots on the
    curve. Bottom: the speed at the normalised samples against the normalised sample index
    (0..29 reach, 30..149 drink, 150..179 return). Traces, in order: speed; reach, drink, return
    dots (top); reach, drink, return (bottom). Annotations: the two subplot titles, the five
    events, then ``"<n> reach"``, ``"<n> drink"``, ``"<n> return"`` sample counts.
    """
    t = np.asarray(time_s, dtype=float)
    v = np.asarray(speed, dtype=float)
    idx = normalised_source_indices(events)
    fig = make_subplots(
        rows=2,
        cols=1,
        vertical_spacing=0.14,
        subplot_titles=(
            "hand speed at the source rate: events and the normalised samples",
            f"time-normalised: {N_REACH} reach + {N_DRINK} drink (+ {N_RETURN} return) samples",
        ),
    )
    fig.add_trace(
        go.Scatter(x=t, y=v, mode="lines", name="hand speed", line={"color": ARM_COLOUR}),
        row=1,
        col=1,
    )
    _add_normalised_samples(fig, t, v, idx)
    _add_event_marks(fig, t, v, events)
    _add_sample_counts(fig, v, idx)
    fig.update_xaxes(title_text="time (s)", row=1, col=1)
    fig.update_xaxes(title_text="normalised sample", row=2, col=1)
    fig.update_yaxes(title_text="speed (m/s)", rangemode="tozero")
    fig.update_layout(title=title, height=650, margin={"l": 50, "r": 10, "t": 80, "b": 40})
    return fig


def _add_normalised_samples(fig: go.Figure, t, v, idx: dict[str, np.ndarray]) -> None:
    """Per phase: its normalised samples as dots on the speed curve (top), then the speed at them
    against the normalised sample index (bottom)."""
    samples = np.arange(len(v), dtype=float)
    for phase, s in idx.items():
        fig.add_trace(
            go.Scatter(
                x=np.interp(s, samples, t),
                y=np.interp(s, samples, v),
                mode="markers",
                name=f"{phase}: {len(s)} samples",
                legendgroup=phase,
                marker={"size": 4, "color": PHASE_COLOURS[phase]},
            ),
            row=1,
            col=1,
        )
    start = 0
    for phase, s in idx.items():
        k = np.arange(start, start + len(s))
        fig.add_trace(
            go.Scatter(
                x=k,
                y=np.interp(s, samples, v),
                mode="lines+markers",
                name=phase,
                legendgroup=phase,
                showlegend=False,
                line={"color": PHASE_COLOURS[phase]},
                marker={"size": 3},
            ),
            row=2,
            col=1,
        )
        start += len(s)


def _add_event_marks(fig: go.Figure, t, v, events: Events) -> None:
    """The phases shaded and each event as a dotted line with its name and time (top)."""
    e = events.as_array()
    for colour, a, b in zip(PHASE_COLOURS.values(), (e[0], e[1], e[3]), (e[1], e[3], e[4])):
        fig.add_vrect(x0=t[a], x1=t[b], fillcolor=colour, opacity=0.08, line_width=0, row=1, col=1)
    for name, k in zip(EVENT_NAMES, e):
        fig.add_vline(x=float(t[k]), line_dash="dot", line_color="grey", row=1, col=1)
        fig.add_annotation(
            x=float(t[k]),
            y=float(v.max()),
            text=f"{name}<br>{t[k]:.2f} s",
            showarrow=False,
            yanchor="bottom",
            font={"size": 10},
            bgcolor="rgba(255,255,255,0.8)",
            row=1,
            col=1,
        )


def _add_sample_counts(fig: go.Figure, v, idx: dict[str, np.ndarray]) -> None:
    """Each phase's sample count above its stretch and dotted lines between them (bottom)."""
    start = 0
    for phase, s in idx.items():
        fig.add_annotation(
            x=start + (len(s) - 1) / 2,
            y=float(v.max()),
            text=f"{len(s)} {phase}",
            showarrow=False,
            yanchor="bottom",
            font={"color": PHASE_COLOURS[phase]},
            row=2,
            col=1,
        )
        if start:
            fig.add_vline(x=start - 0.5, line_dash="dot", line_color="grey", row=2, col=1)
        start += len(s)


def moving_part(joints, rate_hz: float) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]] | None:
    """The hand path and speed of a trial from movement onset to offset, for
    :func:`hand_paths_figure` / :func:`speed_profiles_figure`.

    Parameters
    ----------
    joints : ndarray (N, 4, 3)
        Joint positions, metres, body frame, ``NODE_NAMES`` order.
    rate_hz : float

    Returns
    -------
    (hand path (M, 3) m, (t (M,) s from onset, speed (M,) m/s)), or None where
    :func:`drinklib.prep.segmentation.detect_events` finds no drinking events.
    """
    try:
        events = detect_events(joints, rate_hz)
    except DataError:
        return None
    _, speed = hand_speed(joints, rate_hz)
    part = slice(events.onset, events.offset + 1)
    return np.asarray(joints)[part, HAND], (
        np.arange(part.stop - part.start) / rate_hz,
        speed[part],
    )


def hand_paths_figure(
    groups: Mapping[str, Mapping[str, np.ndarray]], *, frame: str = "body frame", title: str = ""
) -> go.Figure:
    """Hand paths side by side, one 3D scene per group, all on the same axis ranges.

    Parameters
    ----------
    groups : mapping group name -> mapping path name -> ndarray (N_i, 3)
        E.g. ``{"real (UE-ADL)": {...}, "SYNTHETIC": {...}}``; metres, all in ``frame``.
    frame, title : str

    Returns
    -------
    Figure with one scene per group (``scene``, ``scene2``, ...). Traces, in order: every path of
    the first group, then of the second, ...; each named ``"<group>: <path name>"``.
    """
    names = list(groups)
    fig = make_subplots(
        rows=1,
        cols=len(names),
        specs=[[{"type": "scene"}] * len(names)],
        subplot_titles=names,
        horizontal_spacing=0.02,
    )
    ranges = cube_ranges(*[p for g in groups.values() for p in g.values()])
    for c, group in enumerate(names, start=1):
        for i, (label, path) in enumerate(groups[group].items()):
            p = np.asarray(path, dtype=float)
            fig.add_trace(
                go.Scatter3d(
                    x=p[:, 0],
                    y=p[:, 1],
                    z=p[:, 2],
                    mode="lines",
                    name=f"{group}: {label}",
                    legendgroup=group,
                    showlegend=(i == 0),
                    line={"color": PALETTE[(c - 1) % len(PALETTE)], "width": 3},
                ),
                row=1,
                col=c,
            )
        fig.update_layout({f"scene{c if c > 1 else ''}": scene_layout(frame, ranges)})
    fig.update_layout(
        title={"text": title, "subtitle": {"text": f"{frame}, metres"}},
        height=HEIGHT_3D,
        margin={"l": 30, "r": 0, "t": 110, "b": 0},
    )
    return fig


def speed_profiles_figure(
    groups: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]],
    *,
    title: str = "",
    x_title: str = "time from onset (s)",
) -> go.Figure:
    """Speed profiles side by side, one panel per group, shared y axis.

    Parameters
    ----------
    groups : mapping group name -> mapping curve name -> (t (N,), speed (N,))
        Seconds and m/s.
    title, x_title : str

    Returns
    -------
    Figure, one column per group; traces in group order, each named ``"<group>: <curve name>"``.
    """
    names = list(groups)
    fig = make_subplots(
        rows=1, cols=len(names), shared_yaxes=True, subplot_titles=names, horizontal_spacing=0.04
    )
    for c, group in enumerate(names, start=1):
        for i, (label, (t, v)) in enumerate(groups[group].items()):
            fig.add_trace(
                go.Scatter(
                    x=np.asarray(t, float),
                    y=np.asarray(v, float),
                    mode="lines",
                    name=f"{group}: {label}",
                    legendgroup=group,
                    showlegend=(i == 0),
                    opacity=0.7,
                    line={"color": PALETTE[(c - 1) % len(PALETTE)], "width": 1},
                ),
                row=1,
                col=c,
            )
        fig.update_xaxes(title_text=x_title, row=1, col=c)
    fig.update_yaxes(title_text="hand speed (m/s)", row=1, col=1)
    fig.update_layout(title=title, height=380, margin={"l": 50, "r": 10, "t": 70, "b": 40})
    return fig


def reference_ranges_figure(
    ranges: Mapping[str, Mapping[str, Sequence[float]]],
    metrics: Mapping[str, str],
    *,
    title: str = "",
    cols: int = 4,
) -> go.Figure:
    """5-50-95 % ranges of kinematic measures per group (output of ``human_reference_ranges``).

    Parameters
    ----------
    ranges : mapping group name -> mapping metric key -> (p5, p50, p95)
        E.g. ``{"real (UE-ADL)": human_reference_ranges(real), "SYNTHETIC": ...}``.
    metrics : mapping metric key -> axis label
        Which metrics to show, in order, with their label (unit included).
    title : str
    cols : int
        Panels per row.

    Returns
    -------
    Figure, one panel per metric. Traces, in order: for each metric, for each group, one marker
    at p50 with an asymmetric horizontal error bar to p5 and p95 (``error_x.arrayminus`` /
    ``error_x.array``), named after the group.
    """
    keys = list(metrics)
    names = list(ranges)
    rows = -(-len(keys) // cols)
    fig = make_subplots(
        rows=rows,
        cols=cols,
        subplot_titles=[metrics[k] for k in keys],
        vertical_spacing=0.25 / max(rows, 1) + 0.08,
        horizontal_spacing=0.08,
    )
    for m, key in enumerate(keys):
        r, c = m // cols + 1, m % cols + 1
        for g, group in enumerate(names):
            p5, p50, p95 = (float(x) for x in ranges[group][key])
            fig.add_trace(
                go.Scatter(
                    x=[p50],
                    y=[group],
                    mode="markers",
                    name=group,
                    legendgroup=group,
                    showlegend=(m == 0),
                    marker={"size": 9, "color": PALETTE[g % len(PALETTE)]},
                    error_x={
                        "type": "data",
                        "symmetric": False,
                        "array": [p95 - p50],
                        "arrayminus": [p50 - p5],
                        "thickness": 3,
                    },
                    hovertemplate=f"{group}<br>p5 {p5:.3g}<br>p50 {p50:.3g}<br>p95 {p95:.3g}"
                    "<extra></extra>",
                ),
                row=r,
                col=c,
            )
        fig.update_yaxes(showticklabels=(c == 1), row=r, col=c)
    fig.update_layout(
        title=title, height=170 * rows + 100, margin={"l": 10, "r": 10, "t": 80, "b": 30}
    )
    return fig


def report_figure(report: Mapping, *, title: str = "", relative_to=None) -> go.Figure:
    """The batch-preprocessing report (:func:`drinklib.prep.pipeline.preprocess_directory`) as a
    table.

    Parameters
    ----------
    report : mapping
        With ``accepted`` (list of paths) and ``rejected`` (list of ``{"file", "error"}``).
    title : str
    relative_to : path, optional
        Paths (in the recording column and inside error texts) are shown relative to this
        directory where they lie under it.

    Returns
    -------
    Figure with one ``go.Table``: columns ``status``, ``recording``, ``detail``; accepted rows
    first (detail ``"ok"``), then one row per rejected recording with its error text.
    """

    def show(p):
        p = Path(p)
        if relative_to is not None:
            try:
                return str(p.relative_to(relative_to))
            except ValueError:
                pass
        return str(p)

    rows = [("accepted", show(p), "ok") for p in report["accepted"]]
    prefix = f"{Path(relative_to)}/" if relative_to is not None else None
    rows += [
        ("REJECTED", show(r["file"]), r["error"].replace(prefix, "") if prefix else r["error"])
        for r in report["rejected"]
    ]
    fig = table_figure(("status", "recording", "detail"), rows, title=title)
    fig.data[0].columnwidth = [1, 2, 7]
    return fig
