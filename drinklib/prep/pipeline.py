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
from pathlib import Path

import numpy as np
from tqdm.std import tqdm

from drinklib import __version__
from drinklib.conventions import NODE_NAMES, TASK_EVENT_NAMES
from drinklib.errors import DataError
from drinklib.fileio import FileSet
from drinklib.io.c3d import read_marker_map
from drinklib.io.metamotion_session import find_imu_sessions, read_imu_session
from drinklib.io.ue_adl import TASK_LETTERS, find_trials, read_adl_info
from drinklib.prep.dataset import save_dataset
from drinklib.prep.mocap_batch import CENTRES as CENTRES
from drinklib.prep.mocap_batch import MOCAP_SUFFIX, MocapBatch, preprocess_mocap_trials
from drinklib.prep.trial import PreprocessedTrial, normalise_trial, rejection
from drinklib.reconstruct.anatomy import summarise_check
from drinklib.reconstruct.imu import imu_to_joints
from drinklib.reconstruct.virtual_imu import virtual_imu_errors

SOURCES = ("ue-adl", "c3d", "metamotion")
TASKS = tuple(TASK_EVENT_NAMES)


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
    if source in MOCAP_SUFFIX:
        suffix = MOCAP_SUFFIX[source]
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


def preprocess_imu_session(directory) -> PreprocessedTrial:
    """Read one MetaMotion trial directory and return it reconstructed and time-normalised."""
    recording = read_imu_session(directory)
    meta = recording.metadata
    arm = imu_to_joints(recording)
    return normalise_trial(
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
    marker_map = _marker_map(markers, source)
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
    report = _report(source, task, input_dir, out_npz, recordings, accepted, rejected)
    if batch is not None:
        report.update(_mocap_report(batch, centres))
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


def _marker_map(markers, source: str) -> dict[str, str] | None:
    """The ``c3d`` marker mapping read from ``markers`` (None without one); a mapping with another
    source is a DataError."""
    if markers is not None and source != "c3d":
        raise DataError(
            markers,
            f"a marker mapping with source {source!r}",
            expected="--markers with --source c3d (the UE-ADL CSVs carry drinklib's names)",
        )
    return read_marker_map(markers) if markers is not None else None


def _report(
    source: str, task: str, input_dir, out_npz: Path, recordings: list, accepted: list, rejected
) -> dict:
    """The report's common part: what was read, accepted and rejected, and the reconstruction
    diagnostics."""
    return {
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


def _mocap_report(batch: MocapBatch, centres: str) -> dict:
    """The mocap sources' part of the report: the centres, the anatomical check and its summary,
    the static trials that could not be used and the pooled fits."""
    return {
        "centres": centres,
        "anatomical_check": batch.anatomical_check,
        "anatomical_summary": summarise_check(batch.anatomical_check),
        "anatomical_errors": batch.anatomical_errors,
        "pooled_fit": batch.pooled_fit,
    }


def _preprocess_recordings(
    source: str, input_dir, recordings: list, *, task: str, centres: str, marker_map, progress: bool
) -> tuple[list, list, MocapBatch | None]:
    """``(accepted, rejected, mocap batch or None)`` of the ``recordings`` of one ``source``
    (mocap sources read the folder's ``ADLinfo.xlsx`` for the segment-length check)."""
    if source in MOCAP_SUFFIX:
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
        elif (
            isinstance(value, (int, float, np.floating, np.integer))
            and not isinstance(value, bool)
            and np.isfinite(value)
        ):
            flat[name] = float(value)
    return flat


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value)}")
