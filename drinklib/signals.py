"""Signal helpers shared by the pipeline stages: gap filling, zero-phase low-pass, speed, and the
minimum-jerk profile."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline, PchipInterpolator


@dataclass(frozen=True)
class Gap:
    """A run of missing samples ``[start, stop)`` (sample indices)."""

    start: int
    stop: int

    @property
    def length(self) -> int:
        return self.stop - self.start


def find_gaps(x: np.ndarray) -> list[Gap]:
    """Runs of samples where any value of ``x`` is NaN.

    Parameters
    ----------
    x : ndarray, shape (N, ...)
        Samples along axis 0.

    Returns
    -------
    list of Gap, in time order.
    """
    bad = np.isnan(x.reshape(len(x), -1)).any(axis=1)
    edges = np.diff(np.concatenate(([0], bad.astype(np.int8), [0])))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [Gap(int(a), int(b)) for a, b in zip(starts, stops)]


def fill_gaps(x: np.ndarray, max_gap: int) -> tuple[np.ndarray, list[Gap]]:
    """Fill interior NaN runs of at most ``max_gap`` samples by cubic (PCHIP) interpolation.

    Parameters
    ----------
    x : ndarray, shape (N, ...)
    max_gap : int
        Longest run of missing samples that is filled.

    Returns
    -------
    filled : ndarray, shape (N, ...)
        Copy of ``x`` with the short interior gaps filled; longer gaps and gaps touching either
        end stay NaN.
    unfilled : list of Gap
        The gaps left NaN (the caller decides whether that rejects the data).
    """
    out = np.array(x, dtype=float, copy=True)
    flat = out.reshape(len(out), -1)
    gaps = find_gaps(out)
    good = ~np.isnan(flat).any(axis=1)
    unfilled = []
    fillable = []
    for gap in gaps:
        interior = gap.start > 0 and gap.stop < len(out)
        if interior and gap.length <= max_gap:
            fillable.append(gap)
        else:
            unfilled.append(gap)
    if fillable and good.sum() >= 2:
        t = np.arange(len(out))
        interp = PchipInterpolator(t[good], flat[good], axis=0)
        for gap in fillable:
            flat[gap.start : gap.stop] = interp(t[gap.start : gap.stop])
    return out, unfilled


def lowpass(x: np.ndarray, rate_hz: float, cutoff_hz: float, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth low-pass along axis 0 (forward-backward, so the effective order is
    2*order).

    Parameters
    ----------
    x : ndarray, shape (N, ...)
        Samples along axis 0, no NaN.
    rate_hz, cutoff_hz : float
        Sampling rate and -3 dB cut-off of the single pass, Hz.
    order : int
        Filter order of the single pass (the UE-ADL authors use 4th order, 10 Hz).

    Returns
    -------
    ndarray, same shape as ``x``.
    """
    if not 0 < cutoff_hz < rate_hz / 2:
        raise ValueError(f"cut-off {cutoff_hz} Hz must lie in (0, {rate_hz / 2}) Hz")
    from scipy.signal import butter, sosfiltfilt  # scipy.signal is slow to import: only here

    sos = butter(order, cutoff_hz, btype="low", fs=rate_hz, output="sos")
    padlen = min(3 * (2 * len(sos) + 1), len(x) - 1)
    return sosfiltfilt(sos, x, axis=0, padlen=padlen)


# lowpass without scipy.signal: the robot's tilt filter (150 frames) runs on every
# `drinklib retarget`, whose start-up would otherwise pay about a second for importing
# scipy.signal. Same design as scipy.signal.butter (analog prototype poles, pre-warped cut-off,
# bilinear transform) as one transfer function, run forward and backward with the odd extension
# and steady-state initial conditions of sosfiltfilt and lowpass's pad length; cascade and direct
# form differ only in rounding (tests/test_robot_retarget.py compares them).


def butter_lowpass(order: int, wn: float) -> tuple[np.ndarray, np.ndarray]:
    """(b, a) of the digital Butterworth low-pass, ``wn`` = cut-off / Nyquist in (0, 1)."""
    warped = 4.0 * np.tan(np.pi * wn / 2.0)  # scipy's pre-warp with fs = 2
    poles = -np.exp(1j * np.pi * np.arange(-order + 1, order, 2) / (2 * order)) * warped
    digital = (4.0 + poles) / (4.0 - poles)
    gain = warped**order * np.real(1.0 / np.prod(4.0 - poles))
    return gain * np.real(np.poly(-np.ones(order))), np.real(np.poly(digital))


def _steady_state(b: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``scipy.signal.lfilter_zi``: the filter state of a unit step's steady state."""
    n = len(a)
    companion = np.zeros((n - 1, n - 1))
    companion[0] = -a[1:] / a[0]
    companion[1:, :-1] = np.eye(n - 2)
    return np.linalg.solve(np.eye(n - 1) - companion.T, b[1:] - a[1:] * b[0])


def _filter(b: np.ndarray, a: np.ndarray, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Direct form II transposed (``scipy.signal.lfilter`` with initial state ``z``)."""
    n, z, y = len(a), [float(v) for v in z], np.empty(len(x))
    bl, al = b.tolist(), a.tolist()
    for i, xi in enumerate(x.tolist()):
        yi = bl[0] * xi + z[0]
        for j in range(n - 2):
            z[j] = bl[j + 1] * xi + z[j + 1] - al[j + 1] * yi
        z[n - 2] = bl[n - 1] * xi - al[n - 1] * yi
        y[i] = yi
    return y


def lowpass_1d(x: np.ndarray, rate_hz: float, cutoff_hz: float, order: int = 4) -> np.ndarray:
    """:func:`lowpass` of a 1-D signal ``x`` (N,), N >= 2, without importing ``scipy.signal``."""
    if not 0 < cutoff_hz < rate_hz / 2:
        raise ValueError(f"cut-off {cutoff_hz} Hz must lie in (0, {rate_hz / 2}) Hz")
    x = np.asarray(x, dtype=float)
    b, a = butter_lowpass(order, cutoff_hz / (rate_hz / 2))
    pad = min(3 * (2 * ((order + 1) // 2) + 1), len(x) - 1)
    ext = np.concatenate([2 * x[0] - x[pad:0:-1], x, 2 * x[-1] - x[-2 : -pad - 2 : -1]])
    zi = _steady_state(b, a)
    y = _filter(b, a, ext, zi * ext[0])
    y = _filter(b, a, y[::-1], zi * y[-1])[::-1]
    return y[pad : len(y) - pad]


def resample_uniform(
    t: np.ndarray, values: np.ndarray, step_s: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Samples at strictly increasing, possibly uneven times onto a uniform time grid.

    A cubic spline through every sample (not-a-knot ends: no end condition is invented), so
    position, velocity and acceleration stay continuous across an uneven step, which linear
    interpolation would turn into a spike of jerk.

    Parameters
    ----------
    t : ndarray (N,), seconds, strictly increasing, N >= 4.
    values : ndarray (N, ...), any unit (e.g. metres, a fixed Cartesian frame).
    step_s : float, optional
        The grid step, s; default the median step of ``t``.

    Returns
    -------
    t_uniform : ndarray (M,), seconds: ``t[0]`` onwards in steps of ``step_s``, not past ``t[-1]``.
    values_uniform : ndarray (M, ...), same unit and frame as ``values``.
    """
    t = np.asarray(t, dtype=float)
    step = float(np.median(np.diff(t))) if step_s is None else float(step_s)
    n = int(np.floor((t[-1] - t[0]) / step + 1e-9)) + 1
    grid = t[0] + step * np.arange(n)
    return grid, CubicSpline(t, np.asarray(values, dtype=float), axis=0)(grid)


def speed(positions: np.ndarray, rate_hz: float) -> np.ndarray:
    """Speed of a point path by central differences.

    Parameters
    ----------
    positions : ndarray, shape (N, 3), metres
    rate_hz : float

    Returns
    -------
    ndarray, shape (N,), metres per second.
    """
    velocity = np.gradient(positions, 1.0 / rate_hz, axis=0)
    return np.linalg.norm(velocity, axis=-1)


def minimum_jerk(tau) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-jerk path parameter of a point-to-point movement and its rate (Flash & Hogan 1985).

    ``s = 10 tau^3 - 15 tau^4 + 6 tau^5`` goes from 0 to 1 with zero velocity and acceleration at
    both ends; a movement from ``x0`` to ``x1`` over ``T`` seconds is ``x0 + s (x1 - x0)`` with
    ``tau = t / T``, its speed ``|x1 - x0| / T * ds/dtau`` (peak 1.875 |x1 - x0| / T at tau = 0.5).

    Parameters
    ----------
    tau : array_like, shape (...)
        Normalised time (unitless), clipped to [0, 1].

    Returns
    -------
    s : ndarray, shape (...), the path parameter in [0, 1].
    ds_dtau : ndarray, shape (...), its derivative with respect to ``tau``.
    """
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    return (10 * tau**3 - 15 * tau**4 + 6 * tau**5, 30 * tau**2 - 60 * tau**3 + 30 * tau**4)


def dct_basis(n: int, k: int | None = None) -> np.ndarray:
    """The orthonormal DCT-II basis, the one definition of the library's frequency bases.

    Row ``f`` is ``sqrt(2 / n) * cos(pi * (2 t + 1) * f / (2 n))`` over the samples
    ``t = 0 .. n-1``, row 0 scaled by ``1 / sqrt(2)``: ``basis @ x`` gives the first ``k``
    coefficients of ``x`` along its first axis (n samples) and, with ``k = n``, ``basis.T``
    inverts it. Used by the siMLPe transform, the one-pass models' output basis and the
    landmark generator's residual.

    Parameters
    ----------
    n : samples; k : coefficients (rows), default ``n``.

    Returns
    -------
    ndarray (k, n) float64.
    """
    t = np.arange(n, dtype=np.float64)
    f = np.arange(n if k is None else k, dtype=np.float64)[:, None]
    basis = np.cos(np.pi * (2 * t[None, :] + 1) * f / (2 * n)) * np.sqrt(2.0 / n)
    basis[0] /= np.sqrt(2.0)
    return basis
