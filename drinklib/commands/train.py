"""``drinklib train``: train an STS-GCN drinking model into a run directory."""

from __future__ import annotations

from drinklib.learn.model import MODEL_NAMES


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("train", help="train the autoregressive STS-GCN (or the one-shot "
                                            "ablation) on a dataset NPZ")
    p.add_argument("--data", required=True, help="dataset .npz from drinklib preprocess")
    p.add_argument("--out", required=True, help="run directory to write")
    p.add_argument("--model", choices=MODEL_NAMES, default="ar-stsgcn")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--epochs", type=int, default=None, help="maximum epochs")
    p.add_argument("--batch-size", type=int, default=None)
    p.add_argument("--lr", type=float, default=None)
    p.add_argument("--teacher-forcing", type=float, default=None,
                   help="initial scheduled-sampling probability (0 = pure rollout)")
    p.add_argument("--holdout-participants", nargs="*", default=[],
                   help="participants kept out of training and validation (the test set)")
    p.add_argument("--holdout-bottles", nargs="*", type=int, default=[],
                   help="bottle grid indices kept out (synthetic grid)")
    p.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    p.add_argument("--resume", action="store_true", help="continue from RUN_DIR/checkpoint.pt")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from drinklib.learn.train import TrainConfig, train

    overrides = {k: v for k, v in {"epochs": args.epochs, "batch_size": args.batch_size,
                                   "lr": args.lr, "teacher_forcing": args.teacher_forcing}.items()
                 if v is not None}
    config = TrainConfig(model=args.model, seed=args.seed, device=args.device,
                         holdout_participants=tuple(args.holdout_participants),
                         holdout_bottles=tuple(args.holdout_bottles), **overrides)
    out = train(config, args.data, args.out, resume=args.resume, progress=not args.quiet)
    print(f"run written to {out}")
    return 0
