"""Event detection and time normalisation: a synthetic drinking trial with known events, the
failure modes, and every real UE-ADL drinking trial."""

from __future__ import annotations

import numpy as np
import pytest
from drinklib.analysis.reference_ranges import human_reference_ranges
from drinklib.conventions import N_DRINK, N_REACH, N_RETURN
from drinklib.errors import DataError
from drinklib.prep.segmentation import (
    HAND,
    Events,
    detect_events,
    mouth_frame,
    phase_durations_s,
    time_normalise,
)
from drinklib.signals import minimum_jerk

RATE = 100.0
START = np.array([0.25, -0.20, -0.33])  # hand on the table, body frame (m)
CUP = np.array([0.45, -0.15, -0.30])
MOUTH = np.array([0.15, 0.05, 0.05])


def min_jerk_legs(legs, rest_s=1.0):
    """SYNTHETIC hand path: minimum-jerk legs ``(from, to, seconds)`` between rests, with the other
    nodes rigidly offset; joints (N, 4, 3) m, body frame."""
    pieces = [np.repeat(legs[0][0][None], int(rest_s * RATE), axis=0)]
    for a, b, dur in legs:
        n = int(round(dur * RATE))
        s, _ = minimum_jerk(np.arange(1, n + 1) / n)
        pieces.append(a + (b - a) * s[:, None])
    pieces.append(np.repeat(legs[-1][1][None], int(rest_s * RATE), axis=0))
    return arm_from_hand(np.concatenate(pieces))


def arm_from_hand(hand):
    """SYNTHETIC arm (N, 4, 3) m around a hand path (N, 3): shoulder fixed, wrist and elbow
    offset."""
    shoulder = np.zeros_like(hand)
    wrist = hand - [0.08, 0.0, 0.0]
    elbow = 0.5 * (shoulder + wrist) - [0.0, 0.0, 0.05]
    return np.stack([shoulder, elbow, wrist, hand], axis=1)


def synthetic_drinking_trial(
    rng=None,
    *,
    reach_s=1.0,
    grasp_s=0.5,
    transport_s=1.0,
    drink_s=1.5,
    back_s=1.0,
    release_s=0.4,
    return_s=1.0,
    rest_s=1.0,
    noise_m=0.0,
    mouth=MOUTH,
):
    """SYNTHETIC drinking trial: minimum-jerk hand movements start -> cup -> mouth -> cup -> start
    with pauses. Returns joints (N, 4, 3) m and the true event times, seconds (onset, grasp,
    mouth, release, offset; the three pauses' middles)."""
    joints = min_jerk_legs(
        [
            (START, CUP, reach_s),
            (CUP, CUP, grasp_s),
            (CUP, mouth, transport_s),
            (mouth, mouth, drink_s),
            (mouth, CUP, back_s),
            (CUP, CUP, release_s),
            (CUP, START, return_s),
        ],
        rest_s,
    )
    if noise_m:
        joints = joints + rng.normal(scale=noise_m, size=joints.shape)
    grasp = rest_s + reach_s + grasp_s / 2
    mouth_t = grasp + grasp_s / 2 + transport_s + drink_s / 2
    release = mouth_t + drink_s / 2 + back_s + release_s / 2
    offset = release + release_s / 2 + return_s
    return joints, np.array([rest_s, grasp, mouth_t, release, offset])


def test_synthetic_trial_events(rng):
    joints, truth = synthetic_drinking_trial(rng, noise_m=3e-4)
    events = detect_events(joints, RATE, path="synthetic.csv")
    found = events.as_array() / RATE
    # Onset/offset at 3 % of the peak speed lie a few tens of ms inside the minimum-jerk ends.
    assert found[0] == pytest.approx(truth[0], abs=0.12)
    assert found[0] > truth[0]
    assert found[4] == pytest.approx(truth[4], abs=0.12)
    assert found[4] < truth[4]
    np.testing.assert_allclose(found[1:4], truth[1:4], atol=0.12)
    reach, drink, back = phase_durations_s(events, RATE)
    assert reach == pytest.approx(1.25, abs=0.15)
    assert drink == pytest.approx(0.25 + 1.0 + 1.5 + 1.0 + 0.2, abs=0.15)
    assert back == pytest.approx(0.2 + 1.0, abs=0.15)


def normalised_mouth(events: Events) -> float:
    """The detected mouth event as a fractional frame of the 150-frame trial (time_normalise maps
    grasp..release linearly onto frames 29..149)."""
    return N_REACH - 1 + N_DRINK * (events.mouth - events.grasp) / (events.release - events.grasp)


def test_mouth_frame_of_time_normalised_trials(rng):
    trials = []
    for drink_s in (0.8, 1.5, 3.0):
        joints, truth = synthetic_drinking_trial(rng, drink_s=drink_s, noise_m=2e-4)
        events = detect_events(joints, RATE)
        trial, _ = time_normalise(joints, events)
        truth_frame = N_REACH - 1 + N_DRINK * (truth[2] - truth[1]) / (truth[3] - truth[1])
        assert abs(mouth_frame(trial[:, HAND]) - truth_frame) <= 2.0
        assert abs(mouth_frame(trial[:, HAND]) - normalised_mouth(events)) <= 2.0
        trials.append(trial)
    batch = np.stack(trials)
    frames = mouth_frame(batch[..., HAND, :])
    assert frames.shape == (3,) and frames.dtype.kind == "i"
    # The drink alone (120 frames after the grasp) gives the same event, one reach shorter.
    np.testing.assert_array_equal(mouth_frame(batch[:, N_REACH:, HAND]), frames - N_REACH)
    with pytest.raises(ValueError, match="expected"):
        mouth_frame(batch[:, :100, HAND])


def test_mouth_frame_is_middle_of_top_plateau():
    # The drink (frames 29..149): ramp up 50 frames, plateau 21, ramp down to 0.05 over 50.
    z = np.r_[np.zeros(N_REACH - 1), np.linspace(0, 1, 50), np.ones(21), np.linspace(1, 0.05, 50)]
    path = np.stack([np.zeros_like(z), np.zeros_like(z), z], axis=1)
    # Within 10 % of the lift (1 - 0.025) below the top: drink samples 45..76 (ramps of 1/49 and
    # 0.95/49 per sample) -> middle 60 -> trial frame 29 + 60.
    assert mouth_frame(path) == N_REACH - 1 + 60
    assert mouth_frame(path[N_REACH:]) == 60 - 1


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(drink_s=6.0, transport_s=1.6),
        dict(reach_s=0.6, return_s=0.6),
        dict(grasp_s=0.25, release_s=0.25),
    ],
)
def test_synthetic_trial_variants(rng, kwargs):
    joints, truth = synthetic_drinking_trial(rng, noise_m=3e-4, **kwargs)
    found = detect_events(joints, RATE).as_array() / RATE
    np.testing.assert_allclose(found, truth, atol=0.15)


@pytest.mark.parametrize("rate", [60.0, 120.0])
def test_other_sampling_rates(rng, rate):
    joints, truth = synthetic_drinking_trial(rng, noise_m=3e-4)
    src = np.arange(len(joints)) / RATE
    dst = np.arange(0.0, src[-1], 1.0 / rate)
    flat = joints.reshape(len(joints), -1)
    resampled = np.stack([np.interp(dst, src, flat[:, k]) for k in range(flat.shape[1])], axis=1)
    events = detect_events(resampled.reshape(len(dst), 4, 3), rate)
    np.testing.assert_allclose(events.as_array() / rate, truth, atol=0.15)


def test_phase_durations_s():
    assert phase_durations_s(Events(10, 110, 300, 510, 600), 100.0) == pytest.approx(
        (1.0, 4.0, 0.9)
    )


def test_time_normalise_indices_and_interpolation():
    n = 700
    # Joints that move linearly in time: interpolation in time must reproduce them exactly.
    t = np.arange(n, dtype=float)
    joints = np.stack([np.stack([t, 2 * t + v, -t], axis=1) for v in range(4)], axis=1)
    events = Events(onset=50, grasp=137, mouth=300, release=451, offset=603)
    trial, back = time_normalise(joints, events)
    assert trial.shape == (N_REACH + N_DRINK, 4, 3) and back.shape == (N_RETURN, 4, 3)
    expected_s = np.concatenate([np.linspace(50, 137, 30), np.linspace(137, 451, 121)[1:]])
    np.testing.assert_allclose(trial[:, 2, 0], expected_s, atol=1e-9)
    np.testing.assert_allclose(trial[:, 1, 1], 2 * expected_s + 1, atol=1e-9)
    np.testing.assert_allclose(back[:, 3, 2], -np.linspace(451, 603, 31)[1:], atol=1e-9)
    np.testing.assert_allclose(trial[0], joints[50])
    np.testing.assert_allclose(trial[29], joints[137])
    np.testing.assert_allclose(trial[149], joints[451])
    np.testing.assert_allclose(back[-1], joints[603])


def test_time_normalise_nonlinear_and_last_sample():
    joints = np.sin(np.arange(400.0))[:, None, None] * np.ones((1, 4, 3))
    events = Events(0, 100, 200, 300, 399)
    trial, back = time_normalise(joints, events)
    s = np.linspace(0, 100, 30)[7]
    expected = np.interp(s, np.arange(400.0), joints[:, 0, 0])
    assert trial[7, 0, 0] == pytest.approx(expected, abs=1e-12)
    np.testing.assert_allclose(back[-1], joints[399])
    with pytest.raises(ValueError, match="increasing"):
        time_normalise(joints, Events(0, 100, 90, 300, 399))
    with pytest.raises(ValueError):
        time_normalise(joints, Events(0, 100, 200, 300, 400))


def _message(excinfo) -> str:
    return str(excinfo.value)


def test_no_lift_is_rejected(rng):
    joints, _ = synthetic_drinking_trial(rng, mouth=CUP + [-0.2, 0.1, 0.03])
    with pytest.raises(DataError) as info:
        detect_events(joints, RATE, path="trialA.csv")
    msg = _message(info)
    # The "mouth" is 3 cm above the cup, 6 cm above the start.
    assert "trialA.csv" in msg and "mouth" in msg and "rises only 6.0 cm" in msg


def test_trial_cut_mid_movement_is_rejected(rng):
    joints, truth = synthetic_drinking_trial(rng)
    cut = joints[int((truth[0] + 0.5) * RATE) :]
    with pytest.raises(DataError) as info:
        detect_events(cut, RATE, path="trialB.csv")
    msg = _message(info)
    assert "trialB.csv" in msg and "frame 0" in msg and "onset" in msg and "already moves" in msg
    cut = joints[: int((truth[4] - 0.3) * RATE)]
    with pytest.raises(DataError, match="offset: the hand still moves"):
        detect_events(cut, RATE, path="trialB.csv")


def test_reach_straight_to_mouth_has_no_grasp(rng):
    # No cup: the hand goes from the start straight up to the mouth and back.
    joints = min_jerk_legs([(START, MOUTH, 1.2), (MOUTH, MOUTH, 1.5), (MOUTH, START, 1.2)])
    with pytest.raises(DataError) as info:
        detect_events(joints, RATE, path="trialC.csv")
    msg = _message(info)
    assert "trialC.csv" in msg and "grasp" in msg


def test_no_pause_at_the_cup_is_rejected():
    # One minimum-jerk sweep along start -> cup -> mouth: the hand passes the cup at speed.
    corners = np.array([START, CUP, MOUTH])
    seg = np.linalg.norm(np.diff(corners, axis=0), axis=1)
    s_knots = np.concatenate(([0.0], np.cumsum(seg)))
    tau = np.arange(1, 201) / 200
    s = s_knots[-1] * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
    sweep = np.stack([np.interp(s, s_knots, corners[:, k]) for k in range(3)], axis=1)
    back = min_jerk_legs([(MOUTH, MOUTH, 1.5), (MOUTH, START, 1.2)])[:, 3]
    joints = arm_from_hand(np.concatenate([np.repeat(START[None], 100, axis=0), sweep, back]))
    with pytest.raises(DataError) as info:
        detect_events(joints, RATE, path="trialD.csv")
    msg = _message(info)
    assert "trialD.csv" in msg and "grasp: the hand never slows down at the cup" in msg


def test_static_and_malformed_input():
    still = np.zeros((500, 4, 3))
    with pytest.raises(DataError, match="peak speed only 0.000 m/s"):
        detect_events(still, RATE, path="still.csv")
    with pytest.raises(DataError, match=r"shape \(500, 4\)"):
        detect_events(still[:, :, 0], RATE, path="flat.csv")
    joints, _ = synthetic_drinking_trial()
    joints[123, 3, 1] = np.nan
    with pytest.raises(DataError, match="frame 123.*NaN"):
        detect_events(joints, RATE, path="nan.csv")
    with pytest.raises(DataError, match="only 50 samples"):
        detect_events(joints[:50], RATE, path="short.csv")


def test_too_long_drink_is_rejected(rng):
    joints, _ = synthetic_drinking_trial(rng, drink_s=35.0)
    with pytest.raises(DataError, match="drink phase lasts 3[78]\\.[0-9]+ s.*expected 0.5-30.0 s"):
        detect_events(joints, RATE, path="slow.csv")


def test_reference_ranges_of_synthetic_trials(rng):
    trials = [synthetic_drinking_trial(rng, reach_s=r, noise_m=2e-4)[0] for r in (0.8, 1.0, 1.2)]
    ranges = human_reference_ranges([(j, RATE) for j in trials] + [(np.zeros((600, 4, 3)), RATE)])
    assert ranges["n_trials"] == (3.0, 3.0, 3.0)
    assert ranges["n_rejected"] == (1.0, 1.0, 1.0)
    # Reach = minimum-jerk leg + half the 0.5 s grasp pause (1.25 s), less the ~75 ms that the
    # 3 % onset threshold (3 % of the faster transport's peak) cuts off.
    assert 1.1 < ranges["reach_s"][1] < 1.25
    assert ranges["reach_s"][0] < ranges["reach_s"][1] < ranges["reach_s"][2]
    assert ranges["mouth_height_m"][1] == pytest.approx(MOUTH[2] - CUP[2], abs=0.01)
    assert ranges["n_speed_peaks"][1] == 4
    # The synthetic return retraces the outbound path: no hysteresis.
    assert ranges["hysteresis_area_m2"][2] < 1e-3
    with pytest.raises(ValueError, match="no trial"):
        human_reference_ranges([(np.zeros((600, 4, 3)), RATE)])


# --- real UE-ADL trials -------------------------------------------------------------------


@pytest.fixture(scope="module")
def real_motions(ue_adl_root):
    from drinklib.io.ue_adl import find_trials, read_vicon_csv
    from drinklib.reconstruct.mocap import mocap_to_joints

    motions, errors = [], []
    for path in find_trials(ue_adl_root):
        try:
            motions.append((path, mocap_to_joints(read_vicon_csv(path))))
        except DataError as exc:
            errors.append(exc)
    return motions, errors


@pytest.mark.slow
def test_real_trials_segment(real_motions):
    motions, read_errors = real_motions
    assert len(motions) >= 100
    ok, failed = {}, []
    for path, motion in motions:
        try:
            ok[path] = detect_events(motion.joints, motion.rate_hz, path=path)
        except DataError as exc:
            assert str(path) in str(exc)
            failed.append(exc)
    total = len(motions) + len(read_errors)
    assert len(ok) >= 0.95 * total, [str(e) for e in failed + read_errors]
    durations = np.array([phase_durations_s(e, 100.0) for e in ok.values()])
    # Plausible ranges for a comfortable-speed drink by healthy adults.
    assert np.all((durations[:, 0] > 0.3) & (durations[:, 0] < 3.0))
    assert np.all((durations[:, 1] > 1.0) & (durations[:, 1] < 15.0))
    assert np.all((durations[:, 2] > 0.3) & (durations[:, 2] < 3.0))
    for (path, motion), events in zip(motions, ok.values()):
        hand = motion.joints[:, 3]
        e = events.as_array()
        assert np.all(np.diff(e) > 0)
        # The cup is put back near where it was taken, and the mouth is well above it.
        assert np.linalg.norm(hand[events.grasp, :2] - hand[events.release, :2]) < 0.1, path
        assert hand[events.mouth, 2] - hand[events.grasp, 2] > 0.2, path
        # The cup is in front of the hand's start position (body x forward).
        assert hand[events.grasp, 0] > hand[events.onset, 0] - 0.02, path
    # The one mouth-event rule on the time-normalised trials agrees with the detected event.
    joints = dict(motions)
    gap = [
        abs(mouth_frame(time_normalise(joints[p].joints, e)[0][:, HAND]) - normalised_mouth(e))
        for p, e in ok.items()
    ]
    assert max(gap) <= 1.5, max(gap)


@pytest.mark.slow
def test_real_reference_ranges(real_motions):
    motions, _ = real_motions
    ranges = human_reference_ranges([m for _, m in motions])
    assert ranges["n_rejected"][0] <= 0.05 * len(motions)
    for key, (p5, p50, p95) in ranges.items():
        assert p5 <= p50 <= p95, key
    assert 0.5 < ranges["reach_s"][1] < 2.0
    assert 1.5 < ranges["drink_s"][1] < 8.0
    assert 0.4 < ranges["return_s"][1] < 2.0
    assert 0.3 < ranges["peak_speed_m_s"][1] < 1.5
    # Four movement units: less smooth than one minimum-jerk movement (-1.40).
    assert ranges["sparc"][2] < -1.6
    assert ranges["n_speed_peaks"][1] >= 4
