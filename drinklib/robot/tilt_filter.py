"""Zero-phase Butterworth low-pass of a short 1-D signal without ``scipy.signal``.

:func:`drinklib.robot.retarget.tilt_angles` low-passes the bottle tilt (150 frames) with
:func:`drinklib.signals.lowpass`; importing ``scipy.signal`` for it was about a second of every
``drinklib retarget`` start-up. :func:`lowpass_1d` computes the same filter: the digital
Butterworth design of ``scipy.signal.butter`` (analog prototype poles, pre-warped cut-off,
bilinear transform) as one transfer function, run forward and backward with the odd extension and
steady-state initial conditions of ``sosfiltfilt`` (same pad length as
:func:`drinklib.signals.lowpass`). Cascade and direct form differ only in rounding;
``tests/test_robot_retarget.py`` compares both.
"""

from __future__ import annotations

import numpy as np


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
    """:func:`drinklib.signals.lowpass` of a 1-D signal ``x`` (N,), N >= 2."""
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
