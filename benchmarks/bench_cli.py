"""Benchmark: wall time of the ``drinklib`` console script, start-up and one ``retarget`` export.

Each command runs as its own process (what a user waits for: interpreter start, imports, work,
files written), ``--repeats`` times; the script prints the median wall time of each and its ratio
to a baseline measured the same way in the same call: ``python -c "import drinklib"`` (the
package alone), with ``python -c "import torch"`` as the floor of any command that needs torch
(retargeting does: the UR5e kinematics). Commands:

* ``drinklib --help`` (imports no command module);
* ``drinklib retarget --traj ONE.npz`` (one given 150-frame motion -> checked UR5e files);
* ``drinklib retarget --run RUN`` (a landmarks run generates the motion, then the same export).

The inputs are SYNTHETIC: a toy dataset (drinklib.prep.dataset.toy_dataset, seed 0) and, unless
``--run`` is given, a landmarks run trained on it for a few epochs (not timed). Target: the
``retarget`` export < 3 s wall on a quiet machine; the load average is printed with the numbers,
since on a shared machine they scale with it.

    .venv/bin/python benchmarks/bench_cli.py [--repeats 5] [--run LANDMARKS_RUN] [--traj-only]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TARGET_S = 3.0
"""s, wall time of one ``drinklib retarget`` export (issue 23)."""


SCENE = ("--bottle", "0.35", "0.47", "--mouth", "0.05", "0.66", "0.43")
"""Bottle (x, y) and mouth (x, y, z) in the robot base frame, m, for ``retarget --run``: a
reachable drink for the toy run."""


def timed(argv: list[str], repeats: int) -> tuple[float, float]:
    """Median wall time and median CPU time (user + system of the process), s, of running
    ``argv`` ``repeats`` times; the command must succeed. On a loaded machine the CPU time is
    the steadier of the two (the wall time also counts the waits for a core)."""
    walls, cpus = [], []
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        done = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        walls.append(time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        if done.returncode:
            sys.exit(f"{' '.join(argv)} exited {done.returncode}: {done.stderr.strip()[-500:]}")
    return statistics.median(walls), statistics.median(cpus)


def inputs(work: Path, run: Path | None, train: bool = True) -> tuple[Path, Path | None]:
    """(one-motion NPZ, landmarks run or None without ``train``) for the retarget commands, made
    in ``work``."""
    from drinklib.prep.dataset import save_dataset, toy_dataset

    ds = toy_dataset(np.random.default_rng(0), 3, 4)
    traj = work / "one_motion.npz"
    np.savez(traj, joints=ds.joints[0])
    if run is None and train:
        from drinklib.learn.landmark_train import LandmarkConfig, train_landmarks

        data = save_dataset(work / "toy_synthetic.npz", **ds.arrays())
        run = train_landmarks(LandmarkConfig(epochs=30), data, work / "run")
    return traj, run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--run", type=Path, help="a landmarks run (default: a tiny one is trained)")
    parser.add_argument(
        "--traj-only", action="store_true", help="time only the --traj export (no run is trained)"
    )
    args = parser.parse_args()
    py, cli = sys.executable, [sys.executable, "-m", "drinklib.cli"]
    with tempfile.TemporaryDirectory(prefix="bench_cli_") as tmp:
        work = Path(tmp)
        traj, run = inputs(work, args.run, train=not args.traj_only)
        commands = {
            'python -c "import drinklib" (baseline)': [py, "-c", "import drinklib"],
            'python -c "import torch" (floor)': [py, "-c", "import torch"],
            "drinklib --help": [*cli, "--help"],
            "drinklib retarget --traj (one motion)": [
                *cli,
                "retarget",
                "--traj",
                str(traj),
                "--out",
                str(work / "out_traj"),
            ],
            "drinklib retarget --run (one motion)": [
                *cli,
                "retarget",
                "--run",
                str(run),
                *SCENE,
                "--out",
                str(work / "out_run"),
            ],
        }
        if run is None:
            del commands["drinklib retarget --run (one motion)"]
        print(
            f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at the start; "
            f"medians of {args.repeats} runs",
            flush=True,
        )
        medians = {}
        for name, argv in commands.items():
            medians[name] = wall, cpu = timed(argv, args.repeats)
            base = next(iter(medians.values()))
            print(
                f"{name:<42} wall {wall:7.2f} s ({wall / base[0]:6.1f}x baseline)  "
                f"CPU {cpu:7.2f} s ({cpu / max(base[1], 1e-3):6.1f}x)",
                flush=True,
            )
        print(f"load average {os.getloadavg()[0]:.1f} at the end")
    for name, (wall, cpu) in medians.items():
        if "retarget" in name:
            verdict = "met" if wall < TARGET_S else "NOT met"
            print(
                f"{name}: {wall:.2f} s wall, {cpu:.2f} s CPU (median of {args.repeats}); "
                f"target < {TARGET_S:g} s wall on a quiet machine: {verdict}"
            )


if __name__ == "__main__":
    main()
