"""Batch preprocessing: real UE-ADL trials in, the dataset contract out; bad files reported."""

from __future__ import annotations

import json

import numpy as np
import pytest
from drinklib.cli import main
from drinklib.conventions import N_RETURN, N_SAMPLES, NODE_NAMES
from drinklib.errors import DataError
from drinklib.prep.dataset import load_dataset
from drinklib.prep.pipeline import preprocess_directory


@pytest.fixture(scope="module")
def small_ue_adl(tmp_path_factory, ue_adl_root):
    """Two real participants (linked, not copied; only ADL002 with its static trial) plus one
    truncated and one column-less file."""
    root = tmp_path_factory.mktemp("ue-adl")
    (root / "ADLinfo.xlsx").symlink_to(ue_adl_root / "ADLinfo.xlsx")
    for participant in ("ADL002", "ADL007"):
        (root / participant).mkdir()
        for src in sorted((ue_adl_root / participant).glob(f"{participant}D[RL][12].csv")):
            (root / participant / src.name).symlink_to(src)
    (root / "ADL002" / "ADL002_static.csv").symlink_to(ue_adl_root / "ADL002" / "ADL002_static.csv")
    broken = root / "ADL099"
    broken.mkdir()
    lines = (ue_adl_root / "ADL002" / "ADL002DR1.csv").read_text(encoding="utf-8-sig").splitlines()
    (broken / "ADL099DR1.csv").write_text(
        "\ufeff" + "\n".join(lines[:300] + [lines[300][:40]]) + "\n", encoding="utf-8"
    )
    header_only = "\n".join(lines[:5]) + "\n"
    (broken / "ADL099DR2.csv").write_text(header_only, encoding="utf-8")
    return root


@pytest.fixture(scope="module")
def processed(small_ue_adl, tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "small.npz"
    report = preprocess_directory("ue-adl", small_ue_adl, out, progress=False)
    return out, report


def test_good_trials_become_the_dataset_contract(processed):
    out, report = processed
    assert report["n_found"] == 10 and report["n_accepted"] == 8 and report["n_rejected"] == 2
    ds = load_dataset(out)
    raw = np.load(out)
    assert raw["joints"].dtype == np.float32 and raw["joints"].shape == (8, N_SAMPLES, 4, 3)
    assert raw["return_joints"].shape == (8, N_RETURN, 4, 3)
    assert tuple(raw["node_names"]) == NODE_NAMES
    assert set(raw["participant"]) == {"ADL002", "ADL007"}
    assert set(raw["hand"]) == {"R", "L"}
    np.testing.assert_array_equal(raw["mirrored"], raw["hand"] == "L")
    assert not raw["synthetic"].any() and str(raw["source"]) == "ue-adl"
    # bottle = hand node at the grasp = the last reach sample; the mouth is above the bottle
    np.testing.assert_allclose(raw["bottle"], raw["joints"][:, 29, 3], atol=1e-6)
    assert (raw["mouth"][:, 2] - raw["bottle"][:, 2] > 0.15).all()
    # events are ordered and the phase durations agree with them
    events = raw["events"]
    assert (np.diff(events, axis=1) > 0).all()
    np.testing.assert_allclose(
        raw["phase_durations_s"][:, 0], (events[:, 1] - events[:, 0]) / raw["rate_hz"], atol=1e-4
    )
    assert len(ds) == 8


def test_every_bad_file_is_reported_with_its_place(processed, small_ue_adl):
    _, report = processed
    rejected = {item["file"]: item["error"] for item in report["rejected"]}
    truncated = str(small_ue_adl / "ADL099" / "ADL099DR1.csv")
    header_only = str(small_ue_adl / "ADL099" / "ADL099DR2.csv")
    assert set(rejected) == {truncated, header_only}
    assert rejected[truncated].startswith(truncated) and "row 301" in rejected[truncated]
    assert rejected[header_only].startswith(header_only)


def test_report_quotes_segment_lengths_against_adlinfo(processed):
    out, report = processed
    on_disk = json.loads(out.with_suffix(".report.json").read_text())
    assert on_disk["n_accepted"] == report["n_accepted"]
    for segment in ("upperarm", "forearm"):
        stats = on_disk["reconstruction"][f"length_error_mm.{segment}"]
        assert stats["n"] == 8 and abs(stats["median"]) < 80


def test_report_task_and_anatomical_check(processed):
    """The task is recorded; the participant with a static trial gets the check, the other none."""
    out, report = processed
    assert report["task"] == "drink" and set(load_dataset(out).task) == {"drink"}
    assert report["centres"] == "functional" and not report["anatomical_errors"]
    assert {(r["participant"], r["arm"], r["joint"]) for r in report["anatomical_check"]} == {
        ("ADL002", arm, joint) for arm in "RL" for joint in ("elbow", "wrist")
    }
    assert set(report["anatomical_summary"]) == {"elbow", "wrist"}
    assert all(r["distance_mm"] > 0 for r in report["anatomical_check"])


def test_anatomical_centres_need_the_static_trial(small_ue_adl, processed, tmp_path):
    """--centres anatomical: ADL002 is rebuilt on its epicondyle/styloid midpoints, ADL007 (no
    static trial) is rejected trial by trial with the reason."""
    functional = load_dataset(processed[0])
    out = tmp_path / "anat.npz"
    report = preprocess_directory("ue-adl", small_ue_adl, out, progress=False, centres="anatomical")
    ds = load_dataset(out)
    assert set(ds.participant) == {"ADL002"} and len(ds) == 4
    no_static = [r for r in report["rejected"] if "ADL007" in r["file"]]
    assert len(no_static) == 4 and all(
        "no static trial ADL007_static.csv" in r["error"] for r in no_static
    )
    same = functional.participant == "ADL002"
    elbow_shift = np.linalg.norm(ds.joints[:, :, 1] - functional.joints[same][:, :, 1], axis=-1)
    assert (
        1.0 < np.median(elbow_shift) * 1000 < 40.0
    )  # the two elbow centres differ, by anatomy's margin


def test_empty_directory_is_a_clear_error(tmp_path):
    with pytest.raises(DataError, match="no recordings found"):
        preprocess_directory("ue-adl", tmp_path, tmp_path / "x.npz", progress=False)


def test_nothing_is_written_when_every_file_is_bad(tmp_path, small_ue_adl):
    only_bad = tmp_path / "bad"
    (only_bad / "ADL099").mkdir(parents=True)
    for f in (small_ue_adl / "ADL099").iterdir():
        (only_bad / "ADL099" / f.name).write_bytes(f.read_bytes())
    out = tmp_path / "none.npz"
    with pytest.raises(DataError, match="none of the 2 recordings"):
        preprocess_directory("ue-adl", only_bad, out, progress=False)
    assert not out.exists()
    assert json.loads(out.with_suffix(".report.json").read_text())["n_rejected"] == 2
    assert not list(tmp_path.glob("**/*.tmp"))


def test_cli_reports_rejections_and_exits_zero(tmp_path, small_ue_adl, capsys):
    out = tmp_path / "cli.npz"
    code = main(
        [
            "preprocess",
            "--source",
            "ue-adl",
            "--input",
            str(small_ue_adl),
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    printed = capsys.readouterr().out
    assert code == 0 and out.exists()
    assert "8 of 10 drink trials" in printed and printed.count("rejected:") == 2
    assert printed.count("anatomical check, ") == 2  # elbow and wrist medians


def test_cli_error_exit_code_names_the_directory(tmp_path, capsys):
    code = main(
        [
            "preprocess",
            "--source",
            "metamotion",
            "--input",
            str(tmp_path / "missing"),
            "--out",
            str(tmp_path / "x.npz"),
            "--no-progress",
        ]
    )
    assert code == 2
    assert str(tmp_path / "missing") in capsys.readouterr().err
