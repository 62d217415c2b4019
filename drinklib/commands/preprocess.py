"""``drinklib preprocess``: recordings -> dataset NPZ + JSON report."""

from __future__ import annotations

from pathlib import Path

from drinklib.prep.pipeline import SOURCES, preprocess_directory


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "preprocess", help="reconstruct, segment and time-normalise a directory of recordings",
        description="Read every trial under --input, reconstruct the arm, split reach / drink / "
                    "return and write the 150-sample dataset NPZ plus a JSON report of files read, "
                    "rejected (with reasons) and reconstruction errors.")
    parser.add_argument("--source", choices=SOURCES, required=True)
    parser.add_argument("--input", type=Path, required=True, help="directory of recordings")
    parser.add_argument("--out", type=Path, required=True, help="dataset file to write (.npz)")
    parser.add_argument("--report", type=Path, default=None,
                        help="JSON report (default: OUT with suffix .report.json)")
    parser.add_argument("--virtual-imu", action="store_true",
                        help="ue-adl: also run the IMU path on simulated sensors strapped to each "
                             "real trial and report its per-joint error against mocap")
    parser.add_argument("--seed", type=int, default=0, help="seed of the virtual sensors")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.set_defaults(func=run)


def run(args) -> int:
    report = preprocess_directory(args.source, args.input, args.out, args.report,
                                  progress=not args.no_progress, virtual_imu=args.virtual_imu,
                                  seed=args.seed)
    print(f"{report['n_accepted']} of {report['n_found']} trials written to {args.out} "
          f"in {report['seconds']:.1f} s")
    for item in report["rejected"]:
        print(f"rejected: {item['error']}")
    return 0
