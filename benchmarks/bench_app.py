"""Slider update time of the bottle app: human side (landmark generator) and full (+ UR5e).

Targets (issue "Deployment without a human reach"): human-side update < 100 ms, full update
with retargeting and the safety check < 300 ms, one thread. Trains a landmarks run on a SYNTHETIC
toy dataset first (the generator's cost does not depend on how well it is trained), then times
``BottleApp.update`` at random desk positions (seeded) and prints the medians, the share of the
update spent in each step, and the ratio to the targets.

    .venv/bin/python benchmarks/bench_app.py [--repeats 30] [--best-of 3]

``--best-of K`` updates each position K times and keeps the fastest (wall and CPU time each), so
that a machine shared with other work measures closer to a quiet one.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from drinklib.app.bottle_app import DESK_X_RANGE_M, DESK_Y_RANGE_M, BottleApp
from drinklib.learn.landmark_train import LandmarkConfig, train_landmarks
from drinklib.prep.dataset import save_dataset, toy_dataset

HUMAN_TARGET_S, FULL_TARGET_S = 0.100, 0.300


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30, help="updates per measurement")
    parser.add_argument("--seed", type=int, default=0, help="seeds data, run and positions")
    parser.add_argument(
        "--best-of",
        type=int,
        default=1,
        help="updates per position, the fastest kept (a loaded machine only ever slows one down)",
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        data = save_dataset(
            Path(tmp) / "toy.npz", **toy_dataset(np.random.default_rng(args.seed), 4, 6).arrays()
        )
        app = BottleApp(
            train_landmarks(LandmarkConfig(epochs=50, seed=args.seed), data, Path(tmp) / "run")
        )
        rng = np.random.default_rng(args.seed)
        app.update((0.0, 0.0))  # URDF load, first-call allocations
        for robot, target, label in (
            (False, HUMAN_TARGET_S, "human side"),
            (True, FULL_TARGET_S, "full (+ retarget + safety)"),
        ):
            rows, cpu = [], []
            for _ in range(args.repeats):
                xy = (rng.uniform(*DESK_X_RANGE_M), rng.uniform(*DESK_Y_RANGE_M))
                runs = []
                for _ in range(max(args.best_of, 1)):
                    c0 = time.process_time()
                    timings = app.update(xy, robot=robot).timings_s
                    runs.append((timings["total"], time.process_time() - c0, timings))
                rows.append(min(runs, key=lambda r: r[0])[2])
                cpu.append(min(r[1] for r in runs))
            total = float(np.median([r["total"] for r in rows]))
            # A refused motion has no safety step: each step's median is over the updates that
            # ran it (how many, when not all).
            keys = list(dict.fromkeys(k for r in rows for k in r if k != "total"))
            steps = ", ".join(
                f"{k} {1e3 * np.median([r[k] for r in rows if k in r]):.1f} ms"
                + ("" if all(k in r for r in rows) else f" over {sum(k in r for r in rows)}")
                for k in keys
            )
            print(
                f"{label}: median {1e3 * total:.1f} ms over {args.repeats} updates "
                f"({steps}); target {1e3 * target:.0f} ms, ratio {total / target:.2f}; "
                f"CPU time median {1e3 * np.median(cpu):.1f} ms (less sensitive to load)"
            )


if __name__ == "__main__":
    main()
