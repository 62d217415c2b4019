"""Sweep: every default-grid bottle x every participant of a landmarks run, retargeted and exported
with the clearance checks (issue 21).

For each participant of ``--run`` (a ``drinklib train --condition landmarks`` run; its training
participants and the population median) and each of the 6 default-grid bottles: the whole motion
is generated (:func:`drinklib.app.bottle_app.generate_for_scene`, as ``drinklib retarget --run``),
retargeted (:func:`drinklib.robot.retarget.retarget`) and exported
(:func:`drinklib.robot.export.export_trajectory`, which refuses anything closer than the clearance
limits on the streamed servo path) into a temporary directory. Prints one line per motion (exported:
the smallest clearances to the body (5 cm-bound capsules), of the fingers / bottle to anything but the
head, to the desk and between links, and the duration; refused: the one-line reason) and a summary.

    .venv/bin/python benchmarks/clearance_grid.py --run outputs/R1_landmarks
"""

from __future__ import annotations

import argparse
import collections
import tempfile
import time

import numpy as np
import torch
from drinklib.app.bottle_app import generate_for_scene
from drinklib.errors import SafetyError
from drinklib.learn.landmark_train import POPULATION, load_landmark_run
from drinklib.robot.export import export_trajectory
from drinklib.robot.retarget import retarget
from drinklib.robot.scene import Scene
from drinklib.robot.ur5e import UR5e


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", required=True, help="landmarks run directory")
    parser.add_argument(
        "--participants", nargs="*", help="default: all of the run and the population"
    )
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    run, scene, robot = load_landmark_run(args.run), Scene(), UR5e()
    people = args.participants or sorted(run.profiles, key=lambda p: (p != POPULATION, p))
    refused, exported, durations = collections.Counter(), collections.Counter(), []
    start = time.perf_counter()
    for who in people:
        for b in range(len(scene.bottles)):
            motion, _, _ = generate_for_scene(
                run, scene, who, scene.desk.to_desk(scene.bottles[b]), scene.mouth_xyz
            )
            try:
                res = retarget(
                    np.asarray(motion, dtype=float), scene, bottle=scene.bottles[b], robot=robot
                )
                with tempfile.TemporaryDirectory() as out:
                    rep = export_trajectory(out, res.trajectory, scene, robot=robot).report
            except SafetyError as exc:
                refused[who] += 1
                print(f"{who} bottle {b}: REFUSED {exc}")
                continue
            exported[who] += 1
            durations.append(res.trajectory.duration_s)
            print(
                f"{who} bottle {b}: exported, body {rep.body_clearance:.3f} m, gripper-head "
                f"{rep.gripper_head_clearance:.3f} m, fingers/bottle "
                f"{rep.tool_clearance:.3f} m, desk {rep.desk_clearance:.3f} m, self {rep.self_clearance:.3f} m, "
                f"duration {res.trajectory.duration_s:.1f} s, tool error {res.pos_error_m.max() * 1e3:.2f} mm"
            )
    total = sum(exported.values()) + sum(refused.values())
    print(
        f"{sum(exported.values())}/{total} exported in {time.perf_counter() - start:.0f} s; "
        f"population refused {refused[POPULATION]}/6"
    )
    if durations:
        print(
            f"duration median {np.median(durations):.1f} s [{min(durations):.1f}, {max(durations):.1f}]"
        )
    for who in people:
        print(f"  {who}: {exported[who]} exported, {refused[who]} refused")


if __name__ == "__main__":
    main()
