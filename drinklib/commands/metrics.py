"""``drinklib metrics``: human-likeness metrics of any trajectory CSV (columns t,x,y,z in s and m)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from drinklib.analysis.metrics import trajectory_metrics
from drinklib.fileio import atomic_write_text
from drinklib.io.trajectory_csv import read_trajectory_csv


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "metrics", help="smoothness / path-shape metrics of a trajectory CSV",
        description="Compute SPARC, LDLJ, speed peaks, minimum-jerk fit, curvature, straightness "
                    "and hysteresis for a CSV with header t,x,y,z (seconds, metres).")
    parser.add_argument("--traj", type=Path, required=True, help="CSV with columns t,x,y,z")
    parser.add_argument("--json", type=Path, default=None,
                        help="write the metrics here (default: print only)")
    parser.set_defaults(func=run)


def run(args) -> int:
    t, positions = read_trajectory_csv(args.traj)
    metrics = trajectory_metrics(t, positions)
    # Strict JSON has no NaN / Infinity: a metric undefined for this path (e.g. the out-and-back
    # ones of a one-way path, or straightness of a closed loop) is written as null.
    result = {"file": str(args.traj),
              "metrics": {k: (float(v) if math.isfinite(v) else None) for k, v in metrics.items()}}
    text = json.dumps(result, indent=2, allow_nan=False) + "\n"
    if args.json:
        atomic_write_text(args.json, text)
    print(text, end="")
    return 0
