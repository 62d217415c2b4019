"""``drinklib evaluate``: MPJPE of a run and the baselines on unseen trials, as JSON."""

from __future__ import annotations

import json


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("evaluate", help="evaluate a trained run against the baselines")
    p.add_argument("--run", required=True, help="run directory from drinklib train")
    p.add_argument("--data", required=True, help="evaluation set: any dataset .npz (the run's own: its held-out "
                        "trials; another: all of it); baselines are fitted on the run's "
                        "training trials")
    p.add_argument("--participants", nargs="*", default=None,
                   help="evaluate on these participants (default: the run's held-out trials)")
    p.add_argument("--extra-run", action="append", default=[],
                   help="another run reported as a baseline (e.g. the one-shot ablation)")
    p.add_argument("--json", required=True, help="output JSON file")
    p.add_argument("--figures", default=None, help="directory for results table and plot")
    p.set_defaults(func=run)


def run(args) -> int:
    from drinklib.learn.evaluate import evaluate_run, evaluation_figures, markdown_table
    from drinklib.fileio import atomic_write_text

    if args.figures:
        result, paths = evaluation_figures(args.run, args.data, args.figures, args.participants,
                                           extra_runs=args.extra_run)
    else:
        result, paths = evaluate_run(args.run, args.data, args.participants,
                                     extra_runs=args.extra_run), []
    atomic_write_text(args.json, json.dumps(result, indent=2))
    print(markdown_table(result))
    for p in [args.json, *paths]:
        print(f"wrote {p}")
    return 0
