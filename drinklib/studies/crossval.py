"""Cross-validation of the drinking models against every baseline on people never trained on.

Protocol (:func:`crossval`)
---------------------------
1. Splits: leave-one-participant-out or K participant folds
   (:func:`drinklib.prep.dataset.participant_splits`, scikit-learn's group splitters). Every
   method sees the same splits.
2. Per split and seed (one :class:`CrossvalJob` each, run in parallel by
   :func:`drinklib.studies.jobs.run_jobs`): each learned method (:func:`learned_methods`: the
   default model, the paper's configuration, the siMLPe peer) is trained with
   :func:`drinklib.learn.train.train`, which holds out validation participants inside the
   training fold for early stopping; the non-learned baselines are fitted on exactly the
   default run's training trials; all generate the held-out trials (:class:`JobResult`).
3. ``model (seed ensemble)``: per trial, the mean over seeds of the default model's drinks.
4. Accuracy: per-trial MPJPE (mm, 120 frames x 4 joints); per-participant means (over the
   participant's trials and the seeds); paired Wilcoxon signed-rank tests across participants
   of every method against the default model; participant-level (cluster) bootstrap 95 % CIs
   of each method's mean difference to the model (:mod:`drinklib.studies.statistics`).
5. Naturalness of seed 0's drinks (:func:`drinklib.studies.naturalness.naturalness`) beside the
   human interquartile range, and the texture trade-off of the model and of the k-NN template.

Outputs in ``out_dir``: ``crossval.json`` (:class:`drinklib.studies.results.CrossvalResult`,
per-trial errors included), ``crossval.md`` (the README table,
:func:`drinklib.studies.reports.crossval_markdown`), and the run directories under ``runs/``; a
run already there of the same config and data is continued where it stopped or reused when
finished (training is deterministic, so the numbers do not change), one of another config is
refused. With ``select``, the model's texture weight is first chosen per split on its training
participants only (:func:`nested_texture_selection`, ``texture_selection.json`` / ``.md``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from drinklib.conventions import DISCRIMINATOR_BAR, N_DRINK, N_REACH, NODE_NAMES
from drinklib.errors import DataError
from drinklib.fileio import write_file_set
from drinklib.learn.baselines import KNNTemplate, fit_baselines
from drinklib.learn.mpjpe import mpjpe_mm
from drinklib.learn.run import TrainConfig, load_run, paper_config, simlpe_config
from drinklib.learn.train import train_or_continue
from drinklib.prep.dataset import Split, load_dataset, participant_splits
from drinklib.studies.jobs import run_jobs
from drinklib.studies.naturalness import (
    TEXTURE_GRID,
    naturalness,
    select_texture,
    texture_parts,
    texture_tradeoff,
)
from drinklib.studies.reports import crossval_markdown, texture_markdown
from drinklib.studies.results import CrossvalResult, JobResult, MethodScore
from drinklib.studies.statistics import paired_at_equal_texture, paired_to_model

MODEL = "model"
ENSEMBLE = "model (seed ensemble)"


def learned_methods(config: TrainConfig) -> dict[str, TrainConfig]:
    """The learned methods compared: the given (default) config, the paper's, the siMLPe peer."""
    return {
        MODEL: config,
        "ar-stsgcn (paper config)": paper_config(config),
        "simlpe (peer)": simlpe_config(config),
    }


@dataclass(frozen=True)
class CrossvalJob:
    """One (split, seed) job: train every learned method on the split, predict its test trials.

    Attributes
    ----------
    data_path : dataset NPZ; out_dir : the study's folder (runs go to ``out_dir/runs``).
    split : the held-out participants; seed : the training seed.
    methods : dict name -> TrainConfig, the learned methods (``MODEL`` first); each config's
        ``seed`` and hold-outs are set from the job.
    """

    data_path: str | Path
    out_dir: Path
    split: Split
    seed: int
    methods: dict

    def config(self, name: str) -> TrainConfig:
        """Method ``name``'s config for this split and seed."""
        return replace(
            self.methods[name],
            seed=self.seed,
            holdout_participants=self.split.holdout_participants,
            holdout_bottles=self.split.holdout_bottles,
        )

    def run_dir(self, name: str) -> Path:
        """``out_dir/runs/m<i>/<split>_s<seed>``, ``i`` the method's position in ``methods``."""
        i = list(self.methods).index(name)
        return self.out_dir / "runs" / f"m{i}" / f"{self.split.name}_s{self.seed}"


def run_job(job: CrossvalJob) -> JobResult:
    """Train every learned method of ``job``; predict the split's test trials with them and with
    the baselines fitted on the default run's training trials."""
    ds = load_dataset(job.data_path)
    test = job.split.test_index
    reach = ds.joints[test, :N_REACH]
    preds, train_index, texture = {}, None, None
    for name in job.methods:
        run = load_run(train_or_continue(job.config(name), job.data_path, job.run_dir(name)))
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
        template_texture = (
            template,
            baselines[KNNTemplate.name].predict(reach, texture=1.0) - template,
        )
    return JobResult(
        split=job.split.name,
        seed=job.seed,
        test=test,
        preds=preds,
        texture=texture,
        template_texture=template_texture,
    )


def _check(ds, data_path, methods: dict, seeds: int) -> None:
    """Refuse bad arguments before any job starts (a bad pretraining file included)."""
    if MODEL not in methods:
        raise ValueError(f"methods {list(methods)} lack {MODEL!r}")
    if seeds < 1:
        raise DataError(data_path, f"seeds {seeds}", expected="at least 1 seed")
    for cfg in methods.values():
        if cfg.pretrain_data is not None:
            load_dataset(cfg.pretrain_data)


def _stacked(results: list[JobResult], get, seeds: int, n: int) -> np.ndarray:
    """``get(result)`` (N_test, 120, 4, 3) of every job in one (seeds, n, 120, 4, 3) array, m,
    NaN for trials a seed did not test."""
    out = np.full((seeds, n, N_DRINK, len(NODE_NAMES), 3), np.nan)
    for r in results:
        out[r.seed, r.test] = get(r)
    return out


def _accuracy(ds, tested: np.ndarray, pred: dict, rng: np.random.Generator) -> tuple[dict, dict]:
    """Per-trial errors ``{method: (seeds, trials) mm}`` and per-method accuracy rows (the
    per-participant means and, against the model, :func:`paired_to_model`)."""
    true = ds.joints[tested, N_REACH:].astype(float)
    err = {n: mpjpe_mm(p[:, tested], true[None]) for n, p in pred.items()}
    parts = ds.participant[tested]
    people = sorted(set(parts.tolist()))
    per_part = {n: np.array([e[:, parts == p].mean() for p in people]) for n, e in err.items()}
    accuracy = {}
    for n in pred:
        row = {
            "mpjpe_mm": float(per_part[n].mean()),
            "mpjpe_mm_per_seed": [float(e.mean()) for e in err[n]],
            "per_participant_mm": dict(zip(people, map(float, per_part[n]))),
        }
        if n != MODEL:
            row |= paired_to_model(per_part[n], per_part[MODEL], rng)
        accuracy[n] = row
    return err, accuracy


def _tradeoffs(
    ds, tested: np.ndarray, results: list[JobResult], seeds: int, rng: np.random.Generator
) -> tuple[dict | None, dict]:
    """The model's texture trade-off (None without a template) and the k-NN template's with the
    same texture, paired against the model at equal texture."""

    def parts(get):
        return tuple(
            _stacked(results, lambda r, k=k: get(r)[k], seeds, len(ds))[:, tested] for k in (0, 1)
        )

    tradeoff = None
    if all(r.texture is not None for r in results):
        tradeoff = texture_tradeoff(ds, tested, *parts(lambda r: r.texture), rng)
    # The same texture on the k-NN template (the best non-learned baseline on UE-ADL): is the
    # learned residual still worth having once both are made equally human-like?
    template = texture_tradeoff(ds, tested, *parts(lambda r: r.template_texture), rng)
    if tradeoff is not None:
        template["versus_model"] = paired_at_equal_texture(tradeoff, template, rng)
    return tradeoff, template


def crossval(
    data_path,
    out_dir,
    *,
    folds: int | None = None,
    seeds: int = 3,
    jobs: int = 1,
    config: TrainConfig | None = None,
    methods: dict | None = None,
    seed: int = 0,
    select: bool = False,
) -> CrossvalResult:
    """Run the protocol of the module docstring; write ``crossval.json`` and ``crossval.md``.

    Parameters
    ----------
    data_path : str or Path, dataset NPZ (any of the contract).
    out_dir : str or Path
    folds : int or None, K participant folds; None = leave-one-participant-out.
    seeds : int, training seeds 0 .. seeds-1 per split.
    jobs : int, parallel processes (joblib; -1 = all cores).
    config : TrainConfig, optional, the default model's config (default ``TrainConfig()``); its
        ``holdout_*`` and ``seed`` are set per split.
    methods : dict name -> TrainConfig, optional, the learned methods (default
        :func:`learned_methods` of ``config``); must contain ``"model"``.
    seed : int, seeds the bootstrap and the discriminator's folds.
    select : bool, choose the model's texture weight per split by
        :func:`nested_texture_selection` first; otherwise the config's weight is used.
    """
    out_dir = Path(out_dir)
    ds = load_dataset(data_path)
    methods = methods or learned_methods(config or TrainConfig())
    _check(ds, data_path, methods, seeds)
    splits = participant_splits(ds, folds)
    chosen = None
    if select:
        selection = nested_texture_selection(
            data_path, out_dir, folds=folds, jobs=jobs, config=methods[MODEL], seed=seed
        )
        chosen = {f["name"]: f["chosen"] for f in selection["folds"]}
    work = [CrossvalJob(data_path, out_dir, s, k, methods) for k in range(seeds) for s in splits]
    results = run_jobs(jobs, run_job, [(job,) for job in work])
    if chosen is not None:
        for r in results:  # the same weights, the split's own texture weight
            base, offset = r.texture
            r.preds[MODEL] = base + chosen[r.split] * offset
    pred, tested = _predictions(results, seeds, len(ds))
    result = CrossvalResult(
        data=_data_block(ds, data_path, tested),
        protocol=_protocol_block(folds, seeds, splits),
        methods={n: cfg.to_dict() for n, cfg in methods.items()},
        model_texture=chosen or float(methods[MODEL].model_cfg().texture),
        **_scores(ds, tested, pred, results, methods, seeds, np.random.default_rng(seed)),
    )
    # One set: the README table never describes another run than the JSON beside it.
    write_file_set(
        out_dir,
        {
            "crossval.json": json.dumps(result.to_json(), indent=2),
            "crossval.md": crossval_markdown(result),
        },
    )
    return result


def _predictions(results: list[JobResult], seeds: int, n: int) -> tuple[dict, np.ndarray]:
    """Every method's drinks ``{method: (seeds, n, 120, 4, 3)}`` (NaN where not tested), the
    seed ensemble second, and the trials tested."""
    names = list(results[0].preds)
    pred = {m: _stacked(results, lambda r, m=m: r.preds[m], seeds, n) for m in names}
    tested = np.flatnonzero(np.isfinite(pred[MODEL][0, :, 0, 0, 0]))
    pred = {
        names[0]: pred[names[0]],
        ENSEMBLE: pred[MODEL].mean(axis=0, keepdims=True).repeat(seeds, axis=0),
        **{m: pred[m] for m in names[1:]},
    }
    return pred, tested


def _scores(
    ds,
    tested: np.ndarray,
    pred: dict,
    results: list[JobResult],
    methods: dict,
    seeds: int,
    rng: np.random.Generator,
) -> dict:
    """Accuracy, naturalness and texture trade-offs of every method (steps 4 and 5, in that
    order on ``rng``): the :class:`CrossvalResult` fields they fill."""
    err, accuracy = _accuracy(ds, tested, pred, rng)
    nat = naturalness(ds, tested, {n: p[0, tested] for n, p in pred.items()}, rng)
    tradeoff, template_tradeoff = _tradeoffs(ds, tested, results, seeds, rng)
    score = {n: MethodScore.build(n, accuracy[n], nat[n]) for n in pred}
    non_learned = [n for n in pred if n not in methods and n != ENSEMBLE]
    best = min(non_learned, key=lambda n: score[n].mpjpe_mm)
    return dict(
        model=score[MODEL],
        baselines={n: s for n, s in score.items() if n != MODEL},
        human=nat["human"],
        best_non_learned=best,
        ratio_to_best_non_learned=score[MODEL].mpjpe_mm / score[best].mpjpe_mm,
        texture_tradeoff=tradeoff,
        template_texture_tradeoff=template_tradeoff,
        per_trial_mm={
            "trial_ids": ds.trial_ids[tested].tolist(),
            **{n: e.tolist() for n, e in err.items()},
        },
    )


def _data_block(ds, data_path, tested: np.ndarray) -> dict:
    """``crossval.json``'s ``data``: the dataset and the trials and participants tested."""
    return {
        "path": str(Path(data_path).resolve()),
        "hash": ds.data_hash,
        "synthetic": bool(ds.synthetic.any()),
        "n_trials": int(len(tested)),
        "participants": sorted(set(ds.participant[tested].tolist())),
    }


def _protocol_block(folds: int | None, seeds: int, splits: list[Split]) -> dict:
    """``crossval.json``'s ``protocol``: the folds, the seeds and the splits' held-out people."""
    return {
        "folds": "loo" if folds is None else int(folds),
        "seeds": seeds,
        "splits": [
            {"name": s.name, "holdout_participants": list(s.holdout_participants)} for s in splits
        ],
    }


def _inner_job(data_path, out_dir: Path, split: Split, config: TrainConfig) -> tuple:
    """Train the model without one inner participant; ``(test index, base, offset)`` on them."""
    ds = load_dataset(data_path)
    cfg = replace(
        config,
        holdout_participants=split.holdout_participants,
        holdout_bottles=split.holdout_bottles,
    )
    run = load_run(
        train_or_continue(cfg, data_path, out_dir / "runs" / f"{split.name}_s{cfg.seed}")
    )
    parts = texture_parts(run, ds.joints[split.test_index, :N_REACH])
    if parts is None:
        raise ValueError(f"model {cfg.model} with template 'none' has no texture to select")
    return (split.test_index, *parts)


def _inner_splits(ds, outer: list[Split]) -> list[tuple[Split, Split]]:
    """Per outer split, each training participant held out in turn with the outer test set."""
    work = []
    for o in outer:
        for q in sorted(set(ds.participant.tolist()) - set(o.holdout_participants)):
            work.append(
                (
                    o,
                    Split(
                        name=f"{o.name}-{q}",
                        holdout_participants=tuple(sorted((*o.holdout_participants, q))),
                        test_index=np.flatnonzero(ds.participant == q),
                    ),
                )
            )
    return work


def nested_texture_selection(
    data_path,
    out_dir,
    *,
    folds: int | None = None,
    jobs: int = 1,
    config: TrainConfig | None = None,
    seed: int = 0,
    grid=TEXTURE_GRID,
    bar: float = DISCRIMINATOR_BAR,
) -> dict:
    """Choose ``ModelConfig.texture`` on training participants only (nested cross-validation).

    For each outer split of :func:`crossval` (the same ``folds``), every training participant is
    held out in turn (leave-one-participant-out inside the fold, the outer test participants
    always held out too); the model trained without them generates their drinks. On these inner
    predictions :func:`drinklib.studies.naturalness.select_texture` traces the grid and picks
    the weight. The outer test participants are never generated or scored.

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
    work = _inner_splits(ds, outer)
    results = run_jobs(jobs, _inner_job, [(data_path, out_dir, inner, config) for _, inner in work])
    rng = np.random.default_rng(seed)
    per_fold = []
    for o in outer:
        mine = [r for (oo, _), r in zip(work, results) if oo is o]
        index = np.concatenate([r[0] for r in mine])
        per_fold.append(
            {
                "name": o.name,
                "holdout_participants": list(o.holdout_participants),
                "inner_participants": sorted(set(ds.participant[index].tolist())),
                **select_texture(ds, mine, rng, grid, bar),
            }
        )
    chosen = [f["chosen"] for f in per_fold]
    result = {
        "data": {
            "path": str(Path(data_path).resolve()),
            "hash": ds.data_hash,
            "synthetic": bool(ds.synthetic.any()),
        },
        "protocol": {
            "folds": "loo" if folds is None else int(folds),
            "seed": config.seed,
            "grid": list(map(float, grid)),
            "discriminator_bar": bar,
            "config": config.to_dict(),
        },
        "folds": per_fold,
        "chosen": chosen,
        "agreed": len(set(chosen)) == 1,
    }
    write_file_set(
        out_dir,
        {
            "texture_selection.json": json.dumps(result, indent=2),
            "texture_selection.md": texture_markdown(result),
        },
    )
    return result


__all__ = [
    "MODEL",
    "ENSEMBLE",
    "learned_methods",
    "CrossvalJob",
    "run_job",
    "crossval",
    "nested_texture_selection",
]
