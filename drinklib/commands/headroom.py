"""``drinklib headroom``: what the data allow on unseen people -- oracles and a learning curve."""

from __future__ import annotations

from pathlib import Path

from drinklib.commands.arguments import int_in, job_count, nonnegative_int, positive_int
from drinklib.conventions import ACCURACY_BAR
from drinklib.learn.settings import MAX_EPOCHS
from drinklib.studies.headroom import CURVE_SIZES, headroom


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "headroom",
        help="oracles and a participant learning curve: how far any generator can "
        "get on people it never saw",
        description="Leave-one-participant-out oracles beside the plain baselines (the person's "
        "own other trials; the single drink and the convex mixture of the other "
        "people's drinks closest to the truth, in hindsight), the duration ceiling, "
        "and the error on each held-out participant against the number of training "
        "participants (templates, warped mean and, with --model-epochs / "
        "--landmark-epochs, the default model and landmark generator), with each "
        "learned method's ratio to its best non-learned baseline extrapolated in "
        "log(people). Writes OUT/headroom.json and OUT/headroom.md; "
        "the model's runs go to OUT/runs and are reused when finished.",
    )
    p.add_argument("--data", required=True, type=Path, help="dataset .npz")
    p.add_argument("--out", required=True, type=Path, help="output directory")
    p.add_argument(
        "--sizes",
        type=positive_int,
        nargs="*",
        default=list(CURVE_SIZES),
        help="training participants per learning-curve fit (none: oracles only)",
    )
    p.add_argument(
        "--draws",
        type=int_in(1, 1000),
        default=2,
        help="random subsets of the other participants per size",
    )
    p.add_argument(
        "--model-epochs",
        type=int_in(1, MAX_EPOCHS),
        default=None,
        help="also train the default model on each subset for this many epochs",
    )
    p.add_argument(
        "--landmark-epochs",
        type=int_in(1, MAX_EPOCHS),
        default=None,
        help="also train the default landmark generator on each subset for this many epochs",
    )
    p.add_argument(
        "--seed", type=nonnegative_int, default=0, help="subsets and model training seed"
    )
    p.add_argument(
        "--jobs", type=job_count, default=1, help="parallel processes (joblib; -1 = all cores)"
    )
    p.set_defaults(func=run)


def run(args) -> int:
    result = headroom(
        args.data,
        args.out,
        sizes=args.sizes,
        draws=args.draws,
        model_epochs=args.model_epochs,
        landmark_epochs=args.landmark_epochs,
        seed=args.seed,
        jobs=args.jobs,
    )
    for key, rows in result.oracles.items():
        if key == "durations":
            continue
        for method, row in rows.items():
            print(f"{key}: {method:<66} {row['mpjpe_mm']:6.1f} mm")
    curve = result.curve
    for learned, ratio in (curve.ratio if curve else {}).items():
        line = (
            f"{learned} / its best non-learned baseline: "
            f"{' '.join(f'{r:.3f}' for r in ratio)} at {curve.sizes} training people"
        )
        trend = curve.ratio_trend.get(learned)
        if trend:
            line += f"; {ACCURACY_BAR} " + (
                "never, on this trend"
                if trend["crossing_n"] is None
                else f"at about {trend['crossing_n']:.2g} participants (extrapolated)"
            )
        print(line)
    print(f"wrote {args.out / 'headroom.json'} and {args.out / 'headroom.md'}")
    return 0
