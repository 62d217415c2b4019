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
``crossval.md`` (the README table), and the run directories under ``runs/``; a run already
there of the same config and data is continued where it stopped or reused when finished
(training is deterministic, so the numbers do not change), one of another config is refused.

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
from drinklib.conventions import DISCRIMINATOR_BAR, N_DRINK, N_REACH, N_SAMPLES, NODE_NAMES
from drinklib.errors import DataError
from drinklib.fileio import write_file_set
from drinklib.learn.baselines import KNNTemplate, fit_baselines
from drinklib.learn.run import TrainConfig, load_run, paper_config, simlpe_config
from drinklib.learn.train import train_or_continue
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


def texture_parts(run, reach: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """A run's drinks without texture and its texture offset (None for a model without template).

    reach: (B, 30, 4, 3) metres, body frame. Returns ``(base, offset)``, each (B, 120, 4, 3)
    metres: the drink at texture ``t`` is ``base + t * offset`` (the same weights for every t).
    """
    if run.record.model_config.template == "none":
        return None
    base = run.generate(reach, texture=0.0)
    return base, run.generate(reach, texture=1.0) - base


def run_jobs(jobs: int, function, arguments: list) -> list:
    """``function(*a)`` for each ``a`` of ``arguments`` in parallel (joblib); a ``DataError``
    in a job comes back as a value and is raised here once every job has ended, so the pool
    shuts down normally and the command ends on the error's one line (an aborted pool makes
    Python's resource tracker print warnings about leaked semaphores at exit)."""
    results = Parallel(n_jobs=jobs)(delayed(_captured)(function, a) for a in arguments)
    for r in results:
        if isinstance(r, DataError):
            raise r
    return results


def _captured(function, arguments):
    try:
        return function(*arguments)
    except DataError as exc:
        return exc


def _job(data_path, out_dir: Path, split: Split, seed: int, methods: dict) -> dict:
    """Train every learned method on one split and seed; predict the split's test trials."""
    ds = load_dataset(data_path)
    test = split.test_index
    reach = ds.joints[test, :N_REACH]
    preds, train_index, texture = {}, None, None
    for i, (name, cfg) in enumerate(methods.items()):
        cfg = replace(cfg, seed=seed, holdout_participants=split.holdout_participants,
                      holdout_bottles=split.holdout_bottles)
        run_dir = out_dir / "runs" / f"m{i}" / f"{split.name}_s{seed}"
        run = load_run(train_or_continue(cfg, data_path, run_dir))
        preds[name] = run.generate(reach)
        if name == MODEL:
            train_index = run.training_index
            texture = texture_parts(run, reach)
    # One BLAS thread, as in a joblib worker: the baselines' linear algebra then gives the same
    # bits whether this job runs in-process (jobs=1) or in a worker process (jobs>1).
    with threadpool_limits(limits=1):
        baselines = fit_baselines(ds.joints[train_index], groups=ds.participant[train_index])
        for name, b in baselines.items():
            preds[name] = b.predict(reach)
        template = preds[KNNTemplate.name]
        template_texture = (template,
                            baselines[KNNTemplate.name].predict(reach, texture=1.0) - template)
    return {"split": split.name, "seed": seed, "test": test, "preds": preds, "texture": texture,
            "template_texture": template_texture}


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
             seed: int = 0, select: bool = False) -> dict:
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
    select : bool
        Choose the model's texture weight per split by :func:`select_texture` first (also
        writes ``texture_selection.json`` / ``.md``); otherwise the config's weight is used.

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
    for cfg in methods.values():   # a bad pretraining file stops here, before any job starts
        if cfg.pretrain_data is not None:
            load_dataset(cfg.pretrain_data)
    splits = participant_splits(ds, folds)
    chosen = None
    if select:
        selection = select_texture(data_path, out_dir, folds=folds, jobs=jobs,
                                   config=methods[MODEL], seed=seed)
        chosen = {f["name"]: f["chosen"] for f in selection["folds"]}
    work = [(s, k) for k in range(seeds) for s in splits]
    results = run_jobs(jobs, _job, [(data_path, out_dir, s, k, methods) for s, k in work])
    if chosen is not None:
        for r in results:           # the same weights, the split's own texture weight
            base, offset = r["texture"]
            r["preds"][MODEL] = base + chosen[r["split"]] * offset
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
            row |= paired_to_model(per_part[n], per_part[MODEL], rng)
        accuracy[n] = row
    nat = _naturalness(ds, tested, {n: pred[n][0, tested] for n in names}, rng)
    tradeoff = None
    if all(r["texture"] is not None for r in results):
        tradeoff = texture_tradeoff(ds, tested, *_stacked_parts(results, "texture", seeds, ds,
                                                                tested), rng)
    # The same texture on the k-NN template (the best non-learned baseline on UE-ADL): is the
    # learned residual still worth having once both are made equally human-like?
    template_tradeoff = texture_tradeoff(
        ds, tested, *_stacked_parts(results, "template_texture", seeds, ds, tested), rng)
    if tradeoff is not None:
        template_tradeoff["versus_model"] = paired_at_equal_texture(tradeoff, template_tradeoff,
                                                                    rng)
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
        "model_texture": chosen or float(methods[MODEL].model_cfg().texture),
        "texture_tradeoff": tradeoff,
        "template_texture_tradeoff": template_tradeoff,
        "per_trial_mm": {"trial_ids": ds.trial_ids[tested].tolist(),
                         **{n: e.tolist() for n, e in err.items()}},
    }
    # One set: the README table never describes another run than the JSON beside it.
    write_file_set(out_dir, {"crossval.json": json.dumps(result, indent=2),
                             "crossval.md": markdown_table(result)})
    return result


def _stacked_parts(results: list, key: str, seeds: int, ds, tested: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Each job's ``(base, offset)`` under ``key`` gathered into two (seeds, len(tested), 120,
    4, 3) arrays, metres, in the order of ``tested``."""
    base, offset = (np.full((seeds, len(ds), N_DRINK, len(NODE_NAMES), 3), np.nan) for _ in "ab")
    for r in results:
        base[r["seed"], r["test"]], offset[r["seed"], r["test"]] = r[key]
    return base[:, tested], offset[:, tested]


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
            entry["discriminator_ci95"] = [disc[method].ci_low, disc[method].ci_high]
        out[method] = entry
    return out


TEXTURE_GRID = (0.0, 0.2, 0.4, 0.5, 0.6, 0.8, 1.0)
"""Texture weights traced by :func:`texture_tradeoff` (``ModelConfig.texture``)."""


def texture_tradeoff(ds, index: np.ndarray, base: np.ndarray, offset: np.ndarray,
                     rng: np.random.Generator, grid=TEXTURE_GRID) -> dict:
    """Accuracy and naturalness of one set of model weights at each texture weight.

    Parameters
    ----------
    ds : Dataset, index : ndarray (N,) of its trials.
    base, offset : ndarray (S, N, F, 4, 3), metres, F = 120 (the drink) or 150 (the whole
        motion): per seed, the motions without texture and the texture offset
        (:func:`texture_parts`).
    grid : texture weights.

    Returns
    -------
    dict: ``rows``, one per weight: ``texture``, ``mpjpe_mm`` over the F frames (mean over
    participants of their mean over trials and seeds) and the naturalness medians and
    discriminator of seed 0's drinks (the last 120 frames, as :func:`crossval` reports them);
    ``human``: the human medians and IQRs.
    """
    parts = ds.participant[index]
    true = ds.joints[index, N_SAMPLES - base.shape[2]:].astype(float)
    preds = {f"texture {t:g}": base + t * offset for t in grid}
    nat = _naturalness(ds, index, {n: p[0, :, -N_DRINK:] for n, p in preds.items()}, rng)
    rows = []
    people = sorted(set(parts.tolist()))
    for t, (name, p) in zip(grid, preds.items()):
        err = 1000.0 * np.linalg.norm(p - true[None], axis=-1).mean(axis=(2, 3))   # (S, N)
        per = {q: float(err[:, parts == q].mean()) for q in people}
        rows.append({"texture": float(t), "mpjpe_mm": float(np.mean(list(per.values()))),
                     "per_participant_mm": per} | nat[name])
    return {"rows": rows, "human": nat["human"]}


def paired_at_equal_texture(model: dict, other: dict, rng: np.random.Generator) -> list[dict]:
    """The model against another generator at each texture weight of both trade-offs.

    Parameters
    ----------
    model, other : :func:`texture_tradeoff` results over the same trials and grid.

    Returns
    -------
    list of dict, one per weight: ``texture``, ``model_mpjpe_mm``, ``other_mpjpe_mm`` and the
    statistics of :func:`paired_to_model`.
    """
    out = []
    for a, b in zip(model["rows"], other["rows"]):
        people = sorted(a["per_participant_mm"])
        mine = np.array([a["per_participant_mm"][q] for q in people])
        theirs = np.array([b["per_participant_mm"][q] for q in people])
        out.append({"texture": a["texture"], "model_mpjpe_mm": a["mpjpe_mm"],
                    "other_mpjpe_mm": b["mpjpe_mm"]} | paired_to_model(theirs, mine, rng))
    return out


def paired_to_model(other_mm: np.ndarray, model_mm: np.ndarray, rng: np.random.Generator
                    ) -> dict:
    """Another method against the model, paired by participant.

    Parameters
    ----------
    other_mm, model_mm : ndarray (P,), per-participant MPJPE (mm) in the same participant order.

    Returns
    -------
    dict: ``diff_to_model_mm`` (other minus model, mean over participants), its cluster-bootstrap
    ``diff_ci95_mm``, ``participants_model_better`` and the paired Wilcoxon ``wilcoxon_p``
    (1 when the two agree everywhere).
    """
    diff = other_mm - model_mm
    return {"diff_to_model_mm": float(diff.mean()),
            "diff_ci95_mm": list(cluster_bootstrap_ci(diff, rng)),
            "participants_model_better": int((diff > 0).sum()),
            "wilcoxon_p": (float(stats.wilcoxon(other_mm, model_mm).pvalue)
                           if np.any(diff != 0) else 1.0)}


def human_like(row: dict, human: dict, bar: float = DISCRIMINATOR_BAR) -> bool:
    """Whether a method's naturalness passes issue 9's bars: median speed peaks and SPARC inside
    the human interquartile range and a discriminator balanced accuracy of at most ``bar``."""
    inside = all(human[f"{m}_iqr"][0] <= row[f"{m}_median"] <= human[f"{m}_iqr"][1]
                 for m in ("n_speed_peaks", "sparc"))
    return inside and row["discriminator_balanced_accuracy"] <= bar


def choose_texture(tradeoff: dict, bar: float = DISCRIMINATOR_BAR) -> float:
    """The most accurate texture weight whose drinks the discriminator tells from human ones
    with a balanced accuracy of at most ``bar``; if none, the one hardest to discriminate.

    The texture moves the discriminator; the speed-peak count and SPARC are set by the base
    model and barely move with it (they are reported beside, in :func:`tradeoff_table`)."""
    rows = tradeoff["rows"]
    passing = [r for r in rows if r["discriminator_balanced_accuracy"] <= bar]
    if passing:
        return min(passing, key=lambda r: r["mpjpe_mm"])["texture"]
    return min(rows, key=lambda r: r["discriminator_balanced_accuracy"])["texture"]


def _inner_job(data_path, out_dir: Path, split: Split, config: TrainConfig) -> dict:
    """Train the model without one inner participant; its texture parts on that participant."""
    ds = load_dataset(data_path)
    cfg = replace(config, holdout_participants=split.holdout_participants,
                  holdout_bottles=split.holdout_bottles)
    run = load_run(train_or_continue(cfg, data_path,
                                      out_dir / "runs" / f"{split.name}_s{cfg.seed}"))
    parts = texture_parts(run, ds.joints[split.test_index, :N_REACH])
    if parts is None:
        raise ValueError(f"model {cfg.model} with template 'none' has no texture to select")
    return {"split": split.name, "test": split.test_index, "texture": parts}


def select_texture(data_path, out_dir, *, folds: int | None = None, jobs: int = 1,
                   config: TrainConfig | None = None, seed: int = 0, grid=TEXTURE_GRID,
                   bar: float = DISCRIMINATOR_BAR) -> dict:
    """Choose ``ModelConfig.texture`` on training participants only (nested cross-validation).

    For each outer split of :func:`crossval` (the same ``folds``), every training participant is
    held out in turn (leave-one-participant-out inside the fold, the outer test participants
    always held out too); the model trained without them generates their drinks. On these inner
    predictions (all training participants of the fold) :func:`texture_tradeoff` traces the
    grid and :func:`choose_texture` picks the weight. The outer test participants are never
    generated or scored.

    Returns
    -------
    dict, also written as ``texture_selection.json`` and ``texture_selection.md`` in
    ``out_dir``: ``folds`` (per outer split: ``holdout_participants``, ``inner_participants``,
    the trade-off ``rows`` and ``human``, ``chosen``), ``chosen`` (per split) and ``agreed``.
    """
    out_dir = Path(out_dir)
    ds = load_dataset(data_path)
    config = config or TrainConfig()
    outer = participant_splits(ds, folds)
    work = []
    for o in outer:
        for q in sorted(set(ds.participant.tolist()) - set(o.holdout_participants)):
            work.append((o, Split(name=f"{o.name}-{q}",
                                  holdout_participants=tuple(sorted((*o.holdout_participants, q))),
                                  test_index=np.flatnonzero(ds.participant == q))))
    results = run_jobs(jobs, _inner_job, [(data_path, out_dir, inner, config)
                                           for _, inner in work])
    rng = np.random.default_rng(seed)
    per_fold = []
    for o in outer:
        mine = [r for (oo, _), r in zip(work, results) if oo is o]
        index = np.concatenate([r["test"] for r in mine])
        base = np.concatenate([r["texture"][0] for r in mine])[None]
        offset = np.concatenate([r["texture"][1] for r in mine])[None]
        trade = texture_tradeoff(ds, index, base, offset, rng, grid)
        per_fold.append({"name": o.name, "holdout_participants": list(o.holdout_participants),
                         "inner_participants": sorted(set(ds.participant[index].tolist())),
                         **trade, "chosen": choose_texture(trade, bar)})
    chosen = [f["chosen"] for f in per_fold]
    result = {"data": {"path": str(Path(data_path).resolve()), "hash": ds.data_hash,
                       "synthetic": bool(ds.synthetic.any())},
              "protocol": {"folds": "loo" if folds is None else int(folds), "seed": config.seed,
                           "grid": list(map(float, grid)), "discriminator_bar": bar,
                           "config": config.to_dict()},
              "folds": per_fold, "chosen": chosen, "agreed": len(set(chosen)) == 1}
    write_file_set(out_dir, {"texture_selection.json": json.dumps(result, indent=2),
                             "texture_selection.md": texture_markdown(result)})
    return result


def read_result(path) -> dict:
    """A ``crossval.json`` written by :func:`crossval`, checked for what the figures read.

    Raises
    ------
    DataError
        Missing or unreadable file, not JSON, or without ``model``, ``baselines`` and ``data``.
    """
    path = Path(path)
    try:
        result = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataError(path, f"cannot read it as JSON ({type(exc).__name__})",
                        expected="a crossval.json written by drinklib crossval") from None
    missing = [k for k in ("model", "baselines", "data") if not isinstance(result, dict)
               or k not in result]
    if missing:
        raise DataError(path, f"lacks {missing}",
                        expected="a crossval.json written by drinklib crossval")
    return result


def tradeoff_table(tradeoff: dict) -> str:
    """Markdown rows of a texture trade-off: weight, MPJPE and naturalness, human IQR first."""
    h = tradeoff["human"]
    lines = ["| texture | MPJPE mm | speed peaks | SPARC | hysteresis cm^2 | discriminator "
             "bal. acc. | human-like |", "|---|---|---|---|---|---|---|",
             f"| human (median [IQR]) | - | {h['n_speed_peaks_median']:.1f} "
             f"[{h['n_speed_peaks_iqr'][0]:.1f}, {h['n_speed_peaks_iqr'][1]:.1f}] | "
             f"{h['sparc_median']:.2f} [{h['sparc_iqr'][0]:.2f}, {h['sparc_iqr'][1]:.2f}] | "
             f"{h['hysteresis_closed_m2_median'] * 1e4:.1f} | - | - |"]
    for r in tradeoff["rows"]:
        lines.append(f"| {r['texture']:g} | {r['mpjpe_mm']:.1f} | {r['n_speed_peaks_median']:.1f} "
                     f"| {r['sparc_median']:.2f} | {r['hysteresis_closed_m2_median'] * 1e4:.1f} | "
                     f"{r['discriminator_balanced_accuracy']:.3f} | "
                     f"{'yes' if human_like(r, h) else 'no'} |")
    return "\n".join(lines) + "\n"


def texture_markdown(result: dict) -> str:
    """``texture_selection.md``: per outer fold, the inner trade-off and the weight chosen."""
    label = "SYNTHETIC data. " if result["data"]["synthetic"] else ""
    out = [f"{label}Texture weight chosen on training participants only: per outer fold, each "
           "training participant generated by a model trained without them (nested "
           "leave-one-participant-out); rule (`drinklib.learn.crossval.choose_texture`): the "
           "most accurate weight whose discriminator is <= "
           f"{result['protocol']['discriminator_bar']}; 'human-like' "
           f"also asks speed peaks and SPARC inside the human IQR. Chosen: {result['chosen']}.\n"]
    for f in result["folds"]:
        out.append(f"### {f['name']} (test {', '.join(f['holdout_participants'])} never "
                   f"generated): chosen {f['chosen']:g}\n\n" + tradeoff_table(f))
    return "\n".join(out)


def markdown_table(result: dict) -> str:
    """The README table: accuracy, statistics and naturalness per method, human IQR first."""
    h = result["human"]
    cols = ["method", "MPJPE mm", "diff to model mm [95 % CI]", "Wilcoxon p",
            "participants model better", "speed peaks", "SPARC", "LDLJ", "hysteresis cm^2",
            "discriminator bal. acc. [95 % CI]"]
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
        if e.get("discriminator_ci95"):
            nat[-1] += " [{:.2f}, {:.2f}]".format(*e["discriminator_ci95"])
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
               "indistinguishable from human; its CI: t-interval over the cross-validation "
               "folds, averaged over the repeats.")
    table = caption + "\n\n" + "\n".join(lines) + "\n"
    if result.get("texture_tradeoff"):
        used = result["model_texture"]
        used = (", ".join(f"{k} {v:g}" for k, v in used.items()) + ", chosen on each fold's "
                "training participants") if isinstance(used, dict) else f"{used:g}"
        table += (f"\nAccuracy against naturalness: the same model weights at each texture "
                  f"weight (the model above uses {used}).\n\n"
                  + tradeoff_table(result["texture_tradeoff"]))
    if result.get("template_texture_tradeoff"):
        best = (" (the best non-learned baseline here)"
                if result["best_non_learned"] == KNNTemplate.name else "")
        table += (f"\nThe same texture on the {KNNTemplate.name}{best}: its neighbours' mean "
                  "plus the texture weight times the nearest neighbour's deviation from it "
                  "(0 = the baseline above; no learned residual).\n\n"
                  + tradeoff_table(result["template_texture_tradeoff"]))
        versus = result["template_texture_tradeoff"].get("versus_model")
        if versus:
            table += ("\nThe learned residual at equal texture: the model against the "
                      f"{KNNTemplate.name} with the same weight, paired by participant.\n\n"
                      + equal_texture_table(versus, n_people))
    return table


def equal_texture_table(rows: list[dict], n_people: int) -> str:
    """Markdown rows of :func:`paired_at_equal_texture`."""
    lines = ["| texture | model MPJPE mm | template MPJPE mm | template - model mm [95 % CI] | "
             "participants model better | Wilcoxon p |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['texture']:g} | {r['model_mpjpe_mm']:.1f} | {r['other_mpjpe_mm']:.1f} "
                     f"| {r['diff_to_model_mm']:+.1f} [{r['diff_ci95_mm'][0]:+.1f}, "
                     f"{r['diff_ci95_mm'][1]:+.1f}] | {r['participants_model_better']}/{n_people} "
                     f"| {r['wilcoxon_p']:.3g} |")
    return "\n".join(lines) + "\n"


__all__ = ["MODEL", "ENSEMBLE", "NATURALNESS", "TEXTURE_GRID", "DISCRIMINATOR_BAR",
           "learned_methods", "cluster_bootstrap_ci", "crossval", "markdown_table",
           "texture_parts", "texture_tradeoff", "human_like", "choose_texture", "select_texture",
           "tradeoff_table", "texture_markdown", "paired_at_equal_texture", "paired_to_model",
           "read_result", "run_jobs", "equal_texture_table"]
