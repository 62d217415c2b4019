"""``drinklib retarget``: human drinking trajectory -> checked UR5e trajectory files.

Either ``--run RUN_DIR --bottle X Y`` (the trained model generates the drink from a synthetic
reach toward the bottle) or ``--traj FILE.npz`` (a given human trajectory). ``--bottle X Y`` is
the bottle on the desk in the robot base frame (m). The reach (``--reach``):

* ``dataset-mean`` (default): :func:`drinklib.robot.reach.heuristic_reach`, minimum-jerk from the
  training dataset's mean start pose to its mean grasp pose shifted by the bottle's offset from
  the scene's grid centre (the human and robot grids are the same physical grid);
* ``synth``: the reach of one :func:`drinklib.synth.protocol.synthesize_trial` demonstration by a sampled
  synthetic participant, to that participant's grid centre shifted by the same offset.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

from drinklib.conventions import N_REACH
from drinklib.errors import DataError
from drinklib.fileio import atomic_write


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("retarget", help="retarget a drinking trajectory onto the UR5e",
                              description="Retarget a human drinking trajectory onto the UR5e "
                                          "and export safety-checked robot files.")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--run", type=Path, help="trained run directory (drinklib train)")
    src.add_argument("--traj", type=Path, help="NPZ with 'joints' (150|120, 4, 3) or (N, ...)")
    p.add_argument("--index", type=int, default=0, help="trial index when --traj holds several")
    p.add_argument("--bottle", type=float, nargs=2, metavar=("X", "Y"),
                   help="bottle on the desk, robot base frame, m (default: grid centre front)")
    p.add_argument("--mouth", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="user's mouth, robot base frame, m (default: the scene's)")
    p.add_argument("--scene", type=Path, help="scene JSON (drinklib.robot.scene.Scene fields)")
    p.add_argument("--reach", choices=("dataset-mean", "synth"), default="dataset-mean",
                   help="how --run builds the (synthetic) reach: minimum-jerk from the dataset's "
                        "mean start pose, or a drinklib.synth.protocol demonstration")
    p.add_argument("--seed", type=int, default=0, help="seed of --reach synth")
    p.add_argument("--dataset", type=Path,
                   help="dataset NPZ for --reach dataset-mean (default: the run's training data)")
    p.add_argument("--duration", type=float, default=6.0,
                   help="nominal duration in s before slowing to the limits (default 6)")
    p.add_argument("--mode", choices=("servoj", "movej"), default="servoj")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.set_defaults(func=run)


def _load_traj(path: Path, index: int) -> np.ndarray:
    try:
        with np.load(path) as z:
            if "joints" not in z.files:
                raise DataError(path, "no 'joints' array", column="joints",
                                expected="an array (150|120, 4, 3) or (N, 150|120, 4, 3), m")
            joints = np.asarray(z["joints"], dtype=float)
    except (OSError, ValueError) as exc:
        if isinstance(exc, DataError):
            raise
        raise DataError(path, f"cannot read NPZ ({exc})", expected="an .npz file") from exc
    if joints.ndim == 4:
        if not 0 <= index < len(joints):
            raise DataError(path, f"index {index} out of range for {len(joints)} trials",
                            column="joints", expected=f"0..{len(joints) - 1}")
        joints = joints[index]
    if joints.ndim != 3 or joints.shape[0] not in (120, 150) or joints.shape[1:] != (4, 3):
        raise DataError(path, f"'joints' has shape {joints.shape}", column="joints",
                        expected="(150|120, 4, 3) metres, body frame")
    if not np.all(np.isfinite(joints)):
        frame = int(np.flatnonzero(~np.isfinite(joints).all(axis=(1, 2)))[0])
        raise DataError(path, "non-finite joint position", column="joints", frame=frame,
                        expected="finite metres")
    return joints


def _generate(args, scene, robot_bottle: np.ndarray) -> tuple[np.ndarray, str]:
    from drinklib.robot.retarget import yaw_rotation
    from drinklib.learn.train import load_run

    trained = load_run(args.run)
    R = yaw_rotation(np.asarray(scene.user_forward, float))
    offset = R.T @ (robot_bottle - scene.bottles.mean(axis=0))
    offset[2] = 0.0
    if args.reach == "synth":
        reach = _synth_reach(offset, args.seed)
        source = f"run {args.run} (synthetic reach: drinklib.synth.protocol participant, seed {args.seed})"
    else:
        reach = _dataset_reach(args, trained, offset)
        source = f"run {args.run} (synthetic reach: minimum-jerk from the dataset mean)"
    drink = trained.generate(reach[None])[0]
    return np.concatenate([reach, drink], axis=0), source


def _dataset_reach(args, trained, offset: np.ndarray) -> np.ndarray:
    """Minimum-jerk reach from the training data's mean start toward its mean grasp + offset."""
    from drinklib.prep.dataset import load_dataset
    from drinklib.robot.reach import heuristic_reach
    from drinklib.robot.retarget import HAND

    data_path = args.dataset or Path(trained.config.get("data", {}).get("path", ""))
    if not str(data_path) or not Path(data_path).is_file():
        raise DataError(args.run / "config.json", f"training dataset {data_path} not found",
                        column="data.path", expected="an existing NPZ (or pass --dataset)")
    ds = load_dataset(data_path)
    human_grasp = ds.joints[:, N_REACH - 1, HAND].mean(axis=0)
    return heuristic_reach(ds.joints, human_grasp + offset)


def _synth_reach(offset: np.ndarray, seed: int) -> np.ndarray:
    """Reach of one :func:`drinklib.synth.protocol.synthesize_trial` demonstration (a sampled synthetic
    participant) to its grid centre + offset, time-normalised like the dataset."""
    from drinklib.synth.protocol import bottle_grid, normalised_trial, sample_participant, synthesize_trial

    rng = np.random.default_rng(seed)
    participant = sample_participant(rng, "retarget")
    trial = synthesize_trial(participant, bottle_grid(participant).mean(axis=0) + offset, rng)
    return normalised_trial(trial)[0][:N_REACH]


def run(args) -> int:
    from drinklib.robot.export import export_trajectory
    from drinklib.robot.retarget import retarget
    from drinklib.robot.safety import SafetyError
    from drinklib.robot.scene import Scene

    scene = Scene.from_json(args.scene) if args.scene else Scene()
    if args.mouth:
        scene = dataclasses.replace(scene, mouth=tuple(args.mouth))
    if args.bottle:
        bottle = np.array([args.bottle[0], args.bottle[1], scene.bottles[0, 2]])
    else:
        bottle = scene.bottles[1]
    if args.traj:
        human, source = _load_traj(args.traj, args.index), f"{args.traj} [{args.index}]"
    else:
        human, source = _generate(args, scene, bottle)
    result = retarget(human, scene, bottle=bottle, duration_s=args.duration)
    err = result.pos_error_m * 1e3
    print(f"retargeted {len(human)} frames in {result.solve_time_s * 1e3:.0f} ms; tool position "
          f"error mean {err.mean():.3f} mm, max {err.max():.3f} mm; duration "
          f"{result.trajectory.duration_s:.2f} s")
    try:
        files = export_trajectory(args.out, result.trajectory, scene, mode=args.mode,
                                  source=source)
    except SafetyError as exc:
        print(f"drinklib retarget: {exc}", file=sys.stderr)
        return 3
    with atomic_write(Path(args.out) / "retarget.npz", "wb") as f:
        np.savez(f, human_joints=human, t=result.trajectory.t, q=result.trajectory.q,
                 target_xyz=result.target_xyz, tool_xyz=result.tool_xyz,
                 pos_error_m=result.pos_error_m, tilt=result.tilt, bottle=bottle,
                 synthetic_reach=np.asarray(args.run is not None), source=np.asarray(source))
    r = files.report
    print(f"safety: peak speed {r.peak_speed:.2f} rad/s, peak accel {r.peak_accel:.2f} rad/s^2, "
          f"lowest frame {r.lowest_z:.3f} m, closest to mouth {r.closest_to_mouth:.3f} m")
    for p in (files.joints_csv, files.tool_csv, files.urscript, files.rtde_script):
        print(f"wrote {p}")
    return 0
