"""``drinklib figures``: regenerate every figure (PNG + HTML) and the index ``README.md``."""

from __future__ import annotations

import time
from pathlib import Path


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "figures", help="regenerate the paper's figures (PNG + HTML) and figures/README.md",
        description="Make Fig. 1 panels, the architecture shape table, Fig. 3 (GNN vs joint-space "
                    "IK) and the results table from a trained run, or from a default run trained "
                    "on the SYNTHETIC protocol when --run is not given.")
    parser.add_argument("--out", type=Path, default=Path("figures"))
    parser.add_argument("--run", type=Path, default=None, help="run directory (drinklib train)")
    parser.add_argument("--data", type=Path, default=None,
                        help="the dataset NPZ the run was trained on (required with --run)")
    parser.add_argument("--work", type=Path, default=None,
                        help="where the default run is trained (default outputs/figures_run/)")
    parser.add_argument("--smoke", action="store_true", help="tiny default run (seconds)")
    parser.add_argument("--seed", type=int, default=0)
    parser.set_defaults(func=run)


def run(args) -> int:
    from drinklib.app.figures import make_figures

    if (args.run is None) != (args.data is None):
        print("drinklib figures: give --run and --data together (or neither)")
        return 2
    start = time.perf_counter()
    entries = make_figures(args.out, args.run, args.data, smoke=args.smoke, seed=args.seed,
                           work_dir=args.work)
    for e in entries:
        print(f"{e.png}  ({e.seconds:.1f} s, {e.data})")
    print(f"{len(entries)} figures and {args.out / 'README.md'} in {time.perf_counter() - start:.1f} s")
    return 0
