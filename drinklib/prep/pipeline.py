"""Batch preprocessing: a directory of recordings -> the dataset NPZ + a JSON report.

Steps per trial (``source="ue-adl"``: Vicon CSV; ``source="c3d"``: C3D files with the UE-ADL
marker set, or another set mapped onto it; ``source="metamotion"``: one directory of three
MetaMotion CSVs + ``session.json`` per trial):

1. read the recording (:mod:`drinklib.io.ue_adl`, :mod:`drinklib.io.c3d` /
   :mod:`drinklib.io.metamotion_session`);
2. reconstruct shoulder, elbow, wrist and hand centres in the body frame
   (:mod:`drinklib.reconstruct.mocap` / :mod:`drinklib.reconstruct.imu`), left arms mirrored;
   mocap sources check the elbow and wrist centres against the participant's static trial
   where one is present (:mod:`drinklib.reconstruct.anatomy`);
3. detect the five events -- ``task="drink"``: onset, grasp, mouth, release, offset
   (:mod:`drinklib.prep.segmentation`); ``task="comb"``: onset, head, top, neck, offset
   (:mod:`drinklib.prep.comb_events`) -- and time-normalise to 150 (+30) samples.

A trial whose file is bad is rejected with the reason (a :class:`~drinklib.errors.DataError`
naming the file and the place) and the run goes on; the NPZ holds only accepted trials and is
written atomically, and only when at least one trial was accepted.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from drinklib import __version__
from drinklib.conventions import NODE_NAMES, TASK_EVENT_NAMES
from drinklib.errors import DataError
from drinklib.fileio import FileSet
from drinklib.io.c3d import read_c3d, read_c3d_static, read_marker_map
from drinklib.io.metamotion_session import find_imu_sessions, read_imu_session
from drinklib.io.ue_adl import (
    TASK_LETTERS,
    find_static_trial,
    find_trials,
    read_adl_info,
    read_static_trial,
    read_vicon_csv,
)
from drinklib.prep.comb_events import detect_comb_events
from drinklib.prep.dataset import save_dataset
from drinklib.prep.segmentation import detect_events, phase_durations_s, time_normalise
from drinklib.reconstruct.anatomy import (
    anatomical_check,
    anatomical_landmarks,
    summarise_check,
    with_anatomical_centres,
)
from drinklib.reconstruct.imu import imu_to_joints
from drinklib.reconstruct.mocap import fit_pooled, mocap_to_joints
from drinklib.reconstruct.virtual_imu import virtual_imu_errors

SOURCES = ("ue-adl", "c3d", "metamotion")
TASKS = tuple(TASK_EVENT_NAMES)
CENTRES = ("functional", "anatomical")
"""Elbow and wrist centres: functional (SARA / SCoRE from the task trials) or anatomical
(epicondyle / styloid midpoints of the static trial, :func:`drinklib.reconstruct.anatomy.with_anatomical_centres`)."""

_MOCAP_SUFFIX = {"ue-adl": ".csv", "c3d": ".c3d"}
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


def find_recordings(source: str, input_dir, task: str = "drink") -> list[Path]:
    """Every trial recording of ``task`` under ``input_dir`` for ``source``, sorted.

    Returns files (``ue-adl``, ``c3d``: named ``ADLxxx{D,C}{R,L}n``) or trial directories
    (``metamotion``, drinking only). Raises DataError for a missing or empty directory.
    """
    input_dir = Path(input_dir)
    if source not in SOURCES:
        raise ValueError(f"unknown source {source!r}; expected one of {SOURCES}")
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; expected one of {TASKS}")
    if not input_dir.is_dir():
        raise DataError(
            input_dir, "input directory does not exist", expected="a directory of recordings"
        )
    if source in _MOCAP_SUFFIX:
        suffix = _MOCAP_SUFFIX[source]
        found = find_trials(input_dir, task, suffix)
        expected = f"{task} trials named ADLxxx{TASK_LETTERS[task]}{{R,L}}n{suffix}"
    else:
        if task != "drink":
            raise DataError(
                input_dir,
                f"task {task!r} with source 'metamotion'",
                expected="task 'drink' (the MetaMotion sessions record drinking)",
            )
        found = find_imu_sessions(input_dir)
        expected = "trial directories holding three MetaMotion CSVs and a session.json"
    if not found:
        raise DataError(input_dir, "no recordings found", expected=expected)
    return found


def _normalise(
    arm, path, *, participant, hand, trial, bottle_index, synthetic, diagnostics, task="drink"
):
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
    fit fails, each trial of the group is fitted on its own.  Where the participant's static trial (``<participant>_static.csv`` /
    ``.c3d`` beside the trials) is present, the pooled elbow and wrist centres are compared with
    its epicondyle and styloid midpoints (:mod:`drinklib.reconstruct.anatomy`).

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
    rejected, groups = [], {}
    for path in tqdm(paths, desc=f"read {source}", unit="trial", disable=not progress):
        try:
            mocap = read(path)
        except Exception as exc:  # per trial: one bad file must not stop the batch
            rejected.append(rejection(path, exc))
            continue
        groups.setdefault((mocap.participant, mocap.hand), []).append(mocap)

    accepted, check, check_errors, pooled_fit = [], [], [], []
    for (participant, hand), group in tqdm(
        groups.items(), desc="reconstruct", unit="arm", disable=not progress
    ):
        pooled = fit_pooled(group)
        rejected += [rejection(m.path, exc) for m, exc in pooled.excluded]
        pooled_fit.append(
            {
                "participant": participant,
                "arm": hand,
                "trials": len(group),
                "pooled": len(pooled.used),
                "left_out": len(pooled.excluded),
                "fit": "pooled" if pooled.model else "per trial",
            }
        )
        if not pooled.used:
            continue
        model, unusable = _check_against_static(
            pooled, participant, hand, source, read_static, centres, check, check_errors
        )
        if centres == "anatomical" and (model is None or "centres" not in model.quality):
            rejected += [
                {
                    "file": str(m.path),
                    "error": f"{m.path}: anatomical centres need the static trial: "
                    f"{unusable or 'the pooled joint-centre fit failed'}",
                }
                for m in pooled.used
            ]
            continue
        for mocap in pooled.used:
            try:
                arm = mocap_to_joints(mocap, participant_info.get(mocap.participant), model=model)
                accepted.append(
                    _normalise(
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
                rejected.append(rejection(mocap.path, exc))
    order = {str(p): i for i, p in enumerate(paths)}
    accepted.sort(key=lambda t: order[t.file])
    rejected.sort(key=lambda r: order.get(r["file"], len(order)))
    return MocapBatch(accepted, rejected, check, check_errors, pooled_fit)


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
    static_path = find_static_trial(pooled.used[0].path.parent, participant, _MOCAP_SUFFIX[source])
    if static_path is None:
        return (
            model,
            f"{pooled.used[0].path.parent}: no static trial {participant}_static{_MOCAP_SUFFIX[source]}",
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


def preprocess_imu_session(directory) -> PreprocessedTrial:
    """Read one MetaMotion trial directory and return it reconstructed and time-normalised."""
    recording = read_imu_session(directory)
    meta = recording.metadata
    arm = imu_to_joints(recording)
    return _normalise(
        arm,
        directory,
        participant=meta.participant,
        hand=meta.hand,
        trial=meta.trial,
        bottle_index=meta.bottle_index,
        synthetic=meta.synthetic,
        diagnostics=dict(arm.info),
    )


def preprocess_directory(
    source: str,
    input_dir,
    out_npz,
    report_json=None,
    *,
    progress: bool = True,
    virtual_imu: bool = False,
    seed: int = 0,
    task: str = "drink",
    centres: str = "functional",
    markers=None,
):
    """Preprocess every recording under ``input_dir``; write the dataset NPZ and a JSON report.

    Parameters
    ----------
    source : {"ue-adl", "c3d", "metamotion"}
    input_dir : path
        UE-ADL database root (``ADLxxx/ADLxxxD{R,L}n.csv`` + ``ADLinfo.xlsx``, static trials
        ``ADLxxx_static.csv``), the same tree in C3D (``.c3d``), or a directory tree of
        MetaMotion trial directories.
    out_npz : path
        Dataset file (contract in ``docs/architecture.md``), written atomically.
    report_json : path, optional
        Defaults to ``out_npz`` with suffix ``.report.json``.
    virtual_imu : bool
        ``ue-adl`` only: also strap simulated MetaMotion sensors onto every accepted real trial,
        run the IMU path on them and report its per-joint error against the mocap joints
        (:func:`drinklib.reconstruct.virtual_imu.virtual_imu_errors`, seeded by ``seed``).
    task : {"drink", "comb"}
        Which trials (``ADLxxxD...`` / ``ADLxxxC...``) and which event definitions; written to
        the NPZ's ``task`` key.
    centres : {"functional", "anatomical"}
        Mocap sources: elbow and wrist centres (:func:`preprocess_mocap_trials`).
    markers : path, optional
        ``c3d``: marker-mapping JSON (:func:`drinklib.io.c3d.read_marker_map`).

    Returns
    -------
    report : dict
        Files read, accepted and rejected (with the error text), reconstruction diagnostics,
        for mocap sources ``anatomical_check`` (one row per participant, arm and joint:
        ``participant``, ``arm``, ``joint``, ``distance_mm``, ...), its ``anatomical_summary``
        (medians per joint against the targets), ``anatomical_errors`` and ``pooled_fit`` (per
        arm: trials pooled, left out, and whether the fit was pooled), and timing.
        Raises DataError when no trial at all could be used (the NPZ is then not written).
    """
    out_npz = Path(out_npz)
    report_json = Path(report_json) if report_json else out_npz.with_suffix(".report.json")
    start = time.perf_counter()
    if markers is not None and source != "c3d":
        raise DataError(
            markers,
            f"a marker mapping with source {source!r}",
            expected="--markers with --source c3d (the UE-ADL CSVs carry drinklib's names)",
        )
    marker_map = read_marker_map(markers) if markers is not None else None
    recordings = find_recordings(source, input_dir, task)
    accepted, rejected, batch = _preprocess_recordings(
        source,
        input_dir,
        recordings,
        task=task,
        centres=centres,
        marker_map=marker_map,
        progress=progress,
    )
    report = {
        "drinklib_version": __version__,
        "source": source,
        "task": task,
        "input": str(input_dir),
        "output": str(out_npz),
        "n_found": len(recordings),
        "n_accepted": len(accepted),
        "n_rejected": len(rejected),
        "accepted": [trial.file for trial in accepted],
        "rejected": rejected,
        "reconstruction": summarise_diagnostics(accepted),
    }
    if batch is not None:
        report.update(
            centres=centres,
            anatomical_check=batch.anatomical_check,
            anatomical_summary=summarise_check(batch.anatomical_check),
            anatomical_errors=batch.anatomical_errors,
            pooled_fit=batch.pooled_fit,
        )
    if virtual_imu and source == "ue-adl" and accepted:
        errors = virtual_imu_errors(
            [t.file for t in accepted], np.random.default_rng(seed), progress=progress
        )
        errors.pop("per_trial")
        report["virtual_imu"] = {"seed": seed, **errors}
    report["seconds"] = round(time.perf_counter() - start, 3)
    _write_outputs(out_npz, report_json, report, accepted, source, task)
    if not accepted:
        raise DataError(
            input_dir,
            f"none of the {len(recordings)} recordings could be used (see {report_json})",
            expected="at least one valid trial",
        )
    return report


def _preprocess_recordings(
    source: str, input_dir, recordings: list, *, task: str, centres: str, marker_map, progress: bool
) -> tuple[list, list, MocapBatch | None]:
    """``(accepted, rejected, mocap batch or None)`` of the ``recordings`` of one ``source``
    (mocap sources read the folder's ``ADLinfo.xlsx`` for the segment-length check)."""
    if source in _MOCAP_SUFFIX:
        info_path = Path(input_dir) / "ADLinfo.xlsx"
        participant_info = read_adl_info(info_path) if info_path.exists() else {}
        batch = preprocess_mocap_trials(
            recordings,
            participant_info,
            source=source,
            task=task,
            centres=centres,
            marker_map=marker_map,
            progress=progress,
        )
        return batch.accepted, batch.rejected, batch
    accepted, rejected = [], []
    for path in tqdm(recordings, desc="preprocess metamotion", unit="trial", disable=not progress):
        try:
            accepted.append(preprocess_imu_session(path))
        except Exception as exc:  # per trial: one bad directory must not stop the batch
            rejected.append(rejection(path, exc))
    return accepted, rejected, None


def _write_outputs(
    out_npz: Path, report_json: Path, report: dict, accepted: list, source: str, task: str
) -> None:
    """The NPZ (when a trial was accepted; else any old one removed) and its report, as one set:
    an NPZ beside another run's report (or none) misleads."""
    with FileSet() as outputs:
        if accepted:
            save_preprocessed(
                outputs.stage_directory(out_npz.parent) / out_npz.name, accepted, source, task
            )
        else:
            outputs.remove(out_npz)
        outputs.write(report_json, json.dumps(report, indent=2, default=_json_default) + "\n")


def save_preprocessed(
    out_npz, trials: list[PreprocessedTrial], source: str, task: str = "drink"
) -> None:
    """Stack accepted trials of one ``task`` into the dataset contract and save them atomically."""
    joints = np.stack([t.joints for t in trials])
    save_dataset(
        out_npz,
        joints=joints,
        return_joints=np.stack([t.return_joints for t in trials]),
        node_names=np.array(NODE_NAMES),
        participant=np.array([t.participant for t in trials]),
        hand=np.array([t.hand for t in trials]),
        trial=np.array([t.trial for t in trials], dtype=np.int64),
        bottle_index=np.array([t.bottle_index for t in trials], dtype=np.int64),
        mirrored=np.array([t.mirrored for t in trials]),
        bottle=np.stack([t.bottle for t in trials]),
        mouth=np.stack([t.mouth for t in trials]),
        event_names=np.array(TASK_EVENT_NAMES[task]),
        events=np.stack([t.events for t in trials]),
        phase_durations_s=np.stack([t.phase_durations_s for t in trials]),
        rate_hz=np.array([t.rate_hz for t in trials], dtype=np.float32),
        file=np.array([t.file for t in trials]),
        source=np.array(source),
        synthetic=np.array([t.synthetic for t in trials]),
        task=np.array([t.task for t in trials]),
    )


def summarise_diagnostics(trials: list[PreprocessedTrial]) -> dict:
    """Median / 5th / 95th percentile of every numeric per-trial diagnostic."""
    values: dict[str, list[float]] = {}
    for trial in trials:
        for key, value in _flatten(trial.diagnostics).items():
            values.setdefault(key, []).append(value)
    return {
        key: {
            "median": float(np.median(v)),
            "p5": float(np.percentile(v, 5)),
            "p95": float(np.percentile(v, 95)),
            "n": len(v),
        }
        for key, v in sorted(values.items())
    }


def _flatten(d: dict, prefix: str = "") -> dict[str, float]:
    flat = {}
    for key, value in d.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, name + "."))
        elif isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(
            value, bool
        ):
            if np.isfinite(value):
                flat[name] = float(value)
    return flat


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value)}")
