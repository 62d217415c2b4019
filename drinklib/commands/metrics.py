"""``drinklib metrics``: human-likeness metrics of any trajectory CSV (columns t,x,y,z in s and
m)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from drinklib.analysis.metrics import trajectory_metrics
from drinklib.fileio import atomic_write_text
from drinklib.io.trajectory_csv import read_trajectory_csv
from drinklib.signals import resample_uniform


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "metrics",
        help="smoothness / path-shape metrics of a trajectory CSV",
        description="Compute SPARC, LDLJ, speed peaks, minimum-jerk fit, curvature, straightness "
        "and hysteresis for a CSV with header t,x,y,z (seconds, metres), e.g. "
        "drinklib retarget's tool CSV; uneven time steps are resampled onto a uniform "
        "grid (cubic spline, the median step), times must strictly increase.",
    )
    parser.add_argument("--traj", type=Path, required=True, help="CSV with columns t,x,y,z")
    parser.add_argument(
        "--json", type=Path, default=None, help="write the metrics here (default: print only)"
    )
    parser.set_defaults(func=run)


def run(args) -> int:
    t, positions = read_trajectory_csv(args.traj, uniform=False)
    resampled = not np.allclose(np.diff(t), np.median(np.diff(t)), rtol=0.01, atol=0.0)
    if resampled:  # e.g. drinklib's own tool CSV, retimed to the robot's limits
        t, positions = resample_uniform(t, positions)
    metrics = trajectory_metrics(t, positions)
    # Strict JSON has no NaN / Infinity: a metric undefined for this path (e.g. the out-and-back
    # ones of a one-way path, or straightness of a closed loop) is written as null.
    result = {
        "file": str(args.traj),
        "resampled": (
            f"uneven time steps: cubic spline onto a uniform {t[1] - t[0]:.6g} s "
            "grid (the median step)"
            if resampled
            else None
        ),
        "metrics": {k: (float(v) if math.isfinite(v) else None) for k, v in metrics.items()},
    }
    text = json.dumps(result, indent=2, allow_nan=False) + "\n"
    if args.json:
        atomic_write_text(args.json, text)
    print(text, end="")
    return 0
