"""Shared style of the plotly figures: colours, 3D figure size, scene axes and cube ranges.

Positions are ``(N, 3)`` metres in the frame the caller names (shown in the subtitle).
"""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go

from drinklib.conventions import N_REACH, N_SAMPLES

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


def xyz_kwargs(points) -> dict[str, np.ndarray]:
    """``x``, ``y``, ``z`` keyword arguments of a plotly 3D trace from (..., 3) points."""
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


def nested_widths(n: int, widest: float, thinnest: float) -> list[float]:
    """Line widths from wide (first path) to thin (last), so paths that coincide (a target and
    the tool point that tracks it) stay visible as nested lines."""
    return [widest] if n == 1 else list(np.linspace(widest, thinnest, n))
