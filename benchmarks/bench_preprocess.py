"""Preprocessing time for the whole UE-ADL folder (read + reconstruct + segment + normalise).

Prints the median of ``--repeats`` runs of :func:`drinklib.prep.pipeline.preprocess_directory` and,
in the same process, the reading alone as a baseline, so the ratio shows where the time goes.

    .venv/bin/python benchmarks/bench_preprocess.py [--input UE_ADL_FOLDER] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from drinklib.io.ue_adl import GET_DATA_HINT, find_trials, find_ue_adl_root, read_vicon_csv
from drinklib.prep.pipeline import preprocess_directory


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--input",
        type=Path,
        default=find_ue_adl_root(),
        help="the UE-ADL folder (default: drinklib.io.ue_adl.find_ue_adl_root)",
    )
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    if args.input is None:
        parser.error(f"no UE-ADL data found; {GET_DATA_HINT}")

    paths = find_trials(args.input)
    read_s, full_s = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeats):
            start = time.perf_counter()
            for path in paths:
                read_vicon_csv(path)
            read_s.append(time.perf_counter() - start)
            start = time.perf_counter()
            report = preprocess_directory(
                "ue-adl", args.input, Path(tmp) / f"ue_adl{k}.npz", progress=False
            )
            full_s.append(time.perf_counter() - start)
    read_med, full_med = statistics.median(read_s), statistics.median(full_s)
    print(f"UE-ADL folder: {len(paths)} trials, {report['n_accepted']} accepted")
    print(f"read only (baseline): median {read_med:.2f} s over {args.repeats} runs")
    print(
        f"full preprocessing:   median {full_med:.2f} s over {args.repeats} runs "
        f"({full_med / len(paths) * 1000:.0f} ms per trial, {full_med / read_med:.1f}x reading)"
    )


if __name__ == "__main__":
    main()
