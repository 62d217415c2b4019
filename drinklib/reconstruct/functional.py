"""Functional joint-centre geometry: rigid poses of marker clusters and the points and axes fixed
in two moving clusters.

* :func:`fit_cluster_frames` -- per-frame pose of a marker cluster by SVD/Kabsch (Arun et al.
  1987) against its Procrustes mean shape;
* :func:`score_centre` -- SCoRE, the point fixed in two moving frames (Ehrig et al. 2006,
  J Biomech 39:2798);
* :func:`sara_axis` -- SARA, the hinge axis fixed in two moving frames (Ehrig et al. 2007,
  J Biomech 40:2150).

How :mod:`drinklib.reconstruct.mocap` uses them for the shoulder, elbow and wrist is in its
module docstring.
"""

from __future__ import annotations

import numpy as np

MAX_MARKER_COORDINATE_M = 1e3
"""m; :func:`fit_cluster_frames` refuses larger (or non-finite) positions before its SVD."""


def fit_cluster_frames(
    x: np.ndarray, local: np.ndarray | None = None, n_iter: int = 2
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-frame rigid pose of a marker cluster by SVD/Kabsch against its Procrustes mean shape.

    Parameters
    ----------
    x : ndarray, shape (N, M, 3)
        M >= 3 non-collinear markers over N frames, metres, any frame (lab), no NaN.
    local : ndarray, shape (M, 3), optional
        A cluster shape from an earlier fit (the ``local`` this function returns) to express the
        poses in the same cluster frame; default: estimate it from ``x``.
    n_iter : int
        Procrustes iterations for the mean shape.

    Returns
    -------
    R : ndarray, shape (N, 3, 3)
        Cluster -> lab rotation per frame.
    t : ndarray, shape (N, 3)
        Cluster origin (the markers' centroid) in the lab frame, metres.
    local : ndarray, shape (M, 3)
        Mean marker positions in the cluster frame (centred; axes = principal axes of the mean
        shape, most spread first), metres; ``x[n] ~ local @ R[n].T + t[n]``.
    rms : ndarray, shape (N,)
        RMS marker residual of the rigid fit per frame, metres (skin and cluster deformation).
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 3 or x.shape[1] < 3 or x.shape[2] != 3:
        raise ValueError(f"markers have shape {x.shape}; expected (N, M >= 3, 3)")
    # The SVD below hangs for minutes on 1e300 and fails on inf: bound the input first.
    if not np.all(np.isfinite(x)) or np.abs(x).max() > MAX_MARKER_COORDINATE_M:
        raise ValueError(
            f"marker positions must be finite metres within {MAX_MARKER_COORDINATE_M:g} m"
        )
    t = x.mean(axis=1)
    xc = x - t[:, None, :]
    if local is None:
        ref = xc[0]
        for _ in range(n_iter):
            R = _kabsch(ref, xc)
            ref = np.einsum("nji,nmj->mi", R, xc) / len(xc)
        _, _, vt = np.linalg.svd(ref, full_matrices=False)
        axes = vt.T
        # Deterministic signs (marker 1 on +x, marker 2 on +y side) and a right-handed third axis,
        # so a cluster frame reads the same whichever frames it was estimated from.
        for k in range(2):
            if ref[k] @ axes[:, k] < 0:
                axes[:, k] *= -1
        axes[:, 2] = np.cross(axes[:, 0], axes[:, 1])
        local = ref @ axes
    R = _kabsch(local, xc)
    fit = np.einsum("nij,mj->nmi", R, local)
    rms = np.sqrt(((fit - xc) ** 2).sum(axis=-1).mean(axis=-1))
    return R, t, local, rms


def _kabsch(local: np.ndarray, xc: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations R minimising sum |R local_m - xc[n, m]|^2 (both centred)."""
    h = np.einsum("mi,nmj->nij", local, xc)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(np.einsum("nji,nkj->nik", vt, u)))
    vt[:, 2, :] *= d[:, None]
    return np.einsum("nji,nkj->nik", vt, u)


def _stack(R1, t1, R2, t2):
    """The linear system ``[R1, -R2] [c1; c2] = t2 - t1`` over all frames: (3N, 6) and (3N,)."""
    a = np.concatenate([R1, -R2], axis=2).reshape(-1, 6)
    b = (t2 - t1).reshape(-1)
    return a, b


def score_centre(
    R1: np.ndarray, t1: np.ndarray, R2: np.ndarray, t2: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    """SCoRE: the point fixed in two moving frames (Ehrig et al. 2006), linear least squares.

    Minimises ``sum_n |R1[n] c1 + t1[n] - R2[n] c2 - t2[n]|^2``.

    Parameters
    ----------
    R1, R2 : ndarray, shape (N, 3, 3)
        Frame -> lab rotations of the proximal and distal cluster.
    t1, t2 : ndarray, shape (N, 3)
        Their origins in the lab, metres.

    Returns
    -------
    c1, c2 : ndarray, shape (3,)
        The centre in frame 1 and frame 2 coordinates, metres.
    rms : float
        RMS distance between the two per-frame lab estimates, metres.
    """
    a, b = _stack(R1, t1, R2, t2)
    x, *_ = np.linalg.lstsq(a, b, rcond=None)
    c1, c2 = x[:3], x[3:]
    return c1, c2, pair_rms(R1, t1, c1, R2, t2, c2)


def sara_axis(R1: np.ndarray, t1: np.ndarray, R2: np.ndarray, t2: np.ndarray) -> dict:
    """SARA: the hinge axis fixed in two moving frames (Ehrig et al. 2007).

    The SCoRE system ``[R1, -R2] [c1; c2] = t2 - t1`` is rank-deficient along a hinge axis: its
    right singular vector of the smallest singular value gives the axis direction in both
    frames, the truncated-SVD solution a point on it.

    Parameters
    ----------
    R1, R2 : ndarray, shape (N, 3, 3)
    t1, t2 : ndarray, shape (N, 3), metres

    Returns
    -------
    dict with
        ``point`` : (6,) a point on the axis, frame-1 then frame-2 coordinates, metres;
        ``direction`` : (6,) the axis direction in the same stacked form (one step along the axis
        moves both frame coordinates consistently);
        ``singular_ratio`` : smallest / second-smallest singular value (near 0 for a clean hinge).
    """
    a, b = _stack(R1, t1, R2, t2)
    u, s, vt = np.linalg.svd(a, full_matrices=False)
    point = vt[:5].T @ ((u[:, :5].T @ b) / s[:5])
    return {"point": point, "direction": vt[5], "singular_ratio": float(s[5] / s[4])}


def pair_rms(R1, t1, c1, R2, t2, c2) -> float:
    """RMS distance, m, between a point ``c1`` fixed in frame 1 and ``c2`` fixed in frame 2, both
    mapped to the lab per frame (rotations (N, 3, 3), origins (N, 3) m, as :func:`score_centre`)."""
    d = (R1 @ c1 + t1) - (R2 @ c2 + t2)
    return float(np.sqrt((d**2).sum(axis=-1).mean()))
