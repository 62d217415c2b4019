"""How far any generator can get on people it never saw: oracles and a participant learning curve.

The accuracy targets of the project (a generator at most 0.75 x the best non-learned baseline
on unseen participants) are only meaningful against what the data allow. This module measures
that, on the dataset's own trials, without training anything it selects on:

* :func:`motion_headroom` -- leave-one-participant-out **oracles** beside the plain baselines.
  For the drink generated from the reach (120 frames, each relative to the trial's grasp pose,
  as the baselines of :mod:`drinklib.learn.baselines` predict it): the other people's mean
  drink (the mean template), the person's *own* other trials (an oracle that knows the person),
  the other people's single drink closest to the truth (a hindsight oracle: the best any
  "pick one demonstration" method can do), and the convex mixture of the other people's drinks
  closest to the truth (a hindsight oracle: the best any method whose drink is a weighted mean
  of training drinks -- mean, k-NN and kernel templates -- can do). For the whole motion from
  landmarks (150 frames, body frame): the other people's warped mean
  (:class:`drinklib.learn.landmarks.WarpedMean`) and the person's own warped mean.
* :func:`duration_ceiling` -- the same question for the phase durations.
* :func:`learning_curve` -- error on each held-out participant against the number of *training
  participants* (random subsets of the others, ``draws`` per size): the templates, the warped
  mean and, with ``model_epochs`` / ``landmark_epochs``, the default reach-conditioned model
  (:class:`drinklib.learn.run.TrainConfig`) and the default landmark generator
  (:class:`drinklib.learn.landmark_train.LandmarkConfig`), each trained on the chosen people
  only (validation drawn among them) and scored without texture (their most accurate output).
  A straight line in log(people) through each learned method's ratio to its best non-learned
  baseline (the templates for the model, the warped mean for the landmark generator) gives the
  number of participants at which the ratio would cross
  :data:`drinklib.conventions.ACCURACY_BAR` -- an extrapolation far beyond 12 people, reported
  as an order of magnitude, not a prediction.

Every MPJPE here is the mean over the participants of the per-participant mean over trials
(mm), as in :mod:`drinklib.studies.crossval`.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.optimize import nnls
from threadpoolctl import threadpool_limits

from drinklib.conventions import ACCURACY_BAR, N_REACH
from drinklib.errors import DataError
from drinklib.fileio import check_writable_target, write_file_set
from drinklib.learn.baselines import KNNTemplate, MeanTemplate, grasp_displacements
from drinklib.learn.landmark_train import LandmarkConfig, fit_generator
from drinklib.learn.landmarks import Landmarks, WarpedMean
from drinklib.learn.mpjpe import mpjpe_mm as _mm
from drinklib.learn.run import TrainConfig, load_run
from drinklib.learn.rundir import deterministic_torch
from drinklib.learn.train import train_or_continue
from drinklib.prep.dataset import load_dataset, split_trials
from drinklib.studies.jobs import run_jobs
from drinklib.studies.reports import headroom_markdown
from drinklib.studies.results import CurveFit, HeadroomResult, LearningCurve
from drinklib.studies.statistics import log_line_crossing, participant_mean

OTHERS_MEAN = "mean template of other people"
OWN_MEAN = "own other trials' mean (oracle: knows the person)"
BEST_DEMO = "best single drink of other people (hindsight oracle)"
BEST_MIXTURE = "best convex mixture of other people's drinks (hindsight oracle)"
OTHERS_WARPED = "warped mean of other people"
OWN_WARPED = "warped mean of own other trials (oracle: knows the person)"
KNN = "k-NN template"
MODEL = "model (no texture)"
LANDMARK = "landmark generator (no texture)"
CURVE_SIZES = (3, 5, 7, 9, 11)
_SIMPLEX_WEIGHT = 1e3
"""Weight of the sum-to-one row in :func:`best_mixture`, relative to the largest entry of the
bank (the solver's weights then sum to 1 within ~1e-4 before they are normalised)."""


def best_mixture(bank: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The convex combination of ``bank`` closest to ``target`` (least squares).

    Parameters
    ----------
    bank : ndarray (K, ...) ; target : ndarray (...), same trailing shape.

    Returns
    -------
    ndarray (K,) weights >= 0 summing to 1: non-negative least squares with a sum-to-one row
    weighted :data:`_SIMPLEX_WEIGHT` times the data's scale, then divided by their sum (so the
    mixture is exactly convex; the division moves it by the penalty's small slack only).
    """
    a = bank.reshape(len(bank), -1).T
    weight = _SIMPLEX_WEIGHT * max(float(np.abs(a).max()), 1e-12)
    w = nnls(
        np.vstack([a, np.full(a.shape[1], weight)]),
        np.append(target.ravel(), weight),
        maxiter=50 * a.shape[1],
    )[0]
    return w / w.sum()


def motion_headroom(ds) -> dict:
    """Leave-one-participant-out oracles and baselines (module docstring).

    Parameters
    ----------
    ds : drinklib.prep.dataset.Dataset, at least 2 participants.

    Returns
    -------
    dict: ``drink_from_reach`` and ``motion_from_landmarks``, each method ->
    ``{"mpjpe_mm", "per_participant"}`` (mm; methods that need the person's other trials skip
    people with one trial); ``durations``: :func:`duration_ceiling`.
    """
    joints = np.asarray(ds.joints, dtype=float)
    parts = np.asarray(ds.participant)
    if len(np.unique(parts)) < 2:
        raise DataError(
            ds.path or "<in-memory dataset>",
            f"{len(np.unique(parts))} participant",
            column="participant",
            expected="at least 2 participants",
        )
    disp = grasp_displacements(joints)
    lm = Landmarks.from_dataset(ds)
    drink = {
        m: np.full(len(joints), np.nan) for m in (OTHERS_MEAN, OWN_MEAN, BEST_DEMO, BEST_MIXTURE)
    }
    whole = {m: np.full(len(joints), np.nan) for m in (OTHERS_WARPED, OWN_WARPED)}
    with threadpool_limits(limits=1):  # the same bits on any machine's BLAS
        for person in np.unique(parts):
            others = parts != person  # the same for each of the person's trials: fitted once
            others_mean = disp[others].mean(0)
            others_warp = WarpedMean().fit(joints[others])
            for i in np.flatnonzero(~others):
                truth, one = disp[i : i + 1], lm.subset([i])
                own = ~others & (np.arange(len(joints)) != i)
                drink[OTHERS_MEAN][i] = _mm(others_mean[None], truth)[0]
                drink[BEST_DEMO][i] = _mm(disp[others], truth).min()
                mixture = np.tensordot(best_mixture(disp[others], disp[i]), disp[others], 1)
                drink[BEST_MIXTURE][i] = _mm(mixture[None], truth)[0]
                whole[OTHERS_WARPED][i] = _mm(others_warp.predict(one), joints[i : i + 1])[0]
                if own.any():
                    drink[OWN_MEAN][i] = _mm(disp[own].mean(0)[None], truth)[0]
                    whole[OWN_WARPED][i] = _mm(
                        WarpedMean().fit(joints[own]).predict(one), joints[i : i + 1]
                    )[0]

    def table(errors: dict) -> dict:
        out = {}
        for method, e in errors.items():
            mean, per = participant_mean(e, parts)
            out[method] = {"mpjpe_mm": mean, "per_participant": per}
        return out

    return {
        "drink_from_reach": table(drink),
        "motion_from_landmarks": table(whole),
        "durations": duration_ceiling(ds),
    }


def duration_ceiling(ds) -> dict:
    """How far any generator of durations can get without knowing who moves (per phase).

    On the dataset's own trials, per phase (reach, drink): ``between_share``, the share of the
    variance of log duration that lies between the participants' means; ``own_median``, the
    median relative error of a trial's duration predicted by the median of the *same*
    participant's other trials (an oracle that knows the person); ``others_median``, that of the
    median of the other participants' trials (what a generator without person-specific input
    can do at best, roughly).

    Returns
    -------
    dict phase -> {``between_share``, ``own_median_rel_error``, ``others_median_rel_error``}.
    """
    dur = np.asarray(ds.phase_durations_s[:, :2], dtype=float)
    parts = np.asarray(ds.participant)
    out = {}
    for j, phase in enumerate(("reach", "drink")):
        log = np.log(dur[:, j])
        means = {p: log[parts == p].mean() for p in np.unique(parts)}
        between = np.var([means[p] for p in parts]) / max(np.var(log), 1e-300)
        own, others = [], []
        for i in range(len(dur)):
            mine = (parts == parts[i]) & (np.arange(len(dur)) != i)
            if mine.any():
                own.append(abs(np.median(dur[mine, j]) / dur[i, j] - 1.0))
            if (parts != parts[i]).any():
                others.append(abs(np.median(dur[parts != parts[i], j]) / dur[i, j] - 1.0))
        out[phase] = {
            "between_share": float(between),
            "own_median_rel_error": float(np.median(own)) if own else None,
            "others_median_rel_error": float(np.median(others)) if others else None,
        }
    return out


def curve_plan(participants, sizes, draws: int, seed: int) -> list[CurveFit]:
    """The learning curve's fits: per held-out participant, size and draw, the people trained on.

    ``draws`` random subsets of ``n`` of the other participants per size (one when ``n`` is all of
    them); the subsets come from one generator seeded by ``seed``, in sorted participant order.

    Returns
    -------
    list of CurveFit without errors (``train`` a sorted tuple of participant ids).
    """
    names = sorted(set(np.asarray(participants).tolist()))
    sizes = sorted(set(int(n) for n in sizes))
    if not sizes or sizes[0] < 2 or sizes[-1] > len(names) - 1:
        raise DataError(
            "learning curve",
            f"training sizes {sizes}",
            expected=f"sizes between 2 and {len(names) - 1} participants "
            f"(the dataset has {len(names)})",
        )
    rng = np.random.default_rng(seed)
    plan = []
    for test in names:
        others = [p for p in names if p != test]
        for n in sizes:
            for draw in range(draws if n < len(others) else 1):
                chosen = tuple(sorted(rng.choice(others, n, replace=False).tolist()))
                plan.append(CurveFit(test=test, n=n, draw=draw, train=chosen))
    return plan


def _curve_job(
    data_path,
    out_dir: Path | None,
    item: CurveFit,
    model_epochs: int | None,
    landmark_epochs: int | None,
    seed: int,
) -> CurveFit:
    """Errors (mm, per test trial) of every curve method on one plan item."""
    ds = load_dataset(data_path)
    joints = np.asarray(ds.joints, dtype=float)
    parts = np.asarray(ds.participant)
    train = np.flatnonzero(np.isin(parts, item.train))
    test = np.flatnonzero(parts == item.test)
    reach, true = joints[test, :N_REACH], joints[test, N_REACH:]
    lm = Landmarks.from_dataset(ds)
    with threadpool_limits(limits=1):
        errors = {
            MeanTemplate.name: _mm(MeanTemplate().fit(joints[train]).predict(reach), true),
            KNN: _mm(KNNTemplate().fit(joints[train], groups=parts[train]).predict(reach), true),
            OTHERS_WARPED: _mm(
                WarpedMean().fit(joints[train]).predict(lm.subset(test)), joints[test]
            ),
        }
    held = tuple(sorted(set(parts.tolist()) - set(item.train)))
    if model_epochs:
        cfg = TrainConfig(seed=seed, epochs=model_epochs, holdout_participants=held)
        run_dir = out_dir / "runs" / f"{item.test}_n{item.n}_d{item.draw}"
        run = load_run(train_or_continue(cfg, data_path, run_dir))
        errors[MODEL] = _mm(run.generate(reach, texture=0.0), true)
    if landmark_epochs:
        cfg = LandmarkConfig(seed=seed, epochs=landmark_epochs, holdout_participants=held)
        fit, val, _ = split_trials(ds, cfg)
        # One thread, as train_landmarks: the same weights on any core count.
        with deterministic_torch(threads=1, algorithms=False):
            generator = fit_generator(cfg, ds, fit, val)[0]
        errors[LANDMARK] = _mm(generator.generate(lm.subset(test)), joints[test])
    return replace(item, errors={k: v.tolist() for k, v in errors.items()})


def learning_curve(
    data_path,
    out_dir=None,
    *,
    sizes=CURVE_SIZES,
    draws: int = 2,
    model_epochs: int | None = None,
    landmark_epochs: int | None = None,
    seed: int = 0,
    jobs: int = 1,
) -> LearningCurve:
    """The participant learning curve of the module docstring.

    Parameters
    ----------
    data_path : str or Path, dataset NPZ.
    out_dir : Path, needed with ``model_epochs`` (the runs go to ``out_dir/runs``; finished ones
        are reused, :func:`drinklib.learn.train.train_or_continue`).
    sizes : iterable of int, training participants per fit (2 .. participants - 1).
    draws : int, random subsets per size.
    model_epochs : int or None, train the default model for this many epochs.
    landmark_epochs : int or None, train the default landmark generator for this many epochs
        (both None: templates and warped mean only).
    seed : int, the subsets' generator and the model's training seed.
    jobs : int, parallel processes (joblib).

    Returns
    -------
    LearningCurve: ``mpjpe_mm`` method -> per size the mean over held-out participants (of the
    mean over their trials and the draws); ``ratio`` learned method -> per size its MPJPE over
    its best non-learned baseline's at that size, and ``ratio_trend`` learned method ->
    :func:`drinklib.studies.statistics.log_line_crossing` at :data:`ACCURACY_BAR` (with two sizes
    or more); ``fits`` the plan with per-trial errors.
    """
    ds = load_dataset(data_path)
    if model_epochs and out_dir is None:
        raise ValueError("learning_curve with model_epochs needs out_dir for its runs")
    plan = curve_plan(ds.participant, sizes, draws, seed)
    out_dir = Path(out_dir) if out_dir is not None else None
    fits = run_jobs(
        jobs,
        _curve_job,
        [(data_path, out_dir, item, model_epochs, landmark_epochs, seed) for item in plan],
    )
    sizes = sorted({f.n for f in fits})
    curve = {}
    for m in fits[0].errors:
        curve[m] = []
        for n in sizes:
            per = {}  # participant -> mean over trials and draws
            for f in fits:
                if f.n == n:
                    per.setdefault(f.test, []).append(np.mean(f.errors[m]))
            curve[m].append(float(np.mean([np.mean(v) for v in per.values()])))
    out = LearningCurve(
        sizes=sizes,
        draws=draws,
        seed=seed,
        model_epochs=model_epochs,
        landmark_epochs=landmark_epochs,
        mpjpe_mm=curve,
        ratio={},
        ratio_trend={},
        fits=fits,
    )
    baselines = {
        MODEL: np.minimum(curve[MeanTemplate.name], curve[KNN]),
        LANDMARK: np.asarray(curve[OTHERS_WARPED]),
    }
    for learned, best in baselines.items():
        if learned in curve:
            ratio = np.asarray(curve[learned]) / best
            out.ratio[learned] = ratio.tolist()
            if len(sizes) > 1:  # a line needs two sizes
                out.ratio_trend[learned] = log_line_crossing(np.asarray(sizes), ratio, ACCURACY_BAR)
    return out


def headroom(
    data_path,
    out_dir,
    *,
    sizes=CURVE_SIZES,
    draws: int = 2,
    model_epochs: int | None = None,
    landmark_epochs: int | None = None,
    seed: int = 0,
    jobs: int = 1,
) -> HeadroomResult:
    """:func:`motion_headroom` and, with ``sizes``, :func:`learning_curve`; writes
    ``out_dir/headroom.json`` and ``headroom.md`` together."""
    check_writable_target(Path(out_dir), folder=True)  # before minutes of fitting, not after
    ds = load_dataset(data_path)
    result = HeadroomResult(data=str(data_path), oracles=motion_headroom(ds))
    if sizes:
        result.curve = learning_curve(
            data_path,
            out_dir,
            sizes=sizes,
            draws=draws,
            model_epochs=model_epochs,
            landmark_epochs=landmark_epochs,
            seed=seed,
            jobs=jobs,
        )
    write_file_set(
        out_dir,
        {
            "headroom.json": json.dumps(result.to_json(), indent=2),
            "headroom.md": headroom_markdown(result, ACCURACY_BAR),
        },
    )
    return result
