"""Each command's outputs are atomic as a set (issue 12, item 4): a full disk at the k-th write
of ``train``, ``evaluate``, ``generate``, ``crossval``, ``synth`` and ``metrics`` ends in one line
and exit code 4, leaves none of the command's outputs (or, for ``train``, the previous epoch's
complete, resumable set) and no temporary; an earlier set in the same place is left untouched;
a SIGTERM mid-way leaves nothing either.

A full disk is simulated by making the k-th ``os.fsync`` (every drinklib write flushes and syncs
before its rename) raise ``OSError(ENOSPC)``; k runs over the first, a middle and the last write
of a successful run, counted in the same test. Data are SYNTHETIC (toy dataset, synthetic
protocol); models are tiny.
"""

from __future__ import annotations

import csv
import errno
import functools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from drinklib.analysis.comparison import discriminate_methods
from drinklib.cli import main
from drinklib.commands import metrics as metrics_command
from drinklib.fileio import TERMINATION_REQUESTED, FileSet, request_termination
from drinklib.learn.personalise import PRIOR_FILE
from drinklib.learn.run import TrainConfig
from drinklib.learn.train import train
from drinklib.prep.dataset import save_dataset, toy_dataset
from drinklib.studies import crossval as crossval_module
from drinklib.studies import naturalness as naturalness_module
from drinklib.studies.crossval import MODEL

torch.set_num_threads(1)
REAL_FSYNC = os.fsync
TINY_MODEL = {"channels": [3, 16, 8, 16, 3], "decoder_layers": 2}
TINY = TrainConfig(
    model="ar-stsgcn",
    epochs=3,
    batch_size=8,
    patience=10,
    holdout_participants=("TOY004",),
    model_config=TINY_MODEL,
)
RUN_SET = ("model.pt", "config.json", "log.csv", "train_config.json", "checkpoint.pt")
try:  # the population predictor's settings, written just before the prior (one write each)
    from drinklib.learn.population import POPULATION_FILE

    AFTER_RUN: tuple[str, ...] = (POPULATION_FILE, PRIOR_FILE)
except ImportError:  # a tree without the population predictor: the prior alone
    AFTER_RUN = (PRIOR_FILE,)
"""Files ``drinklib train`` writes after the finished run, in order, one synced write each."""


def _after_run_files(k: int, n: int) -> list[str]:
    """What is left of :data:`AFTER_RUN` when write ``k`` of ``n`` fails at or after it."""
    return list(AFTER_RUN[: max(k - (n - len(AFTER_RUN)) - 1, 0)])


class DiskFullAt:
    """``os.fsync`` that fails with ENOSPC at call ``k`` (never for k = None) and counts calls."""

    def __init__(self, k: int | None = None):
        self.k, self.calls = k, 0

    def __call__(self, fd):
        self.calls += 1
        if self.calls == self.k:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return REAL_FSYNC(fd)


def _leftovers(root: Path) -> list[str]:
    """Temporaries and staging folders (hidden ``*.tmp``) anywhere under ``root``."""
    return sorted(
        p.relative_to(root).as_posix() for p in root.rglob("*") if p.name.endswith(".tmp")
    )


def _files(root: Path) -> dict[str, bytes]:
    return (
        {
            p.relative_to(root).as_posix(): p.read_bytes()
            for p in sorted(root.rglob("*"))
            if p.is_file()
        }
        if root.exists()
        else {}
    )


def _writes(monkeypatch, argv) -> int:
    """Run ``argv`` successfully and return how many files it synced."""
    counter = DiskFullAt()
    monkeypatch.setattr("os.fsync", counter)
    assert main(argv) == 0
    monkeypatch.setattr("os.fsync", REAL_FSYNC)
    return counter.calls


def _disk_full_at(monkeypatch, capsys, k, argv) -> None:
    """Run ``argv`` with the disk full at write ``k``: exit 4 and one line naming ENOSPC."""
    capsys.readouterr()
    monkeypatch.setattr("os.fsync", DiskFullAt(k))
    code = main(argv)
    monkeypatch.setattr("os.fsync", REAL_FSYNC)
    err = capsys.readouterr().err
    assert code == 4 and "No space left on device" in err and err.count("\n") == 1, (k, code, err)
    assert "Traceback" not in err


def _checkpoints(n: int) -> list[int]:
    return sorted({1, (n + 1) // 2, n})


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    ds = toy_dataset(np.random.default_rng(7), n_participants=4, trials_per_participant=6)
    return save_dataset(tmp_path_factory.mktemp("data") / "toy.npz", **ds.arrays())


@pytest.fixture(scope="module")
def config_json(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "tiny.json"
    path.write_text(
        json.dumps(
            {
                "model_config": TINY_MODEL,
                "batch_size": 8,
                "patience": 10,
                "holdout_participants": ["TOY004"],
            }
        )
    )
    return path


@pytest.fixture(scope="module")
def run_dir(data, tmp_path_factory):
    return train(TINY, data, tmp_path_factory.mktemp("runs") / "run", progress=False)


def _train_argv(data, config_json, out, *extra):
    return [
        "train",
        "--data",
        str(data),
        "--out",
        str(out),
        "--config",
        str(config_json),
        "--epochs",
        "3",
        "--quiet",
        *extra,
    ]


def test_train_disk_full_leaves_a_complete_epoch_set_that_resumes_bitwise(
    data, config_json, tmp_path, monkeypatch, capsys
):
    straight = tmp_path / "straight"
    n = _writes(monkeypatch, _train_argv(data, config_json, straight))
    # Three epoch sets, then the personalisation prior (and population) once the run is finished.
    assert sorted(_files(straight)) == sorted(RUN_SET + AFTER_RUN)
    n_run = 3 * len(RUN_SET)
    assert n == n_run + len(AFTER_RUN)
    reference = torch.load(straight / "model.pt", weights_only=True)
    for k in range(1, n_run + 1, 2):
        out = tmp_path / f"k{k}"
        _disk_full_at(monkeypatch, capsys, k, _train_argv(data, config_json, out))
        assert not _leftovers(tmp_path), k
        left = _files(out)
        epochs_done = (k - 1) // len(RUN_SET)  # complete epoch sets before the failing one
        if epochs_done == 0:
            assert not left, (k, sorted(left))
            continue
        # the previous epoch's set, whole and of one epoch
        assert sorted(left) == sorted(RUN_SET), (k, sorted(left))
        with open(out / "log.csv", encoding="utf-8") as log:
            rows = list(csv.DictReader(log))
        ckpt = torch.load(out / "checkpoint.pt", weights_only=True)
        assert len(rows) == ckpt["epoch"] == epochs_done
        assert json.loads(left["config.json"])["finished"] is False
        # ... and it resumes to the uninterrupted run, bit for bit
        assert main(_train_argv(data, config_json, out, "--resume")) == 0
        resumed = torch.load(out / "model.pt", weights_only=True)
        assert all(torch.equal(v, resumed[key]) for key, v in reference.items())
        assert _files(out)["train_config.json"] == _files(straight)["train_config.json"]


def test_train_landmarks_disk_full_writes_no_partial_run(data, tmp_path, monkeypatch, capsys):
    def argv(out):
        return [
            "train",
            "--condition",
            "landmarks",
            "--data",
            str(data),
            "--out",
            str(out),
            "--epochs",
            "5",
            "--quiet",
        ]

    n = _writes(monkeypatch, argv(tmp_path / "ok"))
    run = ["config.json", "log.csv", "model.pt"]
    assert sorted(_files(tmp_path / "ok")) == sorted(run + list(AFTER_RUN))
    for k in sorted({*_checkpoints(n), n - len(AFTER_RUN)}):
        out = tmp_path / f"k{k}"
        _disk_full_at(monkeypatch, capsys, k, argv(out))
        # The run is one set; the prior (and population), written after it, fail alone (the
        # finished run stays, and drinklib personalise writes them later).
        left = sorted(_files(out))
        if k <= n - len(AFTER_RUN):
            assert left == [], k
        else:
            assert left == sorted(run + _after_run_files(k, n)), k
        assert not _leftovers(tmp_path), k


def test_evaluate_json_and_figures_are_one_set(run_dir, data, tmp_path, monkeypatch, capsys):
    def argv(root):
        return [
            "evaluate",
            "--run",
            str(run_dir),
            "--data",
            str(data),
            "--json",
            str(root / "eval.json"),
            "--figures",
            str(root / "figures"),
        ]

    n = _writes(monkeypatch, argv(tmp_path / "ok"))
    assert sorted(_files(tmp_path / "ok")) == [
        "eval.json",
        "figures/results.csv",
        "figures/results.md",
        "figures/trajectories.png",
    ]
    for k in (1, n):  # the first figure, the JSON after every figure
        root = tmp_path / f"k{k}"
        _disk_full_at(monkeypatch, capsys, k, argv(root))
        assert not _files(root) and not _leftovers(tmp_path), (k, sorted(_files(root)))
    # A failed rerun over an earlier set leaves that set as it was.
    before = _files(tmp_path / "ok")
    _disk_full_at(monkeypatch, capsys, n, argv(tmp_path / "ok"))
    assert _files(tmp_path / "ok") == before and not _leftovers(tmp_path)


def test_evaluate_failed_rename_leaves_no_mixed_set(run_dir, data, tmp_path, monkeypatch, capsys):
    """A fault while the set is renamed into place (after every write succeeded) leaves neither
    the old nor a half-new set."""
    argv = [
        "evaluate",
        "--run",
        str(run_dir),
        "--data",
        str(data),
        "--json",
        str(tmp_path / "eval.json"),
        "--figures",
        str(tmp_path / "figures"),
    ]
    assert main(argv) == 0
    real_replace = os.replace

    def replace(src, dst):
        # the third of the four renames into place: eval.json and results.csv are already new
        if Path(dst) == tmp_path / "figures" / "results.md":
            raise OSError(errno.EIO, os.strerror(errno.EIO))
        return real_replace(src, dst)

    capsys.readouterr()
    monkeypatch.setattr("os.replace", replace)
    assert main(argv) == 4
    monkeypatch.setattr("os.replace", real_replace)
    assert "Input/output error" in capsys.readouterr().err
    assert not _files(tmp_path) and not _leftovers(tmp_path), sorted(_files(tmp_path))


def test_generate_disk_full_writes_nothing(run_dir, data, tmp_path, monkeypatch, capsys):
    def argv(out):
        return ["generate", "--run", str(run_dir), "--data", str(data), "--out", str(out)]

    n = _writes(monkeypatch, argv(tmp_path / "ok.npz"))
    assert n == 1 and (tmp_path / "ok.npz").is_file()
    _disk_full_at(monkeypatch, capsys, 1, argv(tmp_path / "gen.npz"))
    assert not (tmp_path / "gen.npz").exists() and not _leftovers(tmp_path)


def test_crossval_disk_full_writes_no_table_without_its_json(tmp_path, monkeypatch, capsys):
    ds = toy_dataset(np.random.default_rng(2), n_participants=4, trials_per_participant=3)
    data = save_dataset(tmp_path / "toy.npz", **ds.arrays())
    # The CLI's crossval with one tiny learned method (the default methods train for minutes).
    tiny = {
        MODEL: TrainConfig(
            model="stsgcn-oneshot",
            epochs=1,
            batch_size=8,
            model_config={"channels": (3, 8, 4, 8, 3), "decoder_layers": 2},
        )
    }
    monkeypatch.setattr(
        "drinklib.commands.crossval.crossval",
        functools.partial(crossval_module.crossval, methods=tiny),
    )
    # the discriminator's folds once, not five times: what is checked here is the file set
    monkeypatch.setattr(
        naturalness_module,
        "discriminate_methods",
        functools.partial(discriminate_methods, n_repeats=1),
    )

    def argv(out):
        return ["crossval", "--data", str(data), "--out", str(out), "--folds", "2", "--seeds", "1"]

    n = _writes(monkeypatch, argv(tmp_path / "ok"))
    assert {"crossval.json", "crossval.md"} <= set(_files(tmp_path / "ok"))
    # the last write: crossval.md, after crossval.json was written (the runs' sets: see train)
    out = tmp_path / "full"
    _disk_full_at(monkeypatch, capsys, n, argv(out))
    left = _files(out)
    assert "crossval.json" not in left and "crossval.md" not in left and not _leftovers(tmp_path), (
        sorted(left)
    )


def test_headroom_disk_full_writes_no_table_without_its_json(tmp_path, monkeypatch, capsys):
    data = save_dataset(
        tmp_path / "toy.npz",
        **toy_dataset(
            np.random.default_rng(3), n_participants=4, trials_per_participant=3
        ).arrays(),
    )

    def argv(out):
        return ["headroom", "--data", str(data), "--out", str(out), "--sizes", "2", "--draws", "1"]

    n = _writes(monkeypatch, argv(tmp_path / "ok"))
    assert set(_files(tmp_path / "ok")) == {"headroom.json", "headroom.md"}
    for k in _checkpoints(n):
        out = tmp_path / f"full{k}"
        _disk_full_at(monkeypatch, capsys, k, argv(out))
        assert not _files(out) and not _leftovers(tmp_path), (k, sorted(_files(out)))


def _synth_argv(out, bottles=1, demos=2):
    return [
        "synth",
        "--out",
        str(out),
        "--participants",
        "1",
        "--bottles",
        str(bottles),
        "--demos",
        str(demos),
    ]


def test_synth_disk_full_writes_no_partial_protocol(tmp_path, monkeypatch, capsys):
    n = _writes(monkeypatch, _synth_argv(tmp_path / "ok"))
    written = _files(tmp_path / "ok")
    assert {"SYNTHETIC.md", "protocol.json"} <= set(written) and n == len(written)
    for k in _checkpoints(n):
        out = tmp_path / f"k{k}"
        _disk_full_at(monkeypatch, capsys, k, _synth_argv(out))
        assert not _files(out) and not _leftovers(tmp_path), (k, sorted(_files(out)))
    # the protocol moved into place is the one a direct run writes (no staging path inside)
    assert main(_synth_argv(tmp_path / "again")) == 0
    assert _files(tmp_path / "again") == written


def test_metrics_disk_full_writes_nothing(tmp_path, monkeypatch, capsys):
    t = np.arange(200) / 100.0
    (tmp_path / "path.csv").write_text(
        "t,x,y,z\n" + "".join(f"{a:.2f},{0.1 * np.sin(a)},{0.05 * a},0.3\n" for a in t)
    )

    def argv(out):
        return ["metrics", "--traj", str(tmp_path / "path.csv"), "--json", str(out)]

    assert _writes(monkeypatch, argv(tmp_path / "ok.json")) == 1
    _disk_full_at(monkeypatch, capsys, 1, argv(tmp_path / "m.json"))
    assert not (tmp_path / "m.json").exists() and not _leftovers(tmp_path)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGTERM is POSIX")
def test_synth_terminated_midway_leaves_nothing(tmp_path):
    out = tmp_path / "protocol"
    env = os.environ | {"OMP_NUM_THREADS": "1"}
    # A shell starts a command with no signal blocked; a test process may have blocked SIGTERM
    # in this thread (the child inherits the mask), so unblock it as a shell's child has it.
    proc = subprocess.Popen(
        [sys.executable, "-m", "drinklib.cli", *_synth_argv(out, bottles=6, demos=40)],
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=lambda: signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM}),
    )
    deadline = time.monotonic() + 60
    # wait until trials are being written into the staging folder, then terminate
    while (
        time.monotonic() < deadline
        and proc.poll() is None
        and not any(p.suffix == ".csv" for p in out.glob(".staged.*.tmp/**/*"))
    ):
        time.sleep(0.05)
    staged = len(list(out.glob(".staged.*.tmp/**/*.csv")))
    assert proc.poll() is None, "synth finished before it could be terminated"
    # The child's blocked / ignored / caught signal masks, for the message if it ignores the kill.
    status = Path(f"/proc/{proc.pid}/status")
    masks = (
        [line for line in status.read_text().splitlines() if line.startswith("Sig")]
        if status.exists()
        else []
    )
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, (
        proc.returncode,
        staged,
        err,
        masks,
    )
    assert not out.exists() and not _leftovers(tmp_path), sorted(_files(tmp_path))


def test_failed_commit_removes_the_folders_it_created(tmp_path, monkeypatch):
    real_replace = os.replace

    def replace(src, dst):
        if Path(dst).name == "b.csv":
            raise KeyboardInterrupt  # e.g. SIGTERM while the set is being moved into place
        return real_replace(src, dst)

    files = FileSet()
    stage = files.stage_directory(tmp_path / "out")
    (stage / "p1" / "t1").mkdir(parents=True)
    (stage / "p1" / "t1" / "a.csv").write_text("1\n")
    (stage / "p1" / "t2").mkdir(parents=True)
    (stage / "p1" / "t2" / "b.csv").write_text("2\n")
    files.write(tmp_path / "out.json", "{}")
    monkeypatch.setattr("os.replace", replace)
    with pytest.raises(KeyboardInterrupt):
        files.commit()
    assert not list(tmp_path.iterdir())


def test_no_set_commits_after_a_termination_request(tmp_path):
    # The SIGTERM handler both raises KeyboardInterrupt and sets the flag; the flag alone must stop
    # the commit, for the case where the exception is swallowed before it unwinds the command.
    files = FileSet()
    files.write(tmp_path / "a.json", "{}")
    request_termination()
    try:
        with pytest.raises(KeyboardInterrupt):
            files.commit()
    finally:
        TERMINATION_REQUESTED.clear()
    assert not list(tmp_path.iterdir())


def test_a_swallowed_interrupt_still_ends_as_interrupted(tmp_path, monkeypatch, capsys):
    real_metrics = metrics_command.trajectory_metrics

    def swallowing_metrics(*args, **kwargs):
        request_termination()  # as the handler would, with its exception lost on the way
        return real_metrics(*args, **kwargs)

    monkeypatch.setattr(metrics_command, "trajectory_metrics", swallowing_metrics)
    path = tmp_path / "path.csv"
    path.write_text("t,x,y,z\n" + "".join(f"{i / 100},{i / 1000},0,0\n" for i in range(50)))
    try:
        code = main(["metrics", "--traj", str(path), "--json", str(tmp_path / "m.json")])
    finally:
        TERMINATION_REQUESTED.clear()
    assert code == 130 and "interrupted" in capsys.readouterr().err
    assert not (tmp_path / "m.json").exists()
