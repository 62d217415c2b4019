"""Heuristic reach-to-grasp for a new bottle position (input for the model's rollout).

Stand-in until a protocol-based reach generator exists in :mod:`drinklib.synth.protocol`: the model
(:meth:`drinklib.learn.train.TrainedRun.generate`) needs an observed 30-frame reach, which does not
exist for a bottle position nobody demonstrated. This builds one, **synthetic**, from a
dataset:

* start pose: the dataset's mean frame-0 pose (all four nodes);
* goal pose: the dataset's mean grasp pose (frame ``N_REACH - 1``) with wrist and hand shifted
  by ``bottle - mean grasp hand position``, the elbow by half of that and the shoulder fixed;
* every node moves from start to goal along a minimum-jerk profile (Flash & Hogan 1985,
  ``s = 10 u^3 - 15 u^4 + 6 u^5``).
"""

from __future__ import annotations

import numpy as np

from drinklib.conventions import N_REACH, NODE_NAMES

_NODE_SHIFT = {"shoulder": 0.0, "elbow": 0.5, "wrist": 1.0, "hand": 1.0}


def minimum_jerk(n: int) -> np.ndarray:
    """(n,) minimum-jerk path parameter from 0 to 1 (Flash & Hogan 1985)."""
    u = np.linspace(0.0, 1.0, n)
    return 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5


def heuristic_reach(joints: np.ndarray, bottle: np.ndarray, n: int = N_REACH) -> np.ndarray:
    """SYNTHETIC minimum-jerk reach toward ``bottle`` (module docstring).

    Parameters
    ----------
    joints : (M, >= N_REACH, 4, 3) m, body frame, dataset trajectories (reach first).
    bottle : (3,) m, body frame, where the hand node should end (the grasp).
    n : frames of the reach.

    Returns
    -------
    (n, 4, 3) m, body frame.
    """
    joints = np.asarray(joints, dtype=float)
    if joints.ndim != 4 or joints.shape[1] < N_REACH or joints.shape[2:] != (len(NODE_NAMES), 3):
        raise ValueError(f"joints has shape {joints.shape}; expected (M, >= {N_REACH}, 4, 3)")
    start = joints[:, 0].mean(axis=0)
    grasp = joints[:, N_REACH - 1].mean(axis=0)
    delta = np.asarray(bottle, dtype=float) - grasp[NODE_NAMES.index("hand")]
    shift = np.array([_NODE_SHIFT[name] for name in NODE_NAMES])[:, None] * delta
    goal = grasp + shift
    s = minimum_jerk(n)[:, None, None]
    return start + s * (goal - start)
