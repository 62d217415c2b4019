"""Check: personalised generation gives the same motions bit for bit as a saved reference.

For a reach run and a landmarks run (trained on ``--data`` into ``--runs`` when absent, small
epoch counts: the check does not depend on how well they fit), it generates, for every trial
of ``--data``:

* one motion at a time (batch of one): the person-blind call (K = 0; for the reach run also
  with texture :data:`TEXTURE`), K = 1 and K = 3
  demonstrations of the same participant (other trials), and a sampled style (seed 7);
* every trial at once (a batch): the person-blind call (and with texture) and each trial in
  the style of its own arm's other trials
  (:func:`drinklib.learn.personal_generate.match_demos`), and a sampled style for the trials
  without any; and in the style of half the participants' trials (the others person-blind).

``--save FILE.npz`` writes the motions (and durations); ``--compare FILE.npz`` reports the max
abs difference (m, s) per kind and exits 1 unless all are exactly 0.

Usage: ``.venv/bin/python benchmarks/check_personalise_outputs.py --save before.npz`` (before a
change), then ``... --compare before.npz`` (after it).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch
from drinklib.learn.landmark_train import LandmarkConfig, load_landmark_run, train_landmarks
from drinklib.learn.landmarks import Landmarks
from drinklib.learn.personal_generate import (
    Style,
    fit_run_prior,
    match_demos,
    personal_landmark_motions,
    personal_reach_drinks,
)
from drinklib.learn.personalise import load_prior
from drinklib.learn.run import TrainConfig, load_run
from drinklib.learn.train import train
from drinklib.prep.dataset import load_dataset
from threadpoolctl import threadpool_limits

REPO = Path(__file__).resolve().parents[1]
SEED = 7
TEXTURE = 0.45
"""A texture weight the reach run is also called with (its population's may be 0)."""


def _runs(data: Path, runs: Path) -> tuple[Path, Path]:
    lm_dir, reach_dir = runs / "landmarks", runs / "reach"
    if not (lm_dir / "personal_prior.npz").is_file():
        train_landmarks(LandmarkConfig(epochs=20), data, lm_dir)
        fit_run_prior(lm_dir, data)
    if not (reach_dir / "personal_prior.npz").is_file():
        train(TrainConfig(epochs=1), data, reach_dir, progress=False)
        fit_run_prior(reach_dir, data)
    return lm_dir, reach_dir


def _demos(ds, i: int, k: int):
    """The first ``k`` other trials of trial ``i``'s participant."""
    same = np.flatnonzero((ds.participant == ds.participant[i]) & (np.arange(len(ds)) != i))
    return ds.subset(same[:k])


def _half(ds):
    """The trials of the first half of the participants: demos for some trials, not others."""
    people = sorted(set(ds.participant.astype(str).tolist()))
    return ds.subset(np.flatnonzero(np.isin(ds.participant.astype(str), people[::2])))


def reach_outputs(run_dir: Path, ds) -> dict:
    run, prior = load_run(run_dir), load_prior(run_dir)
    reach = np.asarray(ds.joints[:, :30], float)
    names = ("reach_k0", "reach_texture", "reach_k1", "reach_k3", "reach_style")
    out = {k: [] for k in names}
    for i in range(len(ds)):
        one, r = ds.subset([i]), reach[i : i + 1]
        out["reach_k0"].append(run.generate(r))
        out["reach_texture"].append(run.generate(r, texture=TEXTURE))
        for k in (1, 3):
            demos = _demos(ds, i, k)
            out[f"reach_k{k}"].append(
                personal_reach_drinks(run, prior, r, demos, match_demos(one, demos))
            )
        none = match_demos(one, None)
        out["reach_style"].append(personal_reach_drinks(run, prior, r, None, none, SEED))
    arrays = {k: np.concatenate(v) for k, v in out.items()}
    arrays["reach_batch_k0"] = run.generate(reach)
    arrays["reach_batch_texture"] = run.generate(reach, texture=TEXTURE)
    arrays["reach_batch_arm"] = personal_reach_drinks(
        run, prior, reach, ds, match_demos(ds, ds), SEED
    )
    half = _half(ds)
    arrays["reach_batch_half"] = personal_reach_drinks(
        run, prior, reach, half, match_demos(ds, half)
    )
    return arrays


def landmark_outputs(run_dir: Path, ds) -> dict:
    run, prior = load_landmark_run(run_dir), load_prior(run_dir)
    lm = Landmarks.from_dataset(ds)
    out: dict = {}

    def add(name, joints_durations):
        joints, durations = joints_durations
        out.setdefault(name, []).append(joints)
        out.setdefault(name + "_durations", []).append(durations)

    for i in range(len(ds)):
        one = lm.subset([i])
        add("landmarks_k0", run.generate(one))
        for k in (1, 3):
            add(f"landmarks_k{k}", Style(prior, _demos(ds, i, k)).generate(run, one))
        add("landmarks_style", Style(prior, None, seed=SEED).generate(run, one))
    arrays = {k: np.concatenate(v) for k, v in out.items()}
    arrays["landmarks_batch_k0"], arrays["landmarks_batch_k0_durations"] = run.generate(lm)
    joints, durations = personal_landmark_motions(run, prior, lm, ds, match_demos(ds, ds), SEED)
    arrays["landmarks_batch_arm"], arrays["landmarks_batch_arm_durations"] = joints, durations
    half = _half(ds)
    joints, durations = personal_landmark_motions(run, prior, lm, half, match_demos(ds, half))
    arrays["landmarks_batch_half"], arrays["landmarks_batch_half_durations"] = joints, durations
    return arrays


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=REPO / "outputs" / "final" / "ue_adl.npz")
    ap.add_argument("--runs", type=Path, default=Path("/tmp/drinklib-check-personalise"))
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--save", type=Path)
    group.add_argument("--compare", type=Path)
    args = ap.parse_args()
    torch.set_num_threads(1)
    with threadpool_limits(limits=1):
        lm_dir, reach_dir = _runs(args.data, args.runs)
        ds = load_dataset(args.data)
        arrays = reach_outputs(reach_dir, ds) | landmark_outputs(lm_dir, ds)
    if args.save is not None:
        np.savez(args.save, **arrays)
        print(f"wrote {len(arrays)} arrays to {args.save}")
        return 0
    with np.load(args.compare) as ref:
        worst = 0.0
        for name in sorted(ref.files):
            diff = float(np.abs(arrays[name] - ref[name]).max())
            worst = max(worst, diff)
            print(f"  {name:32s} {str(arrays[name].shape):18s} max abs difference {diff:.3g}")
    print(f"{'identical' if worst == 0.0 else 'DIFFERENT'} (max abs difference {worst:.3g})")
    return 0 if worst == 0.0 else 1


if __name__ == "__main__":
    sys.exit(main())
