"""Reliability of the data side, round three (issue 24): C3D files and marker maps, names that
must never become paths, metrics CSVs, and a batch that keeps its good trials.

Every table row is one case: it runs the ``drinklib`` command a user would, and asserts the exit
code, ONE line on stderr (or in the preprocess report) naming the file, the place and what was
expected, and that nothing partial was written. The C3D, name and metrics files are SYNTHETIC
(built here); the pooled-fit cases corrupt a copy of one real UE-ADL participant's trials and
skip without the data.
"""

from __future__ import annotations

import json
import os
import re
import struct
from dataclasses import replace
from pathlib import Path

import ezc3d
import numpy as np
import pytest
from drinklib.cli import main
from drinklib.errors import DataError
from drinklib.fileio import atomic_write_npz
from drinklib.io.c3d import read_c3d, write_c3d
from drinklib.io.metamotion_session import read_session_metadata
from drinklib.io.mocap_trial import MocapTrial, required_markers
from drinklib.io.names import check_name
from drinklib.prep.dataset import toy_dataset
from drinklib.prep.pipeline import preprocess_directory
from drinklib.reconstruct.pooling import (
    CHAIN_FLOOR_MM,
    SHAPE_FLOOR_MM,
    disagreements,
    pair_disagrees,
)

N_FRAMES = 200


def _one_line(text: str) -> str:
    lines = [line for line in text.splitlines() if line.strip()]
    assert len(lines) == 1, f"expected one line, got {lines}"
    assert "Traceback" not in text
    return lines[0]


def _files_under(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.is_file()) if root.exists() else []


# --------------------------------------------------------------------------- C3D


def _synthetic_trial() -> MocapTrial:
    """A SYNTHETIC right-hand trial: the 21 required markers on rigid plates moving slowly, m."""
    rng = np.random.default_rng(7)
    t = np.arange(N_FRAMES) / 100.0
    markers = {}
    for k, name in enumerate(required_markers("R")):
        base = np.array([0.2 + 0.02 * k, 0.1 * (k % 4), 0.3 + 0.01 * (k // 4)])
        markers[name] = (
            base
            + 0.05 * np.column_stack([np.sin(t + k), np.cos(t), 0 * t])
            + 1e-4 * rng.standard_normal((N_FRAMES, 3))
        )
    return MocapTrial(
        path=Path("ADL001DR1.c3d"),
        participant="ADL001",
        hand="R",
        trial=1,
        rate_hz=100.0,
        frame=np.arange(1, N_FRAMES + 1),
        markers=markers,
    )


def _c3d_file(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    return write_c3d(folder / "ADL001DR1.c3d", _synthetic_trial(), unit="mm")


def _edit_points(path: Path, value: float) -> None:
    c3d = ezc3d.c3d(str(path))
    label = list(c3d["parameters"]["POINT"]["LABELS"]["value"]).index("RUAR1")
    c3d["data"]["points"][0, label, 50] = value
    c3d.write(str(path))


def _edit_rate(path: Path, rate: float) -> None:
    c3d = ezc3d.c3d(str(path))
    c3d["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c3d["header"]["points"]["frame_rate"] = rate
    c3d.write(str(path))


def _cut(path: Path, share: float = 0.9) -> None:
    raw = path.read_bytes()
    path.write_bytes(raw[: int(len(raw) * share)])


def _header_last_frame(path: Path, last: int) -> None:
    raw = bytearray(path.read_bytes())
    raw[8:10] = struct.pack("<H", last)
    path.write_bytes(bytes(raw))


def _damage_parameter(path: Path) -> None:
    """Give the POINT:SCALE record a description longer than the record (one flipped byte made
    ezc3d allocate 12 GB before it failed)."""
    raw = bytearray(path.read_bytes())
    at = raw.index(b"SCALE", (raw[0] - 1) * 512)
    n_dims = raw[at + 5 + 3]
    values = int(np.prod(list(raw[at + 5 + 4 : at + 5 + 4 + n_dims])))
    raw[at + 5 + 4 + n_dims + 4 * values] = 200  # after offset (2), type, n_dims, dims, the floats
    path.write_bytes(bytes(raw))


C3D_CASES = [  # (case, corrupt the file, the report's line for it)
    (
        "1e30 point",
        lambda p: _edit_points(p, 1e30),
        r"ADL001DR1\.c3d: marker 'RUAR1', frame 51, column 'X': position 1e\+27 m; expected "
        r"finite metres within 10 m",
    ),
    (
        "inf point",
        lambda p: _edit_points(p, np.inf),
        r"ADL001DR1\.c3d: marker 'RUAR1', frame 51, column 'X': position inf m; expected finite "
        r"metres within 10 m",
    ),
    (
        "12 m point",
        lambda p: _edit_points(p, 12000.0),
        r"ADL001DR1\.c3d: marker 'RUAR1', frame 51, column 'X': position 12 m; expected finite "
        r"metres within 10 m",
    ),
    (
        "0.5 Hz rate",
        lambda p: _edit_rate(p, 0.5),
        r"ADL001DR1\.c3d: column 'POINT:RATE': rate 0\.5; expected a positive sampling rate in "
        r"Hz, 1\.\.10000",
    ),
    (
        "15 Hz rate",
        lambda p: _edit_rate(p, 15.0),
        r"ADL001DR1\.c3d: rate 15 Hz; expected a rate above 20 Hz for the 10 Hz marker low-pass",
    ),
    (
        "cut to 90 %",
        _cut,
        rf"ADL001DR1\.c3d: column 'header first/last frame': the header declares {N_FRAMES} "
        r"frames, the data hold \d+; expected as many frames as the header declares",
    ),
    (
        "damaged parameter record",
        _damage_parameter,
        r"ADL001DR1\.c3d: column 'parameters': parameter record 'SCALE' does not fit its section; "
        r"expected an undamaged C3D parameter section",
    ),
    (
        "header frames 65000",
        lambda p: _header_last_frame(p, 65000),
        r"ADL001DR1\.c3d: column 'header first/last frame': the header declares 65000 frames, "
        rf"the data hold {N_FRAMES}",
    ),
]


@pytest.mark.parametrize("case, corrupt, line", C3D_CASES, ids=[c[0] for c in C3D_CASES])
def test_bad_c3d_is_refused_on_one_line(tmp_path, capsys, case, corrupt, line):
    path = _c3d_file(tmp_path / "in" / "ADL001")
    read_c3d(path)  # the clean file reads
    corrupt(path)
    out = tmp_path / "out" / "lab.npz"
    assert (
        main(
            [
                "preprocess",
                "--source",
                "c3d",
                "--input",
                str(tmp_path / "in"),
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 2
    )
    assert "none of the 1 recordings could be used" in _one_line(capsys.readouterr().err)
    assert not out.exists()  # nothing partial: no NPZ, only the report saying why
    report = json.loads(out.with_suffix(".report.json").read_text())
    assert re.search(line, _one_line(report["rejected"][0]["error"])), report["rejected"][0][
        "error"
    ]


def test_c3d_nan_point_with_a_valid_residual_is_a_gap(tmp_path):
    path = _c3d_file(tmp_path / "ADL001")
    _edit_points(path, np.nan)
    trial = read_c3d(path)
    assert trial.filled == {"RUAR1": [(51, 51)]} and np.isfinite(trial.markers["RUAR1"]).all()


# --------------------------------------------------------------------------- marker maps


def _labelled_c3d(folder: Path) -> Path:
    """The synthetic trial with the lab's labels: 'RUAR1' -> 'UPA1' etc. (drinklib names absent)."""
    trial = _synthetic_trial()
    lab = {name: name.replace("RUAR", "UPA") for name in trial.markers}
    trial = replace(trial, markers={lab[n]: x for n, x in trial.markers.items()})
    folder.mkdir(parents=True, exist_ok=True)
    return write_c3d(folder / "ADL001DR1.c3d", trial, unit="mm")


MAP_OK = {f"RUAR{i}": f"UPA{i}" for i in range(1, 5)}
MAP_CASES = [  # (case, map document (text), where the line comes from, the line)
    (
        "padded duplicate label",
        json.dumps({"markers": {**MAP_OK, "RUAR2": " UPA1 "}}),
        "err",
        r"map\.json: column 'markers\.RUAR2': label 'UPA1' used for RUAR1 and RUAR2; expected one "
        r"drinklib marker per label",
    ),
    (
        "one marker under two names",
        json.dumps({"markers": {**MAP_OK, "RLAR1": "UPA3"}}),
        "err",
        r"map\.json: column 'markers\.RLAR1': label 'UPA3' used for RUAR3 and RLAR1",
    ),
    (
        "label missing from the file",
        json.dumps({"markers": {**MAP_OK, "RUAR4": "NOPE"}}),
        "report",
        r"ADL001DR1\.c3d: marker \"RUAR4 \(mapped to 'NOPE'\)\", column 'POINT:LABELS': required "
        r"marker not in the file; expected all of",
    ),
    (
        "label that is another marker's own name",
        json.dumps({"markers": {**MAP_OK, "RUAR4": "RLAR1"}}),
        "report",
        r"ADL001DR1\.c3d: marker '\w+', column 'POINT:LABELS': label 'RLAR1' serves both \w+ and "
        r"\w+; expected one file label per drinklib marker",
    ),
    (
        "nested 100 deep",
        '{"markers": ' + "[" * 100 + "]" * 100 + "}",
        "err",
        r"map\.json: JSON nested 101 levels deep \(more than 32\); expected a marker-mapping JSON "
        r"object",
    ),
    (
        "not JSON",
        '{"markers": {"RUAR1": }',
        "err",
        r"map\.json: row 1, column '\d+': not JSON \(.*\); expected a marker-mapping JSON object",
    ),
]


@pytest.mark.parametrize("case, doc, where, line", MAP_CASES, ids=[c[0] for c in MAP_CASES])
def test_bad_marker_map_is_refused_on_one_line(tmp_path, capsys, case, doc, where, line):
    _labelled_c3d(tmp_path / "in" / "ADL001")
    mapping = tmp_path / "map.json"
    mapping.write_text(json.dumps({"markers": MAP_OK}))
    assert set(
        read_c3d(tmp_path / "in" / "ADL001" / "ADL001DR1.c3d", marker_map=MAP_OK).markers
    ) >= set(MAP_OK)
    mapping.write_text(doc)
    out = tmp_path / "out" / "lab.npz"
    assert (
        main(
            [
                "preprocess",
                "--source",
                "c3d",
                "--input",
                str(tmp_path / "in"),
                "--out",
                str(out),
                "--markers",
                str(mapping),
                "--no-progress",
            ]
        )
        == 2
    )
    err = _one_line(capsys.readouterr().err)
    assert not out.exists()
    if where == "err":  # the map itself is refused before any trial is read
        assert re.search(line, err), err
        assert not out.with_suffix(".report.json").exists()
    else:
        report = json.loads(out.with_suffix(".report.json").read_text())
        assert re.search(line, _one_line(report["rejected"][0]["error"])), report["rejected"][0][
            "error"
        ]


def test_marker_map_symlink_to_an_endless_file_is_refused(tmp_path, capsys):
    _labelled_c3d(tmp_path / "in" / "ADL001")
    mapping = tmp_path / "map.json"
    os.symlink("/dev/zero", mapping)
    out = tmp_path / "out" / "lab.npz"
    assert (
        main(
            [
                "preprocess",
                "--source",
                "c3d",
                "--input",
                str(tmp_path / "in"),
                "--out",
                str(out),
                "--markers",
                str(mapping),
                "--no-progress",
            ]
        )
        == 2
    )
    assert re.search(
        r"map\.json: larger than 1000000 bytes; expected a marker-mapping JSON",
        _one_line(capsys.readouterr().err),
    )
    assert _files_under(tmp_path / "out") == []


# ------------------------------------------------------------------------ names never become paths

BAD_NAMES = [  # (case, the name, what the line says about it)
    ("parent folder", "../evil", r"holds '\.\.'"),
    ("absolute path", "/tmp/drinklib-evil-abs", r"holds a '/'"),
    ("backslash", "a\\b", r"holds a '\\'"),
    ("NUL", "p\x00q", r"holds the control character"),
    ("newline", "p\nq", r"holds the control character"),
    ("dot", ".", r"'\.'"),
]


@pytest.mark.parametrize("case, name, says", BAD_NAMES, ids=[c[0] for c in BAD_NAMES])
def test_session_json_participant_is_a_name(tmp_path, capsys, case, name, says):
    trial = tmp_path / "in" / "P01_R1"
    trial.mkdir(parents=True)
    (trial / "upperarm.csv").write_text("")
    (trial / "session.json").write_text(
        json.dumps(
            {
                "participant": name,
                "hand": "R",
                "trial": 1,
                "segment_lengths_m": {"upperarm": 0.3, "forearm": 0.25, "hand": 0.08},
            }
        )
    )
    with pytest.raises(DataError) as exc:
        read_session_metadata(trial)
    line = _one_line(str(exc.value))
    assert re.search(
        rf"session\.json: column 'participant': .*{says}.*; expected a participant name", line
    ), line
    out = tmp_path / "out" / "imu.npz"
    assert (
        main(
            [
                "preprocess",
                "--source",
                "metamotion",
                "--input",
                str(tmp_path / "in"),
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 2
    )
    _one_line(capsys.readouterr().err)
    report = json.loads(out.with_suffix(".report.json").read_text())
    assert re.search(
        rf"session\.json: column 'participant': .*{says}", report["rejected"][0]["error"]
    )
    assert not out.exists()


@pytest.mark.parametrize(
    "file_name, says",
    [
        ("a..bDR1.c3d", r"column 'file name': 'a\.\.b' holds '\.\.'"),
        ("ADL\x01DR1.c3d", r"column 'file name': 'ADL\\x01' holds the control character"),
    ],
    ids=["dots", "control character"],
)
def test_participant_from_a_file_name_is_a_name(tmp_path, capsys, file_name, says):
    path = _c3d_file(tmp_path / "in" / "P")
    path.rename(path.with_name(file_name))
    out = tmp_path / "out" / "lab.npz"
    assert (
        main(
            [
                "preprocess",
                "--source",
                "c3d",
                "--input",
                str(tmp_path / "in"),
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 2
    )
    _one_line(capsys.readouterr().err)
    report = json.loads(out.with_suffix(".report.json").read_text())
    assert re.search(says, _one_line(report["rejected"][0]["error"])), report["rejected"][0][
        "error"
    ]
    assert not out.exists()


def _dataset_with(tmp_path: Path, key: str, name: str) -> Path:
    """A SYNTHETIC toy dataset NPZ whose first trial's ``key`` is ``name``, written raw
    (save_dataset itself refuses it)."""
    arrays = toy_dataset(
        np.random.default_rng(0), n_participants=3, trials_per_participant=3
    ).arrays()
    values = arrays[key].astype(object)
    values[values == values[0]] = name
    arrays[key] = values.astype(str)
    path = tmp_path / "bad.npz"
    atomic_write_npz(path, arrays)
    return path


DATASET_COMMANDS = {
    "headroom": lambda data, out: ["headroom", "--data", str(data), "--out", str(out), "--sizes"],
    "crossval": lambda data, out: [
        "crossval",
        "--data",
        str(data),
        "--out",
        str(out),
        "--seeds",
        "1",
    ],
}


@pytest.mark.parametrize("command", sorted(DATASET_COMMANDS))
@pytest.mark.parametrize(
    "key, name, says",
    [
        ("participant", "../evil", r"holds '\.\.'"),
        ("participant", "/tmp/drinklib-evil-abs", r"holds a '/'"),
        ("participant", "p\x00q", r"holds the control character"),
        ("hand", "R/x", r"holds a '/'"),
    ],
    ids=["parent", "absolute", "NUL", "hand path"],
)
def test_dataset_names_never_become_paths(tmp_path, capsys, command, key, name, says):
    data = _dataset_with(tmp_path, key, name)
    out = tmp_path / "out"
    before = set(_files_under(tmp_path))
    assert main(DATASET_COMMANDS[command](data, out)) == 2
    line = _one_line(capsys.readouterr().err)
    assert re.search(rf"bad\.npz: column '{key}\[0\]': .*{says}.*; expected a {key} name", line), (
        line
    )
    assert set(_files_under(tmp_path)) == before  # nothing written, inside --out or out of it
    assert not Path("/tmp/drinklib-evil-abs").exists() and not (tmp_path / "evil").exists()


def test_check_name_accepts_real_names_and_refuses_paths():
    for name in ("ADL001", "P01", "S-3_b", "R", "L", "Ünal"):
        assert check_name("x.json", name, column="participant") == name
    for name, says in [
        *((n, s) for _, n, s in BAD_NAMES),
        (" ", "an empty name"),
        (7, "int 7"),
        ("x" * 101, "a name of 101 characters"),
        ("a\u202eb", "control character"),
    ]:
        with pytest.raises(DataError, match=rf"x\.json: column 'participant': .*{says}"):
            check_name("x.json", name, column="participant")


# --------------------------------------------------------------------------- metrics CSVs


def _rows(t, x=None) -> str:
    x = np.sin(3 * np.asarray(t)) * 0.1 if x is None else x
    return "t,x,y,z\n" + "".join(
        f"{a!r},{b!r},0.0,0.2\n" for a, b in zip(map(float, t), map(float, x))
    )


def _with_row(text: str, row: int, line: str) -> str:
    lines = text.splitlines()
    lines[row - 1] = line
    return "\n".join(lines) + "\n"


T = np.arange(200) / 100.0
METRICS_CASES = [  # (case, CSV text, the line)
    (
        "nan",
        _with_row(_rows(T), 52, "0.5,0.1,nan,0.2"),
        r"row 52, column 'y': value 'nan' is not a finite number; expected seconds for t, metres",
    ),
    (
        "inf",
        _rows(T[:60]) + "0.6,inf,0.0,0.2\n",
        r"row 62, column 'x': value 'inf' is not a finite number",
    ),
    ("4 rows", _rows(T[:4]), r"only 4 data rows; expected at least 5"),
    (
        "time goes back",
        _rows(np.r_[T[:50], 0.3, T[51:]]),
        r"row 52, column 't': time 0\.3 s does not increase \(going back, after 0\.49 s\); "
        r"expected strictly increasing",
    ),
    (
        "time repeated",
        _rows(np.r_[T[:50], T[49], T[51:]]),
        r"row 52, column 't': time 0\.49 s does not increase \(repeated, after 0\.49 s\)",
    ),
    (
        "9000 s gap",
        _rows(np.r_[T, 9000.0]),
        r"row 202, column 't': time step 8998\.01 s differs from the median 0\.01 s; expected "
        r"steps within 10x",
    ),
    (
        "near-duplicate time",
        _rows(np.r_[T[:50], T[49] + 1e-9, T[50:]]),
        r"row 52, column 't': time step 1e-09 s differs from the median 0\.01 s; expected steps "
        r"within 10x",
    ),
    (
        "times in ms",
        _rows(T * 1000.0),
        r"column 't': median time step 10 s; expected seconds: a step of 1e-05\.\.1 s",
    ),
    (
        "t column twice",
        _rows(T).replace("t,x,y,z", "t,x,y,z,t", 1),
        r"row 1, column 't': column 't' 2 times; expected each of t, x, y, z once",
    ),
    ("NUL byte", _rows(T[:20]) + "\x00\x01", r"row 22: NUL byte \(binary file\?\)"),
    ("still", _rows(T, np.zeros(len(T))), r"column 'x': the path does not move"),
]


@pytest.mark.parametrize("case, text, line", METRICS_CASES, ids=[c[0] for c in METRICS_CASES])
def test_bad_metrics_csv_is_refused_on_one_line(tmp_path, capsys, case, text, line):
    path = tmp_path / "path.csv"
    path.write_text(text)
    out = tmp_path / "metrics.json"
    assert main(["metrics", "--traj", str(path), "--json", str(out)]) == 2
    err = _one_line(capsys.readouterr().err)
    assert re.search(rf"path\.csv: {line}", err), err
    assert _files_under(tmp_path) == [path]


def test_metrics_csv_over_the_size_limit_is_refused_unread(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("drinklib.io.trajectory_csv.MAX_BYTES", 1000)
    path = tmp_path / "path.csv"
    path.write_text(_rows(T))
    assert main(["metrics", "--traj", str(path), "--json", str(tmp_path / "m.json")]) == 2
    assert re.search(r"path\.csv: larger than 1000 bytes", _one_line(capsys.readouterr().err))
    assert _files_under(tmp_path) == [path]


def test_uneven_metrics_csv_within_the_step_ratio_still_reads(tmp_path, capsys):
    t = np.cumsum(np.r_[0.0, np.tile([0.005, 0.015], 100)])  # steps 3x apart: resampled
    path = tmp_path / "path.csv"
    path.write_text(_rows(t))
    assert main(["metrics", "--traj", str(path)]) == 0
    assert json.loads(capsys.readouterr().out)["resampled"]


# ----------------------------------------------------------------- pooled fit (synthetic features)


def _features(**odd) -> list[dict]:
    """Five SYNTHETIC trials' features, one cluster distance and one centroid distance, mm."""
    base = [
        {"UAR1-UAR2": (64.0 + d, SHAPE_FLOOR_MM), "SHO-UAR": (200.0 + 4 * d, CHAIN_FLOOR_MM)}
        for d in (0.0, 0.1, -0.1, 0.2, -0.05)
    ]
    for i, (name, value) in odd.items():
        base[int(i[1:])][name] = (value, base[0][name][1])
    return base


@pytest.mark.parametrize(
    "odd, flagged",
    [
        ({}, []),
        ({"i2": ("UAR1-UAR2", 640.0)}, [2]),  # x10
        ({"i0": ("UAR1-UAR2", 0.064)}, [0]),  # metres read as mm
        ({"i4": ("UAR1-UAR2", 68.0)}, []),  # within the 5 mm floor
        ({"i3": ("SHO-UAR", 330.0)}, [3]),  # a cluster swapped along the arm
        ({"i1": ("SHO-UAR", 240.0)}, []),  # within the 50 mm floor
    ],
    ids=["agree", "x10", "m as mm", "shape within floor", "chain", "chain within floor"],
)
def test_pool_disagreements(odd, flagged):
    features = _features(**{k: v for k, v in odd.items()})
    assert [d.index for d in disagreements(features)] == flagged
    assert disagreements(features[:2]) == [] and not pair_disagrees(_features()[:2])
    assert pair_disagrees([features[0], {**features[0], "UAR1-UAR2": (640.0, SHAPE_FLOOR_MM)}])


# --------------------------------------------------------------------------- pooled fit (real data)


def _scale_coordinates(text: str, factor: float) -> str:
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip().strip(",") == "Trajectories")
    out = lines[: start + 5]
    for line in lines[start + 5 :]:
        fields = line.split(",")
        out.append(
            line
            if not line.strip()
            else ",".join(
                fields[:2] + [f if not f.strip() else repr(float(f) * factor) for f in fields[2:]]
            )
        )
    return "\n".join(out) + "\n"


def _swap_clusters(text: str, a: str = "RUAR", b: str = "RLAR") -> str:
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip().strip(",") == "Trajectories")
    lines[start + 2] = (
        lines[start + 2].replace(f":{a}", ":@").replace(f":{b}", f":{a}").replace(":@", f":{b}")
    )
    return "\n".join(lines) + "\n"


BAD_TRIAL = "ADL001DR3.csv"
POOL_CASES = [  # (case, corrupt the trial's text)
    ("x10 with units still mm", lambda text: _scale_coordinates(text, 10.0)),
    ("cluster labels swapped", _swap_clusters),
    ("metres labelled mm", lambda text: _scale_coordinates(text, 1e-3)),
]


def _arm_copy(root: Path, source: Path, corrupt=None, drop: bool = False) -> Path:
    folder = root / "ADL001"
    folder.mkdir(parents=True)
    for path in sorted(source.glob("ADL001DR[0-9].csv")):
        if path.name == BAD_TRIAL and drop:
            continue
        text = path.read_text(encoding="utf-8-sig")
        (folder / path.name).write_text(
            corrupt(text) if corrupt and path.name == BAD_TRIAL else text
        )
    return root


@pytest.fixture(scope="module")
def arm_without_bad_trial(ue_adl_root, tmp_path_factory):
    """ADL001's right-arm trials but DR3, preprocessed: file name -> joints (150, 4, 3) m."""
    root = _arm_copy(tmp_path_factory.mktemp("without"), ue_adl_root / "ADL001", drop=True)
    preprocess_directory("ue-adl", root, root / "arm.npz", progress=False)
    with np.load(root / "arm.npz") as z:
        return {Path(f).name: j for f, j in zip(z["file"], z["joints"])}


@pytest.mark.parametrize("case, corrupt", POOL_CASES, ids=[c[0] for c in POOL_CASES])
def test_a_wrong_trial_leaves_its_arm_alone(
    ue_adl_root, arm_without_bad_trial, tmp_path, capsys, case, corrupt
):
    root = _arm_copy(tmp_path / "in", ue_adl_root / "ADL001", corrupt)
    out = tmp_path / "arm.npz"
    assert (
        main(
            [
                "preprocess",
                "--source",
                "ue-adl",
                "--input",
                str(root),
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    stdout = capsys.readouterr().out
    assert (
        f"{len(arm_without_bad_trial)} of {len(arm_without_bad_trial) + 1} drink trials written"
        in stdout
    )
    report = json.loads(out.with_suffix(".report.json").read_text())
    assert [Path(r["file"]).name for r in report["rejected"]] == [BAD_TRIAL]
    n = len(arm_without_bad_trial) + 1
    assert report["pooled_fit"] == [
        {
            "participant": "ADL001",
            "arm": "R",
            "trials": n,
            "pooled": n - 1,
            "left_out": 1,
            "fit": "pooled",
        }
    ]
    line = _one_line(report["rejected"][0]["error"])
    assert re.search(
        rf"{BAD_TRIAL}: left out of the pooled joint-centre fit of ADL001/R: \S+ [\d.]+ mm, the "
        r"median of the arm's \d trials [\d.]+ mm \(tolerance [\d.]+ mm\); expected cluster shapes",
        line,
    )
    with np.load(out) as z:
        got = {Path(f).name: j for f, j in zip(z["file"], z["joints"])}
    assert set(got) == set(arm_without_bad_trial)
    worst_mm = max(np.abs(got[k] - arm_without_bad_trial[k]).max() for k in got) * 1000.0
    assert worst_mm < 2.0
