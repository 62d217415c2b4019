"""Benchmark of the drinking models: generation latency, throughput, size, training time.

Prints, for the default model (``TrainConfig()``) and the paper's configuration
(``drinklib.learn.run.paper_config()``) measured in the same process:

* generation latency of one 120-frame trajectory (batch 1, one thread, median of ``--repeats``
  (>= 500) calls of ``model.generate``; target < 2 ms for the default), and their ratio;
* throughput at batch 1024 (trajectories / s, one thread);
* parameter counts;
* training time of the default model to its best checkpoint on the whole dataset (``--data``,
  default the real UE-ADL NPZ, all participants, validation participants held out inside it;
  target < 180 s on 2 cores).

Usage: ``.venv/bin/python benchmarks/bench_model.py [--data outputs/ue_adl.npz] [--threads 1]``
"""

from __future__ import annotations

import argparse
import csv
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import torch
from drinklib.learn.model import build_model, count_parameters
from drinklib.learn.run import TrainConfig, paper_config, read_record
from drinklib.learn.train import train
from drinklib.prep.dataset import load_dataset

REPO = Path(__file__).resolve().parents[1]


def latency_ms(model, batch: int, repeats: int, warmup: int = 20) -> list[float]:
    reach = torch.randn(batch, 30, 4, 3) * 0.2
    times = []
    with torch.inference_mode():
        for _ in range(warmup):
            model.generate(reach)
        for _ in range(repeats):
            t0 = time.perf_counter()
            model.generate(reach)
            times.append(1000.0 * (time.perf_counter() - t0))
    return times


def built(config: TrainConfig, n_bank: int = 90, k: int = 21):
    """The model ``config`` names, in eval mode; a template bank of ``n_bank`` random trials
    (about a UE-ADL training fold) and k neighbours when the model uses one."""
    mcfg = config.model_cfg()
    if mcfg.template != "none":
        mcfg = replace(mcfg, template_trials=n_bank, template_k=k)
    model = build_model(mcfg)
    model.set_normalisation(0.3)
    if mcfg.template != "none":
        joints = torch.randn(n_bank, 150, 4, 3) * 0.2
        model.set_template(joints[:, :30], joints[:, 30:])
    return model.eval()


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(REPO / "outputs" / "ue_adl.npz"))
    ap.add_argument(
        "--threads",
        type=int,
        default=1,
        help="threads for the training timing (on the shared 2-core machine two "
        "threads were far slower than one)",
    )
    ap.add_argument("--repeats", type=int, default=500)
    args = ap.parse_args(argv)

    torch.set_num_threads(1)
    torch.manual_seed(0)
    medians = {}
    for label, config in (("default", TrainConfig()), ("paper", paper_config())):
        model = built(config)
        lat = latency_ms(model, 1, args.repeats)
        big = latency_ms(model, 1024, 5, warmup=1)
        medians[label] = statistics.median(lat)
        print(
            f"{label} ({config.model}): {count_parameters(model)} parameters; latency batch 1, "
            f"1 thread: median {medians[label]:.3f} ms (p10 {sorted(lat)[len(lat) // 10]:.3f}, "
            f"p90 {sorted(lat)[9 * len(lat) // 10]:.3f}; {args.repeats} calls); throughput "
            f"batch 1024: {1024 / (statistics.median(big) / 1000):.0f} trajectories/s"
        )
    print(
        f"latency default / paper: {medians['default'] / medians['paper']:.2f} "
        f"(target: default < 2 ms)"
    )

    data = Path(args.data)
    if not data.is_file():
        print(f"training time: skipped, {data} not found (run drinklib preprocess first)")
        return
    ds = load_dataset(data)
    config = TrainConfig(threads=args.threads)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run = train(config, data, Path(tmp) / "run", progress=False)
        total = time.perf_counter() - t0
        record = read_record(run)
        rows = list(csv.DictReader((run / "log.csv").read_text().splitlines()))
        to_best = sum(float(r["seconds"]) for r in rows[: record.best_epoch])
    print(
        f"training the default model on {data.name} ({len(ds)} trials, "
        f"{len(set(ds.participant))} participants, source {ds.source}"
        f"{', SYNTHETIC' if ds.synthetic.any() else ''}; {len(record.training.ids)} training "
        f"trials, validation {sorted(set(p.split('/')[0] for p in record.validation.ids))}; "
        f"{args.threads} threads): {to_best:.1f} s of epochs to the best checkpoint (epoch "
        f"{record.best_epoch}, val {record.best_val_mm:.1f} mm), {total:.1f} s in all for "
        f"{len(rows)} epochs (target < 180 s)"
    )


if __name__ == "__main__":
    main()
