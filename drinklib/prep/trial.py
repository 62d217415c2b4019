"""One preprocessed trial: the accepted record (events detected, time-normalised) and the report
entry of a rejected one; shared by the mocap batch (:mod:`drinklib.prep.mocap_batch`) and the
batch preprocessing (:mod:`drinklib.prep.pipeline`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from drinklib.errors import DataError
from drinklib.prep.comb_events import detect_comb_events
from drinklib.prep.segmentation import detect_events, phase_durations_s, time_normalise

_DETECT = {"drink": detect_events, "comb": detect_comb_events}


@dataclass
class PreprocessedTrial:
    """One accepted trial, time-normalised (see :mod:`drinklib.conventions`)."""

    file: str
    participant: str
    hand: str
    trial: int
    mirrored: bool
    bottle_index: int
    synthetic: bool
    rate_hz: float
    joints: np.ndarray  # (150, 4, 3) m, body frame
    return_joints: np.ndarray  # (30, 4, 3) m, body frame
    events: np.ndarray  # (5,) int, source-rate sample indices (EVENT_NAMES order)
    phase_durations_s: np.ndarray  # (3,) reach, drink, return
    bottle: np.ndarray  # (3,) m body frame: hand node at event 1 (grasp; comb: head)
    mouth: np.ndarray  # (3,) m body frame: hand node at event 2 (mouth; comb: top)
    diagnostics: dict = field(default_factory=dict)
    task: str = "drink"  # TASKS


def normalise_trial(
    arm, path, *, participant, hand, trial, bottle_index, synthetic, diagnostics, task="drink"
) -> PreprocessedTrial:
    """Detect the ``task``'s five events on the reconstructed ``arm`` and time-normalise it into a
    :class:`PreprocessedTrial` (the other fields as given)."""
    events = _DETECT[task](arm.joints, arm.rate_hz, path=path)
    e = events.as_array()
    trial_150, return_30 = time_normalise(arm.joints, events)
    return PreprocessedTrial(
        file=str(path),
        participant=participant,
        hand=hand,
        trial=int(trial),
        mirrored=bool(arm.mirrored),
        bottle_index=int(bottle_index),
        synthetic=bool(synthetic),
        rate_hz=float(arm.rate_hz),
        joints=trial_150.astype(np.float32),
        return_joints=return_30.astype(np.float32),
        events=e.astype(np.int64),
        phase_durations_s=np.asarray(phase_durations_s(events, arm.rate_hz), dtype=np.float32),
        bottle=arm.joints[e[1], 3].astype(np.float32),
        mouth=arm.joints[e[2], 3].astype(np.float32),
        diagnostics=diagnostics,
        task=task,
    )


def rejection(path, exc: Exception) -> dict:
    """The report entry of a rejected trial: ``file`` and ``error`` (a DataError's text, which
    names the file and the place). Any other exception is an input no reader check names yet (or
    a bug): it is still caught per trial so the batch goes on, and flagged ``"unexpected": true``
    with its type so it is seen rather than lost."""
    if isinstance(exc, DataError):
        return {"file": str(path), "error": str(exc)}
    return {
        "file": str(path),
        "error": f"{path}: unexpected {type(exc).__name__}: {exc}",
        "unexpected": True,
    }
