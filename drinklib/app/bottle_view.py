"""The bottle app's browser side: plotly figures of an :class:`~drinklib.app.bottle_app.AppState`
and the ipywidgets view (sliders, three ``FigureWidget``s, readouts, export button).

The sliders send their value when a drag ends (``continuous_update=False``); the human side
is recomputed at once and only the figure traces that changed are sent
(:class:`drinklib.app.bottle_traces.TraceUpdater`). The robot side is recomputed in a timer
thread ``ROBOT_DEBOUNCE_S`` after the last change (a timer, not the kernel's event loop:
ipykernel may handle widget messages on another thread than the loop, whose timers then do not
fire until something else wakes it). Typed values go through an entry box per slider and are
refused, with a message, when out of range or not a number
(:meth:`drinklib.app.bottle_inputs.NumberField.parse`).
"""

from __future__ import annotations

import threading
import time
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
from drinklib.app.bottle_inputs import NumberField, input_fields
from drinklib.app.bottle_traces import (
    FigureData,
    TraceUpdater,
    human_data,
    human_title,
    robot_arrays,
    robot_data,
    speed_curves,
    speed_data,
)
from drinklib.app.bottle_widgets import figure_widget_classes
from drinklib.conventions import N_REACH
from drinklib.errors import SafetyError
from drinklib.learn.landmark_train import POPULATION
from drinklib.robot.export import export_names
from drinklib.viz import plots

ROBOT_DEBOUNCE_S = 0.2


def human_figure(app: BottleApp, state: AppState) -> go.Figure:
    """Body-frame 3D view (plotly Figure) of the generated reach + drink and its landmarks."""
    h = state.human
    return plots.arm_figure(
        h.reach,
        h.drink,
        bottle=h.grasp_hand_xyz,
        mouth=h.landmarks.mouth[0],
        grid=app.human_grid(state.participant),
        poses=POSE_FRAMES,
        title=human_title(app, state),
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
    links, tool, grasp, title = robot_arrays(app, state)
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
    curves, title = speed_curves(state)
    edge = state.human.time_s[N_REACH - 1]
    return plots.speed_figure(curves, phase_edges=(edge,), title=title)


def readouts_html(readouts: dict[str, str]) -> str:
    """The readouts as an HTML table; each value cell carries ``data-key="<label>"``."""
    rows = "".join(
        f"<tr><th style='text-align:left;padding-right:1em'>{escape(k)}</th>"
        f'<td data-key="{escape(k)}">{escape(v)}</td></tr>'
        for k, v in readouts.items()
    )
    return f"<table class='drinklib-readouts'>{rows}</table>"


def _slider(field: NumberField, value: float) -> w.FloatSlider:
    """A slider without its own editable readout: typed values go through the entry box beside
    it, which refuses what is out of range (the slider's readout clamps silently)."""
    return w.FloatSlider(
        value=float(value),
        min=field.lo,
        max=field.hi,
        step=0.01,
        description=field.label,
        readout=False,
        # One update when the drag ends, not one per step (each costs a model call and a
        # figure update: a queue of them lags the drag by seconds).
        continuous_update=False,
        style={"description_width": "10em"},
        layout={"width": "27em"},
    )


def _entry(field: NumberField, value: float) -> w.Text:
    return w.Text(
        value=_shown(value),
        continuous_update=False,  # checked on Enter or when the box loses focus
        tooltip=f"type a value and press Enter; {field.allowed()}",
        layout={"width": "6em"},
    )


def _shown(value: float) -> str:
    return f"{float(value):+.3f}"


def _dropdown(description: str, options, value, width: str | None = None) -> w.Dropdown:
    return w.Dropdown(
        options=options,
        value=value,
        description=description,
        style={"description_width": "9em"},
        layout={"width": width} if width else {},
    )


class BottleView:
    """ipywidgets view of a :class:`BottleApp` (sliders, three FigureWidgets, readouts).

    Parameters
    ----------
    app : BottleApp
    bottle_desk_xy : (2,) initial desk-frame bottle, m; default ``app.default_bottle`` (the
        bottle ``drinklib retarget`` uses without ``--bottle``).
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
        ``bottle x``, ``bottle y`` (desk frame), ``mouth x``, ``mouth y``, ``mouth z`` (robot
        base frame), ``participant``, ``style`` (a key of ``app.styles``; add choices with
        ``app.add_style_samples`` / ``app.add_demos`` before building the view).
    entries : dict name -> ipywidgets.Text
        The typed-value box beside each numeric slider; a value out of range or not a number
        is refused, :attr:`input_message` says why, and the box shows the kept value again.
    input_message : ipywidgets.HTML
        The last refusal of a typed value (empty after any accepted change).
    """

    def __init__(
        self,
        app: BottleApp,
        bottle_desk_xy=None,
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
        self._syncing = False  # entries being set from the sliders, not typed
        self._human_geometry: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        xy = app.default_bottle if bottle_desk_xy is None else bottle_desk_xy
        self.fields = input_fields(app.scene)
        self._build_inputs(xy, participant, style)
        self.state = app.update(xy, app.scene.mouth_xyz, participant, robot=True, style=style)
        self._build_figures()
        self.readouts = w.HTML(readouts_html(self.state.readouts()))
        self.status = w.HTML("")
        self.input_message = w.HTML("")
        self.widget = self._layout()
        for widget in self.sliders.values():
            widget.observe(self._on_change, names="value")
        for name, entry in self.entries.items():
            entry.observe(lambda change, name=name: self._on_entry(name, change), names="value")

    def _build_inputs(self, bottle_desk_xy, participant: str, style: str) -> None:
        start = dict(zip(("bottle x", "bottle y"), bottle_desk_xy))
        start.update(zip(("mouth x", "mouth y", "mouth z"), self.app.scene.mouth_xyz))
        self.sliders = {name: _slider(f, start[name]) for name, f in self.fields.items()}
        self.entries = {name: _entry(f, start[name]) for name, f in self.fields.items()}
        self.sliders["participant"] = _dropdown("participant", self.app.participants, participant)
        self.sliders["style"] = _dropdown("style", list(self.app.styles), style, "30em")

    def _geometry(self, participant: str) -> tuple[np.ndarray, np.ndarray]:
        """(grid (6, 3), axis ranges (2, 3)) of the human view: they change with the participant
        only, so they are computed once per participant."""
        if participant not in self._human_geometry:
            self._human_geometry[participant] = (
                self.app.human_grid(participant),
                human_ranges(self.app, participant),
            )
        return self._human_geometry[participant]

    def _figure_data(self) -> tuple[FigureData, FigureData, FigureData]:
        grid, ranges = self._geometry(self.state.participant)
        return (
            human_data(self.app, self.state, grid, ranges),
            robot_data(self.app, self.state),
            speed_data(self.state),
        )

    def _build_figures(self) -> None:
        # One copy of plotly's widget bundle for the three (bottle_widgets), in a figure that
        # is never shown: the browser's model set-up of the bundle's carrier can run out of
        # time on a loaded machine, and then no figure of the view is lost.
        carrier, borrower = figure_widget_classes()
        self._bundle = carrier()
        self.human_fig = borrower(human_figure(self.app, self.state))
        self.robot_fig = borrower(robot_figure(self.app, self.state))
        self.speed_fig = borrower(speed_figure(self.state))
        for fig, height in ((self.human_fig, 480), (self.robot_fig, 480), (self.speed_fig, 300)):
            fig.update_layout(height=height)
        figs = (self.human_fig, self.robot_fig, self.speed_fig)
        self._updaters = [TraceUpdater(f, d) for f, d in zip(figs, self._figure_data())]

    def _layout(self) -> w.Box:
        def row(name):
            return w.HBox([self.sliders[name], self.entries[name]])

        controls = [
            w.HTML(
                "<b>Bottle on the desk</b>, <b>desk frame</b> (origin at the grid centre, x "
                "forward, y to the user's left; grid cells at x = &plusmn;0.05, y = 0, "
                "&plusmn;0.10). <code>drinklib retarget --bottle</code> takes the robot base "
                "frame: see <i>same motion from the CLI</i> below."
            ),
            row("bottle x"),
            row("bottle y"),
            w.HTML("<b>User's mouth</b>, <b>robot base frame</b> (as <code>--mouth</code>)"),
            row("mouth x"),
            row("mouth y"),
            row("mouth z"),
            self.input_message,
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
        return w.VBox(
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

    def _set_entry(self, name: str, value: float) -> None:
        self._syncing = True
        try:
            self.entries[name].value = _shown(value)
        finally:
            self._syncing = False

    def _on_entry(self, name: str, change) -> None:
        """A typed value: accepted into the slider, or refused with a message (never clamped)."""
        if self._syncing:
            return
        slider = self.sliders[name]
        try:
            value = self.fields[name].parse(change["new"])
        except ValueError as exc:
            self.input_message.value = (
                f"<span class='drinklib-input-refused' style='color:#b00'>refused: "
                f"{escape(str(exc))}; kept {_shown(slider.value)}</span>"
            )
            self._set_entry(name, slider.value)
            return
        self.input_message.value = ""
        if value == slider.value:
            self._set_entry(name, value)
        else:
            slider.value = value  # -> _on_change

    def _on_change(self, _change=None) -> None:
        bottle, mouth, participant, style = self._inputs()
        state = self.app.update(bottle, mouth, participant, robot=False, style=style)
        with self._lock:
            self.state = state
            # The status line (an export's result or refusal) belongs to the state it was
            # made for; a new input makes a new state, so the old message goes.
            self.status.value = ""
            self.input_message.value = ""
            for name in self.entries:
                self._set_entry(name, self.sliders[name].value)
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
        written = [getattr(files, role) for role in export_names()]  # every file of the set
        self.status.value = f"exported to {escape(str(files.joints_csv.parent))}: " + ", ".join(
            escape(p.name) for p in written
        )
        return files

    def _show(self) -> None:
        """Send what changed since the last show into the figures, and the readouts."""
        t = time.perf_counter()
        for updater, data in zip(self._updaters, self._figure_data()):
            updater.apply(data)
        self.readouts.value = readouts_html(self.state.readouts())
        self.last_show_s = time.perf_counter() - t
