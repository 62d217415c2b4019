"""Figure builders of the preprocessing views: traces, frames and annotations carry the inputs."""

from __future__ import annotations

import numpy as np
import pytest
from drinklib.conventions import EVENT_NAMES, NODE_NAMES
from drinklib.fileio import atomic_write
from drinklib.prep.pipeline import preprocess_directory
from drinklib.prep.segmentation import Events, detect_events, hand_speed
from drinklib.synth.motion import synthesize_trial
from drinklib.synth.participants import bottle_grid, sample_participant
from drinklib.synth.protocol import generate_protocol
from drinklib.viz import arm_plots, plots
from drinklib.viz.arm_plots import (
    arm_animation_figure,
    euler_figure,
    euler_jumps,
    hand_paths_figure,
    normalised_source_indices,
    phase_split_figure,
    reference_ranges_figure,
    report_figure,
    speed_profiles_figure,
)


def _euler(n):
    t = np.arange(n) / 100.0
    e = np.stack([10 * np.sin(t), 5 * np.cos(t), 350.0 + 20 * t], axis=1)
    return t, np.where(np.arange(3) == 2, e % 360.0, e)


def test_euler_jumps_finds_the_heading_wrap_only():
    t, e = _euler(200)
    jumps = euler_jumps(e)
    wrap = int(np.argmax(350.0 + 20 * t >= 360.0))  # first sample past 360 deg, logged as ~0
    assert jumps.shape == (200, 3)
    assert np.flatnonzero(jumps[:, 2]).tolist() == [wrap]
    assert not jumps[:, :2].any()
    assert not euler_jumps(np.unwrap(e, period=360.0, axis=0)).any()


def test_euler_figure_has_one_line_per_stage_and_marks_the_raw_jumps():
    t, raw = _euler(150)
    fixed = np.unwrap(raw, period=360.0, axis=0)
    t2 = t[::2] + 0.005
    stages = {
        "raw": {"upperarm": (t, raw), "hand": (t, raw + 1.0)},
        "unwrapped": {"upperarm": (t, fixed), "hand": (t, fixed + 1.0)},
        "cleaned": {"upperarm": (t2, fixed[::2]), "hand": (t2, fixed[::2] + 1.0)},
    }
    fig = euler_figure(stages, title="SYNTHETIC test")
    assert len(fig.data) == 2 * 3 * (3 + 1)
    assert [a.text for a in fig.layout.annotations][:6] == [
        "upperarm pitch",
        "upperarm roll",
        "upperarm heading",
        "hand pitch",
        "hand roll",
        "hand heading",
    ]
    # Second sensor, heading panel: traces 20..23 are raw, unwrapped, cleaned, jumps.
    raw_h, unw_h, clean_h, jump_h = fig.data[20:24]
    np.testing.assert_allclose(raw_h.y, raw[:, 2] + 1.0)
    np.testing.assert_allclose(unw_h.y, fixed[:, 2] + 1.0)
    np.testing.assert_allclose(clean_h.x, t2)
    k = np.flatnonzero(euler_jumps(raw)[:, 2])
    assert len(k) == 1
    np.testing.assert_allclose(jump_h.x, t[k])
    np.testing.assert_allclose(jump_h.y, raw[k, 2] + 1.0)
    assert [len(tr.x) for tr in fig.data[3:12:4]] == [0, 0, 1]  # upperarm pitch, roll, heading
    assert fig.layout.title.text == "SYNTHETIC test"


def _motion(n, shift=0.0):
    t = np.arange(n) / 100.0
    joints = np.zeros((n, 4, 3))
    joints[:, 1] = [0.0, 0.0, -0.3]
    joints[:, 2] = np.stack([0.25 * np.sin(t), np.zeros(n), -0.3 + 0.25 * np.cos(t)], axis=1)
    joints[:, 3] = joints[:, 2] + [0.08, 0.0, 0.0]
    return t, joints + shift


def test_arm_animation_frames_move_the_chains_over_fixed_axes():
    t, a = _motion(23)
    _, b = _motion(23, shift=0.01)
    fig = arm_animation_figure({"mocap": a, "imu": b}, t, step=5, title="x")
    assert [tr.name for tr in fig.data] == [
        "mocap: hand path",
        "imu: hand path",
        "mocap: arm",
        "imu: arm",
    ]
    np.testing.assert_allclose(fig.data[0].z, a[:, 3, 2])
    assert [f.name for f in fig.frames] == ["0", "5", "10", "15", "20", "22"]
    for f in fig.frames:
        k = int(f.name)
        assert list(f.traces) == [2, 3]
        np.testing.assert_allclose(np.c_[f.data[0].x, f.data[0].y, f.data[0].z], a[k])
        np.testing.assert_allclose(np.c_[f.data[1].x, f.data[1].y, f.data[1].z], b[k])
        assert list(f.data[0].text) == list(NODE_NAMES)
    buttons = fig.layout.updatemenus[0].buttons
    assert [bt.label for bt in buttons] == ["Play", "Pause"]
    assert buttons[0].args[1]["frame"]["duration"] == pytest.approx(50.0)
    assert [s.label for s in fig.layout.sliders[0].steps] == [
        f"{t[k]:.2f}" for k in (0, 5, 10, 15, 20, 22)
    ]
    spans = [np.ptp(fig.layout.scene[ax].range) for ax in ("xaxis", "yaxis", "zaxis")]
    np.testing.assert_allclose(spans, spans[0])
    assert fig.layout.scene.xaxis.range[0] <= min(a[..., 0].min(), b[..., 0].min())
    with pytest.raises(ValueError, match="shape"):
        arm_animation_figure({"bad": a[:, :3]}, t)


def test_normalised_source_indices_follow_the_30_120_30_mapping():
    ev = Events(onset=10, grasp=40, mouth=70, release=100, offset=130)
    idx = normalised_source_indices(ev)
    assert [len(idx[k]) for k in ("reach", "drink", "return")] == [30, 120, 30]
    assert idx["reach"][0] == pytest.approx(10) and idx["reach"][-1] == pytest.approx(40)
    assert idx["drink"][0] == pytest.approx(40.5) and idx["drink"][-1] == pytest.approx(100)
    assert idx["return"][0] == pytest.approx(101) and idx["return"][-1] == pytest.approx(130)


def test_phase_split_figure_marks_events_and_maps_samples():
    rate = 100.0
    n = 400
    t = np.arange(n) / rate
    speed = 0.5 + 0.001 * np.arange(n)  # linear, so interpolated values are exact
    ev = Events(onset=20, grasp=100, mouth=180, release=300, offset=380)
    fig = phase_split_figure(t, speed, ev, title="SYNTHETIC phases")
    assert [tr.name for tr in fig.data] == [
        "hand speed",
        "reach: 30 samples",
        "drink: 120 samples",
        "return: 30 samples",
        "reach",
        "drink",
        "return",
    ]
    texts = [a.text for a in fig.layout.annotations]
    for name, k in zip(EVENT_NAMES, ev.as_array()):
        assert f"{name}<br>{t[k]:.2f} s" in texts
    assert "30 reach" in texts and "120 drink" in texts and "30 return" in texts
    reach_top, drink_top = fig.data[1], fig.data[2]
    np.testing.assert_allclose(reach_top.x, np.linspace(20, 100, 30) / rate)
    np.testing.assert_allclose(drink_top.x[-1], 3.0)
    np.testing.assert_allclose(drink_top.y, 0.5 + 0.001 * np.linspace(100, 300, 121)[1:])
    bottom = fig.data[4:]
    assert [(tr.x[0], tr.x[-1]) for tr in bottom] == [(0, 29), (30, 149), (150, 179)]
    np.testing.assert_allclose(bottom[2].y, 0.5 + 0.001 * np.linspace(300, 380, 31)[1:])
    vlines = [s for s in fig.layout.shapes if s.type == "line"]
    assert sorted(round(s.x0, 3) for s in vlines if s.xref == "x") == sorted(
        t[ev.as_array()].round(3)
    )


def test_phase_split_of_a_synthetic_trial_uses_its_detected_events(rng):
    style = sample_participant(rng, "P01")
    trial = synthesize_trial(style, bottle_grid(style)[1], rng)
    ev = detect_events(trial.joints, trial.rate_hz)
    _, v = hand_speed(trial.joints, trial.rate_hz)
    fig = phase_split_figure(trial.time_s, v, ev, title="SYNTHETIC")
    assert fig.data[1].x[0] == pytest.approx(trial.time_s[ev.onset])
    assert fig.data[3].x[-1] == pytest.approx(trial.time_s[ev.offset])
    # Detected grasp lies within 0.3 s of the synthetic truth.
    assert abs(ev.grasp - trial.events["grasp"]) / trial.rate_hz < 0.3


def test_hand_paths_figure_shares_the_axis_ranges():
    _, a = _motion(50)
    _, b = _motion(60, shift=0.2)
    fig = hand_paths_figure(
        {"real": {"r1": a[:, 3], "r2": a[:, 3] - 0.05}, "SYNTHETIC": {"s1": b[:, 3]}}
    )
    assert [tr.name for tr in fig.data] == ["real: r1", "real: r2", "SYNTHETIC: s1"]
    assert [tr.scene for tr in fig.data] == ["scene", "scene", "scene2"]
    assert fig.layout.scene.xaxis.range == fig.layout.scene2.xaxis.range
    lo, hi = fig.layout.scene.zaxis.range
    assert lo <= (a[:, 3, 2] - 0.05).min() and hi >= b[:, 3, 2].max()
    np.testing.assert_allclose(fig.data[2].x, b[:, 3, 0])


def test_speed_profiles_figure_one_panel_per_group():
    t = np.linspace(0, 2, 50)
    fig = speed_profiles_figure(
        {"real": {"a": (t, t), "b": (t, 2 * t)}, "SYNTHETIC": {"c": (t, 3 * t)}}
    )
    assert [tr.xaxis for tr in fig.data] == ["x", "x", "x2"]
    np.testing.assert_allclose(fig.data[2].y, 3 * t)
    assert [a.text for a in fig.layout.annotations] == ["real", "SYNTHETIC"]


def test_reference_ranges_figure_draws_p5_p50_p95():
    ranges = {
        "real": {"reach_s": (0.8, 1.0, 1.5), "sparc": (-3.0, -2.0, -1.8)},
        "SYNTHETIC": {"reach_s": (0.9, 1.1, 1.2), "sparc": (-2.5, -2.2, -2.0)},
    }
    fig = reference_ranges_figure(ranges, {"reach_s": "reach (s)", "sparc": "SPARC"}, cols=2)
    assert [a.text for a in fig.layout.annotations] == ["reach (s)", "SPARC"]
    assert [tr.name for tr in fig.data] == ["real", "SYNTHETIC", "real", "SYNTHETIC"]
    tr = fig.data[2]  # real SPARC
    assert tr.x == (-2.0,) and tr.y == ("real",)
    assert tr.error_x.arrayminus[0] == pytest.approx(1.0) and tr.error_x.array[0] == pytest.approx(
        0.2
    )
    assert fig.data[1].xaxis == "x" and fig.data[3].xaxis == "x2"


def test_report_figure_from_a_real_batch_run_names_the_broken_file_and_place(tmp_path):
    root = tmp_path / "in"
    result = generate_protocol(root, seed=3, n_participants=1, n_bottles=1, n_demos=1)
    src = result.trial_dirs[0]
    broken = root / "broken"
    for f in src.iterdir():
        data = f.read_bytes()
        if f.name.startswith("hand_"):
            lines = data.decode().split("\n")
            cells = lines[49].split(",")
            cells[3] = "abc"
            lines[49] = ",".join(cells)
            data = "\n".join(lines).encode()
            bad_name = f.name
        with atomic_write(broken / f.name, "wb") as g:
            g.write(data)
    report = preprocess_directory("metamotion", root, tmp_path / "out.npz", progress=False)
    fig = report_figure(report, relative_to=root, title="SYNTHETIC batch")
    status, recording, detail = fig.data[0].cells.values
    assert list(status) == ["accepted", "REJECTED"]
    assert list(recording) == ["P01/B1/T01", "broken"]
    assert detail[0] == "ok"
    assert detail[1].startswith(
        f"broken/{bad_name}: row 50, column 'pitch (deg)': 'abc' is not a number"
    )
    assert str(root) not in detail[1]
    assert list(fig.data[0].header.values) == ["status", "recording", "detail"]


def test_module_reuses_the_shared_palette():
    assert arm_plots.PALETTE is plots.PALETTE
