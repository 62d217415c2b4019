"""The bottle app's browser side: plotly figures of an :class:`~drinklib.app.bottle_app.AppState`
and the ipywidgets view (sliders, three ``FigureWidget``s, readouts, export button).

The robot side is recomputed in a timer thread ``ROBOT_DEBOUNCE_S`` after the last slider
change (a timer, not the kernel's event loop: ipykernel may handle widget messages on another
thread than the loop, whose timers then do not fire until something else wakes it).
"""

from __future__ import annotations

import threading
from html import escape
from pathlib import Path

import ipywidgets as w
import numpy as np
import plotly.graph_objects as go

from drinklib.app.bottle_app import (
    DESK_X_RANGE_M,
    DESK_Y_RANGE_M,
    PERSON_BLIND,
    POSE_FRAMES,
    AppState,
    BottleApp,
    scene_landmarks,
)
from drinklib.conventions import N_DRINK, N_REACH
from drinklib.errors import SafetyError
from drinklib.learn.landmark_train import POPULATION
from drinklib.viz import plots

ROBOT_DEBOUNCE_S = 0.4


def human_figure(app: BottleApp, state: AppState) -> go.Figure:
    """Body-frame 3D view (plotly Figure) of the generated reach + drink and its landmarks."""
    h = state.human
    title = f"Human space (body frame), {state.participant}: {state.generator_label}"
    return plots.arm_figure(
        h.reach,
        h.drink,
        bottle=h.grasp_hand_xyz,
        mouth=h.landmarks.mouth[0],
        grid=app.human_grid(state.participant),
        poses=POSE_FRAMES,
        title=title,
        ranges=human_ranges(app, state.participant),
        width=None,
    )  # two views side by side: the box sets the width


def human_ranges(app: BottleApp, participant: str) -> np.ndarray:
    """Fixed axis ranges of the human view: the whole slider range, shoulder, mouth, arm."""
    corners = [
        scene_landmarks(app.run, app.scene, participant, (x, y)).grasp[0]
        for x in DESK_X_RANGE_M
        for y in DESK_Y_RANGE_M
    ]
    lm = app.run.profile_landmarks(participant)
    return plots.cube_ranges(
        corners, [[0, 0, 0], lm.mouth[0], lm.start[0], [0, 0, 0.5 * lm.lengths.sum()]]
    )


def robot_figure(app: BottleApp, state: AppState) -> go.Figure:
    """Robot-base-frame 3D view (plotly Figure); a placeholder path while not retargeted."""
    if state.robot is None or state.robot.retarget is None:
        # Not retargeted yet, or refused before any motion existed: a placeholder path.
        n = N_REACH + N_DRINK
        links, tool = np.zeros((n, 8, 3)), np.zeros((n, 3))
        grasp = app.scene.desk.to_host(state.bottle_desk_xy)
        title = (
            "Robot space: retargeting..."
            if state.robot is None
            else f"Robot space: {state.robot.verdict}"
        )
    else:
        r = state.robot
        links, tool, grasp = r.links, r.retarget.tool_xyz, r.bottle_grasp_xyz
        title = f"Robot space (UR5e base frame): {r.verdict.split(':')[0]}"
    return plots.robot_figure(
        links,
        tool,
        poses=POSE_FRAMES,
        bottle=grasp,
        grid=app.scene.desk.grid(),
        mouth=state.mouth_xyz,
        title=title,
        ranges=robot_ranges(app),
        width=None,
    )


def robot_ranges(app: BottleApp) -> np.ndarray:
    """Fixed axis ranges of the robot view: base, mouth, desk slider range."""
    corners = [app.scene.desk.to_host((x, y)) for x in DESK_X_RANGE_M for y in DESK_Y_RANGE_M]
    return plots.cube_ranges(corners, [[0, 0, 0], app.scene.mouth_xyz, [0, 0, 0.6]])


def speed_figure(state: AppState) -> go.Figure:
    """Speed profiles: human hand (m/s) and, once retargeted and SAFE, the robot tool point.

    The robot trace is always there (the view updates traces in place); while retargeting and
    in a refused state it holds one point at t = 0, so the time axis stays the human one: a
    refused motion can be slowed to minutes and would flatten the human curve, and it is not
    a motion the robot will make.
    """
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
    return plots.speed_figure(curves, phase_edges=(h.time_s[N_REACH - 1],), title=title)


def readouts_html(readouts: dict[str, str]) -> str:
    """The readouts as an HTML table; each value cell carries ``data-key="<label>"``."""
    rows = "".join(
        f"<tr><th style='text-align:left;padding-right:1em'>{escape(k)}</th>"
        f'<td data-key="{escape(k)}">{escape(v)}</td></tr>'
        for k, v in readouts.items()
    )
    return f"<table class='drinklib-readouts'>{rows}</table>"


def _slider(description, value, lo, hi, continuous):
    return w.FloatSlider(
        value=float(value),
        min=lo,
        max=hi,
        step=0.01,
        description=description,
        readout_format=".2f",
        continuous_update=continuous,
        style={"description_width": "7em"},
        layout={"width": "24em"},
    )


class BottleView:
    """ipywidgets view of a :class:`BottleApp` (sliders, three FigureWidgets, readouts).

    Parameters
    ----------
    app : BottleApp
    bottle_desk_xy : (2,) initial desk-frame bottle, m.
    participant : str
        Initial participant (one of ``app.participants``).
    debounce_s : float or None
        Delay after the last change before the robot side is recomputed (in a timer thread,
        so the sliders stay live meanwhile); None recomputes it at once, in the caller.
    export_dir : Path, optional
        Where the export button writes the robot trajectory; None hides the button.

    Attributes
    ----------
    widget : ipywidgets.Box
        Display this.
    state : AppState
        The state shown now (``state.robot`` may lag behind by ``debounce_s``).
    sliders : dict name -> widget
        ``bottle x``, ``bottle y``, ``mouth x``, ``mouth y``, ``mouth z``, ``participant``,
        ``style`` (a key of ``app.styles``; add choices with ``app.add_style_samples`` /
        ``app.add_demos`` before building the view).
    """

    def __init__(
        self,
        app: BottleApp,
        bottle_desk_xy=(0.0, 0.0),
        participant: str = POPULATION,
        *,
        debounce_s: float | None = ROBOT_DEBOUNCE_S,
        export_dir: Path | None = None,
        style: str = PERSON_BLIND,
    ):
        self.app = app
        self.export_dir = Path(export_dir) if export_dir is not None else None
        self._debounce_s = debounce_s
        # Slider callbacks and the debounce timer run on different threads; the lock keeps
        # state and figures consistent.
        self._lock = threading.RLock()
        self._timer: threading.Timer | None = None
        mouth = app.scene.mouth_xyz
        self.sliders = {
            "bottle x": _slider("bottle x (m)", bottle_desk_xy[0], *DESK_X_RANGE_M, True),
            "bottle y": _slider("bottle y (m)", bottle_desk_xy[1], *DESK_Y_RANGE_M, True),
            "mouth x": _slider("mouth x (m)", mouth[0], mouth[0] - 0.15, mouth[0] + 0.15, False),
            "mouth y": _slider("mouth y (m)", mouth[1], mouth[1] - 0.15, mouth[1] + 0.15, False),
            "mouth z": _slider("mouth z (m)", mouth[2], mouth[2] - 0.15, mouth[2] + 0.15, False),
            "participant": w.Dropdown(
                options=app.participants,
                value=participant,
                description="participant",
                style={"description_width": "7em"},
            ),
            "style": w.Dropdown(
                options=list(app.styles),
                value=style,
                description="style",
                style={"description_width": "7em"},
                layout={"width": "30em"},
            ),
        }
        self.state = app.update(bottle_desk_xy, mouth, participant, robot=True, style=style)
        self.human_fig = go.FigureWidget(human_figure(app, self.state))
        self.robot_fig = go.FigureWidget(robot_figure(app, self.state))
        self.speed_fig = go.FigureWidget(speed_figure(self.state))
        for fig, height in ((self.human_fig, 480), (self.robot_fig, 480), (self.speed_fig, 300)):
            fig.update_layout(height=height)
        self.readouts = w.HTML(readouts_html(self.state.readouts()))
        self.status = w.HTML("")
        controls = [
            w.HTML(
                "<b>Bottle on the desk</b> (desk frame: grid centre, x forward, "
                "y left; grid cells at x = &plusmn;0.05, y = 0, &plusmn;0.10)"
            ),
            self.sliders["bottle x"],
            self.sliders["bottle y"],
            w.HTML("<b>User's mouth</b> (robot base frame)"),
            self.sliders["mouth x"],
            self.sliders["mouth y"],
            self.sliders["mouth z"],
            w.HTML(
                "<b>Participant</b> (sets rest position, segment lengths, the "
                "landmarks at the grid centre)"
            ),
            self.sliders["participant"],
            w.HTML(
                "<b>Style</b> (person-blind; a sampled human style; or one person's "
                "demonstrations: their style, pace, rest position and arm)"
            ),
            self.sliders["style"],
        ]
        if self.export_dir is not None:
            self.export_button = w.Button(
                description="export robot trajectory", layout={"width": "20em"}
            )
            self.export_button.on_click(lambda _: self.export())
            controls.append(self.export_button)
        controls += [self.readouts, self.status]
        for widget in self.sliders.values():
            widget.observe(self._on_change, names="value")
        self.widget = w.VBox(
            [
                w.HBox([w.VBox(controls, layout={"width": "44em"}), self.speed_fig]),
                w.HBox([self.human_fig, self.robot_fig]),
            ]
        )

    def _inputs(self):
        s = self.sliders
        return (
            (s["bottle x"].value, s["bottle y"].value),
            (s["mouth x"].value, s["mouth y"].value, s["mouth z"].value),
            s["participant"].value,
            s["style"].value,
        )

    def _on_change(self, _change=None) -> None:
        bottle, mouth, participant, style = self._inputs()
        state = self.app.update(bottle, mouth, participant, robot=False, style=style)
        with self._lock:
            self.state = state
            # The status line (an export's result or refusal) belongs to the state it was
            # made for; a new input makes a new state, so the old message goes.
            self.status.value = ""
            self._show()
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None
            if self._debounce_s is not None:
                self._timer = threading.Timer(self._debounce_s, self._robot_now, args=(state,))
                self._timer.daemon = True
                self._timer.start()
        if self._debounce_s is None:
            self._robot_now(state)

    def _robot_now(self, state: AppState) -> None:
        try:
            full = self.app.with_robot(state)
        except Exception as exc:  # shown in the view: a timer thread's traceback would be lost
            self.status.value = f"<b style='color:#b00'>robot side failed: {escape(str(exc))}</b>"
            raise
        with self._lock:
            if self.state is not state:
                return  # a newer slider change superseded this one
            self.state = full
            self._show()

    def export(self):
        """Export the shown trajectory into ``export_dir`` (the button's action).

        Returns
        -------
        ExportedFiles, or None when the safety check refused the trajectory (the status line
        then says why and nothing is written).
        """
        with self._lock:
            self.state = self.app.with_robot(self.state)
            self._show()
        try:
            files = self.app.export(self.state, self.export_dir)
        except SafetyError as exc:
            self.status.value = f"<b style='color:#b00'>export refused: {escape(str(exc))}</b>"
            return None
        self.status.value = f"exported to {escape(str(files.joints_csv.parent))}: " + ", ".join(
            escape(p.name)
            for p in (files.joints_csv, files.tool_csv, files.urscript, files.rtde_script)
        )
        return files

    def _show(self) -> None:
        plots.update_in_place(self.human_fig, human_figure(self.app, self.state))
        plots.update_in_place(self.robot_fig, robot_figure(self.app, self.state))
        plots.update_in_place(self.speed_fig, speed_figure(self.state))
        self.readouts.value = readouts_html(self.state.readouts())
