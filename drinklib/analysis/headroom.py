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
(mm), as in :mod:`drinklib.learn.crossval`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from scipy.optimize import nnls
from threadpoolctl import threadpool_limits

from drinklib.conventions import ACCURACY_BAR, N_REACH
from drinklib.errors import DataError
from drinklib.fileio import check_writable_target, write_file_set
from drinklib.learn.baselines import KNNTemplate, MeanTemplate, grasp_displacements
from drinklib.learn.crossval import run_jobs
from drinklib.learn.evaluate import errors_mm
from drinklib.learn.landmark_train import LandmarkConfig, fit_generator
from drinklib.learn.landmarks import Landmarks, WarpedMean
from drinklib.learn.run import TrainConfig, load_run
from drinklib.learn.train import train_or_continue
from drinklib.prep.dataset import load_dataset, split_trials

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


def _mm(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """Per-motion MPJPE: pred, true (N, T, V, 3) metres (broadcast) -> (N,) mm."""
    return errors_mm(pred, true).mean(axis=(1, 2))


def participant_mean(values: np.ndarray, participants: np.ndarray) -> tuple[float, dict]:
    """Mean over participants of the per-participant mean of ``values`` (finite ones only).

    Returns ``(mean, {participant: mean})``.
    """
    ok = np.isfinite(values)
    per = {str(p): float(values[ok & (participants == p)].mean())
           for p in np.unique(participants[ok])}
    return float(np.mean(list(per.values()))), per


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
    w = nnls(np.vstack([a, np.full(a.shape[1], weight)]), np.append(target.ravel(), weight),
             maxiter=50 * a.shape[1])[0]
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
        raise DataError(ds.path or "<in-memory dataset>", f"{len(np.unique(parts))} participant",
                        column="participant", expected="at least 2 participants")
    disp = grasp_displacements(joints)
    lm = Landmarks.from_dataset(ds)
    drink = {m: np.full(len(joints), np.nan) for m in (OTHERS_MEAN, OWN_MEAN, BEST_DEMO,
                                                       BEST_MIXTURE)}
    whole = {m: np.full(len(joints), np.nan) for m in (OTHERS_WARPED, OWN_WARPED)}
    with threadpool_limits(limits=1):    # the same bits on any machine's BLAS
        for person in np.unique(parts):
            others = parts != person   # the same for each of the person's trials: fitted once
            others_mean = disp[others].mean(0)
            others_warp = WarpedMean().fit(joints[others])
            for i in np.flatnonzero(~others):
                truth, one = disp[i:i + 1], lm.subset([i])
                own = ~others & (np.arange(len(joints)) != i)
                drink[OTHERS_MEAN][i] = _mm(others_mean[None], truth)[0]
                drink[BEST_DEMO][i] = _mm(disp[others], truth).min()
                mixture = np.tensordot(best_mixture(disp[others], disp[i]), disp[others], 1)
                drink[BEST_MIXTURE][i] = _mm(mixture[None], truth)[0]
                whole[OTHERS_WARPED][i] = _mm(others_warp.predict(one), joints[i:i + 1])[0]
                if own.any():
                    drink[OWN_MEAN][i] = _mm(disp[own].mean(0)[None], truth)[0]
                    whole[OWN_WARPED][i] = _mm(WarpedMean().fit(joints[own]).predict(one),
                                               joints[i:i + 1])[0]

    def table(errors: dict) -> dict:
        out = {}
        for method, e in errors.items():
            mean, per = participant_mean(e, parts)
            out[method] = {"mpjpe_mm": mean, "per_participant": per}
        return out

    return {"drink_from_reach": table(drink), "motion_from_landmarks": table(whole),
            "durations": duration_ceiling(ds)}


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
        out[phase] = {"between_share": float(between),
                      "own_median_rel_error": float(np.median(own)) if own else None,
                      "others_median_rel_error": float(np.median(others)) if others else None}
    return out


def curve_plan(participants, sizes, draws: int, seed: int) -> list[dict]:
    """The learning curve's fits: per held-out participant, size and draw, the people trained on.

    ``draws`` random subsets of ``n`` of the other participants per size (one when ``n`` is all of
    them); the subsets come from one generator seeded by ``seed``, in sorted participant order.

    Returns
    -------
    list of ``{"test", "n", "draw", "train"}`` (``train`` a sorted tuple of participant ids).
    """
    names = sorted(set(np.asarray(participants).tolist()))
    sizes = sorted(set(int(n) for n in sizes))
    if not sizes or sizes[0] < 2 or sizes[-1] > len(names) - 1:
        raise DataError("learning curve", f"training sizes {sizes}",
                        expected=f"sizes between 2 and {len(names) - 1} participants "
                                 f"(the dataset has {len(names)})")
    rng = np.random.default_rng(seed)
    plan = []
    for test in names:
        others = [p for p in names if p != test]
        for n in sizes:
            for draw in range(draws if n < len(others) else 1):
                chosen = tuple(sorted(rng.choice(others, n, replace=False).tolist()))
                plan.append({"test": test, "n": n, "draw": draw, "train": chosen})
    return plan


def _curve_job(data_path, out_dir: Path | None, item: dict, model_epochs: int | None,
               landmark_epochs: int | None, seed: int) -> dict:
    """Errors (mm, per test trial) of every curve method on one plan item."""
    ds = load_dataset(data_path)
    joints = np.asarray(ds.joints, dtype=float)
    parts = np.asarray(ds.participant)
    train = np.flatnonzero(np.isin(parts, item["train"]))
    test = np.flatnonzero(parts == item["test"])
    reach, true = joints[test, :N_REACH], joints[test, N_REACH:]
    lm = Landmarks.from_dataset(ds)
    with threadpool_limits(limits=1):
        errors = {
            MeanTemplate.name: _mm(MeanTemplate().fit(joints[train]).predict(reach), true),
            KNN: _mm(KNNTemplate().fit(joints[train], groups=parts[train]).predict(reach), true),
            OTHERS_WARPED: _mm(WarpedMean().fit(joints[train]).predict(lm.subset(test)),
                               joints[test])}
    held = tuple(sorted(set(parts.tolist()) - set(item["train"])))
    if model_epochs:
        cfg = TrainConfig(seed=seed, epochs=model_epochs, holdout_participants=held)
        run_dir = out_dir / "runs" / f"{item['test']}_n{item['n']}_d{item['draw']}"
        run = load_run(train_or_continue(cfg, data_path, run_dir))
        errors[MODEL] = _mm(run.generate(reach, texture=0.0), true)
    if landmark_epochs:
        cfg = LandmarkConfig(seed=seed, epochs=landmark_epochs, holdout_participants=held)
        fit, val, _ = split_trials(ds, cfg)
        threads = torch.get_num_threads()
        torch.set_num_threads(1)   # as train_landmarks: the same weights on any core count
        try:
            generator = fit_generator(cfg, ds, fit, val)[0]
        finally:
            torch.set_num_threads(threads)
        errors[LANDMARK] = _mm(generator.generate(lm.subset(test)), joints[test])
    return item | {"errors": {k: v.tolist() for k, v in errors.items()}}


def log_line_crossing(sizes: np.ndarray, values: np.ndarray, level: float) -> dict:
    """Least-squares line ``value = a + b ln(n)`` and where it crosses ``level``.

    Returns ``{"intercept", "slope_per_log_n", "crossing_n"}``; ``crossing_n`` is None when the
    line does not move towards ``level`` (the curve never gets there on this trend).
    """
    x = np.log(np.asarray(sizes, dtype=float))
    b, a = np.polyfit(x, np.asarray(values, dtype=float), 1)
    start = a + b * x[0]
    towards = (level - start) * b > 0
    crossing = float(np.exp((level - a) / b)) if towards else None
    return {"intercept": float(a), "slope_per_log_n": float(b), "crossing_n": crossing}


def learning_curve(data_path, out_dir=None, *, sizes=CURVE_SIZES, draws: int = 2,
                   model_epochs: int | None = None, landmark_epochs: int | None = None,
                   seed: int = 0, jobs: int = 1) -> dict:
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
    dict: ``sizes``; ``mpjpe_mm`` method -> per size the mean over held-out participants (of
    the mean over their trials and the draws); ``ratio`` learned method -> per size its MPJPE
    over its best non-learned baseline's at that size, and ``ratio_trend`` learned method ->
    :func:`log_line_crossing` at :data:`ACCURACY_BAR` (with two sizes or more); ``fits`` the plan
    with per-trial errors.
    """
    ds = load_dataset(data_path)
    if model_epochs and out_dir is None:
        raise ValueError("learning_curve with model_epochs needs out_dir for its runs")
    plan = curve_plan(ds.participant, sizes, draws, seed)
    out_dir = Path(out_dir) if out_dir is not None else None
    fits = run_jobs(jobs, _curve_job, [(data_path, out_dir, item, model_epochs,
                                        landmark_epochs, seed) for item in plan])
    sizes = sorted({f["n"] for f in fits})
    methods = list(fits[0]["errors"])
    curve = {}
    for m in methods:
        curve[m] = []
        for n in sizes:
            per = {}   # participant -> mean over trials and draws
            for f in fits:
                if f["n"] == n:
                    per.setdefault(f["test"], []).append(np.mean(f["errors"][m]))
            curve[m].append(float(np.mean([np.mean(v) for v in per.values()])))
    out = {"sizes": sizes, "draws": draws, "seed": seed, "model_epochs": model_epochs,
           "landmark_epochs": landmark_epochs, "mpjpe_mm": curve, "ratio": {},
           "ratio_trend": {}, "fits": fits}
    baselines = {MODEL: np.minimum(curve[MeanTemplate.name], curve[KNN]),
                 LANDMARK: np.asarray(curve[OTHERS_WARPED])}
    for learned, best in baselines.items():
        if learned in curve:
            ratio = np.asarray(curve[learned]) / best
            out["ratio"][learned] = ratio.tolist()
            if len(sizes) > 1:     # a line needs two sizes
                out["ratio_trend"][learned] = log_line_crossing(np.asarray(sizes), ratio,
                                                                ACCURACY_BAR)
    return out


def markdown(result: dict) -> str:
    """The ``headroom.md`` tables of :func:`headroom` 's result."""
    lines = []
    for key, title, ref in (("drink_from_reach", "Drink (120 frames) from the reach",
                             OTHERS_MEAN),
                            ("motion_from_landmarks", "Whole motion (150 frames) from landmarks",
                             OTHERS_WARPED)):
        rows = result["oracles"][key]
        lines += [f"### {title}, leave one participant out", "",
                  f"| predictor | MPJPE (mm) | vs {ref} |", "|---|---|---|"]
        for method, row in rows.items():
            lines.append(f"| {method} | {row['mpjpe_mm']:.1f} | "
                         f"{row['mpjpe_mm'] / rows[ref]['mpjpe_mm']:.2f} |")
        lines.append("")
    lines += ["### Durations", "", "| phase | variance between people | own-trials oracle | "
              "other people's median |", "|---|---|---|---|"]
    for phase, row in result["oracles"]["durations"].items():
        own, oth = row["own_median_rel_error"], row["others_median_rel_error"]
        lines.append(f"| {phase} | {100 * row['between_share']:.0f} % | "
                     f"{'-' if own is None else f'{100 * own:.1f} %'} | "
                     f"{'-' if oth is None else f'{100 * oth:.1f} %'} |")
    curve = result.get("curve")
    if curve:
        methods, ratios = list(curve["mpjpe_mm"]), list(curve["ratio"])
        lines += ["", f"### Learning curve ({curve['draws']} random subsets per size, seed "
                  f"{curve['seed']})", "",
                  "| training people | " + " | ".join(methods + [f"{m} / its best non-learned"
                                                           for m in ratios]) + " |",
                  "|---" * (len(methods) + len(ratios) + 1) + "|"]
        for i, n in enumerate(curve["sizes"]):
            cells = [f"{curve['mpjpe_mm'][m][i]:.1f}" for m in methods] + \
                [f"{curve['ratio'][m][i]:.3f}" for m in ratios]
            lines.append(f"| {n} | " + " | ".join(cells) + " |")
        for learned, t in curve["ratio_trend"].items():
            where = "never, on this trend" if t["crossing_n"] is None \
                else f"at about {t['crossing_n']:.2g} participants (extrapolated)"
            lines += ["", f"Ratio trend of the {learned}: {t['slope_per_log_n']:+.3f} per unit "
                      f"of ln(people); {ACCURACY_BAR} is reached {where}."]
    return "\n".join(lines) + "\n"


def headroom(data_path, out_dir, *, sizes=CURVE_SIZES, draws: int = 2,
             model_epochs: int | None = None, landmark_epochs: int | None = None,
             seed: int = 0, jobs: int = 1) -> dict:
    """:func:`motion_headroom` and, with ``sizes``, :func:`learning_curve`; writes
    ``out_dir/headroom.json`` and ``headroom.md`` together. Returns the JSON content."""
    check_writable_target(Path(out_dir), folder=True)   # before minutes of fitting, not after
    ds = load_dataset(data_path)
    result = {"data": str(data_path), "oracles": motion_headroom(ds)}
    if sizes:
        result["curve"] = learning_curve(data_path, out_dir, sizes=sizes, draws=draws,
                                         model_epochs=model_epochs,
                                         landmark_epochs=landmark_epochs, seed=seed, jobs=jobs)
    write_file_set(out_dir, {"headroom.json": json.dumps(result, indent=2),
                             "headroom.md": markdown(result)})
    return result
