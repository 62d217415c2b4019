"""Benchmark of the autoregressive STS-GCN: latency, throughput, size, training time.

Prints
* generation latency of one 120-frame trajectory (batch 1, one thread, median of many calls of
  ``TrainedRun.generate``-equivalent ``model.generate``; target < 2 ms),
* throughput at batch 1024 (trajectories / s, one thread),
* parameter count,
* training time to the best checkpoint on the dataset (``--data``, default the real UE-ADL NPZ;
  target < 2 min on 2 cores), with the held-out participant named.

Usage: ``.venv/bin/python benchmarks/bench_model.py [--data outputs/ue_adl.npz] [--threads 1]``
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
import tempfile
import time
from pathlib import Path

import torch

from drinklib.prep.dataset import load_dataset
from drinklib.learn.model import ModelConfig, build_model, count_parameters
from drinklib.learn.train import TrainConfig, train

REPO = Path(__file__).resolve().parents[1]


def latency_ms(model, batch: int, repeats: int) -> list[float]:
    reach = torch.randn(batch, 30, 4, 3) * 0.2
    times = []
    with torch.inference_mode():
        for _ in range(20):
            model.generate(reach)
        for _ in range(repeats):
            t0 = time.perf_counter()
            model.generate(reach)
            times.append(1000.0 * (time.perf_counter() - t0))
    return times


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(REPO / "outputs" / "ue_adl.npz"))
    ap.add_argument("--threads", type=int, default=1,
                    help="threads for the training timing (on the shared 2-core machine two "
                         "threads were far slower than one)")
    ap.add_argument("--repeats", type=int, default=500)
    args = ap.parse_args(argv)

    torch.set_num_threads(1)
    torch.manual_seed(0)
    model = build_model(ModelConfig()).eval()
    one = build_model(ModelConfig(name="stsgcn-oneshot")).eval()
    lat = latency_ms(model, 1, args.repeats)
    big = latency_ms(model, 1024, 20)
    print(f"ar-stsgcn parameters: {count_parameters(model)}")
    print(f"stsgcn-oneshot parameters: {count_parameters(one)}")
    print(f"latency batch 1, 1 thread: median {statistics.median(lat):.3f} ms "
          f"(p10 {sorted(lat)[len(lat) // 10]:.3f}, p90 {sorted(lat)[9 * len(lat) // 10]:.3f}; "
          f"{args.repeats} calls; target < 2 ms)")
    print(f"throughput batch 1024, 1 thread: {1024 / (statistics.median(big) / 1000):.0f} "
          f"trajectories/s (median {statistics.median(big):.1f} ms a batch)")

    data = Path(args.data)
    if not data.is_file():
        print(f"training time: skipped, {data} not found (run drinklib preprocess first)")
        return
    ds = load_dataset(data)
    holdout = (sorted(set(ds.participant.tolist()))[-1],)
    config = TrainConfig(holdout_participants=holdout, threads=args.threads)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run = train(config, data, Path(tmp) / "run", progress=False)
        total = time.perf_counter() - t0
        meta = json.loads((run / "config.json").read_text())
        rows = list(csv.DictReader(open(run / "log.csv")))
        to_best = sum(float(r["seconds"]) for r in rows[: meta["best_epoch"]])
    print(f"training on {data.name} ({len(ds)} trials, source {ds.source}"
          f"{', SYNTHETIC' if ds.synthetic.any() else ''}; held out {holdout[0]}; "
          f"{len(meta['training_trials']['ids'])} training trials; {args.threads} threads): "
          f"{to_best:.1f} s of epochs to the best checkpoint (epoch {meta['best_epoch']}, "
          f"val {meta['best_val_mm']:.1f} mm), {total:.1f} s in all for {len(rows)} epochs "
          f"(target < 120 s)")


if __name__ == "__main__":
    main()
