"""The reconstructed arm as a 3D animation (notebook 01): chains moving over their hand paths,
Play / Pause buttons and a time slider."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import plotly.graph_objects as go

from drinklib.conventions import NODE_NAMES
from drinklib.viz.style import ARM_COLOUR, HEIGHT_3D, PALETTE, cube_ranges, layout_3d


def arm_animation_figure(
    motions: Mapping[str, np.ndarray],
    time_s,
    *,
    step: int = 5,
    frame: str = "body frame",
    title: str = "",
    ranges: np.ndarray | None = None,
) -> go.Figure:
    """Animated 3D view of one or more arm motions of the same trial (e.g. mocap vs IMU path).

    Each motion is drawn as its shoulder-elbow-wrist-hand chain (``NODE_NAMES`` order), moving
    through the frames, over its full hand path. Plotly frames with a Play / Pause button and a
    time slider; the axes are fixed so the view does not rescale while playing.

    Parameters
    ----------
    motions : mapping name -> ndarray (N, 4, 3)
        Joint positions, metres, all in ``frame`` and sampled at the same times.
    time_s : array_like, shape (N,)
        Seconds.
    step : int
        Every ``step``-th sample becomes an animation frame (the last sample is always one).
    frame : str
        Coordinate frame, shown on the axes.
    title : str
    ranges : ndarray (2, 3), optional
        Axis ranges; default :func:`drinklib.viz.style.cube_ranges` of all motions.

    Returns
    -------
    Figure with traces, in order: for each motion its hand path, then for each motion its chain
    at the first sample. ``frames`` (named by sample index) update only the chains; one
    ``updatemenus`` entry holds the Play and Pause buttons, ``sliders[0]`` one step per frame.
    """
    arrays = {name: np.asarray(j, dtype=float) for name, j in motions.items()}
    t = np.asarray(time_s, dtype=float)
    n = len(t)
    for name, j in arrays.items():
        if j.shape != (n, len(NODE_NAMES), 3):
            raise ValueError(
                f"motion {name!r} has shape {j.shape}; expected ({n}, {len(NODE_NAMES)}, 3)"
            )
    if ranges is None:
        ranges = cube_ranges(*arrays.values())
    samples = list(range(0, n, max(1, int(step))))
    if samples[-1] != n - 1:
        samples.append(n - 1)
    colours = {name: PALETTE[i % len(PALETTE)] for i, name in enumerate(arrays)}
    hand = len(NODE_NAMES) - 1
    fig = go.Figure()
    for name, j in arrays.items():
        fig.add_trace(
            go.Scatter3d(
                x=j[:, hand, 0],
                y=j[:, hand, 1],
                z=j[:, hand, 2],
                mode="lines",
                name=f"{name}: hand path",
                line={"color": colours[name], "width": 2},
            )
        )

    def chains(k):
        return [
            _chain(name, j, k, colours[name], single=len(arrays) == 1) for name, j in arrays.items()
        ]

    for trace in chains(samples[0]):
        fig.add_trace(trace)
    chain_idx = list(range(len(arrays), 2 * len(arrays)))
    fig.frames = [go.Frame(name=str(k), traces=chain_idx, data=chains(k)) for k in samples]
    ms = 1000.0 * float(np.median(np.diff(t))) * max(1, int(step)) if n > 1 else 100.0
    layout_3d(fig, title=title, frame=frame, ranges=ranges, height=HEIGHT_3D + 60)
    fig.update_layout(updatemenus=[_play_pause(ms)], sliders=[_time_slider(t, samples)])
    return fig


def _chain(name: str, j: np.ndarray, k: int, colour: str, *, single: bool) -> go.Scatter3d:
    """The shoulder-elbow-wrist-hand chain of one motion at sample ``k`` (grey when it is the
    only motion, else in its colour)."""
    return go.Scatter3d(
        x=j[k, :, 0],
        y=j[k, :, 1],
        z=j[k, :, 2],
        mode="lines+markers",
        name=f"{name}: arm",
        text=list(NODE_NAMES),
        hoverinfo="text+x+y+z",
        line={"color": ARM_COLOUR if single else colour, "width": 7},
        marker={"size": 4, "color": colour},
    )


def _play_pause(frame_ms: float) -> dict:
    """The ``updatemenus`` entry: Play (``frame_ms`` a frame) and Pause, bottom left."""
    play = {
        "args": [
            None,
            {
                "frame": {"duration": frame_ms, "redraw": True},
                "fromcurrent": True,
                "transition": {"duration": 0},
            },
        ],
        "label": "Play",
        "method": "animate",
    }
    pause = {
        "args": [[None], {"frame": {"duration": 0, "redraw": False}, "mode": "immediate"}],
        "label": "Pause",
        "method": "animate",
    }
    return {
        "type": "buttons",
        "buttons": [play, pause],
        "x": 0.05,
        "y": 0.05,
        "xanchor": "left",
        "yanchor": "bottom",
        "direction": "left",
    }


def _time_slider(t: np.ndarray, samples: list[int]) -> dict:
    """One slider step per animation frame, labelled with its time (s)."""
    # Step labels are hidden (hundreds would overprint); the current time is shown above the slider.
    return {
        "active": 0,
        "currentvalue": {"prefix": "t = ", "suffix": " s", "font": {"color": ARM_COLOUR}},
        "font": {"color": "rgba(0,0,0,0)"},
        "pad": {"t": 30},
        "steps": [
            {
                "label": f"{t[k]:.2f}",
                "method": "animate",
                "args": [[str(k)], {"frame": {"duration": 0, "redraw": True}, "mode": "immediate"}],
            }
            for k in samples
        ],
    }
