"""The marker-trial batch: read, reconstruct with joint centres pooled per arm, check against the
static trial and time-normalise (:func:`preprocess_mocap_trials`, used by
:mod:`drinklib.prep.pipeline` for the ``ue-adl`` and ``c3d`` sources)."""

from __future__ import annotations

from dataclasses import dataclass, field

from tqdm.std import tqdm

from drinklib.io.c3d import read_c3d, read_c3d_static
from drinklib.io.ue_adl import find_static_trial, read_static_trial, read_vicon_csv
from drinklib.prep.trial import normalise_trial, rejection
from drinklib.reconstruct.anatomy import (
    anatomical_check,
    anatomical_landmarks,
    with_anatomical_centres,
)
from drinklib.reconstruct.mocap import fit_pooled, mocap_to_joints

CENTRES = ("functional", "anatomical")
"""Elbow and wrist centres: functional (SARA / SCoRE from the task trials) or anatomical
(epicondyle / styloid midpoints of the static trial,
:func:`drinklib.reconstruct.anatomy.with_anatomical_centres`)."""
MOCAP_SUFFIX = {"ue-adl": ".csv", "c3d": ".c3d"}
"""File suffix of each marker source."""


@dataclass
class MocapBatch:
    """What :func:`preprocess_mocap_trials` made of a set of marker trials.

    Attributes
    ----------
    accepted : list of PreprocessedTrial
        In the order of the input paths.
    rejected : list of dict
        ``file`` and ``error`` (the DataError text) per trial that could not be used.
    anatomical_check : list of dict
        :func:`drinklib.reconstruct.anatomy.anatomical_check` rows of every arm with a usable
        static trial (``participant``, ``arm``, ``joint``, ``distance_mm``, ...).
    anatomical_errors : list of dict
        ``file`` and ``error`` per static trial that could not be used for the check.
    pooled_fit : list of dict
        Per arm: ``participant``, ``arm``, ``trials`` read, ``pooled`` (fitted together),
        ``left_out`` (rejected with the reason) and ``fit`` (``"pooled"``, or ``"per trial"``
        where no pooled fit could be trusted: the fit failed, or two trials disagree).
    """

    accepted: list
    rejected: list
    anatomical_check: list
    anatomical_errors: list
    pooled_fit: list = field(default_factory=list)


def preprocess_mocap_trials(
    paths,
    participant_info: dict | None = None,
    *,
    source: str = "ue-adl",
    task: str = "drink",
    centres: str = "functional",
    marker_map: dict[str, str] | None = None,
    progress: bool = False,
) -> MocapBatch:
    """Read, reconstruct, check against anatomy and time-normalise marker trials.

    Joint centres are fitted once per participant and acting hand over that arm's trials
    (:func:`drinklib.reconstruct.mocap.fit_pooled`: more range of motion, one consistent set of
    centres); a trial that disagrees with the arm's other trials (cluster shapes or spacing:
    coordinates in another unit, swapped labels) or cannot be reconstructed is left out of the
    pool and rejected with the reason, so it neither stops nor moves the good ones; if the pooled
    fit fails, each trial of the group is fitted on its own. Where the participant's static trial
    (``<participant>_static.csv`` / ``.c3d`` beside the trials) is present, the pooled elbow and
    wrist centres are compared with its epicondyle and styloid midpoints
    (:mod:`drinklib.reconstruct.anatomy`).

    Parameters
    ----------
    paths : sequence of path
        Trial files of one ``source`` and ``task``.
    participant_info : dict, optional
        :func:`drinklib.io.ue_adl.read_adl_info` (adds the segment-length check).
    source : {"ue-adl", "c3d"}
    task : {"drink", "comb"}
    centres : {"functional", "anatomical"}
        ``anatomical``: elbow and wrist centres from the static trial; an arm without a usable
        static trial is then rejected (every trial, with the reason).
    marker_map : dict, optional
        ``c3d``: drinklib marker name -> the file's label (:func:`drinklib.io.c3d.read_marker_map`).
    progress : bool

    Returns
    -------
    MocapBatch
    """
    if centres not in CENTRES:
        raise ValueError(f"unknown centres {centres!r}; expected one of {CENTRES}")
    participant_info = participant_info or {}
    read, read_static = _mocap_readers(source, marker_map)
    groups, rejected = _read_grouped(paths, read, source, progress)
    batch = MocapBatch([], rejected, [], [], [])
    for (participant, hand), group in tqdm(
        groups.items(), desc="reconstruct", unit="arm", disable=not progress
    ):
        pooled = fit_pooled(group)
        batch.rejected.extend(rejection(m.path, exc) for m, exc in pooled.excluded)
        batch.pooled_fit.append(_pooled_fit_row(participant, hand, group, pooled))
        if not pooled.used:
            continue
        model, unusable = _check_against_static(
            pooled,
            participant,
            hand,
            source,
            read_static,
            centres,
            batch.anatomical_check,
            batch.anatomical_errors,
        )
        if centres == "anatomical" and (model is None or "centres" not in model.quality):
            batch.rejected.extend(
                {
                    "file": str(m.path),
                    "error": f"{m.path}: anatomical centres need the static trial: "
                    f"{unusable or 'the pooled joint-centre fit failed'}",
                }
                for m in pooled.used
            )
            continue
        _reconstruct_arm(batch, pooled.used, model, participant_info, task)
    order = {str(p): i for i, p in enumerate(paths)}
    batch.accepted.sort(key=lambda t: order[t.file])
    batch.rejected.sort(key=lambda r: order.get(r["file"], len(order)))
    return batch


def _read_grouped(paths, read, source: str, progress: bool) -> tuple[dict, list]:
    """``(trials by (participant, hand), rejected)``: every path read, a bad file rejected with
    the reason so the batch goes on."""
    rejected, groups = [], {}
    for path in tqdm(paths, desc=f"read {source}", unit="trial", disable=not progress):
        try:
            mocap = read(path)
        except Exception as exc:  # per trial: one bad file must not stop the batch
            rejected.append(rejection(path, exc))
            continue
        groups.setdefault((mocap.participant, mocap.hand), []).append(mocap)
    return groups, rejected


def _pooled_fit_row(participant: str, hand: str, group: list, pooled) -> dict:
    """The report row of one arm's pooled joint-centre fit (:attr:`MocapBatch.pooled_fit`)."""
    return {
        "participant": participant,
        "arm": hand,
        "trials": len(group),
        "pooled": len(pooled.used),
        "left_out": len(pooled.excluded),
        "fit": "pooled" if pooled.model else "per trial",
    }


def _reconstruct_arm(batch: MocapBatch, trials: list, model, participant_info: dict, task: str):
    """Reconstruct and time-normalise each of one arm's ``trials`` with the arm's joint-centre
    ``model``; appended to ``batch.accepted``, or to ``batch.rejected`` with the reason."""
    for mocap in trials:
        try:
            arm = mocap_to_joints(mocap, participant_info.get(mocap.participant), model=model)
            batch.accepted.append(
                normalise_trial(
                    arm,
                    mocap.path,
                    participant=mocap.participant,
                    hand=mocap.hand,
                    trial=mocap.trial,
                    bottle_index=-1,
                    synthetic=False,
                    diagnostics=dict(arm.info),
                    task=task,
                )
            )
        except Exception as exc:  # per trial: one bad file must not stop the batch
            batch.rejected.append(rejection(mocap.path, exc))


def _mocap_readers(source: str, marker_map: dict[str, str] | None):
    """``(read trial, read static trial)`` functions of path for a mocap ``source``."""
    if source != "c3d":
        return read_vicon_csv, read_static_trial

    def read(path):
        return read_c3d(path, marker_map=marker_map)

    def read_static(path):
        return read_c3d_static(path, marker_map=marker_map)

    return read, read_static


def _check_against_static(
    pooled,
    participant: str,
    hand: str,
    source: str,
    read_static,
    centres: str,
    check: list,
    check_errors: list,
):
    """The arm's joint-centre model after the static-trial check: ``(model, unusable)``.

    Appends the anatomical check rows to ``check`` (or the static trial's error to
    ``check_errors``); with ``centres="anatomical"`` the model's elbow and wrist centres are the
    static trial's. ``unusable`` says why the static trial could not be used (None when it was).
    """
    model = pooled.model
    static_path = find_static_trial(pooled.used[0].path.parent, participant, MOCAP_SUFFIX[source])
    if static_path is None:
        return (
            model,
            f"{pooled.used[0].path.parent}: no static trial "
            f"{participant}_static{MOCAP_SUFFIX[source]}",
        )
    if model is None:
        return model, "the pooled joint-centre fit failed"
    try:
        landmarks = anatomical_landmarks(read_static(static_path), model)
        check += anatomical_check(model, landmarks)
        if centres == "anatomical":
            model = with_anatomical_centres(model, landmarks)
        return model, None
    except Exception as exc:  # a bad static trial is reported, the arm goes on
        problem = rejection(static_path, exc)["error"]
        check_errors.append({"file": str(static_path), "arm": hand, "error": problem})
        return model, problem
