"""Cross-validated study of the landmark generator against its baselines on unseen people.

For every split (participant-grouped folds, or one synthetic bottle position held out) and seed:

1. every :data:`drinklib.learn.landmarks.VARIANTS` generator is fitted on the training
   participants and early-stopped on validation participants among them; the variant with the lowest
   validation MPJPE is the split's **selected** generator (the test trials play no part);
2. the duration model's ridge penalty (or the training median, ``None``) is chosen the same way
   on the validation participants, then refitted on all non-test trials;
3. the baselines of :func:`drinklib.learn.landmarks.fit_landmark_baselines` are fitted on all
   non-test trials; with ``proxy_epochs`` a reach-conditioned AR-STS-GCN is trained per split
   (``drinklib.learn.train``) for the proxy pipeline;
4. the test trials are generated from their landmarks alone;
5. with ``select_texture``, the selected generator's texture weight
   (``LandmarkConfig.texture``) is chosen per split on its non-test participants only
   (:func:`select_texture`: leave-one-participant-out among them, seed 0, the rule of
   :func:`drinklib.studies.naturalness.choose_texture`) and applied to its test drinks; the
   generator without texture is reported beside (``NO_TEXTURE``), and so is its warped mean
   plus the same share of the nearest training motion's deviation from the warped mean, without
   anything learned (``BASE_TEXTURE``, :func:`warped_with_texture`).

Reported (:func:`summarise_study`): MPJPE over the 150 frames and per phase (mean over
participants of the per-participant mean, then mean and SD over seeds), the median relative
reach / drink duration error, naturalness of the drink hand paths of the first seed against the
human ones (median and human IQR of ``n_speed_peaks``, ``sparc``, ``hysteresis_closed_m2`` from
:func:`drinklib.analysis.comparison.metrics_long`, raw output, no filtering; grouped
discriminator accuracy from :func:`drinklib.analysis.comparison.discriminate_methods`), and the
extrapolation curve: error against the distance of the test grasp from the nearest training
grasp; and how much of the duration is who moves
(:func:`drinklib.studies.headroom.duration_ceiling`).
"""

from __future__ import annotations

import io
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from drinklib.analysis.comparison import discriminate_methods, metrics_long, summary_table
from drinklib.analysis.drink_paths import DrinkPath, drink_time
from drinklib.conventions import N_REACH, N_SAMPLES
from drinklib.fileio import write_file_set
from drinklib.learn.evaluate import errors_mm, evaluation_split
from drinklib.learn.landmark_train import LandmarkConfig, fit_generator, load_landmark_run
from drinklib.learn.landmarks import (
    HAND,
    VARIANTS,
    DurationModel,
    Landmarks,
    fit_landmark_baselines,
)
from drinklib.learn.run import TrainConfig, load_run
from drinklib.learn.rundir import deterministic_torch
from drinklib.learn.train import train_or_continue
from drinklib.prep.dataset import load_dataset, split_trials
from drinklib.prep.segmentation import mouth_frame
from drinklib.studies.headroom import duration_ceiling
from drinklib.studies.naturalness import select_texture as _select
from drinklib.studies.results import LandmarkStudyResult
from drinklib.studies.statistics import participant_mean

SELECTED = "landmark generator (selected)"
NO_TEXTURE = "landmark generator (selected, no texture)"
BASE_TEXTURE = "warped mean + texture (no learned residual)"
DURATION_ALPHAS = (None, 1.0, 10.0, 100.0)
NATURALNESS = ("n_speed_peaks", "sparc", "hysteresis_closed_m2")


def _errors_mm(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """(N, 150) per-frame MPJPE (mean over the 4 nodes), mm."""
    return errors_mm(pred, true).mean(axis=-1)


def _rel(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    return np.abs(pred / true - 1.0)


def select_texture(ds, config: LandmarkConfig, rng: np.random.Generator) -> dict:
    """Texture weight of ``config``'s generator chosen without its test trials (step 5).

    Each participant with non-test trials is held out in turn (besides the test set); the
    generator fitted without them (early-stopped on validation participants among the rest)
    generates their non-test trials; :func:`drinklib.studies.naturalness.select_texture` picks
    the weight on the pooled inner motions (150 frames).

    Returns
    -------
    dict: ``chosen`` (float), ``rows`` and ``human`` of the inner trade-off.
    """
    lm = Landmarks.from_dataset(ds)
    _, _, test = split_trials(ds, config)
    inner = np.setdiff1d(np.arange(len(ds)), test)
    predictions = []
    for q in sorted(set(ds.participant[inner].tolist())):
        cfg = replace(config, holdout_participants=tuple(sorted({*config.holdout_participants, q})))
        tr, va, te = split_trials(ds, cfg)
        mine = np.intersect1d(te, inner)
        model, _, _, _ = fit_generator(cfg, ds, tr, va)
        base = model.generate(lm.subset(mine))
        predictions.append((mine, base, model.generate(lm.subset(mine), texture=1.0) - base))
    return _select(ds, predictions, rng)


def warped_with_texture(
    model,
    lm: Landmarks,
    joints: np.ndarray,
    train_idx: np.ndarray,
    test_idx: np.ndarray,
    weight: float,
) -> np.ndarray:
    """The generator's own warped mean plus ``weight`` times the nearest-landmark training
    motion's deviation from the warped mean at its landmarks: texture without a learned part.

    Returns (len(test_idx), 150, 4, 3) float64 metres, body frame (``BASE_TEXTURE``).
    """
    with torch.inference_mode():
        nearest = train_idx[model.nearest_in_bank(lm.subset(test_idx)).numpy()]
        base = model.base(lm.subset(test_idx)).double().numpy()
        deviation = joints[nearest] - model.base(lm.subset(nearest)).double().numpy()
    return base + weight * deviation


def run_study(
    data_path,
    out_dir,
    splits: list[dict],
    *,
    seeds=(0, 1),
    base_config: LandmarkConfig | None = None,
    proxy_epochs: int | None = None,
    progress: bool = False,
    select: bool = False,
) -> dict:
    """Run the study (module docstring); write ``study.json`` and ``predictions.npz``.

    On one torch thread, as :func:`drinklib.learn.landmark_train.train_landmarks` trains: the
    fitted weights, hence every number, then do not depend on the machine's core count.

    Parameters
    ----------
    data_path : dataset NPZ.
    out_dir : directory for the outputs (and the proxy's reach-conditioned runs).
    splits : list of drinklib.prep.dataset.Split
        (:func:`drinklib.prep.dataset.participant_splits` / ``bottle_splits``).
    seeds : seeds of every fitted model and of the validation choice.
    base_config : LandmarkConfig, optional; its variant is overridden per candidate.
    proxy_epochs : int, optional; train the proxy pipeline's reach model for this many epochs.
    select : bool
        Step 5: choose the selected generator's texture weight per split (seed 0's choice is
        used for every seed of the split); otherwise ``base_config.texture``.

    Returns
    -------
    dict: ``predictions`` {method: (S, N, 150, 4, 3)} (NaN outside test), ``durations``
    {method: (S, N, 2)}, ``selected`` [{split, seed, variant, val_mm, duration_alpha}],
    ``validation_mm`` {variant: list}, plus the dataset.
    """
    with deterministic_torch(threads=1, algorithms=False):
        return _run_study(
            data_path,
            out_dir,
            splits,
            seeds=seeds,
            base_config=base_config,
            proxy_epochs=proxy_epochs,
            progress=progress,
            select=select,
        )


def _run_study(
    data_path,
    out_dir,
    splits: list[dict],
    *,
    seeds=(0, 1),
    base_config: LandmarkConfig | None = None,
    proxy_epochs: int | None = None,
    progress: bool = False,
    select: bool = False,
) -> dict:
    """The body of :func:`run_study`."""
    study = _Study(
        data_path,
        out_dir,
        seeds,
        base_config or LandmarkConfig(),
        proxy_epochs=proxy_epochs,
        progress=progress,
        select=select,
    )
    for s, seed in enumerate(seeds):
        for sp in splits:
            study.fit_split(s, seed, sp)
    return study.write(splits)


class _Study:
    """The study's dataset and what its (seed, split) fits gather: the predictions
    ``{method: (S, N, 150, 4, 3)}`` and durations ``{method: (S, N, 2)}`` (NaN outside the test
    trials), the choice per split and seed, the validation MPJPE per variant and the texture
    choice per split (drawn on one generator, in the order of the fits)."""

    def __init__(
        self,
        data_path,
        out_dir,
        seeds,
        base_config: LandmarkConfig,
        *,
        proxy_epochs: int | None,
        progress: bool,
        select: bool,
    ):
        self.data_path, self.out_dir, self.seeds = data_path, Path(out_dir), seeds
        self.ds = load_dataset(data_path)
        self.lm = Landmarks.from_dataset(self.ds)
        self.joints = np.asarray(self.ds.joints, dtype=float)
        self.dur = np.asarray(self.ds.phase_durations_s[:, :2], dtype=float)
        self.base_config = base_config
        self.proxy_epochs, self.progress, self.select = proxy_epochs, progress, select
        self.preds: dict[str, np.ndarray] = {}
        self.durs: dict[str, np.ndarray] = {}
        self.selected, self.val_log = [], {v: [] for v in VARIANTS}
        self.texture, self.rng = {}, np.random.default_rng(0)

    def put(self, store: dict, name: str, s: int, index: np.ndarray, value) -> None:
        """``store[name][s, index] = value``; a new method's array starts all NaN."""
        if name not in store:
            shape = (self.joints if store is self.preds else self.dur).shape
            store[name] = np.full((len(self.seeds),) + shape, np.nan)
        store[name][s, index] = value

    def fit_split(self, s: int, seed: int, sp) -> None:
        """Steps 1 to 5 of the module docstring for seed number ``s`` (``seed``) and split
        ``sp``."""
        over = {
            "holdout_participants": sp.holdout_participants,
            "holdout_bottles": sp.holdout_bottles,
        }
        cfg0 = replace(self.base_config, seed=seed, **over)
        tr, va, te = split_trials(self.ds, cfg0)
        fit = np.sort(np.concatenate([tr, va]))
        variant, val_mm, plain, model = self._variants(s, cfg0, tr, va, te)
        weight = self._texture_weight(sp.name, replace(cfg0, variant=variant))
        self._textured(s, model, plain, tr, te, weight)
        alpha = self._durations(s, tr, va, fit, te)
        self.selected.append(
            {
                "split": sp.name,
                "seed": seed,
                "variant": variant,
                "val_mm": val_mm,
                "duration_alpha": alpha,
                "texture": weight,
            }
        )
        self._baselines(s, seed, sp.name, over, fit, te)
        if self.progress:
            print(
                f"seed {seed} {sp.name}: selected {variant} (val {val_mm:.1f} mm), "
                f"texture {weight:g}, duration alpha {alpha}",
                flush=True,
            )

    def _variants(self, s: int, cfg0: LandmarkConfig, tr, va, te) -> tuple:
        """Step 1: every variant fitted and its test drinks stored; the one of the lowest
        validation MPJPE as ``(variant, val_mm, its test drinks, model)``."""
        best = None
        for variant in VARIANTS:
            model, _, _, val_mm = fit_generator(replace(cfg0, variant=variant), self.ds, tr, va)
            self.val_log[variant].append(val_mm)
            pred = model.generate(self.lm.subset(te))
            self.put(self.preds, f"landmarks: {variant}", s, te, pred)
            if best is None or val_mm < best[1]:
                best = (variant, val_mm, pred, model)
        return best

    def _texture_weight(self, split: str, config: LandmarkConfig) -> float:
        """Step 5: the split's texture weight, chosen at its first seed (``config``: the
        selected generator's) or the base config's."""
        if split not in self.texture:
            self.texture[split] = (
                select_texture(self.ds, config, self.rng)
                if self.select
                else {"chosen": self.base_config.texture}
            )
        return self.texture[split]["chosen"]

    def _textured(self, s: int, model, plain, tr, te, weight: float) -> None:
        """Step 4: the selected generator's test drinks with the texture ``weight``; with
        texture, also without it (``plain``) and the warped mean + texture."""
        self.put(self.preds, SELECTED, s, te, model.generate(self.lm.subset(te), weight))
        if weight:
            self.put(self.preds, NO_TEXTURE, s, te, plain)
            textured = warped_with_texture(model, self.lm, self.joints, tr, te, weight)
            self.put(self.preds, BASE_TEXTURE, s, te, textured)

    def _durations(self, s: int, tr, va, fit, te):
        """Step 2: the duration model's penalty chosen on the validation participants, refitted
        on ``fit``, and the training median; returns the penalty."""
        lm, dur = self.lm, self.dur
        f_tr, f_va = lm.subset(tr).features(), lm.subset(va).features()
        scores = {
            a: np.median(_rel(DurationModel(a).fit(f_tr, dur[tr]).predict(f_va), dur[va])[:, 1])
            for a in DURATION_ALPHAS
        }
        alpha = min(scores, key=scores.get)
        f_fit, f_te = lm.subset(fit).features(), lm.subset(te).features()
        chosen = DurationModel(alpha).fit(f_fit, dur[fit]).predict(f_te)
        self.put(self.durs, SELECTED, s, te, chosen)
        median = DurationModel(None).fit(f_fit, dur[fit]).predict(f_te)
        self.put(self.durs, "training median", s, te, median)
        return alpha

    def _baselines(self, s: int, seed: int, split: str, over: dict, fit, te) -> None:
        """Step 3: the baselines fitted on the non-test trials ``fit`` (with ``proxy_epochs``,
        the proxy pipeline's reach run trained first) generate the test trials."""
        reach_run = None
        if self.proxy_epochs:
            reach_run = load_run(
                train_or_continue(
                    TrainConfig(seed=seed, epochs=self.proxy_epochs, **over),
                    self.data_path,
                    self.out_dir / "proxy_runs" / f"{split}_seed{seed}",
                    progress=self.progress,
                )
            )
        lm_fit = self.lm.subset(fit)
        for name, b in fit_landmark_baselines(self.joints[fit], lm_fit, reach_run).items():
            self.put(self.preds, name, s, te, b.predict(self.lm.subset(te)))

    def write(self, splits) -> dict:
        """Write ``predictions.npz`` and ``study.json`` (one set); :func:`run_study`'s dict."""
        predictions = io.BytesIO()
        np.savez_compressed(
            predictions,
            **{f"joints/{k}": v for k, v in self.preds.items()},
            **{f"durations/{k}": v for k, v in self.durs.items()},
        )
        study = {
            "predictions": self.preds,
            "durations": self.durs,
            "selected": self.selected,
            "texture_selection": {k: v for k, v in self.texture.items() if "rows" in v},
            "validation_mm": self.val_log,
            "dataset": self.ds,
            "splits": splits,
            "seeds": list(self.seeds),
        }
        summary = summarise_study(study).to_json()
        # One set: the summary always describes the predictions beside it.
        write_file_set(
            self.out_dir,
            {
                "predictions.npz": predictions.getvalue(),
                "study.json": json.dumps(summary, indent=2, default=float),
            },
        )
        return study | {"summary": summary}


def drink_paths(ds, predictions: dict, durations_s: np.ndarray | None = None) -> list[DrinkPath]:
    """Drink-phase hand paths (frames 29..149, raw) of the human trials and each method.

    Parameters
    ----------
    ds : Dataset; predictions : {method: (N, 150, 4, 3) m, NaN where not generated}.
    durations_s : ignored for timing: every path is timed with its trial's human drink duration,
        so the measures compare shapes, not durations (durations are scored separately).

    Returns
    -------
    list of DrinkPath (method ``"human"`` plus one per method and generated trial).
    """
    out = []
    for i in range(len(ds)):
        t = drink_time(ds.phase_durations_s[i, 1], N_SAMPLES - N_REACH + 1)
        common = dict(
            trial=i, participant=str(ds.participant[i]), t=t, synthetic=bool(ds.synthetic[i])
        )
        for method, p in [
            ("human", np.asarray(ds.joints[i], float)),
            *((m, v[i]) for m, v in predictions.items()),
        ]:
            if not np.all(np.isfinite(p)):
                continue
            out.append(
                DrinkPath(
                    method=method,
                    positions=p[N_REACH - 1 :, HAND],
                    split=int(mouth_frame(p[:, HAND])) - (N_REACH - 1),
                    **common,
                )
            )
    return out


def summarise_study(study: dict) -> LandmarkStudyResult:
    """The study's numbers (module docstring): ``study.json``'s record."""
    ds = study["dataset"]
    true = np.asarray(ds.joints, dtype=float)
    parts = ds.participant
    mpjpe = {}
    for method, pred in study["predictions"].items():
        rows = []
        for s in range(pred.shape[0]):
            e = _errors_mm(pred[s], true)
            rows.append(
                [
                    participant_mean(e.mean(axis=1), parts)[0],
                    participant_mean(e[:, :N_REACH].mean(axis=1), parts)[0],
                    participant_mean(e[:, N_REACH:].mean(axis=1), parts)[0],
                ]
            )
        r = np.asarray(rows)
        mpjpe[method] = {
            "mpjpe_mm": r[:, 0].mean(),
            "mpjpe_sd_over_seeds_mm": r[:, 0].std(),
            "reach_mm": r[:, 1].mean(),
            "drink_mm": r[:, 2].mean(),
            "per_seed_mm": r[:, 0].tolist(),
        }
    true_d = np.asarray(ds.phase_durations_s[:, :2], dtype=float)
    durations = {}
    for method, d in study["durations"].items():
        rel = _rel(d, true_d[None])
        durations[method] = {
            "reach_median_rel_error": float(np.nanmedian(rel[..., 0])),
            "drink_median_rel_error": float(np.nanmedian(rel[..., 1])),
        }
    first = {m: v[0] for m, v in study["predictions"].items()}
    long = metrics_long(drink_paths(ds, first))
    table = summary_table(long, list(NATURALNESS))
    human = table.loc["human"]
    natural = {}
    for method in pd.unique(long["method"]):
        row = {}
        for metric in NATURALNESS:
            med = float(table.loc[(method, metric), "median"])
            lo, hi = float(human.loc[metric, "q25"]), float(human.loc[metric, "q75"])
            row[metric] = {"median": med, "human_iqr": [lo, hi], "inside": lo <= med <= hi}
        natural[method] = row
    rng = np.random.default_rng(0)
    for res in discriminate_methods(long, "human", rng=rng, n_repeats=3):
        natural[res.method]["discriminator_accuracy"] = res.accuracy
    return LandmarkStudyResult(
        mpjpe=mpjpe,
        durations=durations,
        naturalness=natural,
        selected=study["selected"],
        texture_selection=study.get("texture_selection", {}),
        validation_mm_mean={k: float(np.mean(v)) for k, v in study["validation_mm"].items()},
        extrapolation=extrapolation_curve(study),
        duration_ceiling=duration_ceiling(ds),
        splits=[
            {
                "name": sp.name,
                "holdout_participants": list(sp.holdout_participants),
                "holdout_bottles": list(sp.holdout_bottles),
            }
            for sp in study["splits"]
        ],
        seeds=study["seeds"],
        n_trials=len(ds),
        synthetic=bool(ds.synthetic.any()),
    )


def extrapolation_curve(
    study: dict, methods=(SELECTED, "warped mean", "nearest-landmark demo"), n_bins: int = 4
) -> dict:
    """Test MPJPE against the distance of the test grasp from the nearest training grasp.

    The training grasps of a test trial are those of every trial outside its split's test set.
    Distances are binned at their quartiles (pooled over seeds).

    Returns
    -------
    dict {"bin_edges_m": [n_bins + 1], "n": [n_bins], method: [n_bins] mean MPJPE mm}.
    """
    ds = study["dataset"]
    true = np.asarray(ds.joints, dtype=float)
    grasp = np.asarray(ds.bottle, dtype=float)
    dist = np.full(len(ds), np.nan)
    for sp in study["splits"]:
        over = {
            "holdout_participants": sp.holdout_participants,
            "holdout_bottles": sp.holdout_bottles,
        }
        _, _, te = split_trials(ds, LandmarkConfig(**over))
        train = np.setdiff1d(np.arange(len(ds)), te)
        dist[te] = np.linalg.norm(grasp[te, None] - grasp[None, train], axis=-1).min(axis=1)
    edges = np.quantile(dist, np.linspace(0, 1, n_bins + 1))
    which = np.clip(np.searchsorted(edges, dist, side="right") - 1, 0, n_bins - 1)
    out = {"bin_edges_m": edges.tolist(), "n": np.bincount(which, minlength=n_bins).tolist()}
    for m in methods:
        if m in study["predictions"]:
            e = np.nanmean(
                np.stack([_errors_mm(p, true).mean(axis=1) for p in study["predictions"][m]]),
                axis=0,
            )
            out[m] = [float(np.mean(e[which == b])) for b in range(n_bins)]
    return out


def evaluate_landmark_run(run_dir, data_path, participants=None) -> dict:
    """MPJPE (150 frames, reach, drink) and duration error of a landmarks run, against the
    baselines fitted on its training + validation trials of its training dataset.

    The trials scored are those of a reach run's evaluation
    (:func:`drinklib.learn.evaluate.evaluation_split`): on the run's own dataset its held-out
    trials, on any other dataset of the contract all of it; ``participants``: only theirs.

    Returns
    -------
    dict {"condition": "landmarks", "model": {name, mpjpe_mm, reach_mm, drink_mm,
    reach_duration_rel_error, drink_duration_rel_error}, "baselines": {name: {...}},
    "n_trials", "participants", "synthetic", "test_set", "seen_in_training"} (and "warning":
    one line, for a run trained on SYNTHETIC data scored on real data); the duration errors
    are medians of ``|predicted / true - 1|`` (baselines: the training median).

    Raises
    ------
    DataError
        The run held out no trials (on its own dataset), or its training dataset, needed for the
        baselines, is missing or changed.
    """
    run = load_landmark_run(run_dir)
    ds = load_dataset(data_path)
    split = evaluation_split(run, ds, participants, fit_roles=("training", "validation"))
    test, fit, train_ds = split.test, split.fit, split.train_ds
    lm, lm_fit = Landmarks.from_dataset(ds), Landmarks.from_dataset(train_ds).subset(fit)
    true = np.asarray(ds.joints, dtype=float)[test]
    true_d = np.asarray(ds.phase_durations_s[test, :2], dtype=float)

    def scores(name, pred, durations):
        e = _errors_mm(pred, true)
        rel = _rel(durations, true_d)
        return {
            "name": name,
            "mpjpe_mm": float(e.mean()),
            "reach_mm": float(e[:, :N_REACH].mean()),
            "drink_mm": float(e[:, N_REACH:].mean()),
            "reach_duration_rel_error": float(np.median(rel[:, 0])),
            "drink_duration_rel_error": float(np.median(rel[:, 1])),
        }

    pred, durations = run.generate(lm.subset(test))
    median = DurationModel(None).fit(lm_fit.features(), train_ds.phase_durations_s[fit, :2])
    median_d = median.predict(lm.subset(test).features())
    baselines = {
        name: scores(name, b.predict(lm.subset(test)), median_d)
        for name, b in fit_landmark_baselines(
            np.asarray(train_ds.joints, float)[fit], lm_fit
        ).items()
    }
    result = {
        "condition": "landmarks",
        "model": scores(run.name, pred, durations),
        "baselines": baselines,
        "n_trials": int(len(test)),
        "participants": sorted(set(ds.participant[test].tolist())),
        "synthetic": bool(ds.synthetic[test].any()),
        "test_set": split.test_set,
        "seen_in_training": split.seen,
    }
    if split.warning:
        result["warning"] = split.warning
    return result
