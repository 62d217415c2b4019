"""``drinklib train``: train an STS-GCN drinking model into a run directory.

Every :class:`~drinklib.learn.run.TrainConfig` field can be set in a JSON file (``--config``);
the options below override it, and the resolved config is written to ``OUT/train_config.json``
with the run's other files, as one set (pass it back with ``--config`` to repeat the run).
"""

from __future__ import annotations

import argparse
from dataclasses import fields
from pathlib import Path

import torch

from drinklib.commands.arguments import float_in, int_in, nonnegative_int, positive_int
from drinklib.errors import DataError
from drinklib.fileio import read_json
from drinklib.learn.landmark_train import LandmarkConfig, train_landmarks
from drinklib.learn.landmarks import VARIANTS as LANDMARK_VARIANTS
from drinklib.learn.model import MODEL_NAMES
from drinklib.learn.run import TrainConfig, paper_config
from drinklib.learn.settings import SettingError, check_device, settings_from, value_text
from drinklib.learn.train import TRAIN_CONFIG_FILE, train

_DEFAULTS = TrainConfig()


def torch_device(text: str) -> str:
    """Any torch device string (``cpu``, ``cuda``, ``cuda:1``, ``mps``, ...)."""
    try:
        return str(torch.device(text))
    except RuntimeError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not a torch device ({exc})") from None


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "train",
        help="train a drinking generator (STS-GCN, siMLPe, or the landmark generator) on a "
        "dataset NPZ",
        description="Train a drinking model on a dataset NPZ into a run directory (model.pt, "
        "config.json, log.csv, train_config.json). Settings come from TrainConfig's "
        "defaults, then --config, then the options given here.",
    )
    p.add_argument("--data", required=True, help="dataset .npz from drinklib preprocess")
    p.add_argument("--out", required=True, type=Path, help="run directory to write")
    _add_training_options(p)
    _add_holdout_options(p)
    _add_condition_options(p)
    p.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt")
    p.add_argument(
        "--force",
        action="store_true",
        help="train into an --out that already holds a run, replacing it (without "
        "--force or --resume such an --out is refused)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _add_training_options(p) -> None:
    """``--config`` and the TrainConfig options of the optimisation (model, seed, epochs, ...)."""
    p.add_argument(
        "--config",
        type=Path,
        default=None,
        help="JSON object of TrainConfig fields (any of: "
        + ", ".join(f.name for f in fields(TrainConfig))
        + ")",
    )
    p.add_argument(
        "--model", choices=MODEL_NAMES, default=None, help=f"model (default: {_DEFAULTS.model})"
    )
    p.add_argument(
        "--seed",
        type=nonnegative_int,
        default=None,
        help=f"seeds init, dropout, shuffling and the validation split (default: {_DEFAULTS.seed})",
    )
    p.add_argument(
        "--epochs",
        type=positive_int,
        default=None,
        help=f"maximum epochs (default: {_DEFAULTS.epochs})",
    )
    p.add_argument(
        "--batch-size",
        type=positive_int,
        default=None,
        help=f"trials per batch (default: {_DEFAULTS.batch_size})",
    )
    p.add_argument(
        "--lr",
        type=float_in(1e-8, 10.0),
        default=None,
        help=f"Adam learning rate (default: {_DEFAULTS.lr})",
    )
    p.add_argument(
        "--teacher-forcing",
        type=float_in(0.0, 1.0),
        default=None,
        help="initial scheduled-sampling probability of the autoregressive model (ar-stsgcn; "
        "0 = pure rollout; the one-shot default has no rollout) "
        f"(default: {_DEFAULTS.teacher_forcing})",
    )


def _add_holdout_options(p) -> None:
    """The trials kept out (participants, bottle positions) and the device."""
    p.add_argument(
        "--holdout-participants",
        nargs="*",
        default=None,
        help="participants kept out of training and validation (the test set) (default: none)",
    )
    p.add_argument(
        "--holdout-bottles",
        nargs="*",
        type=int_in(0, 5),
        default=None,
        help="bottle grid indices kept out (synthetic grid) (default: none)",
    )
    p.add_argument(
        "--device",
        type=torch_device,
        default=None,
        help=f"any torch device string, e.g. cpu, cuda, cuda:1, mps (default: {_DEFAULTS.device})",
    )


def _add_condition_options(p) -> None:
    """What the model is given (reach or landmarks), and the starting points of training."""
    p.add_argument(
        "--condition",
        choices=("reach", "landmarks"),
        default="reach",
        help="what the model is given: the observed reach (a reach-conditioned model: by "
        "default the one-shot STS-GCN; --paper-config for the paper's "
        "autoregressive one), or "
        "landmarks only (start, grasp, mouth, segment lengths -> all 150 frames "
        "and the phase durations, drinklib.learn.landmarks); with landmarks "
        "--model, --config, --batch-size, --teacher-forcing, --device, "
        "--pretrain-data and --resume do not apply",
    )
    p.add_argument(
        "--variant",
        choices=LANDMARK_VARIANTS,
        default=LandmarkConfig.variant,
        help="landmark generator variant (--condition landmarks; chosen on validation "
        "participants, see docs/studies.md)",
    )
    p.add_argument(
        "--paper-config",
        action="store_true",
        help="start from Lee & Spiers' configuration (autoregressive STS-GCN with "
        "BatchNorm and absolute-position output, MPJPE loss only; "
        "drinklib.learn.run.paper_config) instead of the default model; "
        "--config and the options above still override it",
    )
    p.add_argument(
        "--pretrain-data",
        default=None,
        help="dataset .npz of another arm task (e.g. drinklib preprocess --task comb) "
        "to pretrain on first, using only its trials of this run's training "
        "participants (OUT/pretrain/) (default: none)",
    )


def read_config_file(path: Path) -> dict:
    """The TrainConfig keys in JSON file ``path`` (bounded, :func:`drinklib.fileio.read_json`),
    checked as a TrainConfig (:mod:`drinklib.learn.settings`): a DataError naming the file, the
    key, the value and what was expected."""
    values = read_json(path, what="a JSON object of TrainConfig keys")
    with settings_from(path):
        TrainConfig.from_dict(values)
    return values


def _checked_options(given: dict, base: dict) -> dict:
    """The options given (key -> value), each checked on top of ``base``: a DataError naming
    the option (``--epochs``) and what it expects."""
    for key, value in given.items():
        try:
            TrainConfig.from_dict(base | {key: value})
        except SettingError as exc:
            option = "--" + key.replace("_", "-")
            problem = f"option {option} {value_text(value)}" if exc.key == key else exc.problem
            raise DataError("command line", problem, expected=exc.expected) from None
    return given


def _device_source(args) -> str:
    return "command line" if args.device is not None else str(args.config or "TrainConfig")


def _train_landmarks(args) -> int:
    given = {
        "seed": args.seed,
        "epochs": args.epochs,
        "lr": args.lr,
        "holdout_participants": args.holdout_participants,
        "holdout_bottles": args.holdout_bottles,
    }
    with settings_from("command line"):
        config = LandmarkConfig(
            variant=args.variant, **{k: v for k, v in given.items() if v is not None}
        )
    out = train_landmarks(config, args.data, args.out)
    print(f"landmarks run written to {out} ({config.variant})")
    _write_prior(out, args.data)
    return 0


RUN_FILES = ("config.json", "model.pt", "checkpoint.pt")
"""Files that make a folder a trained (or interrupted) run: ``train`` will not overwrite them
unless told to (``--force``, or ``--resume`` to continue a reach run)."""


def refuse_existing_run(args) -> None:
    """DataError when ``--out`` already holds a run and neither ``--force`` nor (for a reach
    run) ``--resume`` was given; nothing is read or written before this check."""
    out = Path(args.out)
    found = [name for name in RUN_FILES if (out / name).exists()] if out.is_dir() else []
    resumes = args.resume and args.condition != "landmarks"
    if found and not (args.force or resumes):
        raise DataError(
            out,
            f"already holds a run ({', '.join(found)}); not overwritten",
            expected="a new --out folder, --force to replace the run"
            + ("" if args.condition == "landmarks" else ", or --resume to continue it"),
        )


def _write_prior(run_dir, data_path) -> None:
    """The run's personalisation prior (``drinklib personalise``), or why there is none."""
    from drinklib.errors import DataError
    from drinklib.learn.personal_generate import fit_run_prior

    try:
        print(f"personalisation prior written to {fit_run_prior(run_dir, data_path)}")
    except DataError as exc:
        print(f"no personalisation prior ({exc}); generate --demos / --style-seed need one")


def run(args) -> int:
    refuse_existing_run(args)
    if args.condition == "landmarks":
        return _train_landmarks(args)
    values = paper_config().to_dict() if args.paper_config else {}
    values |= read_config_file(args.config) if args.config else {}
    given = {
        "model": args.model,
        "seed": args.seed,
        "device": args.device,
        "epochs": args.epochs,
        "batch_size": args.batch_size,
        "lr": args.lr,
        "teacher_forcing": args.teacher_forcing,
        "holdout_participants": args.holdout_participants,
        "holdout_bottles": args.holdout_bottles,
        "pretrain_data": args.pretrain_data,
    }
    values |= _checked_options({k: v for k, v in given.items() if v is not None}, values)
    with settings_from(args.config or "command line"):
        config = TrainConfig.from_dict(values)
    with settings_from(_device_source(args)):  # before anything is read or written
        check_device(config.device)
    out = train(config, args.data, args.out, resume=args.resume, progress=not args.quiet)
    print(f"run written to {out} (resolved config: {Path(out) / TRAIN_CONFIG_FILE})")
    _write_prior(out, args.data)
    return 0
