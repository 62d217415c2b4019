"""``drinklib figures``: regenerate every figure (PNG at 2x, SVG, HTML) and the index ``README.md``."""

from __future__ import annotations

import glob
import time
from pathlib import Path

from drinklib.app.figures import make_figures
from drinklib.commands.arguments import nonnegative_int


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "figures", help="regenerate the paper's figures (PNG + SVG + HTML) and figures/README.md",
        description="Make the Fig. 1 panels, the Fig. 2 architecture diagram, Fig. 3 (GNN vs "
                    "joint-space IK vs straight line vs human, side projections) and the results "
                    "figure from a trained run, or from a default run trained on the SYNTHETIC "
                    "protocol when --run is not given; the results figure can come from other "
                    "runs (e.g. a participant cross-fit on real UE-ADL data).")
    parser.add_argument("--out", type=Path, default=Path("figures"), help="output directory")
    parser.add_argument("--run", type=Path, default=None, help="run directory (drinklib train)")
    parser.add_argument("--data", type=Path, default=None,
                        help="the dataset NPZ the run was trained on (required with --run)")
    parser.add_argument("--results-runs", nargs="+", default=None, metavar="RUN",
                        help="runs (or glob patterns) whose held-out participants the results "
                             "figure shows (default: --run / the default run)")
    parser.add_argument("--results-data", type=Path, default=None,
                        help="the dataset NPZ the --results-runs were trained on (default: --data)")
    parser.add_argument("--crossval", type=Path, default=None, metavar="CROSSVAL_JSON",
                        help="a drinklib crossval result (OUT/crossval.json): adds the accuracy "
                             "vs naturalness figure (default: none)")
    parser.add_argument("--work", type=Path, default=None,
                        help="where the default run is trained (default: outputs/figures_run/"
                             "{smoke,full})")
    parser.add_argument("--smoke", action="store_true", help="tiny default run (seconds)")
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the default run")
    parser.set_defaults(func=run)


def run(args) -> int:
    if (args.run is None) != (args.data is None):
        print("drinklib figures: give --run and --data together (or neither)")
        return 2
    results_runs = None
    if args.results_runs:
        results_runs = [Path(p) for pattern in args.results_runs
                        for p in (sorted(glob.glob(pattern)) or [pattern])]
    start = time.perf_counter()
    entries = make_figures(args.out, args.run, args.data, smoke=args.smoke, seed=args.seed,
                           work_dir=args.work, results_runs=results_runs,
                           results_data=args.results_data, crossval_json=args.crossval)
    for e in entries:
        print(f"{e.png}  ({e.seconds:.1f} s, {e.data})")
    print(f"{len(entries)} figures and {args.out / 'README.md'} in {time.perf_counter() - start:.1f} s")
    return 0
