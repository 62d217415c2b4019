"""Distances between point paths: discrete Frechet and dynamic time warping.

Paths are point sequences of shape (N, 3) in metres, any fixed Cartesian frame (drinklib's body
frame is x forward, y left, z up). :func:`frechet_distance` (Eiter & Mannila 1994) and
:func:`dtw_distance` (Sakoe & Chiba 1978) share one anti-diagonal dynamic programme;
:func:`dtw_to_nearest` finds the nearest of a set of reference paths. The per-path measures
(smoothness, shape, hysteresis) are :mod:`drinklib.analysis.metrics`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

N_RESAMPLE = 100
"""Points per path after resampling (hysteresis, Frechet and DTW of the metrics)."""


def as_path(positions, name: str = "positions", min_len: int = 2) -> np.ndarray:
    """``positions`` as a float (N, 3) point path (metres); ValueError naming ``name`` unless it
    has that shape, at least ``min_len`` samples and only finite values."""
    p = np.asarray(positions, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {p.shape}")
    if len(p) < min_len:
        raise ValueError(f"{name} needs at least {min_len} samples, got {len(p)}")
    if not np.isfinite(p).all():
        raise ValueError(f"{name} holds NaN or inf")
    return p


def frechet_distance(path_a, path_b) -> float:
    """Discrete Frechet distance between two point sequences, metres.

    Eiter & Mannila (1994) dynamic programme, O(N M):
    ``c[i, j] = max(d(a_i, b_j), min(c[i-1, j], c[i-1, j-1], c[i, j-1]))``, evaluated one
    anti-diagonal at a time.

    Parameters
    ----------
    path_a : array_like, shape (N, 3), metres
    path_b : array_like, shape (M, 3), metres

    Returns
    -------
    float, metres.
    """
    return _antidiagonal_dp(path_a, path_b, np.maximum)


def dtw_distance(path_a, path_b) -> float:
    """Dynamic time warping distance: the smallest sum of Euclidean point distances along a
    monotone alignment of the two sequences (Sakoe & Chiba 1978; no window), metres.

    ``D[i, j] = d(a_i, b_j) + min(D[i-1, j], D[i-1, j-1], D[i, j-1])``.

    Parameters
    ----------
    path_a : array_like, shape (N, 3), metres
    path_b : array_like, shape (M, 3), metres

    Returns
    -------
    float, metres (a sum over the alignment, so it grows with the number of samples).
    """
    return _antidiagonal_dp(path_a, path_b, np.add)


def _antidiagonal_dp(path_a, path_b, combine) -> float:
    """``c[i, j] = combine(d[i, j], min(c[i-1, j], c[i-1, j-1], c[i, j-1]))``, c[0, 0] = d[0, 0],
    over the point distances ``d[i, j] = |a_i - b_j|`` of the two (checked) paths; returns c[N, M].

    Cells on one anti-diagonal depend only on the two before it, so each diagonal is one
    vectorised step instead of N*M Python iterations.
    """
    a, b = as_path(path_a, "path_a", 1), as_path(path_b, "path_b", 1)
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)
    n, m = d.shape
    c = np.full((n + 1, m + 1), np.inf)
    c[0, 0] = 0.0 if combine is np.add else -np.inf
    for k in range(n + m - 1):
        i = np.arange(max(0, k - m + 1), min(n, k + 1))
        j = k - i
        best = np.minimum(np.minimum(c[i, j + 1], c[i, j]), c[i + 1, j])
        c[i + 1, j + 1] = combine(d[i, j], best)
    return float(c[n, m])


def dtw_to_nearest(positions, references: Sequence, *, n: int = N_RESAMPLE) -> tuple[float, int]:
    """DTW distance from a path to the nearest of a set of reference paths.

    Every path is resampled to ``n`` points evenly spaced in time (so paths of different length
    and sampling rate compare), and the DTW sum (:func:`dtw_distance`) is divided by ``n``: the
    result is a mean distance per query point, metres.

    Parameters
    ----------
    positions : array_like, shape (N, 3), metres
    references : sequence of array_like, each shape (M_k, 3), metres
    n : int

    Returns
    -------
    distance_m : float
        Mean per-point DTW distance to the nearest reference, metres.
    index : int
        Index of that reference in ``references``.
    """
    if len(references) == 0:
        raise ValueError("references is empty")
    query = _resample_in_time(as_path(positions), n)
    dists = [
        dtw_distance(query, _resample_in_time(as_path(r, f"references[{k}]"), n)) / n
        for k, r in enumerate(references)
    ]
    k = int(np.argmin(dists))
    return float(dists[k]), k


def _resample_in_time(p: np.ndarray, n: int) -> np.ndarray:
    src = np.linspace(0.0, 1.0, len(p))
    dst = np.linspace(0.0, 1.0, n)
    return np.stack([np.interp(dst, src, p[:, k]) for k in range(3)], axis=1)
