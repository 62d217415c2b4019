"""Which trials of one arm may share a pooled joint-centre fit.

The joint centres are fitted once per participant and acting arm over all of its trials
(:func:`drinklib.reconstruct.mocap.fit_pooled`), on the assumption that the markers stayed where
they were. One trial that reads fine but is wrong -- coordinates ten times too large with the unit
row still saying mm, metres labelled mm, two markers' or clusters' labels swapped -- breaks that
assumption and, pooled, moves every other trial's joints. Such a trial disagrees with the arm's
other trials on quantities that do not depend on the motion:

* the shape of each rigid 4-marker cluster (its six inter-marker distances: the markers sit on
  one plate), and
* the distances between consecutive cluster centroids along the arm and across the shoulders
  (they change with the joint angles, so their tolerance is wider).

A trial is left out of the pool when one of these, median over its frames, lies farther from the
median over the arm's trials than ``MADS`` robust standard deviations (1.4826 x MAD over the
trials) and than the feature's floor (:data:`SHAPE_FLOOR_MM`, :data:`CHAIN_FLOOR_MM`). With fewer
than three trials the majority cannot be told; two that disagree are then fitted each alone.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from drinklib.io.mocap_trial import CLUSTER_SIZE, CLUSTERS

MADS = 5.0
"""Robust standard deviations (1.4826 x MAD over an arm's trials) a feature may lie off the
median."""
SHAPE_FLOOR_MM = 5.0
"""mm; a cluster's inter-marker distance may always differ this much from the arm's median
(skin and plate movement between trials stays well inside it)."""
CHAIN_FLOOR_MM = 50.0
"""mm; a centroid-to-centroid distance (which follows the joint angles) may always differ this
much."""
MIN_TRIALS = 3
"""Trials needed to tell the odd one out."""

_CHAIN = (("SHO", "UAR"), ("UAR", "LAR"), ("LAR", "HAN"), ("SHO", "other_SHO"))


def pool_features(smooth: dict[str, np.ndarray]) -> dict[str, tuple[float, float]]:
    """The motion-independent features of one trial: name -> (value, floor), mm.

    Parameters
    ----------
    smooth : dict
        Cluster (``SHO``, ``UAR``, ``LAR``, ``HAN``, ``other_SHO``) -> (N, 4, 3) marker positions,
        m, lab frame (``drinklib.reconstruct.mocap._smoothed_clusters``).

    Returns
    -------
    dict
        ``"UAR1-UAR3"``-style inter-marker distances (floor :data:`SHAPE_FLOOR_MM`) and
        ``"SHO-UAR"``-style centroid distances (floor :data:`CHAIN_FLOOR_MM`), medians over the
        frames, mm.
    """
    out = {}
    for c in (*CLUSTERS, "other_SHO"):
        x = smooth[c]
        for i, j in itertools.combinations(range(CLUSTER_SIZE), 2):
            d = np.linalg.norm(x[:, i] - x[:, j], axis=-1)
            out[f"{c}{i + 1}-{c}{j + 1}"] = (float(np.median(d)) * 1000.0, SHAPE_FLOOR_MM)
    centroid = {c: smooth[c].mean(axis=1) for c in (*CLUSTERS, "other_SHO")}
    for a, b in _CHAIN:
        d = np.linalg.norm(centroid[a] - centroid[b], axis=-1)
        out[f"{a}-{b}"] = (float(np.median(d)) * 1000.0, CHAIN_FLOOR_MM)
    return out


@dataclass(frozen=True)
class Disagreement:
    """Why trial ``index`` was left out of its arm's pool: its ``feature`` (mm) against the
    arm's median and the tolerance, mm."""

    index: int
    feature: str
    value_mm: float
    median_mm: float
    tolerance_mm: float

    def describe(self, n_trials: int) -> str:
        return (
            f"{self.feature} {self.value_mm:.1f} mm, the median of the arm's {n_trials} trials "
            f"{self.median_mm:.1f} mm (tolerance {self.tolerance_mm:.1f} mm)"
        )


def disagreements(features: list[dict[str, tuple[float, float]]]) -> list[Disagreement]:
    """The trials (indices into ``features``) that disagree with the others, each with its
    worst-off feature (largest deviation over tolerance); empty for fewer than
    :data:`MIN_TRIALS` trials."""
    if len(features) < MIN_TRIALS:
        return []
    worst: dict[int, tuple[float, Disagreement]] = {}
    for name in features[0]:
        values = np.array([f[name][0] for f in features])
        floor = features[0][name][1]
        median = float(np.median(values))
        tolerance = max(MADS * 1.4826 * float(np.median(np.abs(values - median))), floor)
        for i, v in enumerate(values):
            excess = abs(v - median) / tolerance
            if excess > 1.0 and excess > worst.get(i, (0.0, None))[0]:
                worst[i] = (excess, Disagreement(i, name, float(v), median, tolerance))
    return [worst[i][1] for i in sorted(worst)]


def pair_disagrees(features: list[dict[str, tuple[float, float]]]) -> bool:
    """Two trials (too few for a majority) whose features differ by more than the floors."""
    if len(features) != 2:
        return False
    a, b = features
    return any(abs(a[k][0] - b[k][0]) > a[k][1] for k in a)
