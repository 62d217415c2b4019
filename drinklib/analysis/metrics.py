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
    and the return path); distances between paths (Frechet, DTW) are
    :mod:`drinklib.analysis.path_distance`.
One call
    :func:`trajectory_metrics` computes all of them, the velocity-based ones from one velocity
    profile per path (:func:`kinematic_measures`). The
    ``t,x,y,z`` CSV the ``drinklib metrics`` command takes is read by
    :func:`drinklib.io.trajectory_csv.read_trajectory_csv`; the 5/50/95 % ranges over a set of
    trials are :func:`drinklib.analysis.reference_ranges.human_reference_ranges`.

The measures do not filter: pass a path that is already low-passed as the source needs
(drinklib's reconstructions are).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.signal import find_peaks

from drinklib.analysis.path_distance import N_RESAMPLE, as_path, dtw_to_nearest, frechet_distance
from drinklib.signals import minimum_jerk

SPARC_AMPLITUDE_THRESHOLD = 0.05
SPARC_MAX_CUTOFF_HZ = 10.0
SPARC_PAD_LEVEL = 4
MOVING_FRACTION = 0.10
"""Samples faster than this fraction of the peak speed count as 'moving' (curvature)."""
PEAK_PROMINENCE_FRACTION = 0.10


def _velocity(p: np.ndarray, rate_hz: float) -> np.ndarray:
    """(N, 3) m/s by central differences (one-sided at the ends)."""
    return np.gradient(p, 1.0 / rate_hz, axis=0)


def _speed(vel: np.ndarray) -> np.ndarray:
    """(N,) m/s of a velocity profile (N, 3)."""
    return np.linalg.norm(vel, axis=1)


# --- smoothness --------------------------------------------------------------------------


def sparc(
    positions,
    rate_hz: float,
    *,
    amplitude_threshold: float = SPARC_AMPLITUDE_THRESHOLD,
    max_cutoff_hz: float = SPARC_MAX_CUTOFF_HZ,
    pad_level: int = SPARC_PAD_LEVEL,
) -> float:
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
    p = as_path(positions, min_len=3)
    return sparc_of_speed(
        _speed(_velocity(p, rate_hz)),
        rate_hz,
        amplitude_threshold=amplitude_threshold,
        max_cutoff_hz=max_cutoff_hz,
        pad_level=pad_level,
    )


def sparc_of_speed(
    speed,
    rate_hz: float,
    *,
    amplitude_threshold: float = SPARC_AMPLITUDE_THRESHOLD,
    max_cutoff_hz: float = SPARC_MAX_CUTOFF_HZ,
    pad_level: int = SPARC_PAD_LEVEL,
) -> float:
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
    freq, mag = freq[above[0] : above[-1] + 1], mag[above[0] : above[-1] + 1]
    if len(freq) < 2:
        return 0.0
    df = np.diff(freq) / (freq[-1] - freq[0])
    return float(-np.sum(np.sqrt(df**2 + np.diff(mag) ** 2)))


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
    p = as_path(positions, min_len=5)
    return _ldlj(_velocity(p, rate_hz), rate_hz, kind)


def _ldlj(vel: np.ndarray, rate_hz: float, kind: str) -> float:
    """:func:`ldlj` of a velocity profile (N, 3), m/s."""
    dt = 1.0 / rate_hz
    spd = _speed(vel)
    if kind == "velocity":
        signal = vel
    elif kind == "speed":
        signal = spd[:, None]
    else:
        raise ValueError(f"kind must be 'velocity' or 'speed', got {kind!r}")
    jerk = np.gradient(np.gradient(signal, dt, axis=0), dt, axis=0)
    duration = (len(vel) - 1) * dt
    v_peak = spd.max()
    if v_peak <= 0:
        raise ValueError("LDLJ is undefined for a path that does not move")
    integral = np.trapezoid(np.sum(jerk**2, axis=1), dx=dt)
    return float(-np.log(duration**3 / v_peak**2 * integral))


def speed_peaks(
    positions, rate_hz: float, *, prominence_fraction: float = PEAK_PROMINENCE_FRACTION
) -> int:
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
    p = as_path(positions, min_len=3)
    return _speed_peaks(_speed(_velocity(p, rate_hz)), prominence_fraction)


def _speed_peaks(spd: np.ndarray, prominence_fraction: float) -> int:
    """:func:`speed_peaks` of a speed profile (N,), m/s."""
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
    p = as_path(positions, min_len=3)
    return _peak_speed(_speed(_velocity(p, rate_hz)))


def _peak_speed(spd: np.ndarray) -> tuple[float, float]:
    """:func:`peak_speed` of a speed profile (N,), m/s."""
    i = int(np.argmax(spd))
    return float(spd[i]), i / (len(spd) - 1)


def minimum_jerk_speed(t, start, end) -> np.ndarray:
    """Speed of the minimum-jerk point-to-point movement (Flash & Hogan 1985).

    ``x(tau) = x0 + D s(tau)``, ``tau = (t - t0) / T``, so ``|v| = |D| / T ds/dtau``
    (:func:`drinklib.signals.minimum_jerk`), peak ``1.875 |D| / T`` at tau = 0.5.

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
    return distance / duration * minimum_jerk(tau)[1]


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
    p = as_path(positions, min_len=3)
    return _minimum_jerk_fit(p, _speed(_velocity(p, rate_hz)), rate_hz)


def _minimum_jerk_fit(p: np.ndarray, spd: np.ndarray, rate_hz: float) -> tuple[float, float]:
    """:func:`minimum_jerk_fit` of a path (N, 3), m, and its speed (N,), m/s."""
    t = np.arange(len(p)) / rate_hz
    model = minimum_jerk_speed(t, p[0], p[-1])
    residual = spd - model
    total = np.sum((spd - spd.mean()) ** 2)
    r2 = 1.0 - np.sum(residual**2) / total if total > 0 else float("nan")
    return float(r2), float(np.sqrt(np.mean(residual**2)))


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
    p = as_path(positions, min_len=3)
    return _curvature_profile(_velocity(p, rate_hz), rate_hz)


def _curvature_profile(vel: np.ndarray, rate_hz: float) -> np.ndarray:
    """:func:`curvature_profile` of a velocity profile (N, 3), m/s."""
    acc = np.gradient(vel, 1.0 / rate_hz, axis=0)
    spd = _speed(vel)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.linalg.norm(np.cross(vel, acc), axis=1) / spd**3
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
    p = as_path(positions, min_len=3)
    return _curvature(_velocity(p, rate_hz), rate_hz, moving_fraction)


def _curvature(vel: np.ndarray, rate_hz: float, moving_fraction: float) -> float:
    """:func:`curvature` of a velocity profile (N, 3), m/s."""
    spd = _speed(vel)
    if spd.max() <= 0:
        raise ValueError("curvature is undefined for a path that does not move")
    kappa = _curvature_profile(vel, rate_hz)
    return float(np.median(kappa[spd > moving_fraction * spd.max()]))


def path_length(positions) -> float:
    """Length of the polyline through ``positions`` (N, 3), metres."""
    p = as_path(positions)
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
    p = as_path(positions)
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
    p = as_path(positions)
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
    b = resample_by_arc_length(as_path(return_path, "return_path")[::-1], n)
    t1 = 0.5 * np.linalg.norm(np.cross(a[1:] - a[:-1], b[:-1] - a[:-1]), axis=1)
    t2 = 0.5 * np.linalg.norm(np.cross(b[1:] - a[1:], b[:-1] - a[1:]), axis=1)
    return float(np.sum(t1 + t2))


# --- one call ----------------------------------------------------------------------------


def kinematic_measures(positions, rate_hz: float) -> dict[str, float]:
    """The velocity-based measures of one path, all from a single velocity profile.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Path, metres, uniformly sampled at ``rate_hz``, N >= 5.
    rate_hz : float

    Returns
    -------
    dict of str to float
        ``peak_speed_m_s`` and ``peak_speed_relative_time`` (:func:`peak_speed`),
        ``n_speed_peaks`` (:func:`speed_peaks`), ``sparc``, ``ldlj`` (velocity-based),
        ``min_jerk_r2`` and ``min_jerk_rms_m_s`` (:func:`minimum_jerk_fit`),
        ``curvature_median_1_m`` (:func:`curvature`); defaults of those functions.
    """
    p = as_path(positions, min_len=5)
    vel = _velocity(p, rate_hz)
    spd = _speed(vel)
    peak, peak_time = _peak_speed(spd)
    r2, rms = _minimum_jerk_fit(p, spd, rate_hz)
    return {
        "peak_speed_m_s": peak,
        "peak_speed_relative_time": peak_time,
        "n_speed_peaks": float(_speed_peaks(spd, PEAK_PROMINENCE_FRACTION)),
        "sparc": sparc_of_speed(spd, rate_hz),
        "ldlj": _ldlj(vel, rate_hz, "velocity"),
        "min_jerk_r2": r2,
        "min_jerk_rms_m_s": rms,
        "curvature_median_1_m": _curvature(vel, rate_hz, MOVING_FRACTION),
    }


def default_split(positions) -> int:
    """Index of the turning point of an out-and-back path: the sample farthest from the start."""
    p = as_path(positions)
    return int(np.argmax(np.linalg.norm(p - p[0], axis=1)))


def _uniform_rate(t: np.ndarray, n: int) -> float:
    """Sample rate (Hz, ``1 / median dt``) of ``n`` strictly increasing, uniform times ``t``.

    Raises
    ------
    ValueError
        ``t`` is not of shape (n,), not strictly increasing or not uniform within 1 %.
    """
    if t.shape != (n,):
        raise ValueError(f"t must have shape ({n},), got {t.shape}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise ValueError("t must be strictly increasing")
    step = float(np.median(dt))
    if np.max(np.abs(dt - step)) > 0.01 * step:
        raise ValueError("t must be uniformly sampled (within 1 % of the median step)")
    return 1.0 / step


def trajectory_metrics(
    t, positions, *, outbound_return_split: int | None = None, references: Sequence | None = None
) -> dict[str, float]:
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
    p = as_path(positions, min_len=5)
    rate = _uniform_rate(t, len(p))
    if outbound_return_split is None:
        split = default_split(p)
    else:
        split = int(outbound_return_split)
        if not 1 <= split <= len(p) - 2:
            raise ValueError(f"outbound_return_split {split} must lie in [1, {len(p) - 2}]")
    out_and_back = 1 <= split <= len(p) - 2
    out, back = p[: split + 1], p[split:]
    result = {
        "duration_s": float(t[-1] - t[0]),
        "path_length_m": path_length(p),
        **kinematic_measures(p, rate),
        "straightness": straightness(p),
        "split_index": float(split),
    }
    if out_and_back:
        result.update(
            {
                "straightness_outbound": straightness(out),
                "straightness_return": straightness(back),
                "hysteresis_area_m2": hysteresis_area(out, back),
                "frechet_outbound_return_m": frechet_distance(
                    resample_by_arc_length(out), resample_by_arc_length(back[::-1])
                ),
            }
        )
    else:
        result.update(
            dict.fromkeys(
                (
                    "straightness_outbound",
                    "straightness_return",
                    "hysteresis_area_m2",
                    "frechet_outbound_return_m",
                ),
                math.nan,
            )
        )
    if references is not None:
        result["dtw_nearest_m"] = dtw_to_nearest(p, references)[0]
    return result
