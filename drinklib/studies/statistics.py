"""Statistics of the studies: per-participant means, cluster bootstrap, paired tests, trends.

Every study reports a method's error as the mean over participants of the per-participant mean
(over trials and seeds), so that a participant with many trials does not weigh more; the
comparisons between methods are paired by participant.
"""

from __future__ import annotations

import numpy as np
from scipy import stats


def participant_mean(values: np.ndarray, participants: np.ndarray) -> tuple[float, dict]:
    """Mean over participants of the per-participant mean of ``values`` (finite ones only).

    Parameters
    ----------
    values : ndarray (N,), one value per trial (e.g. mm); participants : ndarray (N,) of str.

    Returns
    -------
    ``(mean, {participant: mean})``, the units of ``values``.
    """
    ok = np.isfinite(values)
    per = {
        str(p): float(values[ok & (participants == p)].mean()) for p in np.unique(participants[ok])
    }
    return float(np.mean(list(per.values()))), per


def cluster_bootstrap_ci(
    diff_by_participant: np.ndarray, rng: np.random.Generator, n_boot: int = 2000
) -> tuple[float, float]:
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


def paired_to_model(other_mm: np.ndarray, model_mm: np.ndarray, rng: np.random.Generator) -> dict:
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
    return {
        "diff_to_model_mm": float(diff.mean()),
        "diff_ci95_mm": list(cluster_bootstrap_ci(diff, rng)),
        "participants_model_better": int((diff > 0).sum()),
        "wilcoxon_p": (
            float(stats.wilcoxon(other_mm, model_mm).pvalue) if np.any(diff != 0) else 1.0
        ),
    }


def paired_at_equal_texture(model: dict, other: dict, rng: np.random.Generator) -> list[dict]:
    """The model against another generator at each texture weight of both trade-offs.

    Parameters
    ----------
    model, other : :func:`drinklib.studies.naturalness.texture_tradeoff` results over the same
        trials and grid.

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
        out.append(
            {
                "texture": a["texture"],
                "model_mpjpe_mm": a["mpjpe_mm"],
                "other_mpjpe_mm": b["mpjpe_mm"],
            }
            | paired_to_model(theirs, mine, rng)
        )
    return out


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


__all__ = [
    "participant_mean",
    "cluster_bootstrap_ci",
    "paired_to_model",
    "paired_at_equal_texture",
    "log_line_crossing",
]
