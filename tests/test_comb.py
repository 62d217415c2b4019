"""Combing hair, the second activity: event definitions on a synthetic path and on every shared
trial."""

from __future__ import annotations

import re

import numpy as np
import pytest
from drinklib.cli import main
from drinklib.conventions import COMB_EVENT_NAMES, N_RETURN, N_SAMPLES, NODE_NAMES
from drinklib.errors import DataError
from drinklib.io.ue_adl import find_trials, read_vicon_csv
from drinklib.prep.comb_events import COMB_PHASE_LIMITS_S, detect_comb_events
from drinklib.prep.dataset import load_dataset, save_dataset, toy_dataset
from drinklib.prep.pipeline import find_recordings
from drinklib.prep.segmentation import detect_events, time_normalise
from drinklib.reconstruct.mocap import mocap_to_joints
from drinklib.signals import minimum_jerk

RATE = 100.0


def _segment(a, b, n):
    """n samples from point a to b (minimum jerk), metres."""
    s, _ = minimum_jerk(np.linspace(0.0, 1.0, n))
    return a + (b - a) * s[:, None]


def synthetic_comb(
    rest=(0.30, -0.08, -0.25),
    head=(0.15, 0.05, 0.25),
    top=(0.02, 0.06, 0.36),
    neck=(-0.08, 0.05, 0.20),
):
    """SYNTHETIC combing-hair hand path (body frame, m) and its true head / neck sample indices.

    Rest 1 s, fast lift to the forehead (0.6 s), slow stroke over the top (1.2 s) down to the neck,
    0.5 s still at the neck, fast return (0.7 s), rest 1 s.  Shoulder/elbow/wrist nodes are placed
    on a line to the hand (only the hand node drives the events).
    """
    rest, head, top, neck = (np.asarray(p) for p in (rest, head, top, neck))
    parts = [
        np.repeat(rest[None], 100, 0),
        _segment(rest, head, 60),
        _segment(head, top, 60)[1:],
        _segment(top, neck, 60)[1:],
        np.repeat(neck[None], 50, 0),
        _segment(neck, rest, 70)[1:],
        np.repeat(rest[None], 100, 0),
    ]
    hand = np.concatenate(parts)
    true_head = 100 + 59
    true_neck = true_head + 59 + 59 + 25  # middle of the pause at the neck
    joints = np.stack([np.zeros_like(hand), 0.4 * hand, 0.8 * hand, hand], axis=1)
    return joints, true_head, true_neck


def test_synthetic_comb_events_found():
    """SYNTHETIC: head at the end of the lift, neck in the middle of the neck pause, top the highest
    point."""
    joints, true_head, true_neck = synthetic_comb()
    ev = detect_comb_events(joints, RATE)
    e = ev.as_array()
    assert (np.diff(e) > 0).all()
    assert true_head - 25 <= ev.head <= true_head + 5, (ev, true_head)  # slowing into the forehead
    assert abs(ev.neck - true_neck) <= 5, (ev, true_neck)
    assert joints[ev.top, 3, 2] == pytest.approx(joints[ev.head : ev.neck, 3, 2].max())
    trial, back = time_normalise(joints, ev)
    assert trial.shape == (N_SAMPLES, 4, 3) and back.shape == (N_RETURN, 4, 3)
    np.testing.assert_allclose(trial[29], joints[ev.head])


@pytest.mark.parametrize(
    "change, match",
    [
        (
            dict(head=(0.25, 0.0, -0.05), top=(0.2, 0.0, 0.0), neck=(0.1, 0.0, -0.02)),
            r"head: the hand rises only",
        ),
        (dict(neck=(0.13, 0.05, 0.26)), r"neck: the hand moves only .* from the head"),
    ],
)
def test_synthetic_not_a_comb_is_refused(change, match):
    """SYNTHETIC: a hand that stays below the head, or never strokes back over it, is no combing
    trial."""
    joints, *_ = synthetic_comb(**change)
    with pytest.raises(DataError, match=match):
        detect_comb_events(joints, RATE, path="synthetic.csv")


def test_bad_joint_arrays():
    joints, *_ = synthetic_comb()
    with pytest.raises(DataError, match="shape"):
        detect_comb_events(joints[:, :2], RATE)
    with pytest.raises(DataError, match="only 50 samples"):
        detect_comb_events(joints[:50], RATE)
    bad = joints.copy()
    bad[300, 3, 0] = np.nan
    with pytest.raises(DataError, match="frame 300: hand position is NaN"):
        detect_comb_events(bad, RATE)
    with pytest.raises(DataError, match="peak speed"):
        detect_comb_events(np.repeat(joints[:1], 500, 0), RATE)


def test_task_key_in_the_dataset_contract(tmp_path):
    """Files from before the key load as drinking; a comb file must carry the comb event names."""
    arrays = toy_dataset(np.random.default_rng(0), 2, 3).arrays()
    assert set(arrays["task"]) == {"drink"}
    old = {k: v for k, v in arrays.items() if k != "task"}
    assert list(load_dataset(save_dataset(tmp_path / "old.npz", **old)).task) == ["drink"] * 6
    with pytest.raises(DataError, match=r"column 'task': task 'brush'"):
        save_dataset(tmp_path / "x.npz", **{**arrays, "task": np.full(6, "brush")})
    with pytest.raises(
        DataError, match=r"column 'event_names': .* for task 'comb'; expected \['onset', 'head'"
    ):
        save_dataset(tmp_path / "x.npz", **{**arrays, "task": np.full(6, "comb")})
    comb = save_dataset(
        tmp_path / "comb.npz",
        **{**arrays, "task": np.full(6, "comb"), "event_names": np.array(COMB_EVENT_NAMES)},
    )
    assert set(load_dataset(comb).task) == {"comb"}


def test_find_trials_by_task(tmp_path):
    for name in (
        "ADL001DR1.csv",
        "ADL001CR1.csv",
        "ADL001CL12.csv",
        "ADL001DR1angles.csv",
        "ADL001_static.csv",
    ):
        (tmp_path / name).write_text("x")
    assert [p.name for p in find_trials(tmp_path, "comb")] == ["ADL001CL12.csv", "ADL001CR1.csv"]
    assert [p.name for p in find_trials(tmp_path)] == ["ADL001DR1.csv"]
    with pytest.raises(ValueError, match="unknown task"):
        find_trials(tmp_path, "brush")
    with pytest.raises(DataError, match="task 'comb' with source 'metamotion'"):
        find_recordings("metamotion", tmp_path, "comb")


def test_real_tasks_are_told_apart(ue_adl_root):
    """Drinking trials fail the comb definitions and combing trials the drinking ones (4
    participants each)."""
    for participant in ("ADL001", "ADL004", "ADL007", "ADL010"):
        for task, other in (("D", detect_comb_events), ("C", detect_events)):
            path = ue_adl_root / participant / f"{participant}{task}R1.csv"
            arm = mocap_to_joints(read_vicon_csv(path))
            with pytest.raises(DataError):
                other(arm.joints, arm.rate_hz, path=path)


def test_real_every_comb_trial_segmented_or_rejected_with_reason(ue_adl_comb_run, ue_adl_root):
    """All shared combing-hair trials: each read and segmented, or its rejection reported (measured:
    120 of 120)."""
    out, report = ue_adl_comb_run
    on_disk = sorted(
        p for p in ue_adl_root.rglob("*.csv") if re.fullmatch(r".+C[RL]\d+\.csv", p.name)
    )
    assert report["task"] == "comb" and report["n_found"] == len(on_disk) > 0
    assert report["n_accepted"] + report["n_rejected"] == len(on_disk)
    for item in report["rejected"]:
        assert item["error"].startswith(item["file"]) and "expected" in item["error"], item
    assert report["n_accepted"] >= 0.95 * len(on_disk), report["rejected"]
    ds = load_dataset(out)
    assert len(ds) == report["n_accepted"] and set(ds.task) == {"comb"}
    assert tuple(ds.event_names) == COMB_EVENT_NAMES and tuple(ds.node_names) == NODE_NAMES
    assert ds.joints.shape == (len(ds), N_SAMPLES, 4, 3)


def test_real_comb_events_are_where_the_task_says(ue_adl_comb_run):
    """Per accepted trial: at the head the hand is above the shoulder and far above its start; the
    main movement goes backwards over the top of the head and ends lower, at the neck; phases in
    their limits."""
    out, _ = ue_adl_comb_run
    ds = load_dataset(out)
    hand = ds.joints[:, :, 3]  # (N, 150, 3) body frame
    at_head, at_neck = hand[:, 29], hand[:, -1]
    assert (at_head[:, 2] > 0.0).all() and (at_head[:, 2] - hand[:, 0, 2] > 0.25).all()
    assert (at_neck[:, 0] < at_head[:, 0]).all()  # backwards over the head
    top = hand[:, 30:, 2].max(axis=1)
    assert (top >= at_head[:, 2] - 1e-3).all() and (top > at_neck[:, 2]).all()
    assert np.allclose(ds.bottle, at_head, atol=1e-5)  # event-1 hand position = the head
    for k, (lo, hi) in enumerate(COMB_PHASE_LIMITS_S.values()):
        assert (ds.phase_durations_s[:, k] >= lo).all() and (ds.phase_durations_s[:, k] <= hi).all()


def test_cli_comb_task(tmp_path, ue_adl_root, capsys):
    root = tmp_path / "ue-adl"
    (root / "ADL003").mkdir(parents=True)
    for name in ("ADL003CR1.csv", "ADL003CR2.csv", "ADL003DR1.csv"):
        (root / "ADL003" / name).symlink_to(ue_adl_root / "ADL003" / name)
    assert (
        main(
            [
                "preprocess",
                "--source",
                "ue-adl",
                "--task",
                "comb",
                "--input",
                str(root),
                "--out",
                str(tmp_path / "c.npz"),
                "--no-progress",
            ]
        )
        == 0
    )
    assert "2 of 2 comb trials written" in capsys.readouterr().out
    assert list(load_dataset(tmp_path / "c.npz").task) == ["comb", "comb"]
