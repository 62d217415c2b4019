"""Metrics against analytic cases (minimum-jerk reach, line, circle, out-and-back paths)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import similaritymeasures
from drinklib.analysis import metrics
from drinklib.analysis.path_distance import dtw_distance, dtw_to_nearest, frechet_distance
from drinklib.errors import DataError
from drinklib.io.trajectory_csv import read_trajectory_csv

RATE = 100.0


def min_jerk(distance=0.3, duration=1.0, rate=RATE, direction=(1.0, 0.0, 0.0)):
    t = np.arange(0.0, duration + 0.5 / rate, 1.0 / rate)
    tau = t / duration
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    d = np.asarray(direction) / np.linalg.norm(direction)
    return t, np.array([0.1, -0.2, 0.05]) + distance * s[:, None] * d


def circle(radius, turns=1.0, duration=2.0, rate=RATE):
    t = np.arange(0.0, duration + 0.5 / rate, 1.0 / rate)
    phi = 2 * np.pi * turns * t / duration
    return t, np.stack([radius * np.cos(phi), radius * np.sin(phi), np.zeros_like(phi)], axis=1)


def test_minimum_jerk_reach():
    t, p = min_jerk(distance=0.3, duration=1.2)
    speed, when = metrics.peak_speed(p, RATE)
    assert speed == pytest.approx(1.875 * 0.3 / 1.2, rel=1e-3)
    assert when == pytest.approx(0.5, abs=0.01)
    assert metrics.speed_peaks(p, RATE) == 1
    r2, rms = metrics.minimum_jerk_fit(p, RATE)
    assert r2 > 0.999
    assert rms < 2e-3
    assert metrics.straightness(p) == pytest.approx(1.0, abs=1e-9)
    assert metrics.curvature(p, RATE) == pytest.approx(0.0, abs=1e-6)
    # Authors' reference code (github.com/siva82kb/SPARC) at the published defaults: -1.40.
    assert metrics.sparc(p, RATE) == pytest.approx(-1.40, abs=0.02)
    # Analytic LDLJ-V of a minimum-jerk movement: -ln(720 / 1.875**2) = -5.32. Finite
    # differences blur the jerk step at the end points, so the error shrinks with the rate.
    expected = -math.log(720 / 1.875**2)
    assert metrics.ldlj(p, RATE) == pytest.approx(expected, abs=0.1)
    _, fine = min_jerk(distance=0.3, duration=1.2, rate=1000.0)
    assert metrics.ldlj(fine, 1000.0) == pytest.approx(expected, abs=0.01)


def test_sparc_is_scale_and_duration_invariant():
    values = [
        metrics.sparc(min_jerk(distance=d, duration=T)[1], RATE)
        for d, T in [(0.1, 0.6), (0.5, 1.0), (0.3, 3.0)]
    ]
    assert np.ptp(values) < 0.02


def test_oscillation_is_less_smooth():
    t, p = min_jerk(distance=0.3, duration=1.5)
    wobble = p.copy()
    # A 3 Hz oscillation along the movement, faded in and out so that rest stays rest.
    envelope = np.sin(np.pi * t / t[-1]) ** 2
    wobble[:, 0] += 0.006 * envelope * np.sin(2 * np.pi * 3.0 * t)
    assert metrics.speed_peaks(p, RATE) == 1
    assert metrics.speed_peaks(wobble, RATE) == 3
    assert metrics.sparc(wobble, RATE) < metrics.sparc(p, RATE) - 0.3
    assert metrics.ldlj(wobble, RATE) < metrics.ldlj(p, RATE) - 2.0
    assert metrics.minimum_jerk_fit(wobble, RATE)[0] < 0.95


def test_speed_peak_prominence_threshold():
    t, p = min_jerk(distance=0.3, duration=1.0)
    two = np.concatenate([p, p[1:] + (p[-1] - p[0])])
    assert metrics.speed_peaks(two, RATE) == 2
    # A bump on the decelerating flank: a local maximum whose prominence is under 10 % of the
    # peak speed, so it counts only with a lower threshold.
    t, p = min_jerk(distance=0.3, duration=1.5)
    v = np.gradient(p[:, 0], 1 / RATE)
    v = v + 0.2 * v.max() * np.exp(-0.5 * ((t - 1.1) / 0.05) ** 2)
    x = np.concatenate(([0.0], np.cumsum((v[1:] + v[:-1]) / 2 / RATE)))
    bump = np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)
    assert metrics.speed_peaks(bump, RATE) == 1
    assert metrics.speed_peaks(bump, RATE, prominence_fraction=0.01) == 2


def test_ldlj_speed_kind_differs_on_a_curved_path():
    # Speed-based LDLJ ignores the centripetal part of the jerk, so on a curve it is larger.
    t, p = min_jerk(distance=1.0, duration=1.0)
    s = p[:, 0] - p[0, 0]
    arc = np.stack([0.2 * np.cos(np.pi * s), 0.2 * np.sin(np.pi * s), np.zeros_like(s)], axis=1)
    assert metrics.ldlj(arc, RATE, kind="speed") > metrics.ldlj(arc, RATE) + 0.1
    # On a straight path the two coincide.
    assert metrics.ldlj(p, RATE, kind="speed") == pytest.approx(metrics.ldlj(p, RATE), rel=1e-6)
    with pytest.raises(ValueError, match="kind"):
        metrics.ldlj(p, RATE, kind="acceleration")


def test_straight_line_constant_speed():
    t = np.arange(0, 1.0, 0.01)
    p = np.stack([0.2 * t, 0.1 * t, -0.3 * t], axis=1)
    assert metrics.curvature(p, RATE) == pytest.approx(0.0, abs=1e-9)
    assert metrics.straightness(p) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("radius", [0.05, 0.2, 1.0])
def test_circle_curvature_and_straightness(radius):
    _, p = circle(radius, turns=1.0)
    assert metrics.curvature(p, RATE) == pytest.approx(1 / radius, rel=1e-3)
    _, half = circle(radius, turns=0.5, duration=1.0)
    # Polyline of 101 chords of a semicircle: length -> pi r.
    assert metrics.straightness(half) == pytest.approx(np.pi / 2, rel=1e-3)
    assert metrics.straightness(p) == math.inf


def test_hysteresis_and_frechet_identical_paths_are_zero():
    _, out = min_jerk()
    back = out[::-1]
    assert metrics.hysteresis_area(out, back) == pytest.approx(0.0, abs=1e-12)
    assert frechet_distance(out, back[::-1]) == pytest.approx(0.0, abs=1e-12)


def test_semicircle_out_straight_back():
    r = 0.15
    phi = np.linspace(np.pi, 0, 400)
    out = np.stack([r * np.cos(phi), r * np.sin(phi), np.full_like(phi, 0.3)], axis=1)
    back = np.stack([np.linspace(r, -r, 300), np.zeros(300), np.full(300, 0.3)], axis=1)
    area = metrics.hysteresis_area(out, back, n=400)
    assert area == pytest.approx(np.pi * r**2 / 2, rel=2e-3)
    # Same planar area from similaritymeasures (x-y projection is the plane here).
    ref = similaritymeasures.area_between_two_curves(out[:, :2], back[::-1, :2])
    assert area == pytest.approx(ref, rel=1e-2)
    # Frechet: the semicircle's top is r away from the diameter.
    assert frechet_distance(out, back[::-1]) == pytest.approx(r, rel=1e-2)


def test_hysteresis_is_rotation_invariant_in_3d():
    r = 0.1
    phi = np.linspace(np.pi, 0, 200)
    out = np.stack([r * np.cos(phi), r * np.sin(phi), np.zeros_like(phi)], axis=1)
    back = np.stack([np.linspace(r, -r, 200), np.zeros(200), np.zeros(200)], axis=1)
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_rotvec([0.3, -1.1, 0.7]).as_matrix()
    a = metrics.hysteresis_area(out, back)
    b = metrics.hysteresis_area(out @ rot.T + 1.0, back @ rot.T + 1.0)
    assert a == pytest.approx(b, rel=1e-9)


def test_frechet_matches_similaritymeasures(rng):
    a = np.cumsum(rng.normal(size=(40, 3)), axis=0)
    b = np.cumsum(rng.normal(size=(55, 3)), axis=0)
    assert frechet_distance(a, b) == pytest.approx(similaritymeasures.frechet_dist(a, b), rel=1e-9)


def test_dtw_matches_similaritymeasures(rng):
    a = np.cumsum(rng.normal(size=(30, 3)), axis=0)
    b = np.cumsum(rng.normal(size=(45, 3)), axis=0)
    ref, _ = similaritymeasures.dtw(a, b)
    assert dtw_distance(a, b) == pytest.approx(ref, rel=1e-9)


def test_dtw_to_nearest_picks_the_time_warped_copy():
    t, p = min_jerk(distance=0.3, duration=1.0)
    # Same path with a different timing (slow start) and a shifted copy 5 cm away.
    warped = np.interp(np.linspace(0, 1, 150) ** 1.3, np.linspace(0, 1, len(p)), p[:, 0])
    warped = np.stack([warped, np.full(150, p[0, 1]), np.full(150, p[0, 2])], axis=1)
    shifted = p + [0.0, 0.05, 0.0]
    dist, index = dtw_to_nearest(p, [shifted, warped])
    assert index == 1
    assert dist < 0.005
    dist_shift, _ = dtw_to_nearest(p, [shifted])
    assert dist_shift == pytest.approx(0.05, rel=1e-6)


def test_trajectory_metrics_out_and_back():
    t1, out = min_jerk(distance=0.3, duration=1.0)
    back = out[::-1][1:]
    p = np.concatenate([out, back])
    t = np.arange(len(p)) / RATE
    m = metrics.trajectory_metrics(t, p)
    assert m["split_index"] == len(out) - 1
    assert m["hysteresis_area_m2"] == pytest.approx(0.0, abs=1e-9)
    assert m["frechet_outbound_return_m"] == pytest.approx(0.0, abs=1e-9)
    assert m["straightness_outbound"] == pytest.approx(1.0, abs=1e-9)
    assert m["n_speed_peaks"] == 2
    assert m["peak_speed_m_s"] == pytest.approx(1.875 * 0.3, rel=1e-3)
    assert m["duration_s"] == pytest.approx(2.0)
    assert m["path_length_m"] == pytest.approx(0.6, rel=1e-6)
    assert "dtw_nearest_m" not in m
    m2 = metrics.trajectory_metrics(t, p, references=[p])
    assert m2["dtw_nearest_m"] == pytest.approx(0.0, abs=1e-12)
    assert all(isinstance(v, float) for v in m2.values())


def test_kinematic_measures_from_one_velocity_match_the_single_measures(rng):
    # A wobbly curved path: every measure is non-trivial, so a helper that drifted would show.
    t = np.arange(200) / RATE
    p = np.stack([0.3 * t, 0.1 * np.sin(3 * t), 0.05 * t**2], axis=1) + rng.normal(
        0, 2e-4, (200, 3)
    )
    k = metrics.kinematic_measures(p, RATE)
    assert (k["peak_speed_m_s"], k["peak_speed_relative_time"]) == metrics.peak_speed(p, RATE)
    assert k["n_speed_peaks"] == metrics.speed_peaks(p, RATE)
    assert k["sparc"] == metrics.sparc(p, RATE)
    assert k["ldlj"] == metrics.ldlj(p, RATE)
    assert (k["min_jerk_r2"], k["min_jerk_rms_m_s"]) == metrics.minimum_jerk_fit(p, RATE)
    assert k["curvature_median_1_m"] == metrics.curvature(p, RATE)
    whole = metrics.trajectory_metrics(t, p)  # its rate is 1 / median(dt): equal to rounding
    assert {key: whole[key] for key in k} == pytest.approx(k, rel=1e-12)


def test_trajectory_metrics_rejects_bad_time():
    _, p = min_jerk()
    t = np.arange(len(p)) / RATE
    t_bad = t.copy()
    t_bad[10] += 0.005
    with pytest.raises(ValueError, match="uniform"):
        metrics.trajectory_metrics(t_bad, p)
    with pytest.raises(ValueError, match="split"):
        metrics.trajectory_metrics(t, p, outbound_return_split=0)


def test_read_trajectory_csv_roundtrip(tmp_path):
    t, p = min_jerk()
    f = tmp_path / "traj.csv"
    lines = ["t,x,y,z"] + [f"{a:.6f},{b[0]:.9f},{b[1]:.9f},{b[2]:.9f}" for a, b in zip(t, p)]
    f.write_text("\n".join(lines) + "\n")
    t2, p2 = read_trajectory_csv(f)
    np.testing.assert_allclose(t2, t, atol=1e-6)
    np.testing.assert_allclose(p2, p, atol=1e-8)
    m = metrics.trajectory_metrics(t2, p2)
    assert m["peak_speed_m_s"] == pytest.approx(1.875 * 0.3, rel=1e-3)
    # A one-way path: the split falls on the last sample, out-and-back measures are NaN.
    assert m["split_index"] == len(p) - 1
    assert math.isnan(m["hysteresis_area_m2"]) and math.isnan(m["straightness_return"])


@pytest.mark.parametrize(
    "body, row, column, what",
    [
        ("t,x,y\n0,0,0\n", 1, None, "missing column(s) z"),
        ("t,x,y,z\n0,0,0,0\n0.01,0,abc,0\n0.02,0,0,0\n0.03,0,0,0\n0.04,0,0,0\n", 3, "y", "'abc'"),
        (
            "t,x,y,z\n0,0,0,0\n0.01,0,0,0\n0.01,0,0,0\n0.03,0,0,0\n0.04,0,0,0\n",
            4,
            "t",
            "does not increase",
        ),
        (
            "t,x,y,z\n0,0,0,0\n0.01,0,0,0\n0.02,0,0,0\n0.05,0,0,0\n0.06,0,0,0\n0.07,0,0,0\n",
            5,
            "t",
            "median",
        ),
        ("t,x,y,z\n0,0,0,0\n0.01,0,0,nan\n0.02,0,0,0\n0.03,0,0,0\n0.04,0,0,0\n", 3, "z", "finite"),
    ],
)
def test_read_trajectory_csv_errors_name_file_and_place(tmp_path, body, row, column, what):
    f = tmp_path / "bad.csv"
    f.write_text(body)
    with pytest.raises(DataError) as info:
        read_trajectory_csv(f)
    msg = str(info.value)
    assert str(f) in msg
    assert f"row {row}" in msg
    if column:
        assert f"column {column!r}" in msg
    assert what in msg


def test_read_trajectory_csv_too_short(tmp_path):
    f = tmp_path / "short.csv"
    f.write_text("t,x,y,z\n0,0,0,0\n0.01,0,0,0\n")
    with pytest.raises(DataError, match="only 2 data rows"):
        read_trajectory_csv(f)
