"""The bottle app's state and orchestration (no browser): bottle and mouth -> whole motion -> UR5e.

:class:`BottleApp` holds everything that needs no browser; :mod:`drinklib.app.bottle_view`
wraps it in ipywidgets + plotly views (``notebooks/06_interactive_bottle.py`` only calls it).

What the generator is given
---------------------------
The landmark-conditioned generator of a ``drinklib train --condition landmarks`` run
(:mod:`drinklib.learn.landmarks`) gets four things, body frame, metres, and nothing else -- no
human reach: the hand at rest, the hand at the grasp (the "bottle"), the hand at the mouth and
the segment lengths. It returns all 150 frames (reach 30 + drink 120) and the reach and drink
durations. The chosen **participant** (one of the run's training participants, or the
population median) sets the rest position, the segment lengths and the landmarks at the
desk-frame origin; the sliders move grasp and mouth from there (:func:`scene_landmarks`).

Frames (:mod:`drinklib.desk`)
-----------------------------
The bottle sliders are in the desk frame (x forward, y to the user's left, m). On the robot side
the desk frame is :attr:`drinklib.robot.scene.Scene.desk` (origin at the grid centre, at the
grasp height), so the tool grasp point is ``scene.desk.to_host(bottle_desk_xy)``. On the human
side the desk frame's origin is the participant's median hand-at-grasp (body x, y are the desk's:
the user faces forward), so the hand at the grasp is that plus the slider offset. The mouth
sliders are the user's mouth in the robot base frame; its offset from the scene's mouth, turned
into the desk axes, moves the participant's hand-at-mouth landmark by the same amount.
``drinklib retarget --run RUN --bottle X Y [--mouth X Y Z]`` uses the same
:func:`scene_landmarks` and :func:`generate_for_scene`, so the app and the CLI give the same
motion for the same inputs; its ``--bottle`` is in the robot base frame, and the readout
"same motion from the CLI" gives those numbers (:mod:`drinklib.app.bottle_inputs`).

Robot side (lazy)
-----------------
:func:`drinklib.robot.retarget.retarget` maps the motion onto the UR5e (landmark scaling,
whole-trajectory IK, limit retiming) and :func:`drinklib.robot.safety.check_trajectory` gives
the verdict. That is too slow to follow a drag, so :meth:`BottleApp.update` computes it only
with ``robot=True``; the view runs it after a short debounce.
"""

from __future__ import annotations

import dataclasses
import re
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drinklib.app.bottle_inputs import (
    DESK_X_RANGE_M,
    DESK_Y_RANGE_M,
    PERSON_BLIND,
    default_bottle_desk_xy,
    retarget_arguments,
)
from drinklib.conventions import N_DRINK, N_REACH, NODE_NAMES
from drinklib.desk import grid_xy
from drinklib.errors import DataError, SafetyError
from drinklib.learn.landmark_train import POPULATION, LandmarkRun, load_landmark_run
from drinklib.learn.landmarks import Landmarks
from drinklib.prep import segmentation
from drinklib.robot.export import export_trajectory
from drinklib.robot.retarget import retarget
from drinklib.robot.safety import check_scene, check_trajectory
from drinklib.robot.scene import Scene
from drinklib.robot.ur5e import UR5e

HAND = NODE_NAMES.index("hand")
POSE_FRAMES = (0, N_REACH - 1, N_REACH + 40, N_REACH + N_DRINK - 1)
"""Frames (of reach + drink) at which the arm / robot skeleton is drawn."""


def scene_landmarks(
    run: LandmarkRun, scene: Scene, participant: str, bottle_desk_xy, mouth_xyz=None, style=None
) -> Landmarks:
    """The generator's landmarks for a bottle on the scene's desk and a mouth (module docstring).

    Parameters
    ----------
    run : LandmarkRun
    scene : Scene
    participant : str
        A key of ``run.profiles`` (a training participant or :data:`POPULATION`).
    bottle_desk_xy : array_like (2,)
        Bottle on the desk, desk frame, m.
    mouth_xyz : array_like (3,), optional
        The user's mouth, robot base frame, m; default the scene's.

    style : drinklib.learn.personal_generate.Style, optional
        With demonstrations, their median landmarks replace the participant profile.

    Returns
    -------
    Landmarks of one motion (body frame, metres).
    """
    own = style.profile() if style is not None else None
    base = own if own is not None else run.profile_landmarks(participant)
    xy = np.asarray(bottle_desk_xy, dtype=float).reshape(2)
    mouth = scene.mouth_xyz if mouth_xyz is None else np.asarray(mouth_xyz, float).reshape(3)
    mouth_shift = scene.desk.vector_to_desk(mouth - scene.mouth_xyz)
    return Landmarks(
        start=base.start,
        grasp=base.grasp + np.array([xy[0], xy[1], 0.0]),
        mouth=base.mouth + mouth_shift,
        lengths=base.lengths,
    )


def generate_for_scene(
    run: LandmarkRun, scene: Scene, participant: str, bottle_desk_xy, mouth_xyz=None, style=None
) -> tuple[np.ndarray, np.ndarray, Landmarks]:
    """Generate the whole motion for a bottle on the desk and a mouth, person-blind or in a
    ``style`` (:class:`drinklib.learn.personal_generate.Style`: one person's demos or a sampled
    human style, their pace included).

    Returns
    -------
    motion : ndarray (150, 4, 3), metres, body frame (reach 0..29, drink 30..149).
    time_s : ndarray (150,), seconds from movement onset, from the generated durations.
    landmarks : the Landmarks it was generated from.
    """
    lm = scene_landmarks(run, scene, participant, bottle_desk_xy, mouth_xyz, style)
    joints, durations = style.generate(run, lm) if style is not None else run.generate(lm)
    reach_s, drink_s = (float(d) for d in durations[0])
    time_s = np.concatenate(
        [np.linspace(0.0, reach_s, N_REACH), reach_s + np.linspace(0.0, drink_s, N_DRINK + 1)[1:]]
    )
    return joints[0], time_s, lm


@dataclass(frozen=True)
class HumanState:
    """Human side of one update (body frame, metres, seconds).

    Attributes
    ----------
    reach : ndarray (30, 4, 3)
        Generated reach-to-grasp, ``NODE_NAMES`` order.
    drink : ndarray (120, 4, 3)
        Generated drink.
    time_s : ndarray (150,)
        Time of each reach + drink frame, s, 0 at movement onset (generated durations).
    landmarks : Landmarks
        What the generator was given.
    mouth_frame : int
        Drink frame (0..119) of the mouth event (:func:`drinklib.prep.segmentation.mouth_frame`).
    mouth_approach_xyz : ndarray (3,)
        Hand node at ``mouth_frame``.
    hand_speed : ndarray (150,)
        Hand-node speed over reach + drink, m/s.
    path_length_m : float
        Hand path length of the drink, m.
    """

    reach: np.ndarray
    drink: np.ndarray
    time_s: np.ndarray
    landmarks: Landmarks
    mouth_frame: int
    mouth_approach_xyz: np.ndarray
    hand_speed: np.ndarray
    path_length_m: float

    @property
    def grasp_hand_xyz(self) -> np.ndarray:
        """(3,) the hand-at-grasp landmark (the generator's "bottle"), body frame, m."""
        return self.landmarks.grasp[0]


@dataclass(frozen=True)
class RobotState:
    """Robot side of one update (robot base frame, metres, seconds, radians).

    Attributes
    ----------
    retarget : drinklib.robot.retarget.RetargetResult or None
        None when the scene or the retargeting was refused (``verdict`` says why).
    bottle_grasp_xyz : ndarray (3,)
        Tool point at the grasp.
    mouth_xyz : ndarray (3,)
        The user's mouth.
    links : ndarray (N, 8, 3)
        Robot base origin then the 7 :data:`drinklib.robot.ur5e.LINK_FRAMES` origins per frame
        (N = 0 when ``retarget`` is None).
    tool_speed : ndarray (N,)
        Tool-point speed, m/s, on ``retarget.trajectory.t`` (N = 0 when ``retarget`` is None).
    safe : bool
    verdict : str
        ``"SAFE: ..."`` with the margins, or ``"REFUSED: ..."`` with the first violation.
    safety : SafetyReport or None
        Margins when safe.
    """

    retarget: object
    bottle_grasp_xyz: np.ndarray
    mouth_xyz: np.ndarray
    links: np.ndarray
    tool_speed: np.ndarray
    safe: bool
    verdict: str
    safety: object | None


@dataclass(frozen=True)
class AppState:
    """Everything the view shows for one (bottle, mouth, participant).

    Attributes
    ----------
    bottle_desk_xy : ndarray (2,)
        Desk frame, m.
    mouth_xyz : ndarray (3,)
        The user's mouth, robot base frame, m.
    participant : str
    generator_label : str
    human : HumanState
    robot : RobotState or None
        None until computed (``update(..., robot=True)``).
    timings_s : dict
        Wall time of each step of the update, s.
    style : str
        A key of :attr:`BottleApp.styles`.
    cli_args : str
        The ``drinklib retarget --run RUN`` arguments of the same motion
        (:func:`drinklib.app.bottle_inputs.retarget_arguments`: bottle in the robot base frame).
    """

    bottle_desk_xy: np.ndarray
    mouth_xyz: np.ndarray
    participant: str
    generator_label: str
    human: HumanState
    robot: RobotState | None
    timings_s: dict
    style: str = PERSON_BLIND
    cli_args: str = ""

    def readouts(self) -> dict[str, str]:
        """The readouts as label -> formatted text (what the view prints, what tests compare)."""
        h = self.human
        out = {
            "bottle (desk frame)": f"x = {self.bottle_desk_xy[0]:+.3f} m, "
            f"y = {self.bottle_desk_xy[1]:+.3f} m",
            "hand at grasp (body frame)": _fmt_xyz(h.grasp_hand_xyz),
            "mouth approach (body frame)": _fmt_xyz(h.mouth_approach_xyz)
            + f" at t = {h.time_s[N_REACH + h.mouth_frame]:.2f} s",
            "durations (generated)": f"reach {h.time_s[N_REACH - 1]:.2f} s, drink "
            f"{h.time_s[-1] - h.time_s[N_REACH - 1]:.2f} s",
            "hand path length (drink)": f"{h.path_length_m:.3f} m",
            "peak hand speed": f"{h.hand_speed.max():.3f} m/s",
            "style": self.style,
            "generator": self.generator_label,
            "same motion from the CLI": f"drinklib retarget --run RUN {self.cli_args}",
        }
        if self.robot is None:
            out["robot"] = "retargeting..."
        else:
            r = self.robot
            out["robot bottle grasp (base frame)"] = _fmt_xyz(r.bottle_grasp_xyz)
            if r.retarget is not None:
                out["robot duration"] = f"{r.retarget.trajectory.duration_s:.2f} s"
                out["max tool tracking error"] = f"{1000 * r.retarget.pos_error_m.max():.1f} mm"
            out["safety verdict"] = r.verdict
        return out


def _fmt_xyz(p) -> str:
    return "(" + ", ".join(f"{v:+.3f}" for v in np.asarray(p, float)) + ") m"


class BottleApp:
    """Bottle and mouth -> landmark generator -> UR5e trajectory -> safety verdict.

    Parameters
    ----------
    run : LandmarkRun, str or Path
        A landmarks run (or its directory, loaded with
        :func:`drinklib.learn.landmark_train.load_landmark_run`).
    scene : drinklib.robot.scene.Scene, optional
        Robot-side geometry; default ``Scene()``.
    """

    def __init__(self, run, scene: Scene | None = None):
        self.run = load_landmark_run(run) if isinstance(run, (str, Path)) else run
        self.scene = scene if scene is not None else Scene()
        self._robot = None
        synthetic = " on SYNTHETIC data" if self.run.record.synthetic else ""
        self.generator_label = (
            f"{self.run.name} model{synthetic}, run {self.run.run_dir}; "
            "given start, grasp, mouth and segment lengths only"
        )
        self.styles: dict = {PERSON_BLIND: None}
        self._prior = None

    @property
    def prior(self):
        """The run's personalisation prior, fitted from its training dataset on first use when
        the run has none (DataError when neither exists)."""
        if self._prior is None:
            from drinklib.learn.personal_generate import fit_run_prior
            from drinklib.learn.personalise import PRIOR_FILE, load_prior

            if (
                not (Path(self.run.run_dir) / PRIOR_FILE).is_file()
                and Path(self.run.record.data_path).is_file()
            ):
                fit_run_prior(self.run.run_dir, self.run.record.data_path)
                # fit_run_prior also writes the run's population.json (the K = 0 settings
                # chosen on its validation participants): reload so they apply now.
                self.run = load_landmark_run(self.run.run_dir)
            self._prior = load_prior(self.run.run_dir)
        return self._prior

    def add_style_samples(self, n: int = 5) -> list[str]:
        """Offer ``n`` sampled human styles (seeds 0..n-1); returns their labels."""
        from drinklib.learn.personal_generate import Style

        labels = [f"sampled style {s}" for s in range(n)]
        self.styles.update({lab: Style(self.prior, None, s) for s, lab in enumerate(labels)})
        return labels

    def add_demos(self, dataset, per_arm: int = 3, label: str | None = None) -> list[str]:
        """Offer the style of each arm (participant + hand) of a dataset NPZ (or Dataset), from
        its first ``per_arm`` trials; returns their labels."""
        from drinklib.learn.personal_generate import Style
        from drinklib.learn.personalise import arm_keys
        from drinklib.prep.dataset import load_dataset

        ds = load_dataset(dataset) if isinstance(dataset, (str, Path)) else dataset
        arms = arm_keys(ds.participant, ds.hand)
        labels = []
        for a in dict.fromkeys(arms.tolist()):
            idx = np.flatnonzero(arms == a)[:per_arm]
            lab = f"{label + ': ' if label else ''}{a.replace('/', ' ')} ({len(idx)} demos)"
            self.styles[lab] = Style(self.prior, ds.subset(idx))
            labels.append(lab)
        return labels

    @property
    def participants(self) -> list[str]:
        """:data:`POPULATION` first, then the run's training participants."""
        return [POPULATION] + sorted(p for p in self.run.profiles if p != POPULATION)

    @property
    def default_bottle(self) -> np.ndarray:
        """(2,) desk frame, m: the bottle ``drinklib retarget`` uses without ``--bottle``."""
        return default_bottle_desk_xy(self.scene)

    @property
    def robot(self) -> UR5e:
        """The UR5e model (built on first use: loading the URDF takes about a second)."""
        if self._robot is None:
            self._robot = UR5e()
        return self._robot

    def human_grid(self, participant: str) -> np.ndarray:
        """(6, 3) the grid's hand-at-grasp landmarks of ``participant``, body frame, m."""
        return np.array(
            [scene_landmarks(self.run, self.scene, participant, xy).grasp[0] for xy in grid_xy()]
        )

    def update(
        self,
        bottle_desk_xy,
        mouth_xyz=None,
        participant: str = POPULATION,
        *,
        robot: bool = True,
        style: str = PERSON_BLIND,
    ) -> AppState:
        """Compute the app state for a bottle position, a mouth position and a participant.

        Parameters
        ----------
        bottle_desk_xy : array_like (2,)
            Bottle on the desk, desk frame, m.
        mouth_xyz : array_like (3,), optional
            The user's mouth in the robot base frame, m; default the scene's.
        participant : str
            One of :attr:`participants`.
        robot : bool
            Also retarget to the UR5e and run the safety check (slow, see module docstring).
        style : str
            A key of :attr:`styles`: the person-blind motion, a sampled human style, or the
            style, pace and body of one person's demonstrations (which then replace the
            participant profile); the robot keeps a styled motion's pace where its limits allow.

        Returns
        -------
        AppState
        """
        timings = {}
        start = time.perf_counter()
        xy = np.asarray(bottle_desk_xy, dtype=float).reshape(2)
        mouth = np.asarray(self.scene.mouth if mouth_xyz is None else mouth_xyz, float).reshape(3)
        if style not in self.styles:
            raise DataError(
                "bottle app", f"style {style!r}", expected=f"one of {list(self.styles)}"
            )
        motion, time_s, lm = generate_for_scene(
            self.run, self.scene, participant, xy, mouth, self.styles[style]
        )
        timings["generate"] = time.perf_counter() - start
        reach, drink = motion[:N_REACH], motion[N_REACH:]
        hand = motion[:, HAND]
        speed = np.linalg.norm(np.gradient(hand, time_s, axis=0), axis=1)
        mouth_frame = int(segmentation.mouth_frame(hand)) - N_REACH  # index into the drink
        human = HumanState(
            reach=reach,
            drink=drink,
            time_s=time_s,
            landmarks=lm,
            mouth_frame=mouth_frame,
            mouth_approach_xyz=drink[mouth_frame, HAND],
            hand_speed=speed,
            path_length_m=float(np.linalg.norm(np.diff(drink[:, HAND], axis=0), axis=1).sum()),
        )
        pace = float(time_s[-1]) if self.styles[style] is not None else None
        robot_state = self.retarget(motion, xy, mouth, timings, pace) if robot else None
        timings["total"] = time.perf_counter() - start
        state = AppState(
            bottle_desk_xy=xy,
            mouth_xyz=mouth,
            participant=participant,
            generator_label=self.generator_label,
            human=human,
            robot=robot_state,
            timings_s=timings,
            style=style,
        )
        return dataclasses.replace(state, cli_args=retarget_arguments(self.scene, state))

    def with_robot(self, state: AppState) -> AppState:
        """``state`` with its robot side computed (no-op if it already has one)."""
        if state.robot is not None:
            return state
        timings = dict(state.timings_s)
        motion = np.concatenate([state.human.reach, state.human.drink])
        pace = float(state.human.time_s[-1]) if self.styles.get(state.style) else None
        robot_state = self.retarget(motion, state.bottle_desk_xy, state.mouth_xyz, timings, pace)
        return dataclasses.replace(state, robot=robot_state, timings_s=timings)

    def retarget(
        self,
        motion: np.ndarray,
        bottle_desk_xy,
        mouth_xyz,
        timings: dict,
        pace_s: float | None = None,
    ) -> RobotState:
        """Retarget reach + drink (150, 4, 3) onto the UR5e and check it (robot base frame);
        ``pace_s``: a styled motion's own duration, kept where the limits allow."""
        scene = dataclasses.replace(self.scene, mouth=tuple(float(v) for v in mouth_xyz))
        grasp = self.scene.desk.to_host(bottle_desk_xy)
        t = time.perf_counter()
        try:
            # The same scene check as ``drinklib retarget``, before any solving.
            check_scene(scene, grasp)
            result = retarget(motion, scene, bottle=grasp, robot=self.robot, pace_s=pace_s)
        except (SafetyError, DataError) as exc:
            # A scene refusal or an out-of-reach target is a verdict shown to the user, not an
            # exception out of a slider callback; there is no robot motion to draw.
            timings["retarget"] = time.perf_counter() - t
            return RobotState(
                retarget=None,
                bottle_grasp_xyz=grasp,
                mouth_xyz=np.asarray(scene.mouth_xyz),
                links=np.zeros((0, 8, 3)),
                tool_speed=np.zeros(0),
                safe=False,
                verdict=f"REFUSED: {exc}",
                safety=None,
            )
        timings["retarget"] = time.perf_counter() - t
        t = time.perf_counter()
        try:
            report = check_trajectory(result.trajectory, scene, robot=self.robot)
        except SafetyError as exc:
            report, safe, verdict = None, False, f"REFUSED: {exc}"
        else:
            safe = True
            verdict = (
                f"SAFE: closest to mouth {100 * report.closest_to_mouth:.1f} cm, "
                f"lowest point z = {100 * report.lowest_z:.1f} cm, "
                f"peak joint speed {np.rad2deg(report.peak_speed):.0f} deg/s"
            )
        timings["safety"] = time.perf_counter() - t
        traj = result.trajectory
        frames = self.robot.fk_links_np(traj.q)[:, :, :3, 3]
        links = np.concatenate([np.zeros((len(frames), 1, 3)), frames], axis=1)
        tool_speed = np.linalg.norm(np.gradient(result.tool_xyz, traj.t, axis=0), axis=1)
        return RobotState(
            retarget=result,
            bottle_grasp_xyz=grasp,
            mouth_xyz=np.asarray(scene.mouth_xyz),
            links=links,
            tool_speed=tool_speed,
            safe=safe,
            verdict=verdict,
            safety=report,
        )

    def export(self, state: AppState, out_dir, *, name: str | None = None):
        """Write the robot trajectory of ``state``
        (:func:`drinklib.robot.export.export_trajectory`).

        The export checks safety again and writes nothing for a refused trajectory. ``name``
        (the file stem) defaults to :func:`export_stem` of the state, so exports of different
        inputs sit side by side and exporting the same inputs again replaces that set only.

        Returns
        -------
        drinklib.robot.export.ExportedFiles

        Raises
        ------
        drinklib.robot.safety.SafetyError
            The scene or the trajectory is refused (no file written).
        """
        state = self.with_robot(state)
        if state.robot.retarget is None:
            raise SafetyError(state.robot.verdict.removeprefix("REFUSED: "))
        scene = dataclasses.replace(self.scene, mouth=tuple(float(v) for v in state.mouth_xyz))
        source = (
            f"drinklib.app.bottle_app; bottle desk xy = {state.bottle_desk_xy.tolist()} m; "
            f"participant {state.participant}; {self.generator_label}"
        )
        return export_trajectory(
            out_dir,
            state.robot.retarget.trajectory,
            scene,
            name=export_stem(state) if name is None else name,
            robot=self.robot,
            source=source,
        )


def export_stem(state: AppState) -> str:
    """File stem of an app export, from its inputs (deterministic, no clock or counter).

    ``drink_x<bottle x>_y<bottle y>_mouth<x>_<y>_<z>_<participant>[_<style>]``: bottle in the
    desk frame, mouth in the robot base frame, m to 3 decimals (the sliders step by 0.01 m);
    characters other than letters, digits, ``-`` and ``.`` in the participant become ``_``.
    """

    def num(v):  # + 0.0 turns a rounded -0.0 into 0.0: one name per position
        return f"{round(float(v), 3) + 0.0:.3f}"

    x, y = state.bottle_desk_xy
    mouth = "_".join(num(v) for v in state.mouth_xyz)
    who = re.sub(r"[^A-Za-z0-9.-]", "_", state.participant)
    styled = (
        "" if state.style == PERSON_BLIND else "_" + re.sub(r"[^A-Za-z0-9.-]", "_", state.style)
    )
    return f"drink_x{num(x)}_y{num(y)}_mouth{mouth}_{who}{styled}"


def median_update_time(app: BottleApp, n: int = 20, *, robot: bool = False, seed: int = 0) -> float:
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
