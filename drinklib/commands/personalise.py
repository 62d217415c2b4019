"""``drinklib personalise``: fit a run's personalisation prior (``RUN/personal_prior.npz``)."""

from __future__ import annotations

from pathlib import Path

HELP = "fit a trained run's personalisation prior (for generate / retarget --demos, --style-seed)"


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "personalise",
        help=HELP,
        description="Fit what a run needs to generate in a person's style from one to three of "
        "their drinks and to sample human styles: the within-arm transfer map and "
        "the shrinkage toward the population (chosen by leave-one-participant-out on "
        "the run's training participants only), and the between-arm style spread. "
        "Writes RUN/personal_prior.npz. drinklib train does this itself; this command "
        "is for runs trained before it did.",
    )
    p.add_argument("--run", required=True, type=Path, help="run directory (reach or landmarks)")
    p.add_argument(
        "--data",
        required=True,
        type=Path,
        help="the run's own training dataset .npz (its hash is checked)",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    from drinklib.learn.personal_generate import fit_run_prior

    print(f"wrote {fit_run_prior(args.run, args.data)}")
    return 0
