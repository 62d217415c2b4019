"""``drinklib synth``: the paper's protocol, synthesised (SYNTHETIC data, labelled as such)."""

from __future__ import annotations

import time
from pathlib import Path

from drinklib.commands.arguments import int_in, nonnegative_int, positive_int
from drinklib.fileio import FileSet
from drinklib.synth.protocol import generate_protocol


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "synth",
        help="write the SYNTHETIC 5 x 6 x 10 drinking protocol as MetaMotion CSVs",
        description="Synthesise the paper's protocol (participants x bottle positions on a 2-by-3 "
        "desk grid x demonstrations): three MetaMotion Euler CSVs, session.json and "
        "ground-truth joints per trial. The data is synthetic and says so.",
    )
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument(
        "--seed",
        type=nonnegative_int,
        default=0,
        help="seeds every participant, motion and sensor draw",
    )
    parser.add_argument(
        "--participants", type=positive_int, default=5, help="SYNTHETIC participants"
    )
    parser.add_argument(
        "--bottles", type=int_in(1, 6), default=6, help="bottle positions (at most 6)"
    )
    parser.add_argument("--demos", type=positive_int, default=10, help="demonstrations per bottle")
    parser.set_defaults(func=run)


def run(args) -> int:
    start = time.perf_counter()
    # The protocol is written into a hidden staging folder in --out and moved into place
    # when complete: a kill or a full disk never leaves a protocol with trials missing.
    with FileSet() as outputs:
        result = generate_protocol(
            outputs.stage_directory(args.out),
            seed=args.seed,
            n_participants=args.participants,
            n_bottles=args.bottles,
            n_demos=args.demos,
        )
    print(
        f"SYNTHETIC protocol: {len(result.trial_dirs)} trials written to {args.out} "
        f"in {time.perf_counter() - start:.1f} s"
    )
    return 0
