"""``drinklib preprocess``: recordings -> dataset NPZ + JSON report."""

from __future__ import annotations

from pathlib import Path

from drinklib.commands.arguments import nonnegative_int
from drinklib.prep.pipeline import CENTRES, SOURCES, TASKS, preprocess_directory


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "preprocess",
        help="reconstruct, segment and time-normalise a directory of recordings",
        description="Read every trial under --input, reconstruct the arm, split reach / drink / "
        "return and write the 150-sample dataset NPZ plus a JSON report of files read, "
        "rejected (with reasons) and reconstruction errors.",
    )
    parser.add_argument(
        "--source",
        choices=SOURCES,
        required=True,
        help="recording format: UE-ADL Vicon CSVs, C3D files with the UE-ADL marker set "
        "(or one mapped with --markers), or MetaMotion IMU CSVs",
    )
    parser.add_argument("--input", type=Path, required=True, help="directory of recordings")
    parser.add_argument("--out", type=Path, required=True, help="dataset file to write (.npz)")
    parser.add_argument(
        "--report",
        type=Path,
        default=None,
        help="JSON report (default: OUT with suffix .report.json)",
    )
    parser.add_argument(
        "--virtual-imu",
        action="store_true",
        help="ue-adl: also run the IMU path on simulated sensors strapped to each "
        "real trial and report its per-joint error against mocap",
    )
    parser.add_argument(
        "--seed", type=nonnegative_int, default=0, help="seed of the virtual sensors"
    )
    parser.add_argument(
        "--task",
        choices=TASKS,
        default="drink",
        help="ue-adl/c3d: which trials and event definitions: drinking (ADLxxxD...) "
        "or combing hair (ADLxxxC...: onset, head, top, neck, offset)",
    )
    parser.add_argument(
        "--centres",
        choices=CENTRES,
        default="functional",
        help="ue-adl/c3d: elbow and wrist centres fitted from the motion (SCoRE) "
        "or the epicondyle/styloid midpoints of each participant's static trial",
    )
    parser.add_argument(
        "--markers",
        type=Path,
        default=None,
        metavar="MAP.json",
        help="c3d: JSON mapping drinklib marker names onto your labels, "
        '{"markers": {"RSHO1": "your label", ...}} (see docs/c3d.md)',
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.set_defaults(func=run)


def run(args) -> int:
    report = preprocess_directory(
        args.source,
        args.input,
        args.out,
        args.report,
        progress=not args.no_progress,
        virtual_imu=args.virtual_imu,
        seed=args.seed,
        task=args.task,
        centres=args.centres,
        markers=args.markers,
    )
    print(
        f"{report['n_accepted']} of {report['n_found']} {args.task} trials written to {args.out} "
        f"in {report['seconds']:.1f} s"
    )
    for joint, row in report.get("anatomical_summary", {}).items():
        print(
            f"anatomical check, {joint}: median {row['median_mm']:.1f} mm from the static "
            "trial's midpoint "
            f"over {row['n']} arms (target <= {row['target_mm']:g} mm: "
            f"{'met' if row['meets_target'] else 'missed'})"
        )
    for item in report.get("anatomical_errors", []):
        print(f"anatomical check skipped: {item['error']}")
    for item in report["rejected"]:
        print(f"rejected: {item['error']}")
    return 0
