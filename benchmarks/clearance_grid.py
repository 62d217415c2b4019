"""Sweep: every default-grid bottle x every participant of a landmarks run, retargeted and exported
with the clearance checks (issue 21).

For each participant of ``--run`` (a ``drinklib train --condition landmarks`` run; its training
participants and the population median) and each of the 6 default-grid bottles: the whole motion
is generated (:func:`drinklib.app.bottle_app.generate_for_scene`, as ``drinklib retarget --run``),
retargeted (:func:`drinklib.robot.retarget.retarget`) and exported
(:func:`drinklib.robot.export.export_trajectory`, which refuses anything closer than the clearance
limits on the streamed servo path) into a temporary directory. Prints one line per motion
(exported: the smallest clearances to the body (5 cm-bound capsules), of the fingers / bottle to
anything but the head, to the desk and between links, and the duration; refused: the one-line
reason) and a summary: every participant's reach + drink durations (min / median / max) and their
ratio to the human median reach + drink of ``--human`` (``phase_durations_s[:, :2].sum(1)`` of a
preprocessed dataset; issue 21's target is at most 2x). ``--style-seeds 0 1 2`` adds each
default-grid bottle x each sampled human style (:class:`drinklib.learn.personal_generate.Style`,
the run's ``personal_prior.npz``; ``drinklib personalise`` writes it) on the population landmarks,
listed as ``style N``.

    .venv/bin/python benchmarks/clearance_grid.py --run outputs/R1_landmarks \
        --human outputs/final/ue_adl.npz [--style-seeds 0 1 2]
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
    parser.add_argument(
        "--human", help="preprocessed dataset (.npz) for the human median reach + drink duration"
    )
    parser.add_argument(
        "--style-seeds",
        nargs="*",
        type=int,
        default=[],
        help="sampled human styles (seeds) to add, each on the population landmarks",
    )
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    run, scene, robot = load_landmark_run(args.run), Scene(), UR5e()
    people = args.participants
    if people is None:
        people = sorted(run.profiles, key=lambda p: (p != POPULATION, p))
    styles = {who: (who, None) for who in people}
    if args.style_seeds:
        from drinklib.learn.personal_generate import Style

        styles.update(
            {f"style {s}": (POPULATION, Style.load(args.run, seed=s)) for s in args.style_seeds}
        )
    people = list(styles)
    refused, exported, durations = collections.Counter(), collections.Counter(), []
    per_person = collections.defaultdict(list)
    start = time.perf_counter()
    for who in people:
        landmarks_of, style = styles[who]
        for b in range(len(scene.bottles)):
            motion, _, _ = generate_for_scene(
                run,
                scene,
                landmarks_of,
                scene.desk.to_desk(scene.bottles[b]),
                scene.mouth_xyz,
                style,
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
            per_person[who].append(res.trajectory.duration_s)
            print(
                f"{who} bottle {b}: exported, body {rep.body_clearance:.3f} m, gripper-head "
                f"{rep.gripper_head_clearance:.3f} m, fingers/bottle "
                f"{rep.tool_clearance:.3f} m, desk {rep.desk_clearance:.3f} m, self "
                f"{rep.self_clearance:.3f} m, duration {res.trajectory.duration_s:.2f} s, "
                f"tool error {res.pos_error_m.max() * 1e3:.2f} mm"
            )
    total = sum(exported.values()) + sum(refused.values())
    print(
        f"{sum(exported.values())}/{total} exported in {time.perf_counter() - start:.0f} s; "
        f"population refused {refused[POPULATION]}/6"
    )
    if durations:
        print(
            f"duration median {np.median(durations):.2f} s "
            f"[{min(durations):.2f}, {max(durations):.2f}]"
        )
    human = _human_median(args.human)
    for who in people:
        print(f"  {who}: {exported[who]} exported, {refused[who]} refused", end="")
        d = per_person[who]
        if d:
            ratio = f" ({np.median(d) / human:.2f}x the human {human:.2f} s)" if human else ""
            print(
                f"; reach + drink {min(d):.2f} / {np.median(d):.2f} / {max(d):.2f} s "
                f"(min / median / max){ratio}",
                end="",
            )
        print()


def _human_median(path) -> float | None:
    """s, the median reach + drink duration of a preprocessed dataset (None without one)."""
    if not path:
        return None
    from drinklib.prep.dataset import load_dataset

    return float(np.median(load_dataset(path).phase_durations_s[:, :2].sum(axis=1)))


if __name__ == "__main__":
    main()
