"""What the bottle view's three figures draw for an :class:`~drinklib.app.bottle_app.AppState`,
as plain arrays, and the in-place updater that sends only what changed.

Building a plotly figure (validation, the 3D layout) costs far more than the numbers in it, so
:mod:`drinklib.app.bottle_view` builds each ``FigureWidget`` once and afterwards hands
:class:`TraceUpdater` the new trace arrays: it compares them with what it sent last and assigns
only the traces (and the title, ranges, phase line) that differ, in one batched message. A
bottle drag therefore moves the human motion and the robot-side bottle marker, and leaves the
grid, the mouth and the axis ranges alone.

The trace order is that of :func:`drinklib.viz.plots.arm_figure`,
:func:`drinklib.viz.plots.robot_figure` and :func:`drinklib.viz.plots.speed_figure` (checked
against freshly built figures in ``tests/test_interactive.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from drinklib.app.bottle_app import POSE_FRAMES, AppState
from drinklib.conventions import N_DRINK, N_REACH, NODE_NAMES

HAND = len(NODE_NAMES) - 1  # the hand node, as plots.arm_figure draws it


@dataclass(frozen=True)
class FigureData:
    """One figure's drawn data: per trace a dict of ``x``, ``y``, ``z`` (arrays) and ``name``,
    the title, and optionally the 3D axis ranges (2, 3) m and the phase-line time (s)."""

    traces: list[dict]
    title: str
    ranges: np.ndarray | None = None
    phase_edge_s: float | None = None


def _xyz(points) -> dict:
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    return {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2]}


def human_title(app, state: AppState) -> str:
    """Short enough for a half-width figure; the full generator label is in the readouts."""
    data = " (SYNTHETIC data)" if app.run.record.synthetic else ""
    return f"Human space, {state.participant}: {app.run.name}{data}"


def human_data(app, state: AppState, grid: np.ndarray, ranges: np.ndarray) -> FigureData:
    """The human view: reach and drink hand paths, the poses, grid, bottle, mouth."""
    h = state.human
    motion = np.concatenate([h.reach, h.drink])
    traces = [_xyz(h.reach[:, HAND]), _xyz(h.drink[:, HAND])]
    traces += [_xyz(motion[k]) for k in POSE_FRAMES]
    traces += [_xyz(grid), _xyz(h.grasp_hand_xyz), _xyz(h.landmarks.mouth[0])]
    return FigureData(traces, human_title(app, state), ranges)


def robot_arrays(app, state: AppState) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """(links (N, 8, 3), tool path (N, 3), grasp (3,), title) of the robot view; a placeholder
    path at the base while not retargeted or when refused before any motion existed."""
    r = state.robot
    if r is None or r.retarget is None:
        n = N_REACH + N_DRINK
        grasp = app.scene.desk.to_host(state.bottle_desk_xy)
        title = (
            "Robot space: retargeting..."
            if r is None
            else "Robot space: REFUSED, no motion (see the safety verdict)"
        )
        return np.zeros((n, 8, 3)), np.zeros((n, 3)), grasp, title
    verdict = r.verdict.split(":")[0]
    return r.links, r.retarget.tool_xyz, r.bottle_grasp_xyz, f"Robot space (UR5e): {verdict}"


def robot_data(app, state: AppState) -> FigureData:
    """The robot view: tool path, the link chain per pose, grid, bottle, mouth."""
    links, tool, grasp, title = robot_arrays(app, state)
    traces = [_xyz(tool)] + [_xyz(links[k]) for k in POSE_FRAMES]
    traces += [_xyz(app.scene.desk.grid()), _xyz(grasp), _xyz(state.mouth_xyz)]
    return FigureData(traces, title)


def speed_curves(state: AppState) -> tuple[dict, str]:
    """Speed curves (name -> (t s, speed m/s)) and title (:func:`bottle_view.speed_figure`)."""
    h = state.human
    curves = {"human hand (body frame)": (h.time_s, h.hand_speed)}
    r = state.robot
    title = "Speed profile (reach | drink)"
    if r is not None and r.safe:
        curves["UR5e tool point"] = (r.retarget.trajectory.t, r.tool_speed)
    elif r is None:
        curves["UR5e tool point (retargeting...)"] = (h.time_s[:1], np.zeros(1))
    else:
        curves["UR5e tool point (refused: not drawn)"] = (h.time_s[:1], np.zeros(1))
        title += ": robot REFUSED, see the safety verdict"
    return curves, title


def speed_data(state: AppState) -> FigureData:
    curves, title = speed_curves(state)
    traces = [
        {"x": np.asarray(t, float), "y": np.asarray(v, float), "name": name}
        for name, (t, v) in curves.items()
    ]
    return FigureData(traces, title, phase_edge_s=float(state.human.time_s[N_REACH - 1]))


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is b
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and bool(np.array_equal(a, b))


@dataclass
class TraceUpdater:
    """Sends a :class:`FigureData` into a ``FigureWidget`` built from the same trace structure,
    assigning only what differs from what it sent (or built) last.

    Attributes
    ----------
    widget : plotly.graph_objects.FigureWidget
    sent : FigureData
        What the widget shows now.
    changes : int
        Trace properties and layout items assigned by the last :meth:`apply` (0: nothing sent).
    changed_traces : list of int
        Indices of the traces the last :meth:`apply` changed.
    """

    widget: object
    sent: FigureData
    changes: int = field(default=0)
    changed_traces: list = field(default_factory=list)

    def apply(self, new: FigureData) -> int:
        """Update the widget to ``new``; returns the number of items assigned."""
        if len(new.traces) != len(self.widget.data):
            raise ValueError(f"{len(new.traces)} traces for a figure of {len(self.widget.data)}")
        trace_changes = [
            (i, key, value)
            for i, (old, fresh) in enumerate(zip(self.sent.traces, new.traces))
            for key, value in fresh.items()
            if not _same(old.get(key), value)
        ]
        title = new.title != self.sent.title
        ranges = new.ranges is not None and not _same(self.sent.ranges, new.ranges)
        phase = new.phase_edge_s is not None and new.phase_edge_s != self.sent.phase_edge_s
        self.changes = len(trace_changes) + title + ranges + phase
        self.changed_traces = sorted({i for i, _, _ in trace_changes})
        if self.changes:
            with self.widget.batch_update():
                for i, key, value in trace_changes:
                    self.widget.data[i][key] = value
                if title:
                    self.widget.layout.title.text = new.title
                if ranges:
                    for k, axis in enumerate(("xaxis", "yaxis", "zaxis")):
                        self.widget.layout.scene[axis].range = new.ranges[:, k]
                if phase:
                    self.widget.layout.shapes[0].update(x0=new.phase_edge_s, x1=new.phase_edge_s)
        self.sent = new
        return self.changes
