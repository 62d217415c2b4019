"""The SYNTHETIC toy trials behind :func:`drinklib.prep.dataset.toy_dataset`: smooth arm-like
drinking curves for tests and smoke runs. Not human data and not the paper's protocol (that is
:mod:`drinklib.synth.protocol`)."""

from __future__ import annotations

import numpy as np

from drinklib.conventions import N_DRINK, N_REACH, N_RETURN, N_SAMPLES
from drinklib.signals import minimum_jerk


def toy_trials(rng: np.random.Generator, n_participants: int, trials_per_participant: int):
    """The toy trials' joints and labels, drawn from ``rng`` participant by participant.

    Each trial is a shoulder at the origin, a hand that reaches to a random bottle on a desk,
    lifts to a participant-specific mouth point and returns to the bottle (:func:`_toy_hand`),
    with the elbow and wrist on a bent chain of the participant's arm length (:func:`_toy_arm`).

    Returns
    -------
    joints : list of ndarray, shape (N_SAMPLES + N_RETURN, 4, 3), m
    participants : list of str
        ``TOY001``, ...
    trials : list of int
        1-based within the participant.
    bottles, mouths : list of ndarray, shape (3,), m
    """
    n_frames = N_SAMPLES + N_RETURN
    min_jerk, _ = minimum_jerk(np.arange(n_frames) / (N_REACH - 1))
    u = np.clip((np.arange(n_frames) - (N_REACH - 1)) / N_DRINK, 0.0, 1.0)
    joints, parts, trials = [], [], []
    bottles, mouths = [], []
    for p in range(n_participants):
        arm = rng.uniform(0.55, 0.7)
        mouth = np.array([0.15, -0.18, 0.25]) + rng.normal(0.0, 0.02, 3)
        start = np.array([0.15, -0.05, -0.45])
        for k in range(trials_per_participant):
            bottle = np.array([0.45, -0.15, -0.3]) + rng.uniform(-0.1, 0.1, 3) * [1, 1, 0.2]
            hand = _toy_hand(start, bottle, mouth, min_jerk, u)
            hand += rng.normal(0.0, 0.001, 3)
            joints.append(_toy_arm(hand, arm))
            parts.append(f"TOY{p + 1:03d}")
            trials.append(k + 1)
            bottles.append(bottle)
            mouths.append(mouth)
    return joints, parts, trials, bottles, mouths


def _toy_hand(start, bottle, mouth, min_jerk: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The hand path (T, 3): a minimum-jerk reach ``start -> bottle``, then a lift to the mouth
    and back (``sin^2`` of the drink phase ``u``) with a sideways bulge."""
    lift = np.sin(np.pi * u) ** 2
    bulge = np.array([0.0, -0.06, 0.04]) * np.sin(2 * np.pi * u)[:, None]
    return start + (bottle - start) * min_jerk[:, None] + (mouth - bottle) * lift[:, None] + bulge


def _toy_arm(hand: np.ndarray, arm: float) -> np.ndarray:
    """Shoulder (origin), elbow, wrist and hand (T, 4, 3): the elbow dropped below and outside the
    shoulder -> hand midpoint as far as the arm length ``arm`` allows, the wrist 8 cm back from
    the hand towards the elbow."""
    shoulder = np.zeros_like(hand)
    mid = hand / 2
    out = np.cross(hand, [0.0, 0.0, 1.0])
    out /= np.linalg.norm(out, axis=1, keepdims=True) + 1e-9
    half = np.linalg.norm(hand, axis=1, keepdims=True) / 2
    drop = np.sqrt(np.clip((arm * 0.45) ** 2 - half**2, 1e-4, None))
    elbow = mid - out * drop * 0.5 + np.array([0, 0, -1.0]) * drop * 0.85
    wrist = hand - (hand - elbow) / np.linalg.norm(hand - elbow, axis=1, keepdims=True) * 0.08
    return np.stack([shoulder, elbow, wrist, hand], axis=1)
