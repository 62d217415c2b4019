"""C3D input: files written from real UE-ADL CSVs with ezc3d give the CSV path's joints (< 1 mm)."""

from __future__ import annotations

import json
from dataclasses import replace

import ezc3d
import numpy as np
import pytest
from drinklib.cli import main
from drinklib.errors import DataError
from drinklib.io.c3d import read_c3d, read_c3d_static, read_marker_map, write_c3d
from drinklib.io.ue_adl import read_static_trial, read_vicon_csv
from drinklib.prep.dataset import load_dataset
from drinklib.prep.pipeline import preprocess_directory
from drinklib.reconstruct.mocap import mocap_to_joints

PARTICIPANT = "ADL002"


@pytest.fixture(scope="module")
def c3d_tree(tmp_path_factory, ue_adl_root):
    """ADL002's drinking and static trials, read from the real CSVs and written as C3D (Subject:
    prefix, mm)."""
    root = tmp_path_factory.mktemp("c3d")
    for src in sorted((ue_adl_root / PARTICIPANT).glob(f"{PARTICIPANT}D[RL][0-9].csv")):
        trial = read_vicon_csv(src, required=())
        write_c3d(root / PARTICIPANT / f"{src.stem}.c3d", trial, subject=PARTICIPANT)
    static = read_static_trial(ue_adl_root / PARTICIPANT / f"{PARTICIPANT}_static.csv")
    write_c3d(root / PARTICIPANT / f"{PARTICIPANT}_static.c3d", static, subject=PARTICIPANT)
    return root


def test_c3d_gives_the_csv_joints(c3d_tree, ue_adl_root):
    csv = read_vicon_csv(ue_adl_root / PARTICIPANT / f"{PARTICIPANT}DR1.csv")
    c3d = read_c3d(c3d_tree / PARTICIPANT / f"{PARTICIPANT}DR1.c3d")
    assert (c3d.participant, c3d.hand, c3d.trial, c3d.task) == (PARTICIPANT, "R", 1, "drink")
    assert c3d.rate_hz == csv.rate_hz and np.array_equal(c3d.frame, csv.frame)
    assert c3d.filled == csv.filled
    a, b = mocap_to_joints(csv).joints, mocap_to_joints(c3d).joints
    assert a.shape == b.shape and np.abs(a - b).max() < 1e-3  # measured: ~1e-6 mm (float32 storage)


def test_labels_without_prefix_metres_and_occlusions(tmp_path, ue_adl_root):
    """No Subject: prefix, POINT:UNITS m, POINT:RATE 120 Hz, and occluded samples (residual -1) as
    gaps filled like the CSV's."""
    src = read_vicon_csv(ue_adl_root / PARTICIPANT / f"{PARTICIPANT}DL2.csv", required=())
    markers = {k: v.copy() for k, v in src.markers.items()}
    markers["LUAR2"][100:110] = np.nan  # a 10-frame occlusion
    holed = replace(src, markers=markers, rate_hz=120.0)
    path = write_c3d(tmp_path / f"{PARTICIPANT}DL2.c3d", holed, unit="m")
    raw = ezc3d.c3d(str(path))
    assert raw["parameters"]["POINT"]["UNITS"]["value"][0] == "m"
    assert raw["parameters"]["POINT"]["LABELS"]["value"][0] == next(iter(markers))  # no prefix
    assert (
        raw["data"]["meta_points"]["residuals"][0, list(markers).index("LUAR2"), 100:110] < 0
    ).all()
    trial = read_c3d(path)
    assert trial.rate_hz == 120.0
    assert trial.filled["LUAR2"] == [(int(src.frame[100]), int(src.frame[109]))]
    assert np.isfinite(trial.markers["LUAR2"]).all()
    np.testing.assert_allclose(trial.markers["LUAR2"][:100], src.markers["LUAR2"][:100], atol=1e-6)


def test_preprocess_c3d_matches_csv(c3d_tree, ue_adl_root, tmp_path):
    """Same trials, naming, segmentation and anatomical check from C3D as from the CSVs (< 1 mm)."""
    csv_root = tmp_path / "csv"
    (csv_root / PARTICIPANT).mkdir(parents=True)
    for src in sorted((ue_adl_root / PARTICIPANT).glob(f"{PARTICIPANT}[D_]*.csv")):
        if "angles" not in src.name:
            (csv_root / PARTICIPANT / src.name).symlink_to(src)
    a = preprocess_directory("ue-adl", csv_root, tmp_path / "csv.npz", progress=False)
    b = preprocess_directory("c3d", c3d_tree, tmp_path / "c3d.npz", progress=False)
    assert (
        b["source"] == "c3d"
        and b["n_accepted"] == a["n_accepted"] > 0
        and b["n_rejected"] == a["n_rejected"]
    )
    da, db = load_dataset(tmp_path / "csv.npz"), load_dataset(tmp_path / "c3d.npz")
    assert [f.rsplit("/", 1)[-1][:-4] for f in da.file] == [
        f.rsplit("/", 1)[-1][:-4] for f in db.file
    ]
    np.testing.assert_array_equal(da.events, db.events)
    assert np.abs(da.joints - db.joints).max() < 1e-3
    ca = {(r["arm"], r["joint"]): r["distance_mm"] for r in a["anatomical_check"]}
    cb = {(r["arm"], r["joint"]): r["distance_mm"] for r in b["anatomical_check"]}
    assert set(ca) == set(cb) == {(arm, j) for arm in "RL" for j in ("elbow", "wrist")}
    assert all(abs(ca[k] - cb[k]) < 0.1 for k in ca)


def test_marker_map_for_another_lab(tmp_path, ue_adl_root, capsys):
    """Another lab's labels, mapped onto drinklib's by a JSON file (``--markers``), give the same
    joints."""
    src = read_vicon_csv(ue_adl_root / PARTICIPANT / f"{PARTICIPANT}DR3.csv", required=())
    theirs = {
        f"{name}": f"lab_{name.lower()}"
        for name in src.markers
        if name[1:4] in ("SHO", "UAR", "LAR")
    }
    renamed = replace(src, markers={theirs.get(k, k): v for k, v in src.markers.items()})
    root = tmp_path / "lab"
    write_c3d(root / "P1" / f"{PARTICIPANT}DR3.c3d", renamed, subject="Lab01")
    with pytest.raises(
        DataError, match=r"marker 'RSHO1', column 'POINT:LABELS': required marker not in the file"
    ):
        read_c3d(root / "P1" / f"{PARTICIPANT}DR3.c3d")
    mapping = tmp_path / "map.json"
    mapping.write_text(json.dumps({"markers": theirs}))
    with pytest.raises(DataError, match=r"marker \"RSHO1 \(mapped to 'RACR1'\)\""):
        read_c3d(root / "P1" / f"{PARTICIPANT}DR3.c3d", marker_map={"RSHO1": "RACR1"})
    got = read_c3d(root / "P1" / f"{PARTICIPANT}DR3.c3d", marker_map=read_marker_map(mapping))
    want = read_vicon_csv(ue_adl_root / PARTICIPANT / f"{PARTICIPANT}DR3.csv")
    assert np.abs(mocap_to_joints(got).joints - mocap_to_joints(want).joints).max() < 1e-3
    out = tmp_path / "lab.npz"
    assert (
        main(
            [
                "preprocess",
                "--source",
                "c3d",
                "--input",
                str(root),
                "--out",
                str(out),
                "--markers",
                str(mapping),
                "--no-progress",
            ]
        )
        == 0
    )
    assert "1 of 1 drink trials written" in capsys.readouterr().out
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
                "--markers",
                str(mapping),
                "--no-progress",
            ]
        )
        == 2
    )
    assert "a marker mapping with source 'ue-adl'" in capsys.readouterr().err


@pytest.mark.parametrize(
    "doc, match",
    [
        ("{not json", r"map\.json: row 1, column '2': not JSON"),
        ('{"mapping": {}}', r"column 'markers': no 'markers' object"),
        ('{"markers": {"RSHOULDER": "x"}}', r"column 'markers.RSHOULDER': unknown drinklib marker"),
        ('{"markers": {"RSHO1": ""}}', r"column 'markers.RSHO1': label ''"),
        ('{"markers": {"RSHO1": "a", "RSHO2": "a"}}', r"label 'a' used for RSHO1 and RSHO2"),
    ],
)
def test_bad_marker_map(tmp_path, doc, match):
    path = tmp_path / "map.json"
    path.write_text(doc)
    with pytest.raises(DataError, match=match):
        read_marker_map(path)


def test_bad_c3d_files(tmp_path, ue_adl_root, capsys):
    garbage = tmp_path / "ADL009DR1.c3d"
    garbage.write_bytes(b"not a c3d file at all" * 10)
    with pytest.raises(DataError, match=r"ADL009DR1\.c3d: cannot read as C3D"):
        read_c3d(garbage)
    with pytest.raises(DataError, match="cannot tell participant"):
        read_c3d(tmp_path / "walk.c3d")
    src = read_vicon_csv(ue_adl_root / PARTICIPANT / f"{PARTICIPANT}DR1.csv", required=())
    path = write_c3d(tmp_path / "ADL002DR1.c3d", src)
    raw = ezc3d.c3d(str(path))
    raw["parameters"]["POINT"]["UNITS"]["value"] = ["inch"]
    raw.write(str(path))
    with pytest.raises(
        DataError, match=r"column 'POINT:UNITS': unit 'inch'; expected mm or cm or m"
    ):
        read_c3d(path)
    # Nothing usable: the batch run says so in one line (non-zero exit), no traceback.
    assert (
        main(
            [
                "preprocess",
                "--source",
                "c3d",
                "--input",
                str(tmp_path),
                "--out",
                str(tmp_path / "x.npz"),
                "--no-progress",
            ]
        )
        != 0
    )
    err = capsys.readouterr().err
    assert "none of the 2 recordings could be used" in err and "Traceback" not in err


def test_c3d_static_trial(c3d_tree):
    static = read_c3d_static(c3d_tree / PARTICIPANT / f"{PARTICIPANT}_static.c3d")
    assert (
        static.task == "static" and static.participant == PARTICIPANT and "RLEP" in static.markers
    )
