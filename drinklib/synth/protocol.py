"""The paper's protocol, synthesised: SYNTHETIC drinking demonstrations with known ground truth,
written as the IMU recordings the pipeline reads.

Lee & Spiers recorded 5 participants x 6 bottle positions (a 2-by-3 grid on a desk) x 10
demonstrations with three MetaMotionS+ IMUs (upper arm, forearm, back of hand). That data is
not public. This module makes a **synthetic** stand-in with the same structure, so the whole
pipeline (IMU CSVs -> reconstruction -> dataset -> model) runs without a download and every
stage can be checked against a known truth. Nothing here is human data; everything it writes
says ``synthetic``.

:func:`generate_protocol` draws the participants (:mod:`drinklib.synth.participants`), one
motion per participant, bottle position and demonstration (:mod:`drinklib.synth.motion`), and
writes per trial three simulated MetaMotion Euler CSVs
(:mod:`drinklib.reconstruct.imu_model`), ``session.json`` and the ground truth
(:func:`write_truth` / :func:`read_truth`).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from drinklib.conventions import EVENT_NAMES, NODE_NAMES, RATE_HZ, SEGMENTS
from drinklib.desk import GRID_COLUMNS, GRID_ROWS, GRID_SPACING_M
from drinklib.errors import DataError
from drinklib.fileio import atomic_write, atomic_write_text
from drinklib.io.metamotion_session import Calibration, SessionMetadata
from drinklib.reconstruct.imu_model import SensorModel, write_imu_session
from drinklib.synth.motion import SyntheticTrial, synthesize_trial
from drinklib.synth.participants import bottle_grid, sample_participant

SYNTHETIC_NOTE = (
    "SYNTHETIC DATA made by drinklib.synth.protocol: not recorded from any person. "
    "A stand-in for the protocol of Lee & Spiers (5 participants x 6 bottle positions x 10 "
    "demonstrations, three MetaMotion IMUs), generated from a documented kinematic model with "
    "known ground truth."
)

BOTTLE_JITTER_M = 0.007
"""Per-axis standard deviation of the bottle placement in a trial (about 1 cm radial), m."""
TRUTH_FILE = "truth.npz"


@dataclass(frozen=True)
class SynthResult:
    """What :func:`generate_protocol` wrote (all of it SYNTHETIC).

    Attributes
    ----------
    out_dir : Path
    trial_dirs : list of Path
        ``P01/B1/T01``-style trial directories in participant, bottle, demonstration order.
    participants : list of ParticipantStyle
    seed : int
    elapsed_s : float
        Wall time of the generation, s.
    synthetic : bool
        Always True.
    """

    out_dir: Path
    trial_dirs: list
    participants: list
    seed: int
    elapsed_s: float
    synthetic: bool = True


def trial_dir_name(participant: int, bottle: int, demo: int) -> Path:
    """Relative trial directory ``P{participant+1:02d}/B{bottle+1}/T{demo+1:02d}`` (0-based
    arguments)."""
    return Path(f"P{participant + 1:02d}") / f"B{bottle + 1}" / f"T{demo + 1:02d}"


def write_truth(
    path, trial: SyntheticTrial, *, participant: str, bottle_index: int, demo: int
) -> Path:
    """Write the ground truth of one SYNTHETIC trial as an NPZ (atomically).

    Keys: ``joints`` (N, 4, 3) m body frame, ``time_s`` (N,) s, ``node_names`` (4,),
    ``event_names`` (5,) and ``events`` (5,) sample indices, ``q_<segment>`` (N, 4) xyzw
    segment -> body, ``bottle_xyz`` (3,) m, ``mouth_xyz`` (3,) m, ``rate_hz``, ``participant``,
    ``bottle_index``, ``trial``, ``static_window_s`` (2,) (start, duration) s, ``synthetic``
    (True) and ``note`` (:data:`SYNTHETIC_NOTE`).
    """
    arrays = {
        "joints": trial.joints,
        "time_s": trial.time_s,
        "node_names": np.array(NODE_NAMES),
        "event_names": np.array(EVENT_NAMES),
        "events": np.array([trial.events[e] for e in EVENT_NAMES]),
        "bottle_xyz": trial.bottle_xyz,
        "mouth_xyz": trial.mouth_xyz,
        "rate_hz": np.float64(trial.rate_hz),
        "participant": np.array(participant),
        "bottle_index": np.int64(bottle_index),
        "trial": np.int64(demo),
        "static_window_s": np.array(trial.static_window_s, dtype=float),
        "synthetic": np.bool_(True),
        "note": np.array(SYNTHETIC_NOTE),
    }
    arrays.update({f"q_{seg}": trial.segment_orientation[seg] for seg in SEGMENTS})
    path = Path(path)
    with atomic_write(path, "wb") as f:
        np.savez(f, **arrays)
    return path


def read_truth(path) -> SyntheticTrial:
    """Read a ``truth.npz`` written by :func:`write_truth` (a file path or its trial directory).

    Raises
    ------
    DataError
        Missing file, a missing key, or a ``joints`` array that is not (N, 4, 3) matching
        ``time_s``.
    """
    path = Path(path)
    if path.is_dir():
        path = path / TRUTH_FILE
    if not path.is_file():
        raise DataError(
            path,
            "no ground-truth file",
            expected=f"{TRUTH_FILE} written by drinklib.synth.protocol",
        )
    with np.load(path, allow_pickle=False) as z:
        need = (
            "joints",
            "time_s",
            "events",
            "bottle_xyz",
            "mouth_xyz",
            "rate_hz",
            "static_window_s",
            *(f"q_{s}" for s in SEGMENTS),
        )
        for key in need:
            if key not in z.files:
                raise DataError(
                    path, f"missing key {key!r}", column=key, expected=f"the keys {list(need)}"
                )
        joints, time_s = z["joints"], z["time_s"]
        if joints.ndim != 3 or joints.shape[1:] != (4, 3) or len(joints) != len(time_s):
            raise DataError(
                path,
                f"joints have shape {joints.shape} for {len(time_s)} times",
                column="joints",
                expected="(N, 4, 3) with N = len(time_s)",
            )
        return SyntheticTrial(
            time_s=time_s,
            joints=joints,
            segment_orientation={s: z[f"q_{s}"] for s in SEGMENTS},
            events={e: int(i) for e, i in zip(EVENT_NAMES, z["events"])},
            bottle_xyz=z["bottle_xyz"],
            mouth_xyz=z["mouth_xyz"],
            rate_hz=float(z["rate_hz"]),
            static_window_s=tuple(float(x) for x in z["static_window_s"]),
        )


def _readme(seed: int, n_participants: int, n_bottles: int, n_demos: int, rate_hz: float) -> str:
    return f"""# SYNTHETIC drinking protocol (drinklib synth)

{SYNTHETIC_NOTE}

* seed {seed}; {n_participants} participants x {n_bottles} bottle positions x {n_demos}
  demonstrations = {n_participants * n_bottles * n_demos} trials, {rate_hz:g} Hz.
* Layout: `P01/B1/T01/` = participant 1, bottle position 1, demonstration 1. Each trial holds three
  simulated MetaMotion Euler-angle CSVs (upper arm, forearm, hand), `session.json` (segment
  lengths, facing heading, the static calibration window with its true segment directions, the
  simulated sensor perturbations, `"synthetic": true`) and `{TRUTH_FILE}` (true joints, segment
  orientations and events).
* Bottle grid: 2 rows x 3 columns, {GRID_SPACING_M:.2f} m apart, on the desk in front of the right
  shoulder; index 3 * row + column, near row first, columns left / in line with the shoulder /
  right.
* `protocol.json` lists the synthetic participants' anthropometrics and style parameters.
* The motion model is documented in the `drinklib.synth.motion` module docstring.
"""


def generate_protocol(
    out_dir,
    *,
    seed: int = 0,
    n_participants: int = 5,
    n_bottles: int = 6,
    n_demos: int = 10,
    rate_hz: float = RATE_HZ,
    sensor_model=None,
) -> SynthResult:
    """Write the SYNTHETIC protocol: per trial three MetaMotion Euler CSVs, session.json, truth.npz.

    Every random draw comes from ``numpy.random.SeedSequence(seed)``: one child sequence per
    participant, split into the participant's style and one motion and one sensor generator per
    trial, so a trial does not depend on how many trials follow it. The same seed gives
    byte-identical CSVs and session.json files.

    Parameters
    ----------
    out_dir : str or Path
        Output directory (created; existing trial files are overwritten).
    seed : int
    n_participants : int
        At most 99.
    n_bottles : int
        Bottle positions used, 1..6 (grid indices 0..n_bottles-1).
    n_demos : int
        Demonstrations per bottle position, at most 99.
    rate_hz : float
        Sampling rate of the motion and of the simulated sensors, Hz.
    sensor_model : drinklib.reconstruct.imu_model.SensorModel, optional
        Default: ``SensorModel(rate_hz=rate_hz)`` (realistic noise, heading offsets and drift,
        mounting error, start delays, clock skew).

    Returns
    -------
    SynthResult
    """
    if not 1 <= n_bottles <= GRID_ROWS * GRID_COLUMNS:
        raise ValueError(f"n_bottles must lie in 1..{GRID_ROWS * GRID_COLUMNS}, got {n_bottles}")
    if not (1 <= n_participants <= 99 and 1 <= n_demos <= 99):
        raise ValueError(
            f"n_participants and n_demos must lie in 1..99, got {n_participants}, {n_demos}"
        )
    model = SensorModel(rate_hz=rate_hz) if sensor_model is None else sensor_model
    out_dir = Path(out_dir)
    t_start = time.perf_counter()
    participants, trial_dirs = [], []
    for pi, p_seq in enumerate(np.random.SeedSequence(seed).spawn(n_participants)):
        style_seq, facing_seq, *trial_seqs = p_seq.spawn(2 + GRID_ROWS * GRID_COLUMNS * n_demos)
        style = sample_participant(np.random.default_rng(style_seq), f"P{pi + 1:02d}")
        facing = float(np.random.default_rng(facing_seq).uniform(0.0, 360.0))
        participants.append(style)
        grid = bottle_grid(style)
        for b in range(n_bottles):
            for d in range(n_demos):
                directory = out_dir / trial_dir_name(pi, b, d)
                where = {"seed": seed, "participant_index": pi, "bottle_index": b, "demo": d}
                seq = trial_seqs[b * n_demos + d]
                _write_trial(directory, style, grid[b], facing, seq, rate_hz, model, where)
                trial_dirs.append(directory)
    atomic_write_text(
        out_dir / "SYNTHETIC.md", _readme(seed, n_participants, n_bottles, n_demos, rate_hz)
    )
    counts = {"n_participants": n_participants, "n_bottles": n_bottles, "n_demos": n_demos}
    _write_protocol_json(out_dir, seed, rate_hz, counts, trial_dirs, participants)
    return SynthResult(
        out_dir=out_dir,
        trial_dirs=trial_dirs,
        participants=participants,
        seed=seed,
        elapsed_s=time.perf_counter() - t_start,
    )


def _write_trial(
    directory: Path,
    style,
    grid_xyz: np.ndarray,
    facing: float,
    trial_seq: np.random.SeedSequence,
    rate_hz: float,
    model: SensorModel,
    where: dict,
) -> None:
    """Synthesise one demonstration at the bottle position ``grid_xyz`` (jittered), sampled at
    ``rate_hz``, and write its IMU session and ground truth to ``directory``. ``where`` holds the
    generator's ``seed``, ``participant_index``, ``bottle_index`` and ``demo`` (0-based)."""
    motion_seq, sensor_seq = trial_seq.spawn(2)
    rng = np.random.default_rng(motion_seq)
    bottle = grid_xyz + np.array([*rng.normal(0.0, BOTTLE_JITTER_M, 2), 0.0])
    trial = synthesize_trial(style, bottle, rng, rate_hz)
    meta = _session_metadata(style, trial, facing, where)
    write_imu_session(
        directory,
        trial.segment_orientation,
        trial.time_s,
        meta,
        np.random.default_rng(sensor_seq),
        replace(model),
    )
    write_truth(
        directory / TRUTH_FILE,
        trial,
        participant=style.name,
        bottle_index=where["bottle_index"],
        demo=where["demo"] + 1,
    )


def _session_metadata(style, trial: SyntheticTrial, facing: float, where: dict) -> SessionMetadata:
    """The ``session.json`` of one SYNTHETIC trial: the true segment lengths and calibration
    directions, the facing heading and the generator's coordinates (``where``)."""
    start, duration = trial.static_window_s
    return SessionMetadata(
        participant=style.name,
        hand="R",
        trial=where["demo"] + 1,
        segment_lengths_m=dict(style.segment_lengths_m),
        calibration=Calibration(
            start_s=start,
            duration_s=duration,
            segment_directions_body=trial.calibration_directions(),
            pose="synthetic rest: hand flat on the desk, arm still",
        ),
        facing_heading_deg=facing,
        bottle_index=where["bottle_index"],
        synthetic=True,
        extra={
            "synthetic_note": SYNTHETIC_NOTE,
            "ground_truth": TRUTH_FILE,
            "bottle_xyz_body_m": trial.bottle_xyz.tolist(),
            "generator": {"module": "drinklib.synth.protocol", **where},
        },
    )


def _write_protocol_json(
    out_dir: Path, seed: int, rate_hz: float, counts: dict, trial_dirs: list, participants: list
) -> None:
    """``protocol.json``: the seed, rate, counts (``n_participants``, ``n_bottles``,
    ``n_demos``), the trial directories and the participants' parameters."""
    atomic_write_text(
        out_dir / "protocol.json",
        json.dumps(
            {
                "synthetic": True,
                "note": SYNTHETIC_NOTE,
                "seed": seed,
                "rate_hz": rate_hz,
                **counts,
                "grid_spacing_m": GRID_SPACING_M,
                "trial_dirs": [str(p.relative_to(out_dir)) for p in trial_dirs],
                "participants": [s.to_json() for s in participants],
            },
            indent=2,
        )
        + "\n",
    )
