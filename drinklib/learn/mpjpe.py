"""MPJPE, the one numpy definition of the project's position error.

In its own module (numpy only) so that the one-motion generation paths (personalisation, the
population predictor) can score candidates without importing :mod:`drinklib.learn.evaluate`,
which loads the plotting stack; :mod:`drinklib.learn.evaluate` re-exports both functions.
"""

from __future__ import annotations

import numpy as np


def errors_mm(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """Per-trial, per-frame, per-joint Euclidean error.

    Parameters
    ----------
    pred, true : ndarray (..., T, V, 3), metres, broadcast against each other.

    Returns
    -------
    ndarray (..., T, V), millimetres.
    """
    return 1000.0 * np.linalg.norm(np.asarray(pred, float) - np.asarray(true, float), axis=-1)


def mpjpe_mm(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """MPJPE per motion: :func:`errors_mm` averaged over the frames and joints.

    Parameters
    ----------
    pred, true : ndarray (..., T, V, 3), metres, broadcast against each other.

    Returns
    -------
    ndarray (...), millimetres.
    """
    return errors_mm(pred, true).mean(axis=(-2, -1))


def pooled_mpjpe_mm(pred: np.ndarray, true: np.ndarray) -> float:
    """One number for a set of motions: :func:`errors_mm` averaged over every trial, frame and
    joint (mm); ``pred``, ``true`` (..., T, V, 3) m."""
    return float(errors_mm(pred, true).mean())
