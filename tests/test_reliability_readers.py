"""Reliability of the readers: every malformed input ends in a DataError naming the file and the
place, never another exception or a hang (issue 12, item 1 and 5).

The named cases come from the issue; the fuzz tests run a seeded mutator (truncation, byte flips,
other encodings, wrong types, huge / NaN / inf values) over a SYNTHETIC MetaMotion export, a
session.json and, when the data is present, a slice of a real UE-ADL trial. Each case must either
read (a mutation the reader may legitimately accept, e.g. a flipped digit) or raise DataError;
the counts per class are printed (``pytest -s``) for the issue note.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from collections import Counter

import numpy as np
import pytest
from drinklib.errors import DataError
from drinklib.io.metamotion import (
    metamotion_filename,
    read_metamotion_csv,
    write_metamotion_euler_csv,
)
from drinklib.io.metamotion_session import (
    SessionMetadata,
    find_imu_sessions,
    read_imu_session,
    read_session_metadata,
    write_session_metadata,
)
from drinklib.io.ue_adl import find_trials, read_vicon_csv
from drinklib.orientation import quat_to_euler_deg
from drinklib.reconstruct.mocap import fit_cluster_frames, mocap_to_joints
from scipy.spatial.transform import Rotation

EPOCH0 = 1547548805.123
CASE_SECONDS = (
    5.0  # no single malformed input may take longer than this (the 1e300 SVD hang took minutes)
)


def _euler_file(directory, name="upperarm", n=300, start=EPOCH0, epoch=None):
    t = np.arange(n) / 100.0
    q = Rotation.from_euler(
        "ZYX",
        np.column_stack([170 + 40 * np.sin(0.7 * t), 30 * np.sin(1.1 * t), 100 * np.sin(0.5 * t)]),
        degrees=True,
    ).as_quat()
    path = directory / metamotion_filename(name, start, "C8-4B-AA-97-50-05")
    write_metamotion_euler_csv(path, start + t if epoch is None else epoch, quat_to_euler_deg(q))
    return path


def _meta(**kw):
    base = dict(
        participant="P01",
        hand="R",
        trial=3,
        segment_lengths_m={"upperarm": 0.3, "forearm": 0.26, "hand": 0.08},
    )
    base.update(kw)
    return SessionMetadata(**base)


def _session_json(directory, **changes):
    write_session_metadata(directory, _meta())
    path = directory / "session.json"
    d = json.loads(path.read_text())
    d.update(changes)
    path.write_text(json.dumps(d))
    return path


# ------------------------------------------------------------------------ MetaMotion, named cases


def test_binary_and_latin1_csv_named(tmp_path):
    path = _euler_file(tmp_path)
    text = path.read_text()
    path.write_bytes(text.replace("pitch", "pitch\u00e9").encode("latin-1"))
    with pytest.raises(DataError, match=r"row 1: byte 0xe9 is not UTF-8"):
        read_metamotion_csv(path)
    path.write_bytes(os.urandom(64) + b"\xff\xfe")
    with pytest.raises(DataError, match="not UTF-8|NUL byte"):
        read_metamotion_csv(path)
    path.write_bytes(text.encode("utf-8")[:200] + b"\x00\x00" + text.encode("utf-8")[200:])
    with pytest.raises(DataError, match=r"row \d+: NUL byte"):
        read_metamotion_csv(path)


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("trial", "abc", r"column 'trial': trial is a string; expected an integer in 0..1000000"),
        ("bottle_index", "B1", r"column 'bottle_index': bottle_index is a string"),
        ("calibration", [1, 2], r"column 'calibration': calibration is a list"),
        (
            "facing_heading_deg",
            "north",
            r"column 'facing_heading_deg': facing_heading_deg is a string",
        ),
        (
            "facing_heading_deg",
            float("nan"),
            r"facing_heading_deg is nan; expected a finite number",
        ),
        ("facing_heading_deg", 1e300, r"facing_heading_deg is 1e\+300"),
        ("sensor_segments", ["upperarm"], r"column 'sensor_segments': sensor_segments is a list"),
        ("sensor_segments", {"upperarm": "leg"}, r"sensor_segments.upperarm is 'leg'"),
        ("hand", "right", r"column 'hand': hand is 'right'; expected one of \['R', 'L'\]"),
        ("participant", 7, r"participant is the number 7"),
        ("synthetic", "yes", r"synthetic is a string; expected true or false"),
        (
            "segment_lengths_m",
            {"upperarm": 300.0, "forearm": 0.26, "hand": 0.08},
            r"segment_lengths_m.upperarm.*between 0.1 and 0.6",
        ),
        ("segment_lengths_m", {"upperarm": True, "forearm": 0.26, "hand": 0.08}, r"length True"),
        (
            "calibration",
            {
                "segment_directions_body": {
                    "upperarm": [0, 0, "down"],
                    "forearm": [0, 0, -1],
                    "hand": [0, 0, -1],
                }
            },
            r"upperarm is \[0, 0, 'down'\]",
        ),
        ("calibration", {"duration_s": -1}, r"calibration.duration_s is -1"),
    ],
)
def test_session_json_wrong_types_named(tmp_path, key, value, message):
    _session_json(tmp_path, **{key: value})
    with pytest.raises(DataError, match=message):
        read_session_metadata(tmp_path)


def test_session_json_not_utf8(tmp_path):
    (tmp_path / "session.json").write_bytes('{"participant": "J\u00fcrgen"}'.encode("latin-1"))
    with pytest.raises(DataError, match=r"session.json: not UTF-8 text"):
        read_session_metadata(tmp_path)


@pytest.mark.parametrize("hole_s", [0.5, 1.0, 3.0])
def test_time_hole_refused_not_interpolated(tmp_path, hole_s):
    t = np.arange(400) / 100.0
    t[200:] += hole_s  # rows missing altogether (not empty cells): the drink would come out longer
    path = _euler_file(tmp_path, n=400, epoch=EPOCH0 + t)
    with pytest.raises(
        DataError,
        match=rf"row 202, column 'epoch \(ms\)': {hole_s + 0.01:.3f} s between "
        r"two samples .*rows are missing",
    ):
        read_metamotion_csv(path)


def test_huge_timestamp_jump_is_quick_named_error(tmp_path):
    t = np.arange(300) / 100.0
    t[150:] += 1e6  # 11 days: resampling would allocate ~7 GiB
    path = _euler_file(tmp_path, epoch=EPOCH0 + t)
    start = time.perf_counter()
    with pytest.raises(DataError, match="rows are missing"):
        read_metamotion_csv(path)
    assert time.perf_counter() - start < CASE_SECONDS


@pytest.mark.parametrize(
    "cell, message",
    [("inf", "'inf' is not finite"), ("1e300", "not a date between"), ("-5", "not a date between")],
)
def test_epoch_cell_bounded(tmp_path, cell, message):
    path = _euler_file(tmp_path)
    lines = path.read_text().splitlines()
    cols = lines[10].split(",")
    cols[0] = cell
    lines[10] = ",".join(cols)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataError, match=rf"row 11, column 'epoch \(ms\)'.*{message}"):
        read_metamotion_csv(path)


def test_session_reader_names_bad_rate(tmp_path):
    for name in ("upperarm", "forearm", "hand"):
        _euler_file(tmp_path, name)
    write_session_metadata(tmp_path, _meta())
    with pytest.raises(ValueError, match="1..1000 Hz"):
        read_imu_session(tmp_path, rate_hz=1e9)


def test_symlinked_trial_folder_is_found(tmp_path):
    real = tmp_path / "elsewhere" / "trial1"
    real.mkdir(parents=True)
    _euler_file(real)
    write_session_metadata(real, _meta())
    root = tmp_path / "root"
    root.mkdir()
    (root / "P01").symlink_to(real, target_is_directory=True)
    (root / "loop").symlink_to(root, target_is_directory=True)  # a cycle is walked once
    assert find_imu_sessions(root) == [root / "P01"]


# --------------------------------------------------------------------------- UE-ADL, named cases


@pytest.fixture(scope="module")
def vicon_slice(ue_adl_root, tmp_path_factory):
    """Header + first 400 frames of a real UE-ADL drinking trial, copied to a temporary folder
    (never into the repository)."""
    src = ue_adl_root / "ADL001" / "ADL001DR1.csv"
    lines = src.read_text(encoding="utf-8-sig").splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip().strip(",") == "Trajectories")
    out = tmp_path_factory.mktemp("vicon") / "ADL001DR1.csv"
    out.write_text("\n".join(lines[: start + 5 + 400]) + "\n")
    return out


def _set_cell(path, row, field, text, out=None):
    lines = path.read_text().splitlines()
    cols = lines[row - 1].split(",")
    cols[field] = text
    lines[row - 1] = ",".join(cols)
    out = out or path
    out.write_text("\n".join(lines) + "\n")
    return out


@pytest.mark.parametrize(
    "value, message",
    [("1e300", "position 1e\\+297 m"), ("inf", "position inf m"), ("-1e30", "position -1e\\+27 m")],
)
def test_vicon_huge_or_inf_cell_named_quickly(vicon_slice, tmp_path, value, message):
    bad = _set_cell(vicon_slice, 60, 5, value, tmp_path / "ADL001DR1.csv")
    start = time.perf_counter()
    with pytest.raises(
        DataError, match=rf"ADL001DR1.csv: marker '\w+', row 60, frame \d+, column 'X': {message}"
    ):
        read_vicon_csv(bad)
    assert time.perf_counter() - start < CASE_SECONDS


def test_vicon_absurd_rate_named(vicon_slice, tmp_path):
    lines = vicon_slice.read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if line.strip().strip(",") == "Trajectories")
    lines[i + 1] = "1e9" + lines[i + 1][len(lines[i + 1].split(",")[0]) :]
    bad = tmp_path / "ADL001DR1.csv"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        DataError, match=rf"row {i + 2}: rate '1e9'; expected a positive sampling rate in Hz"
    ):
        read_vicon_csv(bad)


def test_vicon_millimetres_labelled_metres_refused(vicon_slice, tmp_path):
    lines = vicon_slice.read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if line.strip().strip(",") == "Trajectories")
    lines[i + 4] = lines[i + 4].replace("mm", "m")
    bad = tmp_path / "ADL001DR1.csv"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        DataError,
        match=r"position .* m; expected finite metres within 10 m .*millimetres labelled 'm'",
    ):
        read_vicon_csv(bad)


def test_reconstructed_segment_length_bounded(vicon_slice):
    trial = read_vicon_csv(vicon_slice)
    # Markers 3x farther apart (a scale error the 10 m coordinate bound cannot see at this size).
    scaled = dataclasses.replace(trial, markers={k: v * 3.0 for k, v in trial.markers.items()})
    with pytest.raises(
        DataError,
        match=r"reconstructed upperarm length \d\.\d+ m; expected an adult upperarm of 0.1..0.6 m",
    ):
        mocap_to_joints(scaled)


def test_kabsch_kernel_bounded():
    x = np.random.default_rng(0).normal(size=(50, 4, 3))
    x[3, 1, 2] = 1e300
    with pytest.raises(ValueError, match="finite metres"):
        fit_cluster_frames(x)


def test_symlinked_participant_folder_is_read(vicon_slice, tmp_path):
    real = tmp_path / "other_disk" / "ADL001"
    real.mkdir(parents=True)
    (real / vicon_slice.name).write_bytes(vicon_slice.read_bytes())
    root = tmp_path / "ue-adl"
    root.mkdir()
    (root / "ADL001").symlink_to(real, target_is_directory=True)
    assert [p.name for p in find_trials(root)] == ["ADL001DR1.csv"]


# --------------------------------------------------------------------------- seeded mutator

MUTATIONS = (
    "truncate",
    "byte_flip",
    "encoding",
    "swap_type",
    "huge",
    "nan",
    "inf",
    "delete_line",
    "duplicate_line",
)


def mutate(data: bytes, kind: str, rng: np.random.Generator) -> bytes:
    """One seeded mutation of a text file (see module docstring)."""
    text = data.decode("utf-8-sig")
    lines = text.splitlines()
    row = int(rng.integers(0, len(lines)))
    cells = lines[row].split(",")
    col = int(rng.integers(0, len(cells)))
    if kind == "truncate":
        return data[: int(rng.integers(0, len(data)))]
    if kind == "byte_flip":
        b = bytearray(data)
        for _ in range(int(rng.integers(1, 8))):
            b[int(rng.integers(0, len(b)))] = int(rng.integers(0, 256))
        return bytes(b)
    if kind == "encoding":
        return text.encode(
            ("utf-16", "utf-32", "cp1252")[int(rng.integers(0, 3))], errors="replace"
        )
    if kind == "delete_line":
        del lines[row]
    elif kind == "duplicate_line":
        lines.insert(row, lines[row])
    else:
        cells[col] = {
            "swap_type": str(rng.choice(["abc", "true", "[1, 2]", "null", "{}", "0x1F"])),
            "huge": str(rng.choice(["1e300", "-1e308", "9" * 400])),
            "nan": str(rng.choice(["nan", "NaN", ""])),
            "inf": str(rng.choice(["inf", "-inf", "Infinity"])),
        }[kind]
        lines[row] = ",".join(cells)
    return ("\n".join(lines) + "\n").encode("utf-8")


def _fuzz(tmp_path, original: bytes, name: str, read, n_per_kind: int, seed: int) -> Counter:
    """Run ``read(path)`` on ``n_per_kind`` mutants per kind; tally how each ends."""
    rng = np.random.default_rng(seed)
    outcome = Counter()
    for kind in MUTATIONS:
        for _ in range(n_per_kind):
            path = tmp_path / name
            path.write_bytes(mutate(original, kind, rng))
            start = time.perf_counter()
            try:
                read(path)
                outcome[(kind, "accepted")] += 1
            except DataError as exc:
                assert str(exc).startswith(str(path)), str(exc)
                outcome[(kind, "DataError")] += 1
            assert time.perf_counter() - start < CASE_SECONDS, (kind, path.read_bytes()[:200])
    return outcome


def _print(title, outcome: Counter):
    kinds = sorted({k for k, _ in outcome})
    print(
        f"\n{title}: "
        + "; ".join(
            f"{k} {outcome[(k, 'DataError')] + outcome[(k, 'accepted')]} tried "
            f"({outcome[(k, 'DataError')]} DataError, {outcome[(k, 'accepted')]} read)"
            for k in kinds
        )
    )


def test_fuzz_metamotion_csv(tmp_path):
    src = _euler_file(tmp_path, n=200)
    original = src.read_bytes()
    src.unlink()
    outcome = _fuzz(tmp_path, original, src.name, read_metamotion_csv, n_per_kind=20, seed=12)
    _print("MetaMotion CSV mutants", outcome)
    assert sum(outcome.values()) == 20 * len(MUTATIONS)
    assert outcome[("truncate", "DataError")] + outcome[("encoding", "DataError")] > 0


def test_fuzz_session_json(tmp_path):
    write_session_metadata(tmp_path, _meta())
    original = (tmp_path / "session.json").read_bytes()
    outcome = _fuzz(
        tmp_path,
        original,
        "session.json",
        lambda p: read_session_metadata(p.parent),
        n_per_kind=20,
        seed=13,
    )
    _print("session.json mutants", outcome)
    assert sum(outcome.values()) == 20 * len(MUTATIONS)


def test_fuzz_vicon_csv(vicon_slice, tmp_path):
    original = vicon_slice.read_bytes()
    outcome = _fuzz(tmp_path, original, vicon_slice.name, read_vicon_csv, n_per_kind=10, seed=14)
    _print("UE-ADL CSV mutants (real ADL001DR1, first 400 frames)", outcome)
    assert sum(outcome.values()) == 10 * len(MUTATIONS)


def test_fuzz_scene_json(tmp_path):
    from drinklib.robot.scene import Scene

    Scene().to_json(tmp_path / "scene.json")
    original = (tmp_path / "scene.json").read_bytes()
    outcome = _fuzz(tmp_path, original, "scene.json", Scene.from_json, n_per_kind=20, seed=15)
    _print("scene.json mutants", outcome)
    assert sum(outcome.values()) == 20 * len(MUTATIONS)


def test_fuzz_dataset_npz(tmp_path):
    """Truncated and byte-flipped dataset NPZs (zip + zlib damage) end in DataError or read."""
    from drinklib.prep.dataset import load_dataset, save_dataset, toy_dataset

    original = save_dataset(
        tmp_path / "toy.npz", **toy_dataset(np.random.default_rng(0), 1, 2).arrays()
    ).read_bytes()
    rng = np.random.default_rng(16)
    outcome = Counter()
    for kind in ("truncate", "byte_flip"):
        for _ in range(30):
            data = bytearray(original)
            if kind == "truncate":
                data = data[: int(rng.integers(0, len(data)))]
            else:
                for _ in range(int(rng.integers(1, 6))):
                    data[int(rng.integers(0, len(data)))] = int(rng.integers(0, 256))
            (tmp_path / "m.npz").write_bytes(bytes(data))
            try:
                load_dataset(tmp_path / "m.npz")
                outcome[(kind, "accepted")] += 1
            except DataError as exc:
                assert str(exc).startswith(str(tmp_path / "m.npz"))
                outcome[(kind, "DataError")] += 1
    _print("dataset NPZ mutants", outcome)
    assert outcome[("truncate", "DataError")] == 30
