"""``drinklib crossval``: every method on the same participant splits, several seeds, statistics."""

from __future__ import annotations

import argparse
from pathlib import Path

from drinklib.commands.arguments import int_in, job_count, positive_int
from drinklib.errors import DataError
from drinklib.learn.run import TrainConfig
from drinklib.prep.dataset import load_dataset
from drinklib.studies.crossval import crossval


def folds_argument(text: str) -> int | None:
    """``loo`` (None) or a fold count >= 2."""
    if text == "loo":
        return None
    try:
        k = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected 'loo' or an integer >= 2") from None
    if k < 2:
        raise argparse.ArgumentTypeError(f"{k}: expected 'loo' or an integer >= 2")
    return k


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "crossval",
        help="cross-validate the default model, the paper config, the siMLPe peer "
        "and every baseline on held-out participants",
        description="Leave-one-participant-out (or K participant folds) over several seeds, all "
        "methods on the same splits, in parallel: per-trial errors, per-participant "
        "means, paired Wilcoxon tests and cluster-bootstrap CIs against the model, "
        "naturalness beside the human IQR and the grouped discriminator. Writes "
        "OUT/crossval.json and OUT/crossval.md (tables of docs/results.md). With "
        "--select-texture the model's texture weight is first chosen per fold on "
        "its training participants only (OUT/texture_selection.json and .md). Runs "
        "already in OUT/runs of the same config and data are continued or reused, "
        "so an interrupted command picks up where it stopped.",
    )
    p.add_argument("--data", required=True, type=Path, help="dataset .npz")
    p.add_argument("--out", required=True, type=Path, help="output directory")
    p.add_argument(
        "--folds",
        type=folds_argument,
        default=None,
        help="'loo' or K participant folds (default: loo)",
    )
    p.add_argument("--seeds", type=int_in(1, 100), default=3, help="training seeds per split")
    p.add_argument(
        "--jobs", type=job_count, default=1, help="parallel processes (joblib; -1 = all cores)"
    )
    p.add_argument(
        "--select-texture",
        action="store_true",
        help="choose the model's texture weight per fold by leave-one-participant-out "
        "inside its training participants (seed 0) before the comparison",
    )
    p.add_argument(
        "--pretrain-data",
        type=Path,
        default=None,
        help="dataset .npz of another arm task (e.g. drinklib preprocess --task comb): "
        "the default model is pretrained on its trials of each run's training "
        "participants first (TrainConfig.pretrain_data); the other learned "
        "methods are not",
    )
    p.add_argument(
        "--shots",
        type=shots_argument,
        nargs="+",
        default=None,
        metavar="K",
        help="the K-shot personalisation study instead (e.g. --shots 0 1 2 3): per "
        "held-out arm, K of its trials are the demonstrations and the rest are "
        "generated, beside the person-blind methods, the naive K-shot mean and "
        "the oracle (OUT/shots.json, OUT/shots.md, OUT/error_vs_k.*)",
    )
    p.add_argument(
        "--draws",
        type=positive_int,
        default=3,
        help="with --shots: random draws of the demonstrations per arm and K",
    )
    p.set_defaults(func=run)


def shots_argument(text: str) -> int:
    """K demonstrations: an integer in 0..3 (the study fits shrinkage for K <= 3)."""
    try:
        k = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer 0-3") from None
    if not 0 <= k <= 3:
        raise argparse.ArgumentTypeError(f"{k}: expected an integer 0-3")
    return k


def check_folds(folds: int | None, data: Path) -> None:
    """Refuse more participant folds than the dataset has participants (a fold per participant
    is ``loo``), before anything is trained; DataError naming the option."""
    if folds is None:
        return
    participants = sorted(set(load_dataset(data).participant.tolist()))
    if folds > len(participants):
        raise DataError(
            "command line",
            f"option --folds {folds} with {len(participants)} participants in {data}",
            expected=f"at most {len(participants)} participant folds, or loo",
        )


def _can_render() -> bool:
    """kaleido's PNG export needs Chromium (make test / make demo install it as root)."""
    import shutil

    return shutil.which("chromium") is not None or shutil.which("chromium-browser") is not None


def _shots(args) -> int:
    from drinklib.studies.shots import shots_study

    summary = shots_study(
        args.data,
        args.out,
        folds=args.folds,
        seeds=args.seeds,
        shots=args.shots,
        draws=args.draws,
        jobs=args.jobs,
        train=TrainConfig(pretrain_data=args.pretrain_data),
    )
    for task, block in summary["errors"].items():
        for k, row in block["by_k"].items():
            if "vs_naive" in row and row["vs_naive"]["ratio"] is not None:
                print(
                    f"{task}, K={k}: personalised / naive {row['vs_naive']['ratio']:.3f}, "
                    f"/ best person-blind {row['vs_best_person_blind']['ratio']:.3f}"
                )
    from drinklib.viz.personal_plots import error_vs_k_figure
    from drinklib.viz.plots import write_figure

    png, _ = write_figure(
        error_vs_k_figure(summary),
        args.out,
        "error_vs_k",
        width=1200,
        height=550,
        png=_can_render(),
    )
    print(
        f"wrote {args.out / 'shots.json'}, {args.out / 'shots.md'} and the figure "
        f"{png or args.out / 'error_vs_k.html'}"
    )
    return 0


def run(args) -> int:
    check_folds(args.folds, args.data)
    if args.shots is not None:
        return _shots(args)
    config = TrainConfig(pretrain_data=args.pretrain_data)
    result = crossval(
        args.data,
        args.out,
        folds=args.folds,
        seeds=args.seeds,
        jobs=args.jobs,
        config=config,
        select=args.select_texture,
    )
    if args.select_texture:
        print(f"texture chosen per fold: {result.model_texture}")
    print(
        f"model MPJPE {result.model.mpjpe_mm:.1f} mm; "
        f"{result.ratio_to_best_non_learned:.3f} x {result.best_non_learned}"
    )
    print(f"wrote {args.out / 'crossval.json'} and {args.out / 'crossval.md'}")
    return 0
