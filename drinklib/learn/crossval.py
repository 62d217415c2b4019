"""Cross-validation of the drinking models against every baseline on people never trained on.

Protocol (:func:`crossval`)
---------------------------
1. Splits: leave-one-participant-out or K participant folds
   (:func:`drinklib.prep.dataset.participant_splits`, scikit-learn's group splitters). Every
   method sees the same splits.
2. Per split and seed (one job each, run in parallel with joblib across ``jobs`` processes):
   each learned method (:data:`LEARNED`: the default model, the paper's configuration, the
   siMLPe peer) is trained with :func:`drinklib.learn.train.train`, which holds out validation
   participants inside the training fold for early stopping; the non-learned baselines are
   fitted on exactly the default run's training trials; all generate the held-out trials.
3. ``model (seed ensemble)``: per trial, the mean over seeds of the default model's drinks.
4. Accuracy: per-trial MPJPE (mm, 120 frames x 4 joints); per-participant means (over the
   participant's trials and the seeds); paired Wilcoxon signed-rank tests across participants
   of every method against the default model; participant-level (cluster) bootstrap 95 % CIs
   of each method's mean difference to the model (participants resampled with replacement).
5. Naturalness (seed 0's drinks, hand node, grasp frame + the 120 generated frames, RAW model
   output, timed over the trial's own drink duration): speed-peak count, SPARC, LDLJ and
   hysteresis (:func:`drinklib.analysis.comparison.metrics_long`) medians per method beside the
   human interquartile range, and the participant-grouped logistic human-vs-method
   discriminator (:func:`drinklib.analysis.comparison.discriminate_methods`, balanced accuracy).

Outputs in ``out_dir``: ``crossval.json`` (everything, per-trial errors included),
``crossval.md`` (the README table), and the run directories under ``runs/``.

Scaling out
-----------
Each (split, seed) job is independent and reads only the dataset NPZ, so the same command
scales out by swapping the joblib backend: with Ray, ``joblib.parallel_backend("ray")`` after
``ray.util.joblib.register_ray()`` runs the jobs on a Ray cluster unchanged; with torchrun,
each rank would take the jobs ``jobs[rank::world_size]``, write its predictions to the shared
``out_dir`` and rank 0 would run steps 3-5. Neither is implemented here.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed
from scipy import stats
from threadpoolctl import threadpool_limits

from drinklib.analysis.comparison import discriminate_methods, metrics_long
from drinklib.analysis.drink_paths import DrinkPath, drink_time
from drinklib.conventions import N_REACH, NODE_NAMES
from drinklib.errors import DataError
from drinklib.fileio import write_file_set
from drinklib.learn.baselines import fit_baselines
from drinklib.learn.run import TrainConfig, load_run, paper_config, simlpe_config
from drinklib.learn.train import train
from drinklib.prep.dataset import Split, load_dataset, participant_splits
from drinklib.prep.segmentation import mouth_frame

MODEL = "model"
ENSEMBLE = "model (seed ensemble)"
HAND = NODE_NAMES.index("hand")
NATURALNESS = ("n_speed_peaks", "sparc", "ldlj", "hysteresis_closed_m2")
"""Per-drink naturalness measures reported beside the human interquartile range."""


def learned_methods(config: TrainConfig) -> dict[str, TrainConfig]:
    """The learned methods compared: the given (default) config, the paper's, the siMLPe peer."""
    return {MODEL: config, "ar-stsgcn (paper config)": paper_config(config),
            "simlpe (peer)": simlpe_config(config)}


def _job(data_path, out_dir: Path, split: Split, seed: int, methods: dict) -> dict:
    """Train every learned method on one split and seed; predict the split's test trials."""
    ds = load_dataset(data_path)
    test = split.test_index
    reach = ds.joints[test, :N_REACH]
    preds, train_index = {}, None
    for i, (name, cfg) in enumerate(methods.items()):
        cfg = replace(cfg, seed=seed, holdout_participants=split.holdout_participants,
                      holdout_bottles=split.holdout_bottles)
        run_dir = out_dir / "runs" / f"m{i}" / f"{split.name}_s{seed}"
        run = load_run(train(cfg, data_path, run_dir, progress=False))
        preds[name] = run.generate(reach)
        if name == MODEL:
            train_index = run.training_index
    # One BLAS thread, as in a joblib worker: the baselines' linear algebra then gives the same
    # bits whether this job runs in-process (jobs=1) or in a worker process (jobs>1).
    with threadpool_limits(limits=1):
        for name, b in fit_baselines(ds.joints[train_index],
                                     groups=ds.participant[train_index]).items():
            preds[name] = b.predict(reach)
    return {"split": split.name, "seed": seed, "test": test, "preds": preds}


def cluster_bootstrap_ci(diff_by_participant: np.ndarray, rng: np.random.Generator,
                         n_boot: int = 2000) -> tuple[float, float]:
    """95 % percentile CI of the mean of per-participant differences, participants resampled.

    Parameters
    ----------
    diff_by_participant : ndarray (P,), one value per participant (e.g. mm).
    rng : numpy Generator
    n_boot : int

    Returns
    -------
    (low, high), the units of the input.
    """
    d = np.asarray(diff_by_participant, float)
    draws = rng.integers(0, len(d), size=(n_boot, len(d)))
    means = d[draws].mean(axis=1)
    return float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def _paths(ds, index: np.ndarray, preds: dict) -> list[DrinkPath]:
    """Hand paths (grasp frame + drink) of the human trials and every method's drinks."""
    out = []
    for k, i in enumerate(index):
        t = drink_time(ds.phase_durations_s[i, 1])
        grasp = ds.joints[i, N_REACH - 1:N_REACH].astype(float)
        drinks = {"human": ds.joints[i, N_REACH:].astype(float)}
        drinks |= {name: p[k] for name, p in preds.items()}
        for name, drink in drinks.items():
            full = np.concatenate([ds.joints[i, :N_REACH], drink])[:, HAND]
            split = int(np.clip(mouth_frame(full) - (N_REACH - 1), 1, len(t) - 2))
            out.append(DrinkPath(method=name, trial=int(i), participant=str(ds.participant[i]),
                                 t=t, positions=np.concatenate([grasp, drink])[:, HAND],
                                 split=split, synthetic=bool(ds.synthetic[i])))
    return out


def crossval(data_path, out_dir, *, folds: int | None = None, seeds: int = 3, jobs: int = 1,
             config: TrainConfig | None = None, methods: dict | None = None,
             seed: int = 0) -> dict:
    """Run the protocol of the module docstring; write ``crossval.json`` and ``crossval.md``.

    Parameters
    ----------
    data_path : str or Path
        Dataset NPZ (any of the contract).
    out_dir : str or Path
    folds : int or None
        K participant folds; None = leave-one-participant-out.
    seeds : int
        Training seeds 0 .. seeds-1 per split.
    jobs : int
        Parallel processes (joblib; -1 = all cores).
    config : TrainConfig, optional
        The default model's config (default ``TrainConfig()``); its ``holdout_*`` and ``seed``
        are set per split.
    methods : dict name -> TrainConfig, optional
        Learned methods (default :func:`learned_methods` of ``config``); must contain ``"model"``.
    seed : int
        Seeds the bootstrap and the discriminator's folds.

    Returns
    -------
    dict, the ``crossval.json`` content.
    """
    out_dir = Path(out_dir)
    ds = load_dataset(data_path)
    methods = methods or learned_methods(config or TrainConfig())
    if MODEL not in methods:
        raise ValueError(f"methods {list(methods)} lack {MODEL!r}")
    if seeds < 1:
        raise DataError(data_path, f"seeds {seeds}", expected="at least 1 seed")
    splits = participant_splits(ds, folds)
    work = [(s, k) for k in range(seeds) for s in splits]
    results = Parallel(n_jobs=jobs)(delayed(_job)(data_path, out_dir, s, k, methods)
                                    for s, k in work)
    names = list(results[0]["preds"])
    pred = {name: np.full((seeds, len(ds), 120, len(NODE_NAMES), 3), np.nan) for name in names}
    for r in results:
        for name in names:
            pred[name][r["seed"], r["test"]] = r["preds"][name]
    tested = np.flatnonzero(np.isfinite(pred[MODEL][0, :, 0, 0, 0]))
    pred[ENSEMBLE] = pred[MODEL].mean(axis=0, keepdims=True).repeat(seeds, axis=0)
    names.insert(1, ENSEMBLE)
    true = ds.joints[tested, N_REACH:].astype(float)
    # (method) -> (seeds, trials) MPJPE mm
    err = {n: 1000.0 * np.linalg.norm(pred[n][:, tested] - true[None], axis=-1).mean(axis=(2, 3))
           for n in names}
    parts = ds.participant[tested]
    people = sorted(set(parts.tolist()))
    per_part = {n: np.array([e[:, parts == p].mean() for p in people]) for n, e in err.items()}
    rng = np.random.default_rng(seed)
    accuracy = {}
    for n in names:
        row = {"mpjpe_mm": float(per_part[n].mean()),
               "mpjpe_mm_per_seed": [float(e.mean()) for e in err[n]],
               "per_participant_mm": dict(zip(people, map(float, per_part[n])))}
        if n != MODEL:
            diff = per_part[n] - per_part[MODEL]
            row["diff_to_model_mm"] = float(diff.mean())
            row["diff_ci95_mm"] = list(cluster_bootstrap_ci(diff, rng))
            row["participants_model_better"] = int((diff > 0).sum())
            row["wilcoxon_p"] = (float(stats.wilcoxon(per_part[n], per_part[MODEL]).pvalue)
                                 if np.any(diff != 0) else 1.0)
        accuracy[n] = row
    nat = _naturalness(ds, tested, {n: pred[n][0, tested] for n in names}, rng)
    non_learned = [n for n in names if n not in methods and n != ENSEMBLE]
    best_baseline = min(non_learned, key=lambda n: accuracy[n]["mpjpe_mm"])
    result = {
        "data": {"path": str(Path(data_path).resolve()), "hash": ds.data_hash,
                 "synthetic": bool(ds.synthetic.any()), "n_trials": int(len(tested)),
                 "participants": people},
        "protocol": {"folds": "loo" if folds is None else int(folds), "seeds": seeds,
                     "splits": [{"name": s.name, "holdout_participants": list(
                         s.holdout_participants)} for s in splits]},
        "methods": {n: cfg.to_dict() for n, cfg in methods.items()},
        "model": accuracy[MODEL] | nat[MODEL] | {"name": MODEL},
        "baselines": {n: accuracy[n] | nat[n] | {"name": n} for n in names if n != MODEL},
        "human": nat["human"],
        "best_non_learned": best_baseline,
        "ratio_to_best_non_learned": accuracy[MODEL]["mpjpe_mm"]
        / accuracy[best_baseline]["mpjpe_mm"],
        "per_trial_mm": {"trial_ids": ds.trial_ids[tested].tolist(),
                         **{n: e.tolist() for n, e in err.items()}},
    }
    # One set: the README table never describes another run than the JSON beside it.
    write_file_set(out_dir, {"crossval.json": json.dumps(result, indent=2),
                             "crossval.md": markdown_table(result)})
    return result


def _naturalness(ds, index: np.ndarray, preds: dict, rng: np.random.Generator) -> dict:
    """Per method: medians of :data:`NATURALNESS` and the grouped discriminator; human: IQR."""
    # A path that does not move (hold-last-pose) has no speed profile: no naturalness for it.
    paths = [p for p in _paths(ds, index, preds) if np.ptp(p.positions, axis=0).max() > 0]
    long = metrics_long(paths)
    disc = {d.method: d for d in discriminate_methods(long, "human", rng=rng)}
    out = {m: {f"{k}_median": None for k in NATURALNESS} | {"discriminator_balanced_accuracy": None}
           for m in preds}
    for method, rows in long.groupby("method", sort=False):
        entry = {f"{m}_median": float(rows[m].median()) for m in NATURALNESS}
        if method == "human":
            entry |= {f"{m}_iqr": [float(rows[m].quantile(0.25)), float(rows[m].quantile(0.75))]
                      for m in NATURALNESS}
        else:
            entry["discriminator_balanced_accuracy"] = disc[method].accuracy
        out[method] = entry
    return out


def markdown_table(result: dict) -> str:
    """The README table: accuracy, statistics and naturalness per method, human IQR first."""
    h = result["human"]
    cols = ["method", "MPJPE mm", "diff to model mm [95 % CI]", "Wilcoxon p",
            "participants model better", "speed peaks", "SPARC", "LDLJ", "hysteresis cm^2",
            "discriminator bal. acc."]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]

    def iqr(m, f=1.0):
        lo, hi = h[f"{m}_iqr"]
        return f"{h[m + '_median'] * f:.2f} [{lo * f:.2f}, {hi * f:.2f}]"

    lines.append("| human (median [IQR]) | - | - | - | - | " + " | ".join(
        [iqr("n_speed_peaks"), iqr("sparc"), iqr("ldlj"), iqr("hysteresis_closed_m2", 1e4)])
        + " | - |")
    n_people = len(result["data"]["participants"])
    for e in [result["model"], *sorted(result["baselines"].values(),
                                       key=lambda e: e["mpjpe_mm"])]:
        stat = ("-", "-", "-") if e["name"] == MODEL else (
            f"{e['diff_to_model_mm']:+.1f} [{e['diff_ci95_mm'][0]:+.1f}, "
            f"{e['diff_ci95_mm'][1]:+.1f}]", f"{e['wilcoxon_p']:.3g}",
            f"{e['participants_model_better']}/{n_people}")
        nat = [e["n_speed_peaks_median"], e["sparc_median"], e["ldlj_median"],
               e["hysteresis_closed_m2_median"], e["discriminator_balanced_accuracy"]]
        nat = ["-" if v is None else f"{v * f:{fmt}}"
               for v, f, fmt in zip(nat, (1, 1, 1, 1e4, 1), (".1f", ".2f", ".2f", ".1f", ".3f"))]
        lines.append(f"| {e['name']} | {e['mpjpe_mm']:.1f} | " + " | ".join(stat) + " | "
                     + " | ".join(nat) + " |")
    p = result["protocol"]
    label = "SYNTHETIC data; " if result["data"]["synthetic"] else ""
    folds = "leave-one-participant-out" if p["folds"] == "loo" else f"{p['folds']} participant folds"
    caption = (f"{label}{result['data']['n_trials']} trials of {n_people} participants, each "
               f"generated by models that never saw its participant ({folds}, {p['seeds']} "
               f"seed(s) each; MPJPE = mean over participants of their mean over trials and "
               f"seeds). Model / best non-learned baseline ({result['best_non_learned']}): "
               f"{result['ratio_to_best_non_learned']:.3f}. Naturalness on seed 0's raw drinks "
               "(hand node); discriminator: participant-grouped logistic regression, 0.5 = "
               "indistinguishable from human.")
    return caption + "\n\n" + "\n".join(lines) + "\n"


__all__ = ["MODEL", "ENSEMBLE", "NATURALNESS", "learned_methods", "cluster_bootstrap_ci",
           "crossval", "markdown_table"]
