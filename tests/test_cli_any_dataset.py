"""Every run kind evaluates and generates on any dataset of the contract, and the CLI's rough
edges: ``train --out`` onto a run, SYNTHETIC figures over real ones, a SYNTHETIC-trained run
scored on real data, ``metrics`` of drinklib's own (retimed) tool CSV.

The runs are the shared tiny ones of ``conftest.py`` (``tiny_reach_run``, ``tiny_landmarks_run``,
trained once per test run on ``toy_datasets[0]``).
"""

from __future__ import annotations

import argparse
import json
import shutil

import numpy as np
import pytest
from drinklib.app.figures import write_index
from drinklib.cli import main
from drinklib.commands.figures import REAL_TAG, refuse_synthetic_over_real
from drinklib.commands.train import refuse_existing_run
from drinklib.errors import DataError
from drinklib.learn.landmark_train import load_landmark_run
from drinklib.learn.landmarks import Landmarks
from drinklib.prep.dataset import load_dataset, save_dataset

RUN_KINDS = ("tiny_reach_run", "tiny_landmarks_run")


@pytest.fixture
def runs(request):
    """Run kind -> the shared run directory (built on first use)."""
    return lambda kind: request.getfixturevalue(kind)


@pytest.mark.parametrize("kind", RUN_KINDS)
@pytest.mark.parametrize("which", ["own", "other"])
def test_evaluate_takes_any_dataset_for_every_run_kind(
    runs, toy_datasets, kind, which, tmp_path, capsys
):
    run, data = runs(kind), toy_datasets[which == "other"]
    out = tmp_path / "eval.json"
    assert main(["evaluate", "--run", str(run), "--data", str(data), "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    ds = load_dataset(data)
    if which == "own":  # the run's held-out participant only
        assert result["participants"] == ["TOY003"] and result["n_trials"] == 5
        assert result["seen_in_training"] == 0
    else:  # a dataset the run never saw: all of it
        assert result["participants"] == sorted(set(ds.participant.tolist()))
        assert (
            result["n_trials"] == len(ds) and "not the run's training dataset" in result["test_set"]
        )
    assert result["baselines"] and np.isfinite(result["model"]["mpjpe_mm"])
    assert "warning" not in result and capsys.readouterr().err == ""


def test_a_landmarks_run_on_another_dataset_scores_its_own_generation(
    tiny_landmarks_run, toy_datasets, tmp_path
):
    out = tmp_path / "eval.json"
    other = toy_datasets[1]
    assert (
        main(
            ["evaluate", "--run", str(tiny_landmarks_run), "--data", str(other), "--json", str(out)]
        )
        == 0
    )
    ds = load_dataset(other)
    pred, _ = load_landmark_run(tiny_landmarks_run).generate(Landmarks.from_dataset(ds))
    expected = 1000 * np.linalg.norm(pred - ds.joints, axis=-1).mean()
    assert json.loads(out.read_text())["model"]["mpjpe_mm"] == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("kind", RUN_KINDS)
@pytest.mark.parametrize("which", ["own", "other"])
def test_generate_takes_any_dataset_for_every_run_kind(runs, toy_datasets, kind, which, tmp_path):
    run, data = runs(kind), toy_datasets[which == "other"]
    out = tmp_path / "gen.npz"
    assert main(["generate", "--run", str(run), "--data", str(data), "--out", str(out)]) == 0
    ds = load_dataset(data)
    with np.load(out) as z:
        assert z["joints"].shape == (len(ds), 150, 4, 3)
        assert np.isfinite(z["joints"]).all()
        assert z["trial"].tolist() == ds.trial_ids.astype(str).tolist()


@pytest.mark.parametrize("kind", RUN_KINDS)
def test_a_synthetic_run_scored_on_real_data_warns_on_one_line(
    runs, toy_datasets, kind, tmp_path, capsys
):
    # The toy trials relabelled as real recordings: only the flag matters to the warning.
    arrays = dict(np.load(toy_datasets[1]))
    arrays["synthetic"] = np.zeros_like(arrays["synthetic"])
    real = save_dataset(tmp_path / "flagged_real.npz", **arrays)
    out = tmp_path / "eval.json"
    assert (
        main(["evaluate", "--run", str(runs(kind)), "--data", str(real), "--json", str(out)]) == 0
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "warning" in err and "SYNTHETIC" in err
    assert "SYNTHETIC" in json.loads(out.read_text())["warning"]


def _train_args(out, condition="reach", **flags):
    return argparse.Namespace(
        out=out, condition=condition, **({"force": False, "resume": False} | flags)
    )


@pytest.mark.parametrize(
    "condition, flags, refused",
    [
        ("reach", {}, True),
        ("reach", {"force": True}, False),
        ("reach", {"resume": True}, False),
        ("landmarks", {}, True),
        ("landmarks", {"resume": True}, True),  # a landmarks run does not resume
        ("landmarks", {"force": True}, False),
    ],
)
def test_train_onto_an_existing_run_needs_force_or_resume(
    tiny_reach_run, condition, flags, refused
):
    args = _train_args(tiny_reach_run, condition, **flags)
    if refused:
        with pytest.raises(DataError, match=r"already holds a run \(config\.json, model\.pt"):
            refuse_existing_run(args)
    else:
        refuse_existing_run(args)


def test_train_cli_refuses_an_existing_run_on_one_line_and_leaves_it(
    tiny_landmarks_run, toy_datasets, tmp_path, capsys
):
    run = shutil.copytree(tiny_landmarks_run, tmp_path / "run")
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    argv = [
        "train",
        "--condition",
        "landmarks",
        "--data",
        str(toy_datasets[0]),
        "--out",
        str(run),
        "--epochs",
        "2",
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "already holds a run" in err and "--force" in err
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == before
    assert main([*argv, "--force"]) == 0
    assert (run / "model.pt").read_bytes() != before["model.pt"]
    # An empty folder (or a new one) is no run: trained into as before.
    (tmp_path / "empty").mkdir()
    assert main([*argv[:-3], str(tmp_path / "empty"), "--epochs", "2"]) == 0


def _index(folder, tag):
    folder.mkdir()
    (folder / "README.md").write_text(f"# Figures\n\n| `fig1_speed.png` | ... | x {tag}\n")
    return folder


@pytest.mark.parametrize(
    "tag, given, refused",
    [
        (REAL_TAG, [], True),  # default run: SYNTHETIC over real figures
        (REAL_TAG, ["--force"], False),
        ("| SYNTHETIC |", [], False),  # synthetic over synthetic: the normal rerun
    ],
)
def test_synthetic_figures_never_silently_replace_real_ones(tmp_path, tag, given, refused):
    out = _index(tmp_path / "figures", tag)
    args = argparse.Namespace(out=out, run=None, data=None, force="--force" in given)
    if refused:
        with pytest.raises(DataError, match=r"README\.md: lists figures made from real UE-ADL"):
            refuse_synthetic_over_real(args)
    else:
        refuse_synthetic_over_real(args)


def test_figures_cli_refuses_before_training_and_a_synthetic_run_is_refused_too(
    tmp_path, capsys, tiny_reach_run, toy_datasets
):
    out = _index(tmp_path / "figures", REAL_TAG)
    assert main(["figures", "--out", str(out), "--smoke", "--work", str(tmp_path / "w")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert not (tmp_path / "w").exists() and sorted(p.name for p in out.iterdir()) == ["README.md"]
    assert (
        main(
            [
                "figures",
                "--out",
                str(out),
                "--run",
                str(tiny_reach_run),
                "--data",
                str(toy_datasets[0]),
            ]
        )
        == 2
    )
    assert "SYNTHETIC figures would replace them" in capsys.readouterr().err


def test_the_index_names_figures_left_from_an_earlier_call(tmp_path):
    for stem in ("accuracy_vs_naturalness", "notebook_only_figure"):
        (tmp_path / f"{stem}.png").write_bytes(b"png")
    text = write_index(
        [],
        tmp_path,
        run_dir=tmp_path / "run",
        data_path=tmp_path / "d.npz",
        smoke=True,
        notebooks_dir=tmp_path,
    ).read_text()
    stale = next(line for line in text.splitlines() if "accuracy_vs_naturalness" in line)
    assert stale.startswith("Left from an earlier `drinklib figures` call")
    assert "| `notebook_only_figure.png` | not known to this index |" in text


@pytest.mark.timeout(120)
def test_metrics_reads_the_tool_csv_retarget_writes(tiny_landmarks_run, tmp_path, capsys):
    out = tmp_path / "robot"
    assert (
        main(
            [
                "retarget",
                "--run",
                str(tiny_landmarks_run),
                "--bottle",
                "0.35",
                "0.47",
                "--mouth",
                "0.05",
                "0.66",
                "0.43",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    tool = out / "drink_tool.csv"
    t = np.loadtxt(tool, delimiter=",", skiprows=1, usecols=0)
    capsys.readouterr()
    assert main(["metrics", "--traj", str(tool)]) == 0
    result = json.loads(capsys.readouterr().out)
    uneven = not np.allclose(np.diff(t), np.median(np.diff(t)), rtol=0.01, atol=0.0)
    assert (result["resampled"] is not None) == uneven
    assert result["metrics"]["peak_speed_m_s"] > 0


@pytest.mark.timeout(120)
def test_the_meshcat_server_moves_on_when_another_program_holds_its_default_ports():
    # meshcat's defaults are 6000 (zmq) and 7000 (web); hold whichever are free, as another
    # program (or a parallel test worker's server) would, and the server still starts elsewhere.
    import socket

    from drinklib.robot.meshcat_view import MeshcatServer

    held = []
    for port in (6000, 7000):
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            s.bind(("127.0.0.1", port))
            s.listen()
            held.append(s)
        except OSError:  # already held by something else: just as good for this test
            s.close()
    held_ports = {s.getsockname()[1] for s in held}
    try:
        with MeshcatServer() as server:
            # It started, and its web server is not on a port this test holds. (A port another
            # program held a moment ago may be free again by now, so only the ports held here
            # are excluded. ZeroMQ binds with SO_REUSEADDR, so on some kernels its socket may
            # share 6000 with a plain listener; what matters is that the server starts and
            # serves.)
            assert server.zmq_url.startswith("tcp://127.0.0.1:")
            assert server.port not in held_ports, (server.port, held_ports)
    finally:
        for s in held:
            s.close()
