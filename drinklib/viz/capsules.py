"""Capsules (a segment swept by a sphere) as plotly meshes: the robot's volumes and the user's body.

Geometry only (arrays in, traces out), so any frame works; drinklib's robot code passes the
capsules of :mod:`drinklib.robot.volumes` and :mod:`drinklib.robot.body` in the robot base frame.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import plotly.graph_objects as go


def capsule_mesh(a, b, r: float, n: int = 14) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and triangles (F, 3) of the capsule ``a -> b`` (m) of radius ``r`` (m).

    A UV sphere of radius ``r`` whose half on ``b``'s side is moved to ``b`` and the other half to
    ``a``: the band across the equator becomes the cylinder wall.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    axis = b - a
    length = float(np.linalg.norm(axis))
    u = axis / length if length > 1e-12 else np.array([0.0, 0.0, 1.0])
    e1 = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    rings = 2 * (n // 2)
    theta = np.linspace(0.0, np.pi, rings + 1)  # from the b pole to the a pole
    phi = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    T, P = np.meshgrid(theta, phi, indexing="ij")
    local = np.cos(T)[..., None] * u + np.sin(T)[..., None] * (
        np.cos(P)[..., None] * e1 + np.sin(P)[..., None] * e2
    )
    centre = np.where((np.arange(rings + 1) <= rings // 2)[:, None, None], b, a)
    verts = (centre + r * local).reshape(-1, 3)
    faces = []
    for i in range(rings):
        for j in range(n):
            p, q = i * n + j, i * n + (j + 1) % n
            faces += [(p, q, p + n), (q, q + n, p + n)]
    return verts, np.array(faces)


def capsule_traces(
    a: np.ndarray,
    b: np.ndarray,
    r: np.ndarray,
    names: Sequence[str],
    *,
    color: str,
    opacity: float = 0.35,
    group: str = "",
) -> list[go.Mesh3d]:
    """One ``Mesh3d`` per capsule: end points ``a``, ``b`` (K, 3) m, radii ``r`` (K,) m; the
    traces share the legend entry ``group`` (shown once) and hover their name."""
    traces = []
    for k, name in enumerate(names):
        v, f = capsule_mesh(a[k], b[k], float(r[k]))
        traces.append(
            go.Mesh3d(
                x=v[:, 0],
                y=v[:, 1],
                z=v[:, 2],
                i=f[:, 0],
                j=f[:, 1],
                k=f[:, 2],
                color=color,
                opacity=opacity,
                name=group or name,
                hovertext=name,
                hoverinfo="text",
                legendgroup=group or name,
                showlegend=bool(group) and k == 0 or not group,
                flatshading=True,
            )
        )
    return traces


def capsules_figure(
    groups: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, Sequence[str], str]],
    *,
    paths: dict[str, np.ndarray] | None = None,
    title: str = "",
    frame: str = "robot base frame",
) -> go.Figure:
    """3D view of capsule groups: name -> (a (K, 3) m, b (K, 3) m, r (K,) m, part names, colour),
    with optional paths name -> (N, 3) m, in ``frame``."""
    from drinklib.viz.style import PALETTE, cube_ranges, layout_3d

    fig = go.Figure()
    for group, (a, b, r, names, color) in groups.items():
        for trace in capsule_traces(a, b, r, names, color=color, group=group):
            fig.add_trace(trace)
    for i, (name, p) in enumerate((paths or {}).items()):
        p = np.asarray(p, dtype=float)
        fig.add_trace(
            go.Scatter3d(
                x=p[:, 0],
                y=p[:, 1],
                z=p[:, 2],
                mode="lines",
                name=name,
                line={"color": PALETTE[(i + 1) % len(PALETTE)], "width": 5},
            )
        )
    pad = max(float(np.max([g[2].max() for g in groups.values()])), 0.05)
    ranges = cube_ranges(*[np.concatenate([g[0], g[1]]) for g in groups.values()], margin=pad)
    return layout_3d(fig, title=title, frame=frame, ranges=ranges)


def clearance_figure(
    t: np.ndarray, clearances: dict[str, np.ndarray], *, limit: float, title: str = ""
) -> go.Figure:
    """Clearance over time: name -> (M,) m at times ``t`` (M,) s, with the limit dashed."""
    fig = go.Figure()
    for name, d in clearances.items():
        d = np.where(np.isfinite(d), d, np.nan)
        fig.add_trace(go.Scatter(x=t, y=100 * d, mode="lines", name=name))
    fig.add_hline(
        y=100 * limit,
        line_dash="dash",
        line_color="grey",
        annotation_text=f"limit {100 * limit:.0f} cm",
    )
    fig.update_layout(
        title=title,
        xaxis_title="t (s)",
        yaxis_title="clearance to the user (cm)",
        height=420,
        template="plotly_white",
    )
    return fig
