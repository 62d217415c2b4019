"""Sweep: every trial of a dataset retargeted to the UR5e and checked as it would be streamed.

For each trial of ``--data`` (metres, body frame, (N, 150, 4, 3)):
:func:`drinklib.robot.retarget.retarget`
onto the default scene's centre bottle, then :func:`drinklib.robot.export.export_trajectory`
(``servoj``; it runs :func:`drinklib.robot.safety.check_trajectory` on the streamed path and
writes nothing unless every check passes) into a temporary directory. Prints how many trials
export, the median / range of the shortest safe durations (s), the largest tool position error
(mm), the refusals by reason, and the wall time (one thread).

    .venv/bin/python benchmarks/sweep_retarget.py --data outputs/final/ue_adl.npz
"""

from __future__ import annotations

import argparse
import collections
import tempfile
import time

import numpy as np
import torch
from drinklib.errors import SafetyError
from drinklib.prep.dataset import load_dataset
from drinklib.robot.export import export_trajectory
from drinklib.robot.retarget import retarget
from drinklib.robot.safety import check_scene
from drinklib.robot.scene import Scene


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="dataset .npz")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    ds = load_dataset(args.data)
    scene = Scene()
    bottle = scene.bottles[1]
    check_scene(scene, bottle)
    durations, errors_mm, refused = [], [], collections.Counter()
    start = time.perf_counter()
    for i in range(len(ds)):
        try:
            result = retarget(np.asarray(ds.joints[i], dtype=float), scene, bottle=bottle)
            with tempfile.TemporaryDirectory() as out:
                export_trajectory(
                    out, result.trajectory, scene, mode="servoj", source=f"{args.data} [{i}]"
                )
        except SafetyError as exc:
            # The reason without the sample and value: refusals of one kind count together.
            refused[str(exc).split(": ", 1)[-1].split(" = ")[0]] += 1
            continue
        durations.append(result.trajectory.duration_s)
        errors_mm.append(float(result.pos_error_m.max()) * 1e3)
    label = "SYNTHETIC " if ds.synthetic.any() else ""
    print(
        f"{len(durations)}/{len(ds)} {label}trials exported in {time.perf_counter() - start:.0f} s"
    )
    if durations:
        print(
            f"shortest safe duration: median {np.median(durations):.1f} s "
            f"[{min(durations):.1f}, {max(durations):.1f}]; largest tool error "
            f"{max(errors_mm):.3f} mm"
        )
    for reason, n in refused.most_common():
        print(f"refused {n}: {reason}")


if __name__ == "__main__":
    main()
