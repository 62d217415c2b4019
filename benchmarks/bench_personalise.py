"""Benchmark: generating one motion in a person's style, beside the person-blind call.

Prints the median wall time (one torch / BLAS thread, ``--repeats`` calls after a warm-up) of

* a landmarks run: ``run.generate`` of one motion (person-blind) against
  :meth:`drinklib.learn.personal_generate.Style.generate` with K = 3 demonstrations and with a
  sampled style (target < 5 ms);
* a reach run: ``run.generate`` of one drink against
  :func:`drinklib.learn.personal_generate.personal_reach_drinks` with K = 3 demonstrations,

and each ratio to the person-blind call measured in the same process. It also checks that the
one-sample convolutions without oneDNN (:func:`drinklib.learn.stsgcn.one_sample_kernels`) give
the same motion bit for bit as oneDNN's, over every trial of ``--data`` (max abs difference).
The runs are trained here on ``--data`` (default: the real UE-ADL NPZ if present, else a
SYNTHETIC toy dataset) with small epoch counts: the timing does not depend on how well they fit.

Usage: ``.venv/bin/python benchmarks/bench_personalise.py [--data FILE.npz] [--repeats 300]
[--clock wall|cpu]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from drinklib.learn.landmark_train import LandmarkConfig, load_landmark_run, train_landmarks
from drinklib.learn.landmarks import Landmarks
from drinklib.learn.personal_generate import (
    Style,
    fit_run_prior,
    match_demos,
    personal_reach_drinks,
)
from drinklib.learn.personalise import load_prior
from drinklib.learn.run import TrainConfig, load_run
from drinklib.learn.train import train
from drinklib.prep.dataset import load_dataset, save_dataset, toy_dataset
from threadpoolctl import threadpool_limits

REPO = Path(__file__).resolve().parents[1]


CLOCKS = {"wall": time.perf_counter, "cpu": time.thread_time}
"""``--clock``: wall time, or this thread's CPU time (on a loaded machine, what a quiet one's
wall time would be, near enough: the call runs on one thread)."""
CLOCK = [time.perf_counter]


def median_ms(call, repeats: int, warmup: int = 20) -> float:
    clock = CLOCK[0]
    for _ in range(warmup):
        call()
    times = []
    for _ in range(repeats):
        t0 = clock()
        call()
        times.append(1000.0 * (clock() - t0))
    return statistics.median(times)


def one_sample_difference(reach_run, lm_run, ds) -> float:
    """Max abs difference (m) of every one-trial motion of ``ds`` with and without oneDNN."""
    import contextlib

    from drinklib.learn import landmarks, model

    def both():
        lm = Landmarks.from_dataset(ds)
        return [reach_run.generate(ds.joints[i : i + 1, :30]) for i in range(len(ds))] + [
            lm_run.generate(lm.subset([i]))[0] for i in range(len(ds))
        ]

    plain = both()
    kept = model.one_sample_kernels, landmarks.one_sample_kernels
    model.one_sample_kernels = landmarks.one_sample_kernels = lambda n: contextlib.nullcontext()
    try:
        onednn = both()
    finally:
        model.one_sample_kernels, landmarks.one_sample_kernels = kept
    return max(float(np.abs(a - b).max()) for a, b in zip(plain, onednn))


def _data(path: Path | None, tmp: Path) -> Path:
    if path is not None and path.is_file():
        return path
    print("SYNTHETIC toy dataset (no --data given and outputs/final/ue_adl.npz absent)")
    return save_dataset(tmp / "toy.npz", **toy_dataset(np.random.default_rng(0), 4, 6).arrays())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=REPO / "outputs" / "final" / "ue_adl.npz")
    ap.add_argument("--repeats", type=int, default=300)
    ap.add_argument("--clock", choices=sorted(CLOCKS), default="wall")
    args = ap.parse_args()
    CLOCK[0] = CLOCKS[args.clock]
    load_before = os.getloadavg()[0]
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp, threadpool_limits(limits=1):
        tmp = Path(tmp)
        data = _data(args.data, tmp)
        ds = load_dataset(data)
        demos = ds.subset(np.flatnonzero(ds.participant == ds.participant[0])[:3])
        lm_dir = train_landmarks(LandmarkConfig(epochs=20), data, tmp / "landmarks")
        reach_dir = train(TrainConfig(epochs=1), data, tmp / "reach", progress=False)
        for run_dir in (lm_dir, reach_dir):
            fit_run_prior(run_dir, data)
        run = load_landmark_run(lm_dir)
        lm = Landmarks.from_dataset(ds.subset([0]))
        with_demos = Style(load_prior(lm_dir), demos)
        sampled = Style(load_prior(lm_dir), None, seed=1)
        blind = median_ms(lambda: run.generate(lm), args.repeats)
        rows = [
            ("landmarks: person-blind", blind),
            ("landmarks: K=3 demos", median_ms(lambda: with_demos.generate(run, lm), args.repeats)),
            (
                "landmarks: sampled style",
                median_ms(lambda: sampled.generate(run, lm), args.repeats),
            ),
        ]
        reach_run, prior = load_run(reach_dir), load_prior(reach_dir)
        one = ds.subset([0])
        reach = np.asarray(one.joints[:, :30], float)
        match = match_demos(one, demos)
        reach_blind = median_ms(lambda: reach_run.generate(reach), args.repeats)
        rows += [
            ("reach: person-blind", reach_blind),
            (
                "reach: K=3 demos",
                median_ms(
                    lambda: personal_reach_drinks(reach_run, prior, reach, demos, match),
                    args.repeats,
                ),
            ),
        ]
        difference = one_sample_difference(reach_run, run, ds)
    print(
        f"one motion, one thread, median {args.clock} time of {args.repeats} calls ({data.name}; "
        f"1-minute load average {load_before:.2f} at the start, "
        f"{os.getloadavg()[0]:.2f} at the end):"
    )
    for name, ms in rows:
        base = blind if name.startswith("landmarks") else reach_blind
        print(f"  {name:28s} {ms:7.3f} ms   x{ms / base:5.2f} of the person-blind call")
    worst = max(ms for name, ms in rows if "K=3" in name or "sampled" in name)
    print(f"one-sample convolutions without oneDNN: max abs difference {difference:.3g} m")
    print(
        f"slowest personalised call {worst:.3f} ms (target < 5 ms): "
        f"{'met' if worst < 5.0 else 'missed'}"
    )


if __name__ == "__main__":
    main()
