"""``drinklib evaluate``: MPJPE of a run and the baselines on unseen trials, as JSON."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from drinklib.commands.arguments import positive_int
from drinklib.errors import DataError
from drinklib.fileio import FileSet
from drinklib.learn.evaluate import evaluate_run, evaluation_figures, markdown_table
from drinklib.learn.landmark_train import CONDITION as LANDMARKS
from drinklib.learn.landmark_train import run_condition
from drinklib.prep.dataset import bottle_splits, load_dataset, participant_splits
from drinklib.studies.landmark_study import evaluate_landmark_run, run_study
from drinklib.studies.reports import landmark_run_markdown


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "evaluate",
        help="evaluate a trained run against the baselines",
        description="MPJPE (mm) of a trained run and of the baselines on unseen trials, written "
        "as JSON and printed as a table; optionally the results table (markdown, CSV) "
        "and a generated-vs-true plot.",
    )
    p.add_argument(
        "--run", help="run directory from drinklib train (required unless --landmark-study)"
    )
    p.add_argument(
        "--data",
        required=True,
        help="evaluation set: any dataset .npz (the run's own: its held-out trials; "
        "another: all of it); baselines are fitted on the run's training trials",
    )
    p.add_argument(
        "--participants",
        nargs="*",
        default=None,
        help="evaluate on these participants (default: the run's held-out trials)",
    )
    p.add_argument(
        "--extra-run",
        action="append",
        default=[],
        help="another run reported as a baseline (e.g. the one-shot ablation); repeatable",
    )
    p.add_argument("--json", help="output JSON file (required unless --landmark-study)")
    p.add_argument(
        "--figures",
        default=None,
        help="directory for the results table and plot (default: none written)",
    )
    p.add_argument(
        "--landmark-study",
        type=Path,
        metavar="OUT_DIR",
        help="instead of one run: the cross-validated landmark-generator study on "
        "--data (every variant selected on validation participants, the landmark "
        "baselines, durations, naturalness, extrapolation) -> OUT_DIR/study.json",
    )
    p.add_argument(
        "--study-split",
        choices=("participants", "bottles"),
        default="participants",
        help="--landmark-study test sets: participant folds, or each bottle grid "
        "position held out in turn (synthetic grid)",
    )
    p.add_argument(
        "--folds", type=positive_int, default=4, help="--landmark-study participant folds"
    )
    p.add_argument("--seeds", type=positive_int, default=3, help="--landmark-study seeds")
    p.add_argument(
        "--proxy-epochs",
        type=positive_int,
        default=None,
        help="--landmark-study: also train a reach-conditioned run per split for this "
        "many epochs, for the proxy baseline (min-jerk reach + reach model)",
    )
    p.add_argument(
        "--select-texture",
        action="store_true",
        help="--landmark-study: choose the generator's texture weight per split by "
        "leave-one-participant-out among its non-test participants",
    )
    p.set_defaults(func=run)


def _landmark_study(args) -> int:
    ds = load_dataset(args.data)
    splits = (
        participant_splits(ds, args.folds)
        if args.study_split == "participants"
        else bottle_splits(ds)
    )
    study = run_study(
        args.data,
        args.landmark_study,
        splits,
        seeds=tuple(range(args.seeds)),
        proxy_epochs=args.proxy_epochs,
        progress=True,
        select=args.select_texture,
    )
    for method, row in sorted(study["summary"]["mpjpe"].items(), key=lambda kv: kv[1]["mpjpe_mm"]):
        print(
            f"{method:<45} MPJPE {row['mpjpe_mm']:6.1f} mm (reach {row['reach_mm']:.1f}, "
            f"drink {row['drink_mm']:.1f})"
        )
    print(f"wrote {Path(args.landmark_study) / 'study.json'}")
    return 0


def _warn(result: dict) -> None:
    """The evaluation's one-line warning (a SYNTHETIC-trained run scored on real data), if any."""
    if result.get("warning"):
        print(f"drinklib evaluate: {result['warning']}", file=sys.stderr)


def _evaluate_landmarks(args) -> int:
    result = evaluate_landmark_run(args.run, args.data, args.participants)
    _warn(result)
    table = landmark_run_markdown(result)
    with FileSet() as outputs:  # the JSON and the table appear together or not at all
        outputs.write(args.json, json.dumps(result, indent=2))
        if args.figures:
            outputs.write(Path(args.figures) / "results_landmarks.md", table)
    print(table)
    for p in outputs.written:
        print(f"wrote {p}")
    return 0


def run(args) -> int:
    if args.landmark_study:
        return _landmark_study(args)
    if not args.run or not args.json:
        raise DataError(
            "command line",
            "--run and --json are required",
            expected="--run RUN_DIR --json OUT.json, or --landmark-study OUT_DIR",
        )
    if run_condition(args.run) == LANDMARKS:
        # Scored on the trials a reach run would be (own dataset: held-out; another: all of it),
        # against the landmark baselines.
        return _evaluate_landmarks(args)
    # The JSON, the tables and the plot appear together or not at all: the figures are drawn
    # into a hidden staging folder and moved into --figures with the JSON.
    with FileSet() as outputs:
        if args.figures:
            result, _ = evaluation_figures(
                args.run,
                args.data,
                outputs.stage_directory(args.figures),
                args.participants,
                extra_runs=args.extra_run,
            )
        else:
            result = evaluate_run(args.run, args.data, args.participants, extra_runs=args.extra_run)
        outputs.write(args.json, json.dumps(result, indent=2))
    _warn(result)
    print(markdown_table(result))
    for p in outputs.written:
        print(f"wrote {p}")
    return 0
