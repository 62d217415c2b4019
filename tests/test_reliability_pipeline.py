"""Batch preprocessing keeps going: every bad trial is caught on its own, reported in the JSON
report with its named error, and the good trials beside it are written (issue 12, item 1).

MetaMotion batches are SYNTHETIC (:func:`drinklib.synth.protocol.generate_protocol`); the UE-ADL
batch copies real trials into a temporary folder and damages some of the copies.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from drinklib.cli import main
from drinklib.errors import DataError
from drinklib.prep import pipeline
from drinklib.prep.dataset import load_dataset
from drinklib.prep.pipeline import preprocess_directory
from drinklib.synth.protocol import generate_protocol


@pytest.fixture(scope="module")
def synthetic_trials(tmp_path_factory):
    """Five SYNTHETIC MetaMotion trial directories of one participant."""
    root = tmp_path_factory.mktemp("synth")
    return generate_protocol(root, seed=0, n_participants=1, n_bottles=1, n_demos=5).trial_dirs


def _copy(trials, tmp_path):
    root = tmp_path / "batch"
    dirs = []
    for d in trials:
        dst = root / d.name
        shutil.copytree(d, dst)
        dirs.append(dst)
    return root, dirs


def _first_csv(directory):
    return sorted(directory.glob("*.csv"))[0]


def test_metamotion_batch_reports_every_bad_trial_and_keeps_the_good(synthetic_trials, tmp_path):
    root, dirs = _copy(synthetic_trials, tmp_path)
    _first_csv(dirs[1]).write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))  # binary
    meta = json.loads((dirs[2] / "session.json").read_text())
    meta["trial"] = "abc"  # JSON type
    (dirs[2] / "session.json").write_text(json.dumps(meta))
    csv = _first_csv(dirs[3])  # time hole
    lines = csv.read_text().splitlines()
    (csv).write_text("\n".join(lines[:120] + lines[320:]) + "\n")
    out = tmp_path / "out.npz"
    report = preprocess_directory("metamotion", root, out, progress=False)
    assert report["n_found"] == 5 and report["n_accepted"] == 2 and report["n_rejected"] == 3
    rejected = {r["file"]: r["error"] for r in report["rejected"]}
    assert set(rejected) == {str(dirs[1]), str(dirs[2]), str(dirs[3])}
    assert "not UTF-8" in rejected[str(dirs[1])] or "NUL byte" in rejected[str(dirs[1])]
    assert "column 'trial': trial is a string" in rejected[str(dirs[2])]
    assert "rows are missing" in rejected[str(dirs[3])]
    assert not any(r.get("unexpected") for r in report["rejected"])
    on_disk = json.loads(out.with_suffix(".report.json").read_text())
    assert on_disk["rejected"] == report["rejected"]
    assert sorted(load_dataset(out).file.tolist()) == sorted([str(dirs[0]), str(dirs[4])])


def test_unexpected_exception_in_one_trial_is_reported_not_fatal(
    synthetic_trials, tmp_path, monkeypatch
):
    root, dirs = _copy(synthetic_trials[:3], tmp_path)
    real = pipeline.imu_to_joints

    def flaky(recording):
        if recording.directory == dirs[1]:
            raise np.linalg.LinAlgError("SVD did not converge")
        return real(recording)

    monkeypatch.setattr(pipeline, "imu_to_joints", flaky)
    report = preprocess_directory("metamotion", root, tmp_path / "out.npz", progress=False)
    assert report["n_accepted"] == 2
    (bad,) = report["rejected"]
    assert bad["unexpected"] is True and bad["file"] == str(dirs[1])
    assert bad["error"] == f"{dirs[1]}: unexpected LinAlgError: SVD did not converge"


def test_cli_all_bad_batch_is_one_line_and_writes_no_npz(synthetic_trials, tmp_path, capsys):
    root, dirs = _copy(synthetic_trials[:2], tmp_path)
    for d in dirs:
        (d / "session.json").write_text("{not json")
    out = tmp_path / "out.npz"
    assert (
        main(
            [
                "preprocess",
                "--source",
                "metamotion",
                "--input",
                str(root),
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "none of the 2 recordings could be used" in err
    assert not out.exists() and out.with_suffix(".report.json").is_file()
    assert not list(tmp_path.glob(".*.tmp"))


def test_ue_adl_batch_with_damaged_copies(ue_adl_root, tmp_path):
    participant = tmp_path / "ue-adl" / "ADL001"
    participant.mkdir(parents=True)
    good = ["ADL001DR1.csv", "ADL001DR2.csv", "ADL001DR3.csv"]
    for name in good:
        shutil.copy(ue_adl_root / "ADL001" / name, participant / name)
    lines = (ue_adl_root / "ADL001" / "ADL001DR4.csv").read_text(encoding="utf-8-sig").splitlines()
    cols = lines[100].split(",")
    cols[5] = "1e300"  # hung the Kabsch SVD for minutes
    (participant / "ADL001DR4.csv").write_text(
        "\n".join(lines[:100] + [",".join(cols)] + lines[101:]) + "\n"
    )
    i = next(k for k, line in enumerate(lines) if line.strip().strip(",") == "Trajectories")
    mm_as_m = list(lines)
    mm_as_m[i + 4] = mm_as_m[i + 4].replace("mm", "m")  # a 274 m upper arm
    (participant / "ADL001DR5.csv").write_text("\n".join(mm_as_m) + "\n")
    report = preprocess_directory(
        "ue-adl", tmp_path / "ue-adl", tmp_path / "real.npz", progress=False
    )
    assert report["n_accepted"] == 3 and report["n_rejected"] == 2
    errors = {r["file"].rsplit("/", 1)[-1]: r["error"] for r in report["rejected"]}
    assert (
        "position 1e+300 m" in errors["ADL001DR4.csv"]
        or "position 1e+297 m" in errors["ADL001DR4.csv"]
    )
    assert "millimetres labelled 'm'" in errors["ADL001DR5.csv"]
    assert not any(r.get("unexpected") for r in report["rejected"])


def test_npz_and_report_are_one_set(synthetic_trials, tmp_path, monkeypatch):
    root, dirs = _copy(synthetic_trials[:2], tmp_path)
    out = tmp_path / "out.npz"
    preprocess_directory("metamotion", root, out, progress=False)
    assert out.is_file() and out.with_suffix(".report.json").is_file()
    for d in dirs:  # a rerun where nothing is usable any more
        (d / "session.json").write_text("[]")
    with pytest.raises(DataError, match="none of the 2 recordings"):
        preprocess_directory("metamotion", root, out, progress=False)
    assert not out.exists()  # the old NPZ does not stay beside the new report
    assert json.loads(out.with_suffix(".report.json").read_text())["n_accepted"] == 0
