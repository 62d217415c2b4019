"""Faults: a full disk or a permission error ends in one line and exit code 4 with no partial or
temporary file left, a command's outputs are atomic as a set, ``--resume`` cleans stale
temporaries, and degenerate inputs to train / metrics end in one line (issue 12, item 4).

A full disk is simulated by making ``os.fsync`` (every drinklib write flushes and syncs before
its rename) raise ``OSError(ENOSPC)``; a permission error by making ``tempfile.mkstemp`` raise
``PermissionError(EACCES)`` (the tests may run as root, for whom chmod does not deny). Data are
SYNTHETIC (toy dataset, synthetic protocol).
"""

from __future__ import annotations

import errno
import json
import os

import numpy as np
import pytest
import torch
from drinklib import fileio
from drinklib.cli import main
from drinklib.prep.dataset import save_dataset, toy_dataset
from drinklib.synth.protocol import generate_protocol

torch.set_num_threads(1)
EXPORT_NAMES = (
    "drink_joints.csv",
    "drink_tool.csv",
    "drink_servo.csv",
    "drink.script",
    "drink_rtde_play.py",
    "retarget.npz",
)


def _disk_full(*_):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def _denied(*_, dir=None, **__):
    raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(dir))


def _run(args, capsys):
    code = main(args)
    return code, capsys.readouterr().err


def _leftovers(root):
    return sorted(
        p.relative_to(root).as_posix() for p in root.rglob("*") if p.name.endswith(".tmp")
    )


@pytest.fixture(scope="module")
def toy_npz(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("toy")
    ds = toy_dataset(np.random.default_rng(3), 2, 2)
    np.savez(tmp / "human.npz", joints=ds.joints[0].astype(float))
    return save_dataset(tmp / "toy.npz", **ds.arrays()), tmp / "human.npz"


@pytest.fixture
def path_csv(tmp_path):
    t = np.arange(200) / 100.0
    rows = "".join(f"{a:.2f},{0.1 * np.sin(a)},{0.05 * a},0.3\n" for a in t)
    (tmp_path / "path.csv").write_text("t,x,y,z\n" + rows)
    return tmp_path / "path.csv"


@pytest.mark.parametrize(
    "fault, patch, text",
    [
        ("disk full", "os.fsync", "No space left on device"),
        ("permission", "tempfile.mkstemp", "Permission denied"),
    ],
)
def test_metrics_json_fault_one_line_nothing_left(
    path_csv, tmp_path, capsys, monkeypatch, fault, patch, text
):
    out = tmp_path / "m" / "metrics.json"
    monkeypatch.setattr(patch, _disk_full if fault == "disk full" else _denied)
    code, err = _run(["metrics", "--traj", str(path_csv), "--json", str(out)], capsys)
    assert code == 4 and text in err and err.count("\n") == 1, err
    assert not out.exists() and not _leftovers(tmp_path)


def test_retarget_disk_full_leaves_no_set_and_no_stale_set(toy_npz, tmp_path, capsys, monkeypatch):
    out = tmp_path / "robot"
    assert _run(["retarget", "--traj", str(toy_npz[1]), "--out", str(out)], capsys)[0] == 0
    assert all((out / n).is_file() for n in EXPORT_NAMES)
    monkeypatch.setattr("os.fsync", _disk_full)
    code, err = _run(["retarget", "--traj", str(toy_npz[1]), "--out", str(out)], capsys)
    assert code == 4 and "No space left on device" in err and err.count("\n") == 1
    # All or nothing: neither new CSVs without their script nor the earlier (now unmatched) set.
    assert not any((out / n).exists() for n in EXPORT_NAMES) and not _leftovers(tmp_path)


def test_rename_failure_midway_leaves_nothing(tmp_path, monkeypatch):
    real = os.replace
    calls = []

    def flaky(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(errno.EIO, "I/O error")
        return real(src, dst)

    monkeypatch.setattr(os, "replace", flaky)
    with pytest.raises(OSError, match="I/O error"):
        fileio.write_file_set(tmp_path, {"a.csv": "1\n", "b.script": "2\n", "c.py": "3\n"})
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_preprocess_disk_full(tmp_path, capsys, monkeypatch):
    generate_protocol(tmp_path / "syn", seed=0, n_participants=1, n_bottles=1, n_demos=2)
    monkeypatch.setattr("os.fsync", _disk_full)
    out = tmp_path / "out" / "syn.npz"
    code, err = _run(
        [
            "preprocess",
            "--source",
            "metamotion",
            "--input",
            str(tmp_path / "syn"),
            "--out",
            str(out),
            "--no-progress",
        ],
        capsys,
    )
    assert code == 4 and "No space left on device" in err and err.count("\n") == 1
    assert not out.exists() and not _leftovers(tmp_path / "out")


def test_train_disk_full_then_resume_cleans_temporaries(toy_npz, tmp_path, capsys, monkeypatch):
    run = tmp_path / "run"
    with monkeypatch.context() as m:
        m.setattr("os.fsync", _disk_full)
        code, err = _run(
            ["train", "--data", str(toy_npz[0]), "--out", str(run), "--epochs", "1", "--quiet"],
            capsys,
        )
    assert code == 4 and "No space left on device" in err and err.count("\n") == 1
    assert not _leftovers(tmp_path)
    assert (
        _run(
            ["train", "--data", str(toy_npz[0]), "--out", str(run), "--epochs", "1", "--quiet"],
            capsys,
        )[0]
        == 0
    )
    stale = run / ".model.pt.k1ll3d.tmp"  # what a kill between write and rename leaves
    stale.write_bytes(b"partial")
    code, err = _run(
        [
            "train",
            "--data",
            str(toy_npz[0]),
            "--out",
            str(run),
            "--epochs",
            "2",
            "--quiet",
            "--resume",
        ],
        capsys,
    )
    assert code == 0, err
    assert not stale.exists() and not _leftovers(run)


def test_resume_without_config_json_one_line(toy_npz, tmp_path, capsys):
    run = tmp_path / "run"
    assert (
        _run(
            ["train", "--data", str(toy_npz[0]), "--out", str(run), "--epochs", "1", "--quiet"],
            capsys,
        )[0]
        == 0
    )
    (run / "config.json").unlink()
    code, err = _run(
        [
            "train",
            "--data",
            str(toy_npz[0]),
            "--out",
            str(run),
            "--epochs",
            "2",
            "--quiet",
            "--resume",
        ],
        capsys,
    )
    assert code == 2 and "config.json" in err and err.count("\n") == 1, err


def test_zero_trial_npz_one_line(tmp_path, capsys):
    ds = toy_dataset(np.random.default_rng(0), 1, 2)
    zero = {
        k: (v[:0] if isinstance(v, np.ndarray) and v.ndim >= 1 and len(v) == len(ds) else v)
        for k, v in ds.arrays().items()
    }
    save_dataset(tmp_path / "zero.npz", **zero)
    code, err = _run(
        [
            "train",
            "--data",
            str(tmp_path / "zero.npz"),
            "--out",
            str(tmp_path / "run"),
            "--epochs",
            "1",
            "--quiet",
        ],
        capsys,
    )
    assert code == 2 and "zero.npz" in err and err.count("\n") == 1, err


@pytest.mark.parametrize(
    "values, message", [("flat", "the path does not move"), ("1e308", "is implausibly large")]
)
def test_metrics_degenerate_path_one_line(tmp_path, capsys, values, message):
    t = np.arange(100) / 100.0
    x = np.full(100, 0.1) if values == "flat" else 0.1 * t
    cells = [f"{v}" for v in x]
    if values == "1e308":
        cells[5] = "1e308"
    (tmp_path / "p.csv").write_text(
        "t,x,y,z\n" + "".join(f"{a},{c},0.2,0.3\n" for a, c in zip(t, cells))
    )
    code, err = _run(["metrics", "--traj", str(tmp_path / "p.csv")], capsys)
    assert code == 2 and message in err and err.count("\n") == 1, err


def test_debug_shows_the_traceback(path_csv, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("os.fsync", _disk_full)
    code = main(["--debug", "metrics", "--traj", str(path_csv), "--json", str(tmp_path / "m.json")])
    err = capsys.readouterr().err
    assert (
        code == 4
        and "Traceback (most recent call last)" in err
        and "No space left on device" in err
    )


def test_unexpected_error_is_one_line_exit_1(path_csv, capsys, monkeypatch):
    def broken(*_):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr("drinklib.commands.metrics.trajectory_metrics", broken)
    code, err = _run(["metrics", "--traj", str(path_csv)], capsys)
    assert code == 1 and err.count("\n") == 1 and "internal error ZeroDivisionError" in err


@pytest.mark.parametrize(
    "key, value", [("input_frames", 0), ("output_frames", "30"), ("n_nodes", -4)]
)
def test_run_config_bad_model_size_one_line(toy_npz, tmp_path, capsys, key, value):
    run = tmp_path / "run"
    assert (
        _run(
            ["train", "--data", str(toy_npz[0]), "--out", str(run), "--epochs", "1", "--quiet"],
            capsys,
        )[0]
        == 0
    )
    config = json.loads((run / "config.json").read_text())
    config["model_config"][key] = value
    (run / "config.json").write_text(json.dumps(config))
    code, err = _run(
        [
            "evaluate",
            "--run",
            str(run),
            "--data",
            str(toy_npz[0]),
            "--json",
            str(tmp_path / "e.json"),
        ],
        capsys,
    )
    assert code == 2 and "config.json" in err and key in err and err.count("\n") == 1, err
    assert not (tmp_path / "e.json").exists()


@pytest.mark.parametrize("content", [b"PK\x03\x04not a zip", b"garbage\n", b""])
def test_train_damaged_npz_one_line(tmp_path, capsys, content):
    (tmp_path / "bad.npz").write_bytes(content)
    code, err = _run(
        [
            "train",
            "--data",
            str(tmp_path / "bad.npz"),
            "--out",
            str(tmp_path / "run"),
            "--epochs",
            "1",
            "--quiet",
        ],
        capsys,
    )
    assert code == 2 and "bad.npz" in err and err.count("\n") == 1, err
    assert not (tmp_path / "run").exists() or not _leftovers(tmp_path / "run")
