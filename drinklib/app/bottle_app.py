"""The interactive bottle app: move the bottle on the desk, see the generated drinking motion.

:class:`BottleApp` holds everything that needs no browser; :func:`build_view` wraps it in
ipywidgets + plotly ``FigureWidget`` views (``notebooks/06_interactive_bottle.py`` only calls
it).

The desk frame (the frame of the bottle sliders)
------------------------------------------------
Metres on the desk top, origin at the centre of the paper's 2-by-3 bottle grid, x forward (away
from the user), y to the user's left. The six grid positions are
``x = -0.05, +0.05`` (near row, far row) times ``y = +0.10, 0, -0.10``
(:data:`drinklib.synth.protocol.GRID_SPACING_M` apart); any other position is allowed (unseen bottle
positions, the paper's generalisation test). The same desk position is placed

* on the human side at ``grid centre + (x, y)`` in the demonstrator's body frame (the centre of
  :func:`drinklib.synth.protocol.bottle_grid` of the chosen participant style, on that style's desk),
* on the robot side at ``centre of Scene.bottle_grid + yaw(user_forward) @ (x, y)`` in the
  robot base frame, at the scene's grasp height: the bottle keeps its place relative to the
  user, whatever the robot's grid numbering.

The reach heuristic (the model's input)
----------------------------------------
The model needs the observed reach-to-grasp (30 frames) to generate the drink. For a bottle
that nobody reached for, the reach is synthesised by :func:`drinklib.synth.protocol.synthesize_trial`
for the chosen participant style and bottle position: a minimum-jerk-timed hand path from the
participant's rest pose to the grasp point with the style's path bulge and corrective
sub-movement, arm posture from two-link inverse kinematics with the style's elbow swivel.
The generator is seeded with :data:`REACH_SEED` on every update, so the reach depends on
(bottle, style) only and dragging the slider changes nothing else. The trial's true onset and
grasp events time-normalise it to 30 frames (:func:`drinklib.prep.segmentation.time_normalise`); the
drink is timed with the same synthetic trial's drink duration. The reach is SYNTHETIC.

The generator of the drink
--------------------------
A trained run (``drinklib.learn.train.load_run``): the autoregressive STS-GCN rolls the reach out to
the 120-frame drink. Without a run the app shows the drink of the same synthetic trial instead
and says so everywhere (``generator_label`` starts with ``NO MODEL``).

Robot side (lazy)
-----------------
:func:`drinklib.robot.retarget.retarget` maps reach + drink onto the UR5e (landmark scaling,
whole-trajectory IK, limit retiming) and :func:`drinklib.robot.safety.check_trajectory` gives
the verdict. That costs a few hundred ms, too slow to follow a drag, so
:meth:`BottleApp.update` computes it only with ``robot=True`` and the view runs it in a
timer thread ``ROBOT_DEBOUNCE_S`` after the last slider change (a timer, not the kernel's event
loop: ipykernel may handle widget messages on another thread than the loop, whose timers then do
not fire until something else wakes it).
"""

from __future__ import annotations

import dataclasses
import threading
import time
from dataclasses import dataclass
from html import escape
from pathlib import Path

import numpy as np

from drinklib.viz import plots
from drinklib.synth import protocol as synth
from drinklib.conventions import N_DRINK, N_REACH, NODE_NAMES

HAND = NODE_NAMES.index("hand")
REACH_SEED = 20240601
"""Seed of the synthetic reach: fixed, so the reach changes only with the bottle and the style."""
STYLE_SEED = 0
"""Seed from which the participant styles are drawn (style ``i`` uses ``[STYLE_SEED, i]``)."""
N_STYLES = 5
DESK_X_RANGE_M = (-0.12, 0.12)
DESK_Y_RANGE_M = (-0.18, 0.18)
"""Slider ranges of the desk frame (grid +- 7-8 cm beyond its outer positions), m."""
ROBOT_DEBOUNCE_S = 0.4
POSE_FRAMES = (0, N_REACH - 1, N_REACH + 40, N_REACH + N_DRINK - 1)
"""Frames (of reach + drink) at which the arm / robot skeleton is drawn."""


def desk_grid() -> np.ndarray:
    """The six grid positions in the desk frame.

    Returns
    -------
    ndarray (6, 2), metres, desk frame (module docstring), index ``3 * row + column`` as in
    :func:`drinklib.synth.protocol.bottle_grid`.
    """
    s = synth.GRID_SPACING_M
    rows = (np.arange(synth.GRID_ROWS) - (synth.GRID_ROWS - 1) / 2) * s
    return np.array([[x, y] for x in rows for y in synth.GRID_COLUMN_Y_M])


def participant_style(index: int, seed: int = STYLE_SEED) -> synth.ParticipantStyle:
    """SYNTHETIC participant style ``index`` (anthropometrics, desk, rest pose, movement style).

    Parameters
    ----------
    index : int
        0-based style number.
    seed : int
        Styles are drawn with ``numpy.random.default_rng([seed, index])``.
    """
    if index < 0:
        raise ValueError(f"style index {index}; expected >= 0")
    return synth.sample_participant(np.random.default_rng([seed, index]), f"S{index + 1:02d}")


def _yaw(forward) -> np.ndarray:
    f = np.asarray(forward, dtype=float)[:2]
    f = f / np.linalg.norm(f)
    return np.array([[f[0], -f[1]], [f[1], f[0]]])


@dataclass(frozen=True)
class HumanState:
    """Human side of one update (body frame of the demonstrator, metres, seconds).

    Attributes
    ----------
    reach : ndarray (30, 4, 3)
        SYNTHETIC reach-to-grasp from the heuristic (module docstring), ``NODE_NAMES`` order.
    drink : ndarray (120, 4, 3)
        The generated drink (or the synthetic reference without a model).
    time_s : ndarray (150,)
        Time of each reach + drink frame, s, 0 at movement onset.
    bottle_xyz : ndarray (3,)
        Bottle base centre on the desk, body frame.
    lips_xyz : ndarray (3,)
        The style's lips, body frame.
    mouth_frame : int
        Drink frame (0..119) where the hand is highest: the generated mouth approach.
    mouth_approach_xyz : ndarray (3,)
        Hand node at ``mouth_frame``, body frame.
    hand_speed : ndarray (150,)
        Hand-node speed over reach + drink, m/s.
    path_length_m : float
        Hand path length of the drink, m.
    """

    reach: np.ndarray
    drink: np.ndarray
    time_s: np.ndarray
    bottle_xyz: np.ndarray
    lips_xyz: np.ndarray
    mouth_frame: int
    mouth_approach_xyz: np.ndarray
    hand_speed: np.ndarray
    path_length_m: float


@dataclass(frozen=True)
class RobotState:
    """Robot side of one update (robot base frame, metres, seconds, radians).

    Attributes
    ----------
    retarget : drinklib.robot.retarget.RetargetResult
    bottle_xyz : ndarray (3,)
        Robot bottle grasp point.
    mouth_xyz : ndarray (3,)
        The user's mouth.
    links : ndarray (N, 8, 3)
        Robot base origin then the 7 :data:`drinklib.robot.ur5e.LINK_FRAMES` origins per frame.
    tool_speed : ndarray (N,)
        Tool-point speed, m/s, on ``retarget.trajectory.t``.
    safe : bool
    verdict : str
        ``"SAFE: ..."`` with the margins, or ``"REFUSED: ..."`` with the first violation.
    safety : SafetyReport or None
        Margins when safe.
    """

    retarget: object
    bottle_xyz: np.ndarray
    mouth_xyz: np.ndarray
    links: np.ndarray
    tool_speed: np.ndarray
    safe: bool
    verdict: str
    safety: object | None


@dataclass(frozen=True)
class AppState:
    """Everything the view shows for one (bottle, mouth, style).

    Attributes
    ----------
    bottle_xy : ndarray (2,)
        Desk frame, m.
    mouth_xyz : ndarray (3,)
        The user's mouth, robot base frame, m.
    style : int
    generator_label : str
    human : HumanState
    robot : RobotState or None
        None until computed (``update(..., robot=True)``).
    timings_s : dict
        Wall time of each step of the update, s.
    """

    bottle_xy: np.ndarray
    mouth_xyz: np.ndarray
    style: int
    generator_label: str
    human: HumanState
    robot: RobotState | None
    timings_s: dict

    def readouts(self) -> dict[str, str]:
        """The readouts as label -> formatted text (what the view prints, what tests compare)."""
        h = self.human
        out = {
            "bottle (desk frame)": f"x = {self.bottle_xy[0]:+.3f} m, y = {self.bottle_xy[1]:+.3f} m",
            "bottle (body frame)": _fmt_xyz(h.bottle_xyz),
            "mouth approach (body frame)": _fmt_xyz(h.mouth_approach_xyz)
            + f" at t = {h.time_s[N_REACH + h.mouth_frame]:.2f} s",
            "hand path length (drink)": f"{h.path_length_m:.3f} m",
            "peak hand speed": f"{h.hand_speed.max():.3f} m/s",
            "generator": self.generator_label,
        }
        if self.robot is None:
            out["robot"] = "retargeting..."
        else:
            r = self.robot
            out["robot bottle (base frame)"] = _fmt_xyz(r.bottle_xyz)
            out["robot duration"] = f"{r.retarget.trajectory.duration_s:.2f} s"
            out["max tool tracking error"] = f"{1000 * r.retarget.pos_error_m.max():.1f} mm"
            out["safety verdict"] = r.verdict
        return out


def _fmt_xyz(p) -> str:
    return "(" + ", ".join(f"{v:+.3f}" for v in np.asarray(p, float)) + ") m"


class BottleApp:
    """Bottle position -> reach heuristic -> generated drink -> UR5e trajectory -> safety verdict.

    Parameters
    ----------
    run : TrainedRun, str, Path or None
        A trained run (or its directory, loaded with ``drinklib.learn.train.load_run``). None: no
        model; the drink of the synthetic reach trial is shown, labelled ``NO MODEL``.
    scene : drinklib.robot.scene.Scene, optional
        Robot-side geometry; default ``Scene()``.
    """

    def __init__(self, run=None, scene=None):
        from drinklib.robot.scene import Scene

        if isinstance(run, (str, Path)):
            from drinklib.learn.train import load_run

            run = load_run(run)
        self.run = run
        self.scene = scene if scene is not None else Scene()
        self._robot = None
        self._styles: dict[int, synth.ParticipantStyle] = {}
        if run is None:
            self.generator_label = ("NO MODEL: drink of the SYNTHETIC reach trial "
                                    "(drinklib.synth.protocol), not generated")
        else:
            self.generator_label = f"{run.name} model, run {run.run_dir}"

    @property
    def robot(self):
        """The UR5e model (built on first use: loading the URDF takes about a second)."""
        if self._robot is None:
            from drinklib.robot.ur5e import UR5e

            self._robot = UR5e()
        return self._robot

    def style(self, index: int) -> synth.ParticipantStyle:
        """Cached :func:`participant_style`."""
        if index not in self._styles:
            self._styles[index] = participant_style(index)
        return self._styles[index]

    def human_bottle(self, bottle_xy, style: int) -> np.ndarray:
        """Desk-frame bottle (2,) m -> bottle base centre (3,) m in the style's body frame."""
        p = self.style(style)
        centre = synth.bottle_grid(p).mean(axis=0)
        return centre + np.array([bottle_xy[0], bottle_xy[1], 0.0])

    def robot_bottle(self, bottle_xy) -> np.ndarray:
        """Desk-frame bottle (2,) m -> robot bottle grasp point (3,) m, robot base frame."""
        grid = self.scene.bottles
        xy = grid[:, :2].mean(axis=0) + _yaw(self.scene.user_forward) @ np.asarray(bottle_xy, float)
        return np.array([xy[0], xy[1], grid[:, 2].mean()])

    def reach(self, bottle_xy, style: int):
        """The reach heuristic (module docstring).

        Returns
        -------
        trial150 : ndarray (150, 4, 3)
            SYNTHETIC reach + drink of the heuristic trial, body frame, m.
        time_s : ndarray (150,)
            Frame times from onset, s.
        trial : drinklib.synth.protocol.SyntheticTrial
        """
        p = self.style(style)
        trial = synth.synthesize_trial(p, self.human_bottle(bottle_xy, style),
                                       np.random.default_rng(REACH_SEED))
        trial150, time_s = synth.normalised_trial(trial)
        return trial150, time_s, trial

    def update(self, bottle_xy, mouth_xyz=None, style: int = 0, *, robot: bool = True) -> AppState:
        """Compute the app state for a bottle position, a mouth position and a style.

        Parameters
        ----------
        bottle_xy : array_like (2,)
            Bottle on the desk, desk frame (module docstring), m.
        mouth_xyz : array_like (3,), optional
            The user's mouth in the robot base frame, m; default the scene's.
        style : int
            Participant style index (:func:`participant_style`).
        robot : bool
            Also retarget to the UR5e and run the safety check (slow, see module docstring).

        Returns
        -------
        AppState
        """
        timings = {}
        start = time.perf_counter()
        bottle_xy = np.asarray(bottle_xy, dtype=float).reshape(2)
        mouth = np.asarray(self.scene.mouth if mouth_xyz is None else mouth_xyz, float).reshape(3)
        trial150, time_s, trial = self.reach(bottle_xy, style)
        reach = trial150[:N_REACH]
        timings["reach"] = time.perf_counter() - start
        t = time.perf_counter()
        drink = trial150[N_REACH:] if self.run is None else self.run.generate(reach)
        timings["generate"] = time.perf_counter() - t
        motion = np.concatenate([reach, drink])
        hand = motion[:, HAND]
        speed = np.linalg.norm(np.gradient(hand, time_s, axis=0), axis=1)
        mouth_frame = int(np.argmax(drink[:, HAND, 2]))
        human = HumanState(
            reach=reach, drink=drink, time_s=time_s, bottle_xyz=trial.bottle_xyz,
            lips_xyz=trial.mouth_xyz, mouth_frame=mouth_frame,
            mouth_approach_xyz=drink[mouth_frame, HAND], hand_speed=speed,
            path_length_m=float(np.linalg.norm(np.diff(drink[:, HAND], axis=0), axis=1).sum()))
        robot_state = self.retarget(motion, bottle_xy, mouth, timings) if robot else None
        timings["total"] = time.perf_counter() - start
        return AppState(bottle_xy=bottle_xy, mouth_xyz=mouth, style=style,
                        generator_label=self.generator_label, human=human, robot=robot_state,
                        timings_s=timings)

    def with_robot(self, state: AppState) -> AppState:
        """``state`` with its robot side computed (no-op if it already has one)."""
        if state.robot is not None:
            return state
        timings = dict(state.timings_s)
        motion = np.concatenate([state.human.reach, state.human.drink])
        robot_state = self.retarget(motion, state.bottle_xy, state.mouth_xyz, timings)
        return dataclasses.replace(state, robot=robot_state, timings_s=timings)

    def retarget(self, motion: np.ndarray, bottle_xy, mouth_xyz, timings: dict) -> RobotState:
        """Retarget reach + drink (150, 4, 3) onto the UR5e and check it (robot base frame)."""
        from drinklib.robot.retarget import retarget
        from drinklib.robot.safety import SafetyError, check_trajectory

        scene = dataclasses.replace(self.scene, mouth=tuple(float(v) for v in mouth_xyz))
        bottle = self.robot_bottle(bottle_xy)
        t = time.perf_counter()
        result = retarget(motion, scene, bottle=bottle, robot=self.robot)
        timings["retarget"] = time.perf_counter() - t
        t = time.perf_counter()
        try:
            report = check_trajectory(result.trajectory, scene, robot=self.robot)
        except SafetyError as exc:
            report, safe, verdict = None, False, f"REFUSED: {exc}"
        else:
            safe = True
            verdict = (f"SAFE: closest to mouth {100 * report.closest_to_mouth:.1f} cm, "
                       f"lowest point z = {100 * report.lowest_z:.1f} cm, "
                       f"peak joint speed {np.rad2deg(report.peak_speed):.0f} deg/s")
        timings["safety"] = time.perf_counter() - t
        traj = result.trajectory
        frames = self.robot.fk_links_np(traj.q)[:, :, :3, 3]
        links = np.concatenate([np.zeros((len(frames), 1, 3)), frames], axis=1)
        tool_speed = np.linalg.norm(np.gradient(result.tool_xyz, traj.t, axis=0), axis=1)
        return RobotState(retarget=result, bottle_xyz=bottle, mouth_xyz=np.asarray(scene.mouth_xyz),
                          links=links, tool_speed=tool_speed, safe=safe, verdict=verdict,
                          safety=report)

    def export(self, state: AppState, out_dir, *, name: str = "drink"):
        """Write the robot trajectory of ``state`` with :func:`drinklib.robot.export.export_trajectory`.

        The export checks safety again and writes nothing for a refused trajectory.

        Returns
        -------
        drinklib.robot.export.ExportedFiles

        Raises
        ------
        drinklib.robot.safety.SafetyError
            The trajectory is refused (no file written).
        """
        from drinklib.robot.export import export_trajectory

        state = self.with_robot(state)
        scene = dataclasses.replace(self.scene, mouth=tuple(float(v) for v in state.mouth_xyz))
        source = (f"drinklib.app.bottle_app; bottle desk xy = {state.bottle_xy.tolist()} m; "
                  f"style S{state.style + 1:02d} (synthetic reach); {self.generator_label}")
        return export_trajectory(out_dir, state.robot.retarget.trajectory, scene, name=name,
                                 robot=self.robot, source=source)

    # ----------------------------------------------------------------------------- figures
    def human_figure(self, state: AppState):
        """Body-frame 3D view (plotly Figure) of reach + drink for ``state``."""
        h = state.human
        title = f"Human space (body frame), style S{state.style + 1:02d}: {state.generator_label}"
        grid = np.array([self.human_bottle(xy, state.style) for xy in desk_grid()])
        return plots.arm_figure(h.reach, h.drink, bottle=h.bottle_xyz, mouth=h.lips_xyz,
                                grid=grid, poses=POSE_FRAMES, title=title, ranges=self.human_ranges(state.style))

    def human_ranges(self, style: int) -> np.ndarray:
        """Fixed axis ranges of the human view: whole slider range of the style, arm reach."""
        p = self.style(style)
        corners = [self.human_bottle((x, y), style) for x in DESK_X_RANGE_M for y in DESK_Y_RANGE_M]
        arm = sum(p.segment_lengths_m.values())
        return plots.cube_ranges(corners, [[0, 0, 0], p.mouth_xyz, [0, 0, arm * 0.5]])

    def robot_figure(self, state: AppState):
        """Robot-base-frame 3D view (plotly Figure); a placeholder path while not retargeted."""
        if state.robot is None:
            n = N_REACH + N_DRINK
            links = np.zeros((n, 8, 3))
            tool = np.zeros((n, 3))
            bottle, title = self.robot_bottle(state.bottle_xy), "Robot space: retargeting..."
        else:
            r = state.robot
            links, tool, bottle = r.links, r.retarget.tool_xyz, r.bottle_xyz
            title = f"Robot space (UR5e base frame): {r.verdict.split(':')[0]}"
        grid = np.array([self.robot_bottle(xy) for xy in desk_grid()])
        return plots.robot_figure(links, tool, poses=POSE_FRAMES, bottle=bottle, grid=grid,
                                  mouth=state.mouth_xyz, title=title, ranges=self.robot_ranges())

    def robot_ranges(self) -> np.ndarray:
        """Fixed axis ranges of the robot view: base, mouth, desk slider range."""
        corners = [self.robot_bottle((x, y)) for x in DESK_X_RANGE_M for y in DESK_Y_RANGE_M]
        return plots.cube_ranges(corners, [[0, 0, 0], self.scene.mouth_xyz, [0, 0, 0.6]])

    def speed_figure(self, state: AppState):
        """Speed profiles: human hand (m/s) and, once retargeted, the robot tool point."""
        h = state.human
        curves = {"human hand (body frame)": (h.time_s, h.hand_speed)}
        if state.robot is not None:
            curves["UR5e tool point"] = (state.robot.retarget.trajectory.t, state.robot.tool_speed)
        else:
            curves["UR5e tool point"] = (h.time_s[:1], np.zeros(1))
        return plots.speed_figure(curves, phase_edges=(h.time_s[N_REACH - 1],),
                                  title="Speed profile (reach | drink)")


def median_update_time(app: BottleApp, n: int = 20, *, robot: bool = False,
                       seed: int = 0) -> float:
    """Median wall time (s) of ``n`` updates at random desk positions (the slider budget).

    Parameters
    ----------
    app : BottleApp
    n : int
    robot : bool
        Include the retargeting and the safety check.
    seed : int
        Seeds the random positions (uniform over the slider ranges).
    """
    rng = np.random.default_rng(seed)
    times = []
    for _ in range(n):
        xy = (rng.uniform(*DESK_X_RANGE_M), rng.uniform(*DESK_Y_RANGE_M))
        t = time.perf_counter()
        app.update(xy, robot=robot)
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def readouts_html(readouts: dict[str, str]) -> str:
    """The readouts as an HTML table; each value cell carries ``data-key="<label>"``."""
    rows = "".join(f"<tr><th style='text-align:left;padding-right:1em'>{escape(k)}</th>"
                   f"<td data-key=\"{escape(k)}\">{escape(v)}</td></tr>"
                   for k, v in readouts.items())
    return f"<table class='drinklib-readouts'>{rows}</table>"


class BottleView:
    """ipywidgets view of a :class:`BottleApp` (sliders, three FigureWidgets, readouts).

    Parameters
    ----------
    app : BottleApp
    bottle_xy : (2,) initial desk-frame bottle, m.
    style : int
        Initial participant style.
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
        ``bottle x``, ``bottle y``, ``mouth x``, ``mouth y``, ``mouth z``, ``style``.
    """

    def __init__(self, app: BottleApp, bottle_xy=(0.0, 0.0), style: int = 0, *,
                 debounce_s: float | None = ROBOT_DEBOUNCE_S, export_dir: Path | None = None):
        import ipywidgets as w
        import plotly.graph_objects as go

        self.app = app
        self.export_dir = Path(export_dir) if export_dir is not None else None
        self._debounce_s = debounce_s
        # Slider callbacks and the debounce timer run on different threads; the lock keeps
        # state and figures consistent.
        self._lock = threading.RLock()
        self._timer: threading.Timer | None = None
        mouth = app.scene.mouth_xyz

        def slider(description, value, lo, hi, continuous):
            return w.FloatSlider(value=float(value), min=lo, max=hi, step=0.01,
                                 description=description, readout_format=".2f",
                                 continuous_update=continuous, style={"description_width": "7em"},
                                 layout={"width": "24em"})

        self.sliders = {
            "bottle x": slider("bottle x (m)", bottle_xy[0], *DESK_X_RANGE_M, True),
            "bottle y": slider("bottle y (m)", bottle_xy[1], *DESK_Y_RANGE_M, True),
            "mouth x": slider("mouth x (m)", mouth[0], mouth[0] - 0.15, mouth[0] + 0.15, False),
            "mouth y": slider("mouth y (m)", mouth[1], mouth[1] - 0.15, mouth[1] + 0.15, False),
            "mouth z": slider("mouth z (m)", mouth[2], mouth[2] - 0.15, mouth[2] + 0.15, False),
            "style": w.Dropdown(options=[(f"S{i + 1:02d} (synthetic)", i) for i in range(N_STYLES)],
                                value=style, description="style",
                                style={"description_width": "7em"}),
        }
        self.state = app.update(bottle_xy, mouth, style, robot=True)
        self.human_fig = go.FigureWidget(app.human_figure(self.state))
        self.robot_fig = go.FigureWidget(app.robot_figure(self.state))
        self.speed_fig = go.FigureWidget(app.speed_figure(self.state))
        for fig, height in ((self.human_fig, 480), (self.robot_fig, 480), (self.speed_fig, 300)):
            fig.update_layout(height=height)
        self.readouts = w.HTML(readouts_html(self.state.readouts()))
        self.status = w.HTML("")
        controls = [w.HTML("<b>Bottle on the desk</b> (desk frame: grid centre, x forward, "
                           "y left; grid cells at x = &plusmn;0.05, y = 0, &plusmn;0.10)"),
                    self.sliders["bottle x"], self.sliders["bottle y"],
                    w.HTML("<b>User's mouth</b> (robot base frame)"),
                    self.sliders["mouth x"], self.sliders["mouth y"], self.sliders["mouth z"],
                    self.sliders["style"]]
        if self.export_dir is not None:
            self.export_button = w.Button(description="export robot trajectory",
                                          layout={"width": "20em"})
            self.export_button.on_click(lambda _: self.export())
            controls.append(self.export_button)
        controls += [self.readouts, self.status]
        for name, widget in self.sliders.items():
            widget.observe(self._on_change, names="value")
        self.widget = w.VBox([
            w.HBox([w.VBox(controls, layout={"width": "44em"}), self.speed_fig]),
            w.HBox([self.human_fig, self.robot_fig])])

    def _inputs(self):
        s = self.sliders
        return ((s["bottle x"].value, s["bottle y"].value),
                (s["mouth x"].value, s["mouth y"].value, s["mouth z"].value), s["style"].value)

    def _on_change(self, _change=None) -> None:
        bottle, mouth, style = self._inputs()
        state = self.app.update(bottle, mouth, style, robot=False)
        with self._lock:
            self.state = state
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
                return              # a newer slider change superseded this one
            self.state = full
            self._show()

    def export(self):
        """Export the shown trajectory into ``export_dir`` (the button's action).

        Returns
        -------
        ExportedFiles, or None when the safety check refused the trajectory (the status line
        then says why and nothing is written).
        """
        from drinklib.robot.safety import SafetyError

        with self._lock:
            self.state = self.app.with_robot(self.state)
            self._show()
        try:
            files = self.app.export(self.state, self.export_dir)
        except SafetyError as exc:
            self.status.value = f"<b style='color:#b00'>export refused: {escape(str(exc))}</b>"
            return None
        self.status.value = f"exported to {escape(str(files.joints_csv.parent))}: " + ", ".join(
            escape(p.name) for p in (files.joints_csv, files.tool_csv, files.urscript,
                                     files.rtde_script))
        return files

    def _show(self) -> None:
        plots.update_in_place(self.human_fig, self.app.human_figure(self.state))
        plots.update_in_place(self.robot_fig, self.app.robot_figure(self.state))
        plots.update_in_place(self.speed_fig, self.app.speed_figure(self.state))
        self.readouts.value = readouts_html(self.state.readouts())
