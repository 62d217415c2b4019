"""``drinklib figures``: regenerate every figure (PNG at 2x, SVG, HTML) and the index
``README.md``."""

from __future__ import annotations

import glob
import time
from pathlib import Path

from drinklib.app.figures import make_figures
from drinklib.commands.arguments import nonnegative_int
from drinklib.errors import DataError
from drinklib.prep.dataset import load_dataset

DEFAULT_OUT = Path("outputs") / "figures"
"""Where figures go by default: git-ignored, so that a default (SYNTHETIC) call leaves the
committed real-data ``figures/`` alone."""
REAL_TAG = "| real (UE-ADL) |"
"""How the index (``README.md``, :func:`drinklib.app.figures.write_index`) marks a real figure."""


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "figures",
        help="regenerate the paper's figures (PNG + SVG + HTML) and figures/README.md",
        description="Make the Fig. 1 panels, the Fig. 2 architecture diagram, Fig. 3 (GNN vs "
        "joint-space IK vs straight line vs human, side projections) and the results "
        "figure from a trained run, or from a default run trained on the SYNTHETIC "
        "protocol when --run is not given; the results figure can come from other "
        "runs (e.g. a participant cross-fit on real UE-ADL data).",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=DEFAULT_OUT,
        help="output directory (the committed real-data figures are in figures/: "
        "SYNTHETIC figures are not written over real ones without --force)",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="write SYNTHETIC figures into a folder whose index lists real-data "
        "ones, replacing them",
    )
    parser.add_argument("--run", type=Path, default=None, help="run directory (drinklib train)")
    parser.add_argument(
        "--data",
        type=Path,
        default=None,
        help="the dataset NPZ the run was trained on (required with --run)",
    )
    parser.add_argument(
        "--results-runs",
        nargs="+",
        default=None,
        metavar="RUN",
        help="runs (or glob patterns) whose held-out participants the results "
        "figure shows (default: --run / the default run)",
    )
    parser.add_argument(
        "--results-data",
        type=Path,
        default=None,
        help="the dataset NPZ the --results-runs were trained on (default: --data)",
    )
    parser.add_argument(
        "--crossval",
        type=Path,
        default=None,
        metavar="CROSSVAL_JSON",
        help="a drinklib crossval result (OUT/crossval.json): adds the accuracy "
        "vs naturalness figure (default: none)",
    )
    parser.add_argument(
        "--work",
        type=Path,
        default=None,
        help="where the default run is trained (default: outputs/figures_run/{smoke,full})",
    )
    parser.add_argument("--smoke", action="store_true", help="tiny default run (seconds)")
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the default run")
    parser.set_defaults(func=run)


def refuse_synthetic_over_real(args) -> None:
    """DataError when this call would make SYNTHETIC figures (no ``--run``: the default run is
    trained on the synthetic protocol; or a synthetic ``--data``) in a folder whose index lists
    real-data figures, unless ``--force``; checked before anything is trained or written."""
    index = Path(args.out) / "README.md"
    if args.force or not index.is_file() or REAL_TAG not in index.read_text(errors="replace"):
        return
    synthetic = args.run is None or bool(load_dataset(args.data).synthetic.any())
    if synthetic:
        raise DataError(
            index,
            "lists figures made from real UE-ADL data; SYNTHETIC figures would replace them",
            expected="another --out (default outputs/figures), --run/--data of a "
            "real-data run, or --force",
        )


def run(args) -> int:
    if (args.run is None) != (args.data is None):
        print("drinklib figures: give --run and --data together (or neither)")
        return 2
    refuse_synthetic_over_real(args)
    results_runs = None
    if args.results_runs:
        results_runs = [
            Path(p)
            for pattern in args.results_runs
            for p in (sorted(glob.glob(pattern)) or [pattern])
        ]
    start = time.perf_counter()
    entries = make_figures(
        args.out,
        args.run,
        args.data,
        smoke=args.smoke,
        seed=args.seed,
        work_dir=args.work,
        results_runs=results_runs,
        results_data=args.results_data,
        crossval_json=args.crossval,
    )
    for e in entries:
        print(f"{e.png}  ({e.seconds:.1f} s, {e.data})")
    seconds = time.perf_counter() - start
    print(f"{len(entries)} figures and {args.out / 'README.md'} in {seconds:.1f} s")
    return 0
