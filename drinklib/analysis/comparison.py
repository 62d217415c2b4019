"""Human-likeness of drinking motions: the metrics table, the discriminator and the statistics.

Lee & Spiers claim that the GNN path, like human reaching, is curved and shows hysteresis (the
path to the mouth differs from the path back), unlike the joint-space IK and straight-line
baselines. This module makes that measurable on the paths of
:mod:`drinklib.analysis.drink_paths` (every method on the same trials).

Hysteresis is measured twice: ``hysteresis_area_m2`` of
:func:`drinklib.analysis.metrics.trajectory_metrics`, and ``hysteresis_closed_m2`` after
:func:`close_return` removes the grasp-release gap that a straight line out and back would
otherwise count as hysteresis.

Outputs: :func:`metrics_long` / :func:`summary_table` (median and IQR of every
:func:`drinklib.analysis.metrics.trajectory_metrics` measure per method), :func:`hysteresis_test`
(paired Wilcoxon against the human paths), :func:`discriminate` (how well a classifier tells a
method's paths from real human ones; ~50 % = indistinguishable), :func:`rollout_discontinuity`
(steps at the rollout-chunk boundaries). The paper's Fig. 3 is
:func:`drinklib.viz.analysis_plots.fig3_figure`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats
from sklearn.ensemble import RandomForestClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import balanced_accuracy_score
from sklearn.model_selection import StratifiedGroupKFold
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from drinklib.analysis.drink_paths import DrinkPath
from drinklib.analysis.metrics import hysteresis_area, resample_by_arc_length, trajectory_metrics
from drinklib.analysis.path_distance import dtw_to_nearest, frechet_distance
from drinklib.conventions import MODEL_OUTPUT_FRAMES

DISCRIMINATOR_FEATURES = (
    "path_length_m",
    "peak_speed_m_s",
    "peak_speed_relative_time",
    "n_speed_peaks",
    "sparc",
    "ldlj",
    "min_jerk_r2",
    "min_jerk_rms_m_s",
    "curvature_median_1_m",
    "straightness_outbound",
    "straightness_return",
    "hysteresis_area_m2",
    "frechet_outbound_return_m",
    "hysteresis_closed_m2",
    "frechet_closed_m",
)
"""Per-path features the discriminator reads: every :func:`trajectory_metrics` measure except
``duration_s`` (identical by construction within a trial), ``split_index`` (bookkeeping) and the
whole-path ``straightness`` (infinite for a path that returns exactly to its start); plus the
endpoint-gap-free hysteresis measures of :func:`metrics_long`."""


def rollout_discontinuity(paths: np.ndarray, chunk: int = MODEL_OUTPUT_FRAMES) -> dict:
    """Frame-to-frame steps of generated drink paths at and between rollout-chunk boundaries.

    The autoregressive model emits the drink in chunks of ``chunk`` frames; a path that jumps
    where one chunk hands over to the next (or from the observed grasp frame to the first
    generated frame) shows it here.

    Parameters
    ----------
    paths : ndarray (N, 1 + k * chunk, 3), metres: the grasp frame then the generated frames
        (e.g. ``DrinkPath.positions`` of the GNN stacked).
    chunk : int

    Returns
    -------
    dict with ``boundary_step_mm`` (median step across a boundary: grasp -> first generated
    frame and between consecutive chunks), ``within_step_mm`` (median of the other steps) and
    their ``ratio``; millimetres.
    """
    p = np.asarray(paths, dtype=float)
    if p.ndim != 3 or (p.shape[1] - 1) % chunk:
        raise ValueError(f"paths shape {p.shape}; expected (N, 1 + k * {chunk}, 3)")
    step = 1000.0 * np.linalg.norm(np.diff(p, axis=1), axis=2)
    boundary = np.zeros(step.shape[1], bool)
    boundary[np.arange(0, step.shape[1], chunk)] = True
    b, w = float(np.median(step[:, boundary])), float(np.median(step[:, ~boundary]))
    return {"boundary_step_mm": b, "within_step_mm": w, "ratio": b / w if w > 0 else math.inf}


def close_return(positions: np.ndarray, split: int) -> np.ndarray:
    """The path with its return part bent so that it ends where the outbound part started.

    The release point is rarely exactly the grasp point, and :func:`hysteresis_area` /
    Frechet then count the gap between the two as 'hysteresis' (a straight line out and a
    straight line back to a point 2 cm off give a band of area > 0). Adding to the return part
    the offset ``start - end`` weighted by its arc-length fraction (0 at the mouth, 1 at the
    end) removes that: a straight line back becomes the outbound line retraced, area 0.

    Parameters
    ----------
    positions : ndarray (N, 3), metres; split : int, the mouth event.

    Returns
    -------
    ndarray (N, 3), metres; equal to ``positions`` up to ``split``.
    """
    p = np.array(positions, dtype=float)
    back = p[split:]
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(back, axis=0), axis=1))))
    w = s / s[-1] if s[-1] > 0 else np.linspace(0.0, 1.0, len(back))
    p[split:] = back + w[:, None] * (p[0] - p[-1])
    return p


def metrics_long(
    paths: Sequence[DrinkPath], *, reference_method: str | None = None, dtw_points: int = 50
) -> pd.DataFrame:
    """One row per path with every :func:`drinklib.analysis.metrics.trajectory_metrics` measure.

    Also ``hysteresis_closed_m2`` and ``frechet_closed_m``: the hysteresis area and the
    outbound/return Frechet distance after :func:`close_return` (endpoint gap removed, so they
    measure only that the way back differs in shape from the way out).

    Parameters
    ----------
    paths : DrinkPath sequence (any methods)
    reference_method : str, optional
        With it, ``dtw_nearest_reference_m``: the DTW distance
        (:func:`drinklib.analysis.path_distance.dtw_to_nearest`, mean per point, m) from each
        path to the nearest path of this method (e.g. the human demonstrations) of *another*
        participant, so a human trial is never matched with itself or its own participant's
        other trials.
    dtw_points : int
        Points each path is resampled to for the DTW (time-uniform).

    Returns
    -------
    DataFrame with columns ``method``, ``trial``, ``participant``, ``synthetic`` and the
    measures (``split_index`` is the mouth event used).
    """
    references = [p for p in paths if p.method == reference_method] if reference_method else []
    rows = []
    for p in paths:
        m = trajectory_metrics(p.t, p.positions, outbound_return_split=p.split)
        closed = close_return(p.positions, p.split)
        out, back = closed[: p.split + 1], closed[p.split :]
        m["hysteresis_closed_m2"] = hysteresis_area(out, back)
        m["frechet_closed_m"] = frechet_distance(
            resample_by_arc_length(out), resample_by_arc_length(back[::-1])
        )
        if references:
            others = [r.positions for r in references if r.participant != p.participant]
            m["dtw_nearest_reference_m"] = (
                dtw_to_nearest(p.positions, others, n=dtw_points)[0] if others else math.nan
            )
        rows.append(
            {
                "method": p.method,
                "trial": p.trial,
                "participant": p.participant,
                "synthetic": p.synthetic,
                **m,
            }
        )
    return pd.DataFrame(rows)


def summary_table(long: pd.DataFrame, metrics: Sequence[str] | None = None) -> pd.DataFrame:
    """Median and interquartile range of each measure per method.

    Parameters
    ----------
    long : output of :func:`metrics_long` (several may be concatenated).
    metrics : measures to keep; default every numeric measure except ``split_index``.

    Returns
    -------
    DataFrame indexed by (method, metric) with columns ``median``, ``q25``, ``q75``, ``n``
    (finite values used); methods in order of first appearance.
    """
    skip = {"trial", "split_index", "synthetic"}
    metrics = (
        list(metrics)
        if metrics is not None
        else [c for c in long.columns if c not in skip and pd.api.types.is_numeric_dtype(long[c])]
    )
    rows = []
    for method in pd.unique(long["method"]):
        part = long[long["method"] == method]
        for metric in metrics:
            v = part[metric].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            q25, med, q75 = np.percentile(v, [25, 50, 75]) if len(v) else (np.nan,) * 3
            rows.append(
                {
                    "method": method,
                    "metric": metric,
                    "median": med,
                    "q25": q25,
                    "q75": q75,
                    "n": len(v),
                }
            )
    return pd.DataFrame(rows).set_index(["method", "metric"])


def wide_table(summary: pd.DataFrame, *, digits: int = 3) -> pd.DataFrame:
    """``median [q25, q75]`` strings, metrics as rows and methods as columns."""
    text = summary.apply(
        lambda r: f"{r['median']:.{digits}g} [{r['q25']:.{digits}g}, {r['q75']:.{digits}g}]", axis=1
    )
    wide = text.unstack(level=0)
    return wide[list(pd.unique(summary.index.get_level_values(0)))]


@dataclass(frozen=True)
class DiscriminatorResult:
    """How well a classifier tells a method's paths from human ones.

    Attributes
    ----------
    method : str
    accuracy : float, mean balanced accuracy over all test folds (0.5 = chance, i.e. the
        method's paths cannot be told from human ones by these features).
    ci_low, ci_high : float, 95 % t-interval of the fold accuracies (half-width per repeat,
        averaged over repeats), clipped to [0, 1].
    fold_accuracies : ndarray (R, K), per repeat and fold.
    n_human, n_method : int
    classifier : str
    features : tuple of str
    """

    method: str
    accuracy: float
    ci_low: float
    ci_high: float
    fold_accuracies: np.ndarray
    n_human: int
    n_method: int
    classifier: str
    features: tuple

    def as_row(self) -> dict:
        return {
            "method": self.method,
            "accuracy": self.accuracy,
            "ci_low": self.ci_low,
            "ci_high": self.ci_high,
            "n_human": self.n_human,
            "n_method": self.n_method,
            "classifier": self.classifier,
        }


def _classifier(kind: str, rng: np.random.Generator):
    if kind == "logistic":
        return make_pipeline(StandardScaler(), LogisticRegression(C=1.0, max_iter=2000))
    if kind == "forest":
        return RandomForestClassifier(
            n_estimators=200, min_samples_leaf=2, random_state=int(rng.integers(2**31 - 1))
        )
    raise ValueError(f"classifier {kind!r}; expected 'logistic' or 'forest'")


def discriminate(
    human: np.ndarray,
    other: np.ndarray,
    *,
    rng: np.random.Generator,
    human_groups=None,
    other_groups=None,
    method: str = "method",
    classifier: str = "logistic",
    n_splits: int = 5,
    n_repeats: int = 5,
    features: Sequence[str] = DISCRIMINATOR_FEATURES,
) -> DiscriminatorResult:
    """Cross-validated human-vs-method classification on per-path features.

    Folds: ``StratifiedGroupKFold`` (shuffled with ``rng``), grouped so that all paths of one
    group (e.g. participant: a human trial and the GNN path generated from its reach share it)
    are on the same side; without groups every path is its own group. Repeated ``n_repeats``
    times with fresh shuffles. Score: balanced accuracy on each test fold.

    Parameters
    ----------
    human, other : ndarray (N_h, F), (N_o, F), feature rows (e.g.
        ``long[features].to_numpy()``); non-finite values are replaced by the training folds'
        median of that feature.
    rng : numpy Generator (fold shuffles, forest seed).
    human_groups, other_groups : ndarray (N_h,), (N_o,), optional.
    method : str, name for the result.
    classifier : ``"logistic"`` (standardised L2 logistic regression) or ``"forest"``
        (random forest, 200 trees).
    n_splits, n_repeats : int
    features : names of the F columns (recorded in the result).

    Returns
    -------
    DiscriminatorResult
    """
    h = np.asarray(human, dtype=float)
    o = np.asarray(other, dtype=float)
    if h.ndim != 2 or o.ndim != 2 or h.shape[1] != o.shape[1]:
        raise ValueError(f"feature arrays {h.shape} and {o.shape} must be (N, F) with one F")
    x = np.concatenate([h, o])
    y = np.r_[np.zeros(len(h), int), np.ones(len(o), int)]
    if human_groups is None or other_groups is None:
        groups = np.arange(len(x)).astype(str)
    else:
        groups = np.r_[np.asarray(human_groups, str), np.asarray(other_groups, str)]
    k = min(n_splits, len(np.unique(groups)))
    acc = np.empty((n_repeats, k))
    for r in range(n_repeats):
        cv = StratifiedGroupKFold(
            n_splits=k, shuffle=True, random_state=int(rng.integers(2**31 - 1))
        )
        for f, (train, test) in enumerate(cv.split(x, y, groups)):
            xt, xs = x[train].copy(), x[test].copy()
            fill = np.nanmedian(np.where(np.isfinite(xt), xt, np.nan), axis=0)
            fill = np.where(np.isfinite(fill), fill, 0.0)
            xt = np.where(np.isfinite(xt), xt, fill)
            xs = np.where(np.isfinite(xs), xs, fill)
            model = _classifier(classifier, rng).fit(xt, y[train])
            acc[r, f] = balanced_accuracy_score(y[test], model.predict(xs))
    half = stats.t.ppf(0.975, k - 1) * acc.std(axis=1, ddof=1) / math.sqrt(k)
    mean = float(acc.mean())
    return DiscriminatorResult(
        method=method,
        accuracy=mean,
        ci_low=max(0.0, mean - float(half.mean())),
        ci_high=min(1.0, mean + float(half.mean())),
        fold_accuracies=acc,
        n_human=len(h),
        n_method=len(o),
        classifier=classifier,
        features=tuple(features),
    )


def discriminate_methods(
    long: pd.DataFrame,
    reference: str,
    *,
    rng: np.random.Generator,
    classifier: str = "logistic",
    n_splits: int = 5,
    n_repeats: int = 5,
    features: Sequence[str] = DISCRIMINATOR_FEATURES,
) -> list[DiscriminatorResult]:
    """:func:`discriminate` of every other method in ``long`` against the ``reference`` method's
    paths (e.g. ``"human"``), grouped by participant.

    Returns
    -------
    list of DiscriminatorResult, methods in order of first appearance.
    """
    ref = long[long["method"] == reference]
    if ref.empty:
        raise ValueError(f"no paths of the reference method {reference!r}")
    out = []
    for method in pd.unique(long["method"]):
        if method == reference:
            continue
        part = long[long["method"] == method]
        out.append(
            discriminate(
                ref[list(features)].to_numpy(float),
                part[list(features)].to_numpy(float),
                rng=rng,
                human_groups=ref["participant"].to_numpy(),
                other_groups=part["participant"].to_numpy(),
                method=method,
                classifier=classifier,
                n_splits=n_splits,
                n_repeats=n_repeats,
                features=features,
            )
        )
    return out


def hysteresis_test(
    long: pd.DataFrame,
    method: str,
    reference: str,
    *,
    metric: str = "hysteresis_closed_m2",
    threshold: float = 1e-4,
) -> dict:
    """Paired comparison of a hysteresis measure of ``method`` and ``reference`` on the same
    trials (Wilcoxon signed-rank test), each one's median, and the share of ``method``'s paths
    above ``threshold`` (default 1 cm^2; a path retraced exactly gives 0).

    Returns
    -------
    dict with ``method``, ``reference``, ``metric``, ``median``, ``reference_median``,
    ``ratio`` (median of the per-trial ratio method / reference), ``share_above``,
    ``wilcoxon_p``, ``n``.
    """
    a = long[long["method"] == method].set_index("trial")[metric]
    b = long[long["method"] == reference].set_index("trial")[metric]
    both = pd.concat([a, b], axis=1, join="inner", keys=["m", "r"]).dropna()
    differs = len(both) > 0 and bool(np.any(both["m"] != both["r"]))
    p = float(stats.wilcoxon(both["m"], both["r"]).pvalue) if differs else float("nan")
    return {
        "method": method,
        "reference": reference,
        "metric": metric,
        "median": float(both["m"].median()),
        "reference_median": float(both["r"].median()),
        "ratio": float((both["m"] / both["r"]).median()),
        "share_above": float(np.mean(both["m"] > threshold)),
        "wilcoxon_p": p,
        "n": int(len(both)),
    }
