"""``drinklib retarget``: human drinking trajectory -> checked UR5e trajectory files.

Either ``--run RUN_DIR [--bottle X Y] [--mouth X Y Z]`` -- a landmarks run
(``drinklib train --condition landmarks``) generates the whole motion, reach and drink, from the
bottle and the mouth alone (:func:`drinklib.app.bottle_app.generate_for_scene`, the same function
as the sliders app, so both give the same motion for the same inputs) -- or ``--traj FILE.npz``
(a given human trajectory). ``--bottle X Y`` is the bottle on the desk in the robot base frame
(m), mapped into the desk frame of the scene (:attr:`drinklib.robot.scene.Scene.desk`);
``--participant`` picks whose rest position and segment lengths the generator is given.
"""

from __future__ import annotations

import dataclasses
import io
import zipfile
import zlib
from pathlib import Path

import numpy as np

from drinklib.commands.arguments import WORKSPACE_M, float_in, nonnegative_int
from drinklib.conventions import N_DRINK, N_SAMPLES
from drinklib.errors import DataError, SafetyError
from drinklib.fileio import remove_files
from drinklib.robot.export import export_names, export_trajectory
from drinklib.robot.retarget import retarget
from drinklib.robot.safety import check_scene
from drinklib.robot.scene import Scene

RESULT_NPZ = "retarget.npz"
"""Written with the robot files, in the same all-or-nothing set: human joints, targets, tool
path."""
MAX_BODY_COORDINATE_M = 3.0
"""m; a human joint farther than this from the shoulder is a unit mix-up, not an arm."""


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "retarget",
        help="retarget a drinking trajectory onto the UR5e",
        description="Retarget a human drinking trajectory onto the UR5e "
        "and export safety-checked robot files.",
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--run", type=Path, help="trained run directory (drinklib train)")
    src.add_argument("--traj", type=Path, help="NPZ with 'joints' (150|120, 4, 3) or (N, ...)")
    p.add_argument(
        "--index", type=nonnegative_int, default=0, help="trial index when --traj holds several"
    )
    p.add_argument(
        "--bottle",
        type=WORKSPACE_M,
        nargs=2,
        metavar=("X", "Y"),
        help="bottle on the desk, robot base frame, m (default: grid centre front)",
    )
    p.add_argument(
        "--mouth",
        type=WORKSPACE_M,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help="user's mouth, robot base frame, m (default: the scene's)",
    )
    p.add_argument("--scene", type=Path, help="scene JSON (drinklib.robot.scene.Scene fields)")
    p.add_argument(
        "--participant",
        default=None,
        help="--run: whose rest position, segment lengths and landmarks at the grid "
        "centre the generator is given (a training participant of the run, or "
        "the population median)",
    )
    p.add_argument(
        "--duration",
        type=float_in(0.1, 600.0, "s"),
        default=None,
        help="duration of the robot motion in s, honoured exactly or refused when the "
        "joint speed / acceleration / jerk bounds and the face slow zone need "
        "longer (default: the shortest within them)",
    )
    p.add_argument(
        "--mode",
        choices=("servoj", "movej"),
        default="servoj",
        help="URScript streaming: servoj at the trajectory rate, or movej through waypoints",
    )
    p.add_argument(
        "--demos",
        type=Path,
        metavar="DEMOS.npz",
        help="with --run: one person's demonstrations (dataset .npz, 1-3 drinks): the "
        "motion in their style and pace, from their rest position and segment "
        "lengths (instead of --participant's)",
    )
    p.add_argument(
        "--style-seed",
        type=nonnegative_int,
        metavar="N",
        help="with --run and no --demos: one sampled human style (same N, same style)",
    )
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument(
        "--physics-check",
        action="store_true",
        help="re-check the exported servo set-points in MuJoCo (drinklib.robot.physics: "
        "tracking < 1 mm, torques within the UR5e limits, distances as drinklib's); "
        "a failure removes the export and exits 3",
    )
    p.set_defaults(func=run)


def _load_traj(path: Path, index: int) -> np.ndarray:
    try:
        with np.load(path) as z:
            if "joints" not in z.files:
                raise DataError(
                    path,
                    "no 'joints' array",
                    column="joints",
                    expected="an array (150|120, 4, 3) or (N, 150|120, 4, 3), m",
                )
            joints = np.asarray(z["joints"], dtype=float)
    except DataError:
        raise
    except (
        OSError,
        ValueError,
        TypeError,
        EOFError,
        KeyError,
        zipfile.BadZipFile,
        zlib.error,
    ) as exc:
        # np.load raises all of these for a damaged, truncated, pickled or non-NPZ file.
        raise DataError(
            path,
            f"cannot read NPZ ({type(exc).__name__}: {exc})",
            expected="an .npz file without pickled objects",
        ) from None
    if joints.size == 0:
        raise DataError(
            path,
            f"'joints' is empty (shape {joints.shape})",
            column="joints",
            expected="at least one trajectory (150|120, 4, 3), m",
        )
    if joints.ndim == 4:
        if not 0 <= index < len(joints):
            raise DataError(
                path,
                f"index {index} out of range for {len(joints)} trials",
                column="joints",
                expected=f"0..{len(joints) - 1}",
            )
        joints = joints[index]
    frames_ok = joints.ndim == 3 and joints.shape[0] in (N_DRINK, N_SAMPLES)
    if not frames_ok or joints.shape[1:] != (4, 3):
        raise DataError(
            path,
            f"'joints' has shape {joints.shape}",
            column="joints",
            expected="(150|120, 4, 3) metres, body frame",
        )
    if not np.all(np.isfinite(joints)):
        frame = int(np.flatnonzero(~np.isfinite(joints).all(axis=(1, 2)))[0])
        raise DataError(
            path,
            "non-finite joint position",
            column="joints",
            frame=frame,
            expected="finite metres",
        )
    if np.abs(joints).max() > MAX_BODY_COORDINATE_M:
        frame = int(np.flatnonzero(np.abs(joints).max(axis=(1, 2)) > MAX_BODY_COORDINATE_M)[0])
        raise DataError(
            path,
            f"joint position {np.abs(joints[frame]).max():.4g} m from the shoulder",
            column="joints",
            frame=frame,
            expected=f"metres within {MAX_BODY_COORDINATE_M:g} m of the shoulder (millimetres?)",
        )
    return joints


def _scene_mouth(args) -> tuple:
    """The mouth of the scene file (or the default scene), before ``--mouth``."""
    return (Scene.from_json(args.scene) if args.scene else Scene()).mouth


def _generate(args, scene) -> tuple[np.ndarray, str]:
    """The whole motion (150, 4, 3) from the landmarks run, for ``scene``'s bottle and mouth."""
    # Lazy: the generator (and its model code) loads only for --run, not for --traj.
    from drinklib.app.bottle_app import generate_for_scene
    from drinklib.learn.landmark_train import POPULATION, load_landmark_run

    run = load_landmark_run(args.run)
    if args.participant is None:
        args.participant = POPULATION
    if args.participant not in run.profiles:
        raise DataError(
            args.run / "config.json",
            f"participant {args.participant!r} not in the run",
            key="profiles",
            expected=f"one of {sorted(run.profiles)}",
        )
    desk_xy = (
        scene.desk.to_desk(np.array([*args.bottle, 0.0]))
        if args.bottle
        else scene.desk.to_desk(scene.bottles[1])
    )
    # The run's profiles stand for the scene's own mouth: --mouth moves the mouth landmark by its
    # offset from that one, as the app's mouth sliders do.
    reference = dataclasses.replace(scene, mouth=_scene_mouth(args))
    style = None
    if args.demos is not None or args.style_seed is not None:
        from drinklib.learn.personal_generate import Style

        style = Style.load(args.run, args.demos, args.style_seed)
    motion, time_s, _ = generate_for_scene(
        run, reference, args.participant, desk_xy, scene.mouth_xyz, style
    )
    # A styled motion keeps its pace where the robot's limits allow (retarget's pace_s).
    args.pace_s = float(time_s[-1]) if style is not None else None
    who = f"the demonstrations {args.demos}" if args.demos is not None else args.participant
    styled = (
        f", sampled human style {args.style_seed}"
        if args.style_seed is not None and args.demos is None
        else ""
    )
    return motion, (
        f"run {args.run}: {run.name}, whole motion generated from the bottle, mouth, "
        f"rest position and segment lengths of {who}{styled}"
    )


def _physics_check(files, traj, scene: Scene, out: Path, stale: list[str]) -> None:
    """``--physics-check``: the written ``*_servo.csv`` through
    :func:`drinklib.robot.physics.physics_check`."""
    from drinklib.robot.physics import physics_check, read_servo_csv

    t, q = read_servo_csv(files.servo_csv)
    result = physics_check(t, q, scene, grasp_s=traj.grasp_s)
    print(result.summary())
    if not result.ok:
        remove_files(out, stale)
        raise SafetyError(
            f"{files.servo_csv}: MuJoCo physics check failed: {'; '.join(result.reasons)}; "
            f"export removed"
        )


def _result_npz(human, result, bottle, generated: bool, source: str) -> bytes:
    """The bytes of :data:`RESULT_NPZ`."""
    buf = io.BytesIO()
    np.savez(
        buf,
        human_joints=human,
        t=result.trajectory.t,
        q=result.trajectory.q,
        target_xyz=result.target_xyz,
        tool_xyz=result.tool_xyz,
        pos_error_m=result.pos_error_m,
        tilt=result.tilt,
        bottle=bottle,
        generated=np.asarray(generated),
        source=np.asarray(source),
    )
    return buf.getvalue()


def _print_report(r, scene: Scene) -> None:
    """The safety report's peaks and clearances, one line each."""
    print(
        f"safety: peak speed {r.peak_speed:.2f} rad/s, peak accel {r.peak_accel:.2f} rad/s^2, "
        f"lowest frame {r.lowest_z:.3f} m, closest to mouth {r.closest_to_mouth:.3f} m"
    )
    if scene.user_body:
        print(
            f"clearance: arm to the user {r.body_clearance:.3f} m, gripper to the head "
            f"{r.gripper_head_clearance:.3f} m, fingers / bottle to the body below the head "
            f"{r.tool_clearance:.3f} m, to the desk {r.desk_clearance:.3f} m, between links "
            f"{r.self_clearance:.3f} m"
        )


def run(args) -> int:
    out = Path(args.out)
    stale = [*export_names().values(), RESULT_NPZ]
    try:
        scene = Scene.from_json(args.scene) if args.scene else Scene()
        if args.mouth:
            scene = dataclasses.replace(scene, mouth=tuple(args.mouth))
        if args.bottle:
            bottle = np.array([args.bottle[0], args.bottle[1], scene.bottles[0, 2]])
        else:
            bottle = scene.bottles[1]
        check_scene(scene, bottle)
        if args.traj:
            human, source = _load_traj(args.traj, args.index), f"{args.traj} [{args.index}]"
        else:
            human, source = _generate(args, scene)
        try:
            result = retarget(
                human,
                scene,
                bottle=bottle,
                duration_s=args.duration,
                pace_s=getattr(args, "pace_s", None),
            )
        except SafetyError:
            raise
        except ValueError as exc:  # a trajectory the landmark fit cannot use (e.g. constant)
            raise DataError(
                args.traj or args.run,
                str(exc),
                column="joints",
                expected="a drinking motion: the wrist moves from the grasp to the mouth",
            ) from None
    except SafetyError:
        # A refusal invalidates whatever an earlier run left under the same names.
        if out.is_dir():
            remove_files(out, stale)
        raise
    err = result.pos_error_m * 1e3
    print(
        f"retargeted {len(human)} frames in {result.solve_time_s * 1e3:.0f} ms; tool position "
        f"error mean {err.mean():.3f} mm, max {err.max():.3f} mm; duration "
        f"{result.trajectory.duration_s:.2f} s"
    )
    files = export_trajectory(
        out,
        result.trajectory,
        scene,
        mode=args.mode,
        source=source,
        extra_files={RESULT_NPZ: _result_npz(human, result, bottle, args.run is not None, source)},
    )
    _print_report(files.report, scene)
    if args.physics_check:
        _physics_check(files, result.trajectory, scene, out, stale)
    for p in (
        files.joints_csv,
        files.tool_csv,
        files.servo_csv,
        files.urscript,
        files.rtde_script,
        out / RESULT_NPZ,
    ):
        print(f"wrote {p}")
    return 0
