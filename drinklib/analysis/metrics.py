"""Measures of human-likeness of a hand (or end-effector) path.

Every measure takes a point path ``positions`` of shape (N, 3) in metres, sampled uniformly at
``rate_hz`` (any fixed Cartesian frame; the drinklib body frame is x forward, y left, z up), and
returns SI units (seconds, metres, metres per second, 1/metre) or a dimensionless number.

Smoothness
    :func:`sparc` (spectral arc length, Balasubramanian et al. 2015),
    :func:`ldlj` (log dimensionless jerk, Balasubramanian et al. 2015),
    :func:`speed_peaks` (number of speed maxima), :func:`minimum_jerk_fit`
    (Flash & Hogan 1985), :func:`peak_speed`.
Path shape
    :func:`curvature`, :func:`straightness`, :func:`hysteresis_area` (area between the outbound
    and the return path), :func:`frechet_distance`, :func:`dtw_distance` /
    :func:`dtw_to_nearest`.
One call
    :func:`trajectory_metrics` computes all of them; :func:`read_trajectory_csv` reads the
    ``t,x,y,z`` CSV the ``drinklib metrics`` command takes; :func:`human_reference_ranges`
    gives the 5/50/95 % ranges of phase durations and kinematics over a set of trials (used to
    calibrate the synthetic data generator against the real UE-ADL trials).

The measures do not filter: pass a path that is already low-passed as the source needs
(drinklib's reconstructions are).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np
from scipy.signal import find_peaks

from drinklib.errors import DataError

SPARC_AMPLITUDE_THRESHOLD = 0.05
SPARC_MAX_CUTOFF_HZ = 10.0
SPARC_PAD_LEVEL = 4
MOVING_FRACTION = 0.10
"""Samples faster than this fraction of the peak speed count as 'moving' (curvature)."""
PEAK_PROMINENCE_FRACTION = 0.10
N_RESAMPLE = 100
"""Points per path after arc-length resampling (hysteresis, Frechet, DTW)."""


def _as_path(positions, name: str = "positions", min_len: int = 2) -> np.ndarray:
    p = np.asarray(positions, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {p.shape}")
    if len(p) < min_len:
        raise ValueError(f"{name} needs at least {min_len} samples, got {len(p)}")
    if not np.isfinite(p).all():
        raise ValueError(f"{name} holds NaN or inf")
    return p


def _velocity(p: np.ndarray, rate_hz: float) -> np.ndarray:
    return np.gradient(p, 1.0 / rate_hz, axis=0)


# --- smoothness --------------------------------------------------------------------------


def sparc(positions, rate_hz: float, *, amplitude_threshold: float = SPARC_AMPLITUDE_THRESHOLD,
          max_cutoff_hz: float = SPARC_MAX_CUTOFF_HZ, pad_level: int = SPARC_PAD_LEVEL) -> float:
    """Spectral arc length (SPARC) of the speed profile.

    Balasubramanian, Melendez-Calderon, Roby-Brami & Burdet (2015), "On the analysis of movement
    smoothness", J. NeuroEng. Rehabil. 12:112, eq. (6), as their reference code computes it:
    the speed profile is zero-padded to ``2**(ceil(log2 N) + pad_level)`` samples, its Fourier
    magnitude spectrum normalised by its maximum (the DC value), the spectrum kept from 0 Hz up to
    the adaptive cut-off (the last frequency below ``max_cutoff_hz`` whose magnitude is still
    at least ``amplitude_threshold``), and SPARC is minus the arc length of that curve with the
    frequency axis normalised by the cut-off.

    A single minimum-jerk speed profile gives -1.40 at the defaults (independent of its duration
    and amplitude; the same as the authors' code, github.com/siva82kb/SPARC
    ``scripts/smoothness.py``); more negative is less smooth.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Path, metres, uniformly sampled.
    rate_hz : float
        Sampling rate, Hz.
    amplitude_threshold, max_cutoff_hz, pad_level
        The published defaults 0.05, 10 Hz, 4.

    Returns
    -------
    float
        SPARC, dimensionless, <= 0.
    """
    p = _as_path(positions, min_len=3)
    return sparc_of_speed(np.linalg.norm(_velocity(p, rate_hz), axis=1), rate_hz,
                          amplitude_threshold=amplitude_threshold,
                          max_cutoff_hz=max_cutoff_hz, pad_level=pad_level)


def sparc_of_speed(speed, rate_hz: float, *, amplitude_threshold: float = SPARC_AMPLITUDE_THRESHOLD,
                   max_cutoff_hz: float = SPARC_MAX_CUTOFF_HZ,
                   pad_level: int = SPARC_PAD_LEVEL) -> float:
    """SPARC of a speed profile (algorithm and parameters in :func:`sparc`).

    Parameters
    ----------
    speed : array_like, shape (N,)
        Speed, m/s, uniformly sampled, N >= 3.
    rate_hz : float

    Returns
    -------
    float, dimensionless, <= 0.
    """
    v = np.asarray(speed, dtype=float)
    if v.ndim != 1 or len(v) < 3 or not np.isfinite(v).all():
        raise ValueError("speed must be a finite 1-D array of at least 3 samples")
    if not np.any(v > 0):
        raise ValueError("SPARC is undefined for a path that does not move")
    nfft = int(2 ** (math.ceil(math.log2(len(v))) + pad_level))
    freq = np.arange(nfft) * (rate_hz / nfft)
    mag = np.abs(np.fft.fft(v, nfft))
    mag = mag / mag.max()
    keep = freq <= max_cutoff_hz
    freq, mag = freq[keep], mag[keep]
    above = np.flatnonzero(mag >= amplitude_threshold)
    freq, mag = freq[above[0]:above[-1] + 1], mag[above[0]:above[-1] + 1]
    if len(freq) < 2:
        return 0.0
    df = np.diff(freq) / (freq[-1] - freq[0])
    return float(-np.sum(np.sqrt(df ** 2 + np.diff(mag) ** 2)))


def ldlj(positions, rate_hz: float, *, kind: str = "velocity") -> float:
    """Log dimensionless jerk (LDLJ).

    ``LDLJ = -ln( (t2 - t1)**3 / v_peak**2 * integral_{t1}^{t2} |d2v/dt2|**2 dt )`` with
    ``v_peak`` the peak speed and ``[t1, t2]`` the whole path.

    ``kind="velocity"`` (default, LDLJ-V; Melendez-Calderon, Shirota & Balasubramanian 2021,
    "Estimating movement smoothness from inertial measurement units", Front. Bioeng.
    Biotechnol. 8:558771) differentiates the velocity vector, so the jerk is the third
    derivative of position; ``kind="speed"`` differentiates the scalar speed profile, as
    Balasubramanian et al. (2015, eq. 4) define it for speed profiles. Derivatives by central
    differences (one-sided at the ends), the integral by the trapezoidal rule. A minimum-jerk
    movement gives ``-ln(720 / 1.875**2) = -5.32`` with either kind (straight path); more
    negative is less smooth.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Path, metres, uniformly sampled, N >= 5.
    rate_hz : float
    kind : {"velocity", "speed"}

    Returns
    -------
    float, dimensionless.
    """
    p = _as_path(positions, min_len=5)
    dt = 1.0 / rate_hz
    vel = _velocity(p, rate_hz)
    spd = np.linalg.norm(vel, axis=1)
    if kind == "velocity":
        signal = vel
    elif kind == "speed":
        signal = spd[:, None]
    else:
        raise ValueError(f"kind must be 'velocity' or 'speed', got {kind!r}")
    jerk = np.gradient(np.gradient(signal, dt, axis=0), dt, axis=0)
    duration = (len(p) - 1) * dt
    v_peak = spd.max()
    if v_peak <= 0:
        raise ValueError("LDLJ is undefined for a path that does not move")
    integral = np.trapezoid(np.sum(jerk ** 2, axis=1), dx=dt)
    return float(-np.log(duration ** 3 / v_peak ** 2 * integral))


def speed_peaks(positions, rate_hz: float, *,
                prominence_fraction: float = PEAK_PROMINENCE_FRACTION) -> int:
    """Number of speed peaks (local maxima of speed) whose prominence is at least
    ``prominence_fraction`` of the peak speed (scipy.signal.find_peaks prominence).

    Parameters
    ----------
    positions : array_like, shape (N, 3), metres
    rate_hz : float
    prominence_fraction : float
        Relative prominence threshold (0.1 = 10 % of the peak speed).

    Returns
    -------
    int
    """
    p = _as_path(positions, min_len=3)
    spd = np.linalg.norm(_velocity(p, rate_hz), axis=1)
    if spd.max() <= 0:
        return 0
    # Padding with zeros lets a peak at either end (a path cut mid-movement) still count.
    padded = np.concatenate(([0.0], spd, [0.0]))
    peaks, _ = find_peaks(padded, prominence=prominence_fraction * spd.max())
    return int(len(peaks))


def peak_speed(positions, rate_hz: float) -> tuple[float, float]:
    """Peak speed and its relative timing.

    Parameters
    ----------
    positions : array_like, shape (N, 3), metres
    rate_hz : float

    Returns
    -------
    speed_m_s : float
        Maximum speed, m/s.
    relative_time : float
        Time of that maximum as a fraction of the path's duration, in [0, 1]
        (0.5 for a minimum-jerk movement, Flash & Hogan 1985).
    """
    p = _as_path(positions, min_len=3)
    spd = np.linalg.norm(_velocity(p, rate_hz), axis=1)
    i = int(np.argmax(spd))
    return float(spd[i]), i / (len(p) - 1)


def minimum_jerk_speed(t, start, end) -> np.ndarray:
    """Speed of the minimum-jerk point-to-point movement (Flash & Hogan 1985).

    ``x(tau) = x0 + D (10 tau**3 - 15 tau**4 + 6 tau**5)``, ``tau = (t - t0) / T``, so
    ``|v| = |D| / T (30 tau**2 - 60 tau**3 + 30 tau**4)``, peak ``1.875 |D| / T`` at tau = 0.5.

    Parameters
    ----------
    t : array_like, shape (N,)
        Times, seconds; ``t[0]`` and ``t[-1]`` are the start and end of the movement.
    start, end : array_like, shape (3,)
        End points, metres.

    Returns
    -------
    ndarray, shape (N,), m/s.
    """
    t = np.asarray(t, dtype=float)
    duration = t[-1] - t[0]
    tau = (t - t[0]) / duration
    distance = np.linalg.norm(np.asarray(end, float) - np.asarray(start, float))
    return distance / duration * (30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4)


def minimum_jerk_fit(positions, rate_hz: float) -> tuple[float, float]:
    """How well a minimum-jerk movement between the same end points explains the speed profile.

    The model (Flash & Hogan 1985, :func:`minimum_jerk_speed`) has no free parameter once the
    end points and the duration are those of the path.

    Parameters
    ----------
    positions : array_like, shape (N, 3), metres
    rate_hz : float

    Returns
    -------
    r2 : float
        Coefficient of determination of the measured speed by the model speed
        (1 = identical; can be negative).
    rms_m_s : float
        Root-mean-square speed error, m/s.
    """
    p = _as_path(positions, min_len=3)
    spd = np.linalg.norm(_velocity(p, rate_hz), axis=1)
    t = np.arange(len(p)) / rate_hz
    model = minimum_jerk_speed(t, p[0], p[-1])
    residual = spd - model
    total = np.sum((spd - spd.mean()) ** 2)
    r2 = 1.0 - np.sum(residual ** 2) / total if total > 0 else float("nan")
    return float(r2), float(np.sqrt(np.mean(residual ** 2)))


# --- path shape --------------------------------------------------------------------------


def curvature_profile(positions, rate_hz: float) -> np.ndarray:
    """Curvature ``|v x a| / |v|**3`` at each sample, 1/m (NaN where the path is at rest).

    Parameters
    ----------
    positions : array_like, shape (N, 3), metres
    rate_hz : float

    Returns
    -------
    ndarray, shape (N,), 1/m.
    """
    p = _as_path(positions, min_len=3)
    vel = _velocity(p, rate_hz)
    acc = np.gradient(vel, 1.0 / rate_hz, axis=0)
    spd = np.linalg.norm(vel, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.linalg.norm(np.cross(vel, acc), axis=1) / spd ** 3
    kappa[spd <= 1e-12] = np.nan
    return kappa


def curvature(positions, rate_hz: float, *, moving_fraction: float = MOVING_FRACTION) -> float:
    """Median path curvature over the moving part, 1/m.

    The moving part is the samples faster than ``moving_fraction`` of the peak speed: near rest
    ``|v|**3`` vanishes and curvature is dominated by noise. A straight line gives 0, a circle of
    radius r gives 1/r.

    Parameters
    ----------
    positions : array_like, shape (N, 3), metres
    rate_hz : float
    moving_fraction : float

    Returns
    -------
    float, 1/m.
    """
    p = _as_path(positions, min_len=3)
    spd = np.linalg.norm(_velocity(p, rate_hz), axis=1)
    if spd.max() <= 0:
        raise ValueError("curvature is undefined for a path that does not move")
    kappa = curvature_profile(p, rate_hz)
    return float(np.median(kappa[spd > moving_fraction * spd.max()]))


def path_length(positions) -> float:
    """Length of the polyline through ``positions`` (N, 3), metres."""
    p = _as_path(positions)
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))


def straightness(positions) -> float:
    """Path length divided by the chord (straight-line distance between the end points).

    1 for a straight movement, pi/2 for a semicircle; infinite for a closed path (a chord
    shorter than 1e-9 of the path length).

    Parameters
    ----------
    positions : array_like, shape (N, 3), metres

    Returns
    -------
    float, dimensionless, >= 1.
    """
    p = _as_path(positions)
    chord = float(np.linalg.norm(p[-1] - p[0]))
    length = path_length(p)
    return length / chord if chord > 1e-9 * length else math.inf


def resample_by_arc_length(positions, n: int = N_RESAMPLE) -> np.ndarray:
    """``n`` points spaced evenly along the path's arc length (linear interpolation).

    Parameters
    ----------
    positions : array_like, shape (N, 3), metres
    n : int

    Returns
    -------
    ndarray, shape (n, 3), metres; the first and last points are the path's end points.
    """
    p = _as_path(positions)
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))))
    if s[-1] <= 0:
        return np.repeat(p[:1], n, axis=0)
    target = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(target, s, p[:, k]) for k in range(3)], axis=1)


def hysteresis_area(outbound, return_path, *, n: int = N_RESAMPLE) -> float:
    """Area between an outbound path and the return path, m**2.

    Both paths are resampled to ``n`` points evenly spaced in arc length, the return path is
    reversed so that both run from the start to the turning point, and point ``i`` of one is
    joined to point ``i`` of the other. The area is that of the ruled surface spanned
    by these rungs, triangulated (two triangles per quad). For planar paths that do not cross
    it equals the enclosed planar area (a semicircle out and the diameter back: pi r**2 / 2); for
    3-D paths it is the area of the band between them, defined without choosing a projection
    plane. Identical paths give 0.

    Parameters
    ----------
    outbound : array_like, shape (N, 3)
        Path from the start to the turning point, metres.
    return_path : array_like, shape (M, 3)
        Path from the turning point back, metres.
    n : int
        Resampling points per path.

    Returns
    -------
    float, m**2.
    """
    a = resample_by_arc_length(outbound, n)
    b = resample_by_arc_length(_as_path(return_path, "return_path")[::-1], n)
    t1 = 0.5 * np.linalg.norm(np.cross(a[1:] - a[:-1], b[:-1] - a[:-1]), axis=1)
    t2 = 0.5 * np.linalg.norm(np.cross(b[1:] - a[1:], b[:-1] - a[1:]), axis=1)
    return float(np.sum(t1 + t2))


def _pairwise(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)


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
    d = _pairwise(_as_path(path_a, "path_a", 1), _as_path(path_b, "path_b", 1))
    return float(_antidiagonal_dp(d, np.maximum))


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
    d = _pairwise(_as_path(path_a, "path_a", 1), _as_path(path_b, "path_b", 1))
    return float(_antidiagonal_dp(d, np.add))


def _antidiagonal_dp(d: np.ndarray, combine) -> float:
    """``c[i, j] = combine(d[i, j], min(c[i-1, j], c[i-1, j-1], c[i, j-1]))``, c[0, 0] = d[0, 0].

    Cells on one anti-diagonal depend only on the two before it, so each diagonal is one
    vectorised step instead of N*M Python iterations.
    """
    n, m = d.shape
    c = np.full((n + 1, m + 1), np.inf)
    c[0, 0] = 0.0 if combine is np.add else -np.inf
    for k in range(n + m - 1):
        i = np.arange(max(0, k - m + 1), min(n, k + 1))
        j = k - i
        best = np.minimum(np.minimum(c[i, j + 1], c[i, j]), c[i + 1, j])
        c[i + 1, j + 1] = combine(d[i, j], best)
    return c[n, m]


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
    query = _resample_in_time(_as_path(positions), n)
    dists = [dtw_distance(query, _resample_in_time(_as_path(r, f"references[{k}]"), n)) / n
             for k, r in enumerate(references)]
    k = int(np.argmin(dists))
    return float(dists[k]), k


def _resample_in_time(p: np.ndarray, n: int) -> np.ndarray:
    src = np.linspace(0.0, 1.0, len(p))
    dst = np.linspace(0.0, 1.0, n)
    return np.stack([np.interp(dst, src, p[:, k]) for k in range(3)], axis=1)


# --- one call ----------------------------------------------------------------------------


def default_split(positions) -> int:
    """Index of the turning point of an out-and-back path: the sample farthest from the start."""
    p = _as_path(positions)
    return int(np.argmax(np.linalg.norm(p - p[0], axis=1)))


def trajectory_metrics(t, positions, *, outbound_return_split: int | None = None,
                       references: Sequence | None = None) -> dict[str, float]:
    """All measures of this module on one path.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, seconds, strictly increasing and uniform (the rate is ``1 / median dt``).
    positions : array_like, shape (N, 3)
        Path, metres (e.g. the hand node in the body frame).
    outbound_return_split : int, optional
        Sample index where the outbound part ends and the return part begins (both include it).
        Default: the sample farthest from the start (:func:`default_split`). Where that is the
        last sample (a one-way path) the out-and-back measures are NaN.
    references : sequence of (M_k, 3) arrays, optional
        Reference paths for ``dtw_nearest_m``; the key is left out when not given.

    Returns
    -------
    dict of str to float
        ``duration_s``, ``path_length_m``, ``peak_speed_m_s``, ``peak_speed_relative_time``,
        ``n_speed_peaks``, ``sparc``, ``ldlj`` (velocity-based), ``min_jerk_r2``,
        ``min_jerk_rms_m_s``, ``curvature_median_1_m``, ``straightness`` (whole path; inf for a
        closed one), ``straightness_outbound``, ``straightness_return``, ``hysteresis_area_m2``,
        ``frechet_outbound_return_m`` (return reversed so both run start -> turning point, both
        resampled to 100 points by arc length), ``split_index``, and ``dtw_nearest_m`` when
        ``references`` is given.
    """
    t = np.asarray(t, dtype=float)
    p = _as_path(positions, min_len=5)
    if t.shape != (len(p),):
        raise ValueError(f"t must have shape ({len(p)},), got {t.shape}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise ValueError("t must be strictly increasing")
    step = float(np.median(dt))
    if np.max(np.abs(dt - step)) > 0.01 * step:
        raise ValueError("t must be uniformly sampled (within 1 % of the median step)")
    rate = 1.0 / step
    if outbound_return_split is None:
        split = default_split(p)
    else:
        split = int(outbound_return_split)
        if not 1 <= split <= len(p) - 2:
            raise ValueError(f"outbound_return_split {split} must lie in [1, {len(p) - 2}]")
    out_and_back = 1 <= split <= len(p) - 2
    out, back = p[:split + 1], p[split:]
    peak, peak_time = peak_speed(p, rate)
    r2, rms = minimum_jerk_fit(p, rate)
    result = {
        "duration_s": float(t[-1] - t[0]),
        "path_length_m": path_length(p),
        "peak_speed_m_s": peak,
        "peak_speed_relative_time": peak_time,
        "n_speed_peaks": float(speed_peaks(p, rate)),
        "sparc": sparc(p, rate),
        "ldlj": ldlj(p, rate),
        "min_jerk_r2": r2,
        "min_jerk_rms_m_s": rms,
        "curvature_median_1_m": curvature(p, rate),
        "straightness": straightness(p),
        "split_index": float(split),
    }
    if out_and_back:
        result.update({
            "straightness_outbound": straightness(out),
            "straightness_return": straightness(back),
            "hysteresis_area_m2": hysteresis_area(out, back),
            "frechet_outbound_return_m": frechet_distance(resample_by_arc_length(out),
                                                          resample_by_arc_length(back[::-1])),
        })
    else:
        result.update(dict.fromkeys(("straightness_outbound", "straightness_return",
                                     "hysteresis_area_m2", "frechet_outbound_return_m"), math.nan))
    if references is not None:
        result["dtw_nearest_m"] = dtw_to_nearest(p, references)[0]
    return result


def read_trajectory_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a path from a CSV with header ``t,x,y,z`` (seconds, metres).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    t : ndarray, shape (N,), seconds, strictly increasing and uniform.
    positions : ndarray, shape (N, 3), metres.

    Raises
    ------
    DataError
        Missing columns, a value that is not a finite number (row and column named), fewer than
        5 rows, time not strictly increasing or not uniform (row named).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(path, f"cannot read the file ({exc})") from exc
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise DataError(path, "the file is empty", expected="a header t,x,y,z")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in ("t", "x", "y", "z") if c not in header]
    if missing:
        raise DataError(path, f"missing column(s) {', '.join(missing)}", row=1,
                        expected="a header with t,x,y,z")
    index = {c: header.index(c) for c in ("t", "x", "y", "z")}
    values = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or all(not cell.strip() for cell in row):
            continue
        record = []
        for name, col in index.items():
            cell = row[col].strip() if col < len(row) else ""
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise DataError(path, f"value {cell!r} is not a finite number", row=lineno,
                                column=name, expected="seconds for t, metres for x, y, z")
            record.append(value)
        values.append((lineno, record))
    if len(values) < 5:
        raise DataError(path, f"only {len(values)} data rows", expected="at least 5")
    lines = np.array([v[0] for v in values])
    data = np.array([v[1] for v in values])
    t, positions = data[:, 0], data[:, 1:]
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if len(bad):
        raise DataError(path, f"time {t[bad[0] + 1]} s does not increase", row=int(lines[bad[0] + 1]),
                        column="t", expected="strictly increasing times")
    step = float(np.median(dt))
    uneven = np.flatnonzero(np.abs(dt - step) > 0.01 * step)
    if len(uneven):
        k = uneven[0] + 1
        raise DataError(path, f"time step {dt[k - 1]:.6g} s differs from the median {step:.6g} s",
                        row=int(lines[k]), column="t", expected="uniformly sampled times")
    return t, positions


# --- reference ranges over real trials --------------------------------------------------


def human_reference_ranges(motions: Iterable, *, hand_node: int = 3) -> dict[str, tuple[float, float, float]]:
    """5th, 50th and 95th percentiles of phase durations and hand kinematics over trials.

    Events come from :func:`drinklib.prep.segmentation.detect_events`; trials it rejects
    (``DataError``) are left out and counted under ``"n_rejected"``. Run it on the real UE-ADL
    trials to get the targets, and on synthetic trials to compare.

    Parameters
    ----------
    motions : iterable
        Each item is an ``ArmMotion`` (anything with ``joints`` (N, 4, 3) m, body frame, and
        ``rate_hz``; an optional ``path`` or ``info["path"]`` names it in errors) or a
        ``(joints, rate_hz)`` pair.
    hand_node : int
        Node index of the hand (``NODE_NAMES``).

    Returns
    -------
    dict of str to (p5, p50, p95)
        ``reach_s``, ``drink_s``, ``return_s``, ``total_s`` (onset -> offset), seconds;
        ``peak_speed_m_s`` (hand, whole movement); ``sparc`` and ``ldlj`` (hand speed, onset ->
        offset), ``sparc_reach``; ``curvature_1_m`` (median over the moving part, onset ->
        offset); ``n_speed_peaks``; ``straightness_reach`` (onset -> grasp);
        ``mouth_height_m`` (hand z at the mouth event minus hand z at grasp);
        ``hysteresis_area_m2`` and ``frechet_outbound_return_m`` between the outbound
        (onset -> mouth) and the return (mouth -> offset) hand paths. Also ``n_trials`` and
        ``n_rejected`` as (n, n, n).
    """
    from drinklib.prep.segmentation import detect_events, phase_durations_s

    rows: dict[str, list[float]] = {}
    n_ok = n_rejected = 0
    for item in motions:
        if isinstance(item, tuple):
            joints, rate_hz, path = item[0], float(item[1]), None
        else:
            joints, rate_hz = item.joints, float(item.rate_hz)
            info = getattr(item, "info", None) or {}
            path = getattr(item, "path", None) or (info.get("path") if isinstance(info, Mapping) else None)
        try:
            events = detect_events(joints, rate_hz, path=path)
        except DataError:
            n_rejected += 1
            continue
        n_ok += 1
        hand = np.asarray(joints, float)[events.onset:events.offset + 1, hand_node]
        reach = np.asarray(joints, float)[events.onset:events.grasp + 1, hand_node]
        reach_s, drink_s, return_s = phase_durations_s(events, rate_hz)
        split = events.mouth - events.onset
        values = {
            "reach_s": reach_s, "drink_s": drink_s, "return_s": return_s,
            "total_s": (events.offset - events.onset) / rate_hz,
            "peak_speed_m_s": peak_speed(hand, rate_hz)[0],
            "sparc": sparc(hand, rate_hz),
            "sparc_reach": sparc(reach, rate_hz),
            "ldlj": ldlj(hand, rate_hz),
            "curvature_1_m": curvature(hand, rate_hz),
            "n_speed_peaks": float(speed_peaks(hand, rate_hz)),
            "straightness_reach": straightness(reach),
            "mouth_height_m": float(joints[events.mouth, hand_node, 2] - joints[events.grasp, hand_node, 2]),
            "hysteresis_area_m2": hysteresis_area(hand[:split + 1], hand[split:]),
            "frechet_outbound_return_m": frechet_distance(resample_by_arc_length(hand[:split + 1]),
                                                          resample_by_arc_length(hand[split:][::-1])),
        }
        for key, value in values.items():
            rows.setdefault(key, []).append(float(value))
    if n_ok == 0:
        raise ValueError(f"no trial gave drinking events ({n_rejected} rejected)")
    out = {key: tuple(float(x) for x in np.percentile(vals, [5, 50, 95])) for key, vals in rows.items()}
    out["n_trials"] = (float(n_ok),) * 3
    out["n_rejected"] = (float(n_rejected),) * 3
    return out
