"""Batch preprocessing: a directory of recordings -> the dataset NPZ + a JSON report.

Steps per trial (``source="ue-adl"``: Vicon CSV; ``source="metamotion"``: one directory of three
MetaMotion CSVs + ``session.json`` per trial):

1. read the recording (:mod:`drinklib.io.ue_adl` / :mod:`drinklib.io.metamotion`);
2. reconstruct shoulder, elbow, wrist and hand centres in the body frame
   (:mod:`drinklib.reconstruct.mocap` / :mod:`drinklib.reconstruct.imu`), left arms mirrored;
3. detect onset, grasp, mouth, release and offset and time-normalise to 150 (+30) samples
   (:mod:`drinklib.prep.segmentation`).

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
from drinklib.conventions import EVENT_NAMES, NODE_NAMES
from drinklib.errors import DataError
from drinklib.fileio import atomic_write_text

SOURCES = ("ue-adl", "metamotion")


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
    joints: np.ndarray          # (150, 4, 3) m, body frame
    return_joints: np.ndarray   # (30, 4, 3) m, body frame
    events: np.ndarray          # (5,) int, source-rate sample indices (EVENT_NAMES order)
    phase_durations_s: np.ndarray  # (3,) reach, drink, return
    bottle: np.ndarray          # (3,) m body frame: hand node at the grasp event
    mouth: np.ndarray           # (3,) m body frame: hand node at the mouth event
    diagnostics: dict = field(default_factory=dict)


def find_recordings(source: str, input_dir) -> list[Path]:
    """Every trial recording under ``input_dir`` for ``source``, sorted.

    Returns files (``ue-adl``) or trial directories (``metamotion``). Raises DataError for a
    missing or empty directory.
    """
    input_dir = Path(input_dir)
    if source not in SOURCES:
        raise ValueError(f"unknown source {source!r}; expected one of {SOURCES}")
    if not input_dir.is_dir():
        raise DataError(input_dir, "input directory does not exist", expected="a directory of recordings")
    if source == "ue-adl":
        from drinklib.io.ue_adl import find_drinking_trials
        found = find_drinking_trials(input_dir)
        expected = "UE-ADL drinking trials named ADLxxxD{R,L}n.csv"
    else:
        from drinklib.io.metamotion import find_imu_sessions
        found = find_imu_sessions(input_dir)
        expected = "trial directories holding three MetaMotion CSVs and a session.json"
    if not found:
        raise DataError(input_dir, "no recordings found", expected=expected)
    return found


def _normalise(arm, path, *, participant, hand, trial, bottle_index, synthetic, diagnostics):
    from drinklib.prep.segmentation import detect_events, phase_durations_s, time_normalise

    events = detect_events(arm.joints, arm.rate_hz, path=path)
    trial_150, return_30 = time_normalise(arm.joints, events)
    return PreprocessedTrial(
        file=str(path), participant=participant, hand=hand, trial=int(trial),
        mirrored=bool(arm.mirrored), bottle_index=int(bottle_index), synthetic=bool(synthetic),
        rate_hz=float(arm.rate_hz), joints=trial_150.astype(np.float32),
        return_joints=return_30.astype(np.float32),
        events=np.array([getattr(events, name) for name in EVENT_NAMES], dtype=np.int64),
        phase_durations_s=np.asarray(phase_durations_s(events, arm.rate_hz), dtype=np.float32),
        bottle=arm.joints[events.grasp, 3].astype(np.float32),
        mouth=arm.joints[events.mouth, 3].astype(np.float32),
        diagnostics=diagnostics)


def preprocess_ue_adl_trials(paths, participant_info: dict | None = None, *, progress: bool = False
                             ) -> tuple[list[PreprocessedTrial], list[dict]]:
    """Read, reconstruct and time-normalise UE-ADL Vicon trials.

    Joint centres are fitted once per participant and acting hand over all of that arm's trials
    (:func:`drinklib.reconstruct.mocap.fit_joint_centres`: more range of motion, one consistent set
    of centres); if that pooled fit fails, each trial of the group is fitted on its own, so a bad
    trial is reported alone.

    Returns
    -------
    accepted : list of PreprocessedTrial, in the order of ``paths``
    rejected : list of dict with ``file`` and ``error`` (the DataError text)
    """
    from drinklib.io.ue_adl import read_vicon_csv
    from drinklib.reconstruct.mocap import fit_joint_centres, mocap_to_joints

    participant_info = participant_info or {}
    rejected, groups = [], {}
    for path in tqdm(paths, desc="read ue-adl", unit="trial", disable=not progress):
        try:
            mocap = read_vicon_csv(path)
        except DataError as exc:
            rejected.append({"file": str(path), "error": str(exc)})
            continue
        groups.setdefault((mocap.participant, mocap.hand), []).append(mocap)

    accepted = []
    for group in tqdm(groups.values(), desc="reconstruct", unit="arm", disable=not progress):
        try:
            model = fit_joint_centres(group)
        except DataError:
            model = None
        for mocap in group:
            try:
                arm = mocap_to_joints(mocap, participant_info.get(mocap.participant), model=model)
                accepted.append(_normalise(
                    arm, mocap.path, participant=mocap.participant, hand=mocap.hand,
                    trial=mocap.trial, bottle_index=-1, synthetic=False,
                    diagnostics=dict(arm.info)))
            except DataError as exc:
                rejected.append({"file": str(mocap.path), "error": str(exc)})
    order = {str(p): i for i, p in enumerate(paths)}
    accepted.sort(key=lambda t: order[t.file])
    return accepted, rejected


def preprocess_imu_session(directory) -> PreprocessedTrial:
    """Read one MetaMotion trial directory and return it reconstructed and time-normalised."""
    from drinklib.io.metamotion import read_imu_session
    from drinklib.reconstruct.imu import imu_to_joints

    recording = read_imu_session(directory)
    meta = recording.metadata
    arm = imu_to_joints(recording)
    return _normalise(arm, directory, participant=meta.participant, hand=meta.hand, trial=meta.trial,
                      bottle_index=meta.bottle_index, synthetic=meta.synthetic,
                      diagnostics=dict(arm.info))


def preprocess_directory(source: str, input_dir, out_npz, report_json=None, *, progress: bool = True,
                         virtual_imu: bool = False, seed: int = 0):
    """Preprocess every recording under ``input_dir``; write the dataset NPZ and a JSON report.

    Parameters
    ----------
    source : {"ue-adl", "metamotion"}
    input_dir : path
        UE-ADL database root (``ADLxxx/ADLxxxD{R,L}n.csv`` + ``ADLinfo.xlsx``) or a directory
        tree of MetaMotion trial directories.
    out_npz : path
        Dataset file (contract in ``docs/architecture.md``), written atomically.
    report_json : path, optional
        Defaults to ``out_npz`` with suffix ``.report.json``.
    virtual_imu : bool
        ``ue-adl`` only: also strap simulated MetaMotion sensors onto every accepted real trial,
        run the IMU path on them and report its per-joint error against the mocap joints
        (:func:`drinklib.reconstruct.virtual_imu.virtual_imu_errors`, seeded by ``seed``).

    Returns
    -------
    report : dict
        Files read, accepted and rejected (with the error text), reconstruction diagnostics and
        timing. Raises DataError when no trial at all could be used (the NPZ is then not written).
    """
    out_npz = Path(out_npz)
    report_json = Path(report_json) if report_json else out_npz.with_suffix(".report.json")
    start = time.perf_counter()
    recordings = find_recordings(source, input_dir)
    participant_info = {}
    if source == "ue-adl":
        from drinklib.io.ue_adl import read_adl_info
        info_path = Path(input_dir) / "ADLinfo.xlsx"
        if info_path.exists():
            participant_info = read_adl_info(info_path)

    if source == "ue-adl":
        accepted, rejected = preprocess_ue_adl_trials(recordings, participant_info, progress=progress)
    else:
        accepted, rejected = [], []
        for path in tqdm(recordings, desc="preprocess metamotion", unit="trial", disable=not progress):
            try:
                accepted.append(preprocess_imu_session(path))
            except DataError as exc:
                rejected.append({"file": str(path), "error": str(exc)})

    report = {
        "drinklib_version": __version__,
        "source": source,
        "input": str(input_dir),
        "output": str(out_npz),
        "n_found": len(recordings),
        "n_accepted": len(accepted),
        "n_rejected": len(rejected),
        "accepted": [trial.file for trial in accepted],
        "rejected": rejected,
        "reconstruction": summarise_diagnostics(accepted),
    }
    if virtual_imu and source == "ue-adl" and accepted:
        from drinklib.reconstruct.virtual_imu import virtual_imu_errors
        errors = virtual_imu_errors([t.file for t in accepted], np.random.default_rng(seed),
                                    progress=progress)
        errors.pop("per_trial")
        report["virtual_imu"] = {"seed": seed, **errors}
    report["seconds"] = round(time.perf_counter() - start, 3)
    if accepted:
        save_preprocessed(out_npz, accepted, source)
    atomic_write_text(report_json, json.dumps(report, indent=2, default=_json_default) + "\n")
    if not accepted:
        raise DataError(input_dir, f"none of the {len(recordings)} recordings could be used "
                        f"(see {report_json})", expected="at least one valid trial")
    return report


def save_preprocessed(out_npz, trials: list[PreprocessedTrial], source: str) -> None:
    """Stack accepted trials into the dataset contract and save them atomically."""
    from drinklib.prep.dataset import save_dataset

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
        event_names=np.array(EVENT_NAMES),
        events=np.stack([t.events for t in trials]),
        phase_durations_s=np.stack([t.phase_durations_s for t in trials]),
        rate_hz=np.array([t.rate_hz for t in trials], dtype=np.float32),
        file=np.array([t.file for t in trials]),
        source=np.array(source),
        synthetic=np.array([t.synthetic for t in trials]),
    )


def summarise_diagnostics(trials: list[PreprocessedTrial]) -> dict:
    """Median / 5th / 95th percentile of every numeric per-trial diagnostic."""
    values: dict[str, list[float]] = {}
    for trial in trials:
        for key, value in _flatten(trial.diagnostics).items():
            values.setdefault(key, []).append(value)
    return {key: {"median": float(np.median(v)), "p5": float(np.percentile(v, 5)),
                  "p95": float(np.percentile(v, 95)), "n": len(v)} for key, v in sorted(values.items())}


def _flatten(d: dict, prefix: str = "") -> dict[str, float]:
    flat = {}
    for key, value in d.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, name + "."))
        elif isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool):
            if np.isfinite(value):
                flat[name] = float(value)
    return flat


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value)}")


def default_ue_adl_root() -> Path:
    """Where the UE-ADL database is looked for: ``$DRINKLIB_SHARED/data/ue-adl``, else
    ``../shared/data/ue-adl`` beside the repository (as the tests and CI lay it out)."""
    import os

    repo = Path(__file__).resolve().parents[1]
    return Path(os.environ.get("DRINKLIB_SHARED", repo.parent / "shared")) / "data" / "ue-adl"


def ensure_ue_adl_dataset(out_npz, root=None, *, progress: bool = True) -> Path:
    """The preprocessed UE-ADL dataset at ``out_npz``, made from ``root`` first if it is missing.

    Lets every notebook start from a fresh clone: the first one that needs the real dataset
    builds it (about half a minute), later ones reuse it.
    """
    out_npz = Path(out_npz)
    if not out_npz.is_file():
        preprocess_directory("ue-adl", Path(root) if root else default_ue_adl_root(), out_npz,
                             progress=progress)
    return out_npz
