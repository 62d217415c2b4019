"""``drinklib demo``: the end-to-end pipeline on the embedded default (SYNTHETIC protocol, no
download).

The demo runs the public commands in sequence, exactly as a user would type them (it prints
each one; they are parsed by the command modules themselves, not through :func:`drinklib.cli.main`,
which would make the CLI import itself):

1. ``drinklib synth`` — the paper's 5 participants x 6 bottles x 10 demonstrations, SYNTHETIC,
   as MetaMotion CSVs;
2. ``drinklib preprocess --source metamotion`` — IMU path -> 150-sample dataset + report;
3. ``drinklib train`` — the reach-conditioned STS-GCN (default configuration), with one bottle
   position held out;
4. ``drinklib evaluate`` — MPJPE of the model and the baselines on the held-out bottle;
5. ``drinklib train --condition landmarks`` and ``drinklib evaluate`` — the landmark generator
   (the whole motion from start, bottle, mouth and segment lengths, no human reach), same
   held-out bottle;
6. ``drinklib retarget`` — the landmark run's motion for the scene's bottle and mouth -> a
   checked UR5e trajectory, URScript and a dry-run playback script.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from drinklib.app.workflows import FULL_PROTOCOL, HELD_OUT_BOTTLE
from drinklib.commands import evaluate, preprocess, retarget, synth, train
from drinklib.commands.arguments import nonnegative_int, positive_int

STEPS = (synth, preprocess, train, evaluate, retarget)


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "demo",
        help="end-to-end demo on the embedded SYNTHETIC protocol (no download)",
        description="Run the end-to-end pipeline on the embedded SYNTHETIC protocol (no download): "
        "synth -> preprocess -> train -> evaluate (the reach model, then the landmark "
        "generator) -> retarget, printing each command.",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("outputs/demo"),
        help="output directory (everything the demo writes goes here)",
    )
    parser.add_argument(
        "--seed",
        type=nonnegative_int,
        default=0,
        help="seeds the synthetic participants, their sensors and the training",
    )
    parser.add_argument(
        "--participants",
        type=positive_int,
        default=FULL_PROTOCOL["participants"],
        help="SYNTHETIC participants",
    )
    parser.add_argument(
        "--demos",
        type=positive_int,
        default=FULL_PROTOCOL["demos"],
        help="demonstrations per bottle",
    )
    parser.add_argument(
        "--epochs",
        type=positive_int,
        default=FULL_PROTOCOL["epochs"],
        help="maximum training epochs",
    )
    parser.set_defaults(func=run)


def _run_step(argv: list[str]) -> int:
    """Parse ``argv`` with the step's own command parser and run it."""
    parser = argparse.ArgumentParser(prog="drinklib")
    subparsers = parser.add_subparsers(dest="command", required=True)
    for step in STEPS:
        step.add_parser(subparsers)
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


def run(args) -> int:
    out: Path = args.out
    seed = str(args.seed)
    steps = [
        *_data_steps(args, out, seed),
        *_reach_steps(args, out, seed),
        *_landmark_steps(out, seed),
    ]
    for step in steps:
        start = time.perf_counter()
        print(f"\n$ drinklib {' '.join(step)}", flush=True)
        code = _run_step(step)
        if code:
            print(f"demo stopped: 'drinklib {step[0]}' exited with {code}")
            return code
        print(f"[{step[0]} took {time.perf_counter() - start:.1f} s]", flush=True)
    _print_summary(out, seed)
    return 0


def _data_steps(args, out: Path, seed: str) -> list[list[str]]:
    """Steps 1 and 2: the SYNTHETIC protocol's CSVs, preprocessed into the dataset."""
    synth_args = ["--seed", seed, "--participants", str(args.participants)]
    return [
        ["synth", "--out", str(out / "synthetic"), *synth_args, "--demos", str(args.demos)],
        [
            "preprocess",
            "--source",
            "metamotion",
            "--input",
            str(out / "synthetic"),
            "--out",
            str(out / "synth.npz"),
            "--no-progress",
        ],
    ]


def _reach_steps(args, out: Path, seed: str) -> list[list[str]]:
    """Steps 3 and 4: the reach model trained without the held-out bottle, then evaluated."""
    data = ["--data", str(out / "synth.npz")]
    return [
        [
            "train",
            *data,
            "--out",
            str(out / "run"),
            "--seed",
            seed,
            "--epochs",
            str(args.epochs),
            "--holdout-bottles",
            str(HELD_OUT_BOTTLE),
            "--quiet",
            "--force",
        ],
        [
            "evaluate",
            "--run",
            str(out / "run"),
            *data,
            "--json",
            str(out / "evaluation.json"),
            "--figures",
            str(out / "figures"),
        ],
    ]


def _landmark_steps(out: Path, seed: str) -> list[list[str]]:
    """Steps 5 and 6: the landmark generator trained and evaluated, its motion retargeted."""
    data = ["--data", str(out / "synth.npz")]
    run_dir = str(out / "landmarks_run")
    return [
        [
            "train",
            *data,
            "--out",
            run_dir,
            "--condition",
            "landmarks",
            "--seed",
            seed,
            "--holdout-bottles",
            str(HELD_OUT_BOTTLE),
            "--force",
        ],
        ["evaluate", "--run", run_dir, *data, "--json", str(out / "evaluation_landmarks.json")],
        ["retarget", "--run", run_dir, "--out", str(out / "robot")],
    ]


def _print_summary(out: Path, seed: str) -> None:
    """What the demo wrote, and the two evaluations' MPJPE on the held-out bottle."""
    evaluation = json.loads((out / "evaluation.json").read_text())
    print(f"\nDemo finished (data: SYNTHETIC protocol, seed {seed}). Outputs under {out}/:")
    for name, what in [
        ("synthetic/", "SYNTHETIC MetaMotion CSVs + ground truth, one directory per trial"),
        ("synth.npz", "the preprocessed dataset (150 samples per trial); synth.report.json"),
        ("run/", "trained STS-GCN (default config): model.pt, config.json, log.csv"),
        ("evaluation.json", "MPJPE (mm) of the model and baselines on the held-out bottle"),
        ("landmarks_run/", "landmark generator (whole motion from the landmarks): model.pt, ..."),
        ("evaluation_landmarks.json", "its MPJPE and duration error vs the landmark baselines"),
        ("figures/", "results table (markdown, CSV) and generated-vs-true plot"),
        ("robot/", "UR5e joint trajectory CSV, end-effector CSV, URScript, dry-run playback"),
    ]:
        print(f"  {name:<16} {what}")
    model = evaluation["model"]
    print(
        f"\nHeld-out bottle {HELD_OUT_BOTTLE}: {model['name']} MPJPE {model['mpjpe_mm']:.1f} mm; "
        + ", ".join(f"{k} {v['mpjpe_mm']:.1f} mm" for k, v in evaluation["baselines"].items())
    )
    landmarks = json.loads((out / "evaluation_landmarks.json").read_text())
    print(
        f"Landmarks only (150 frames): {landmarks['model']['name']} MPJPE "
        f"{landmarks['model']['mpjpe_mm']:.1f} mm; "
        + ", ".join(f"{k} {v['mpjpe_mm']:.1f} mm" for k, v in landmarks["baselines"].items())
    )
