"""Mocap reconstruction: synthetic checks of the estimators and the whole path, then all real UE-ADL
trials."""

from __future__ import annotations

import collections
from pathlib import Path

import numpy as np
import pytest
from drinklib.conventions import SEGMENTS, STATIC_WINDOW_S
from drinklib.errors import DataError
from drinklib.io.ue_adl import MocapTrial, find_trials, read_adl_info, read_vicon_csv
from drinklib.reconstruct import ArmMotion
from drinklib.reconstruct.mocap import (
    fit_cluster_frames,
    fit_joint_centres,
    mocap_to_joints,
    reconstruct_trials,
    sara_axis,
    score_centre,
)
from drinklib.signals import speed
from scipy.spatial.transform import Rotation

# ------------------------------------------------------------- synthetic arm (labelled synthetic)

RATE = 100.0
L_UA, L_FA = 0.30, 0.25
TETRA = np.array([[0.03, 0.0, 0.0], [-0.015, 0.026, 0.0], [-0.015, -0.026, 0.0], [0.0, 0.0, 0.025]])
"""Marker layout of a synthetic 4-marker cluster around its centre (m), not coplanar."""


def _bump(t):
    """0 during the first second (static window), smooth 0 -> 1 -> 0 until 7.5 s."""
    w = np.sin(np.pi * np.clip((t - 1.0) / 6.5, 0.0, 1.0)) ** 2
    return np.where(t < 1.0, 0.0, w)


def synthetic_right_arm(
    rng: np.random.Generator,
    noise_m: float = 3e-4,
    duration_s: float = 8.0,
    pronation_deg: float = 0.0,
):
    """SYNTHETIC right-arm drinking-like motion: markers (lab, Z up, facing +Y) and the true joints.

    Shoulder (glenohumeral) centre fixed in a slowly moving acromion cluster; 3-DoF humerus about
    it; a hinge elbow (axis = humerus x, through the humeral long axis 0.30 m below the shoulder),
    pure unless ``pronation_deg`` > 0 turns the forearm (and its cluster) about its own long axis
    through the elbow centre by up to that angle; 2-DoF wrist 0.25 m further.  Returns ``(markers,
    truth)`` where truth holds the lab joint positions (N, 4, 3) and the humerus/forearm/hand
    rotations (N, 3, 3).
    """
    t = np.arange(int(duration_s * RATE)) / RATE
    w = _bump(t)
    deg = np.deg2rad
    # Acromion: small elevation about a sternoclavicular pivot.
    sc = np.array([0.02, 0.0, 0.33])
    R_acr = Rotation.from_euler("y", -deg(6) * w[:, None]).as_matrix()
    gh0 = np.array([0.17, 0.0, 0.35])
    gh = sc + np.einsum("nij,j->ni", R_acr, gh0 - sc)
    angles = np.stack(
        [
            deg(70) * w * (0.6 + 0.4 * np.sin(2 * np.pi * 0.4 * t)),
            deg(30) * w * np.sin(2 * np.pi * 0.3 * t),
            deg(40) * w * np.sin(2 * np.pi * 0.5 * t + 1.0),
        ],
        axis=1,
    )
    R_hum = R_acr @ Rotation.from_euler("xyz", angles).as_matrix()
    elbow = gh + R_hum @ np.array([0.0, 0.0, -L_UA])
    flex = deg(80) + deg(60) * w * (0.5 + 0.5 * np.sin(2 * np.pi * 0.35 * t))
    pronation = deg(pronation_deg) * w * np.sin(2 * np.pi * 0.55 * t + 0.3)
    R_fa = R_hum @ Rotation.from_euler("xz", np.stack([flex, pronation], axis=1)).as_matrix()
    wrist = elbow + R_fa @ np.array([0.0, 0.0, -L_FA])
    hand_angles = np.stack(
        [
            deg(30) * w * np.sin(2 * np.pi * 0.6 * t),
            deg(20) * w * np.sin(2 * np.pi * 0.45 * t + 0.5),
        ],
        1,
    )
    R_hand = R_fa @ Rotation.from_euler("xy", hand_angles).as_matrix()

    def cluster(R, origin, centre):
        return origin[:, None, :] + np.einsum("nij,mj->nmi", R, centre + TETRA)

    static = np.eye(3)[None].repeat(len(t), 0)
    clusters = {
        "RSHO": cluster(R_acr, gh, np.array([0.0, 0.0, 0.05])),
        "RUAR": cluster(R_hum, gh, np.array([0.05, 0.0, -0.15])),
        "RLAR": cluster(R_fa, elbow, np.array([0.03, 0.0, -0.18])),
        "RHAN": cluster(R_hand, wrist, np.array([0.0, -0.02, -0.07])),
        "LSHO": cluster(
            static, np.tile([-0.17, 0.0, 0.35], (len(t), 1)), np.array([0.0, 0.0, 0.05])
        ),
    }
    hand = clusters["RHAN"].mean(axis=1)
    markers = {}
    for name, x in clusters.items():
        for i in range(4):
            markers[f"{name}{i + 1}"] = x[:, i] + rng.normal(0.0, noise_m, x[:, i].shape)
    markers["STRN"] = np.tile([0.0, 0.05, 0.30], (len(t), 1)) + rng.normal(
        0.0, noise_m, (len(t), 3)
    )
    truth = {
        "joints": np.stack([gh, elbow, wrist, hand], axis=1),
        "R": {"upperarm": R_hum, "forearm": R_fa, "hand": R_hand},
    }
    return markers, truth


def synthetic_trial(markers: dict, hand: str = "R") -> MocapTrial:
    n = len(next(iter(markers.values())))
    return MocapTrial(
        path=Path(f"synthetic_D{hand}1.csv"),
        participant="SYNTH",
        hand=hand,
        trial=1,
        rate_hz=RATE,
        frame=np.arange(1, n + 1),
        markers=markers,
    )


def mirror_to_left(markers: dict) -> dict:
    """The same SYNTHETIC motion performed by a mirror-image participant with the left arm."""
    swap = {"R": "L", "L": "R"}
    out = {}
    for name, x in markers.items():
        new = swap[name[0]] + name[1:] if name[0] in swap else name
        out[new] = x * np.array([-1.0, 1.0, 1.0])
    return out


# Synthetic body frame: participant faces lab +Y, left is lab -X, origin = static shoulder centre.
R_BODY_LAB = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def test_synthetic_score_recovers_known_centre(rng):
    """SYNTHETIC: a centre fixed in two clusters, wide 3-DoF motion, 0.5 mm marker noise -> < 1.5
    mm."""
    n = 600
    t = np.arange(n) / RATE
    R1 = Rotation.from_rotvec(
        np.stack([0.1 * np.sin(t), 0.05 * np.cos(0.7 * t), 0.1 * t / t[-1]], 1)
    ).as_matrix()
    t1 = np.stack([0.01 * np.sin(t), 0.02 * t / t[-1], np.zeros(n)], 1)
    c_in_1 = np.array([0.04, -0.03, -0.06])
    rel = Rotation.from_euler(
        "xyz",
        np.stack([1.0 * np.sin(1.3 * t), 0.6 * np.sin(0.9 * t + 1), 0.8 * np.sin(0.5 * t)], 1),
    )
    R2 = R1 @ rel.as_matrix()
    c_in_2_true = np.array([0.0, 0.01, 0.12])  # centre relative to cluster-2 centre, cluster-2 axes
    centre = t1 + R1 @ c_in_1
    x1 = t1[:, None] + np.einsum("nij,mj->nmi", R1, TETRA)
    x2 = (centre - R2 @ c_in_2_true)[:, None] + np.einsum("nij,mj->nmi", R2, TETRA * 1.3)
    x1 = x1 + rng.normal(0, 5e-4, x1.shape)
    x2 = x2 + rng.normal(0, 5e-4, x2.shape)
    Ra, ta, _, rms_a = fit_cluster_frames(x1)
    Rb, tb, _, _ = fit_cluster_frames(x2)
    assert 3e-4 < rms_a.mean() < 7e-4  # the fit sees the noise, not more
    c1, c2, rms = score_centre(Ra, ta, Rb, tb)
    est = 0.5 * ((Ra @ c1 + ta) + (Rb @ c2 + tb))
    err = est - centre
    assert np.linalg.norm(err.mean(axis=0)) < 1e-3  # the estimated point itself
    assert np.sqrt((err**2).sum(axis=1).mean()) < 1.5e-3  # per frame, incl. cluster-pose noise
    assert rms < 3e-3


def test_synthetic_sara_recovers_hinge_axis(rng):
    """SYNTHETIC: a pure hinge with 0.5 mm marker noise -> axis direction within 1 deg, point within
    1.5 mm."""
    n = 500
    t = np.arange(n) / RATE
    R1 = Rotation.from_rotvec(
        np.stack([0.3 * np.sin(0.8 * t), 0.2 * np.cos(0.5 * t), 0.2 * np.sin(0.3 * t)], 1)
    ).as_matrix()
    t1 = np.stack([0.05 * np.sin(0.4 * t), np.zeros(n), 0.02 * np.cos(0.6 * t)], 1)
    axis_1 = np.array([1.0, 0.2, 0.0]) / np.linalg.norm([1.0, 0.2, 0.0])
    point_1 = np.array([0.02, 0.0, -0.15])
    R_rel = Rotation.from_rotvec(np.outer(1.2 + 0.9 * np.sin(1.1 * t), axis_1)).as_matrix()
    R2 = R1 @ R_rel
    c2 = np.array(
        [0.01, 0.03, -0.10]
    )  # cluster-2 centre relative to the hinge point, cluster-2 axes
    t2 = t1 + R1 @ point_1 + R2 @ c2
    x1 = t1[:, None] + np.einsum("nij,mj->nmi", R1, TETRA) + rng.normal(0, 5e-4, (n, 4, 3))
    x2 = t2[:, None] + np.einsum("nij,mj->nmi", R2, TETRA) + rng.normal(0, 5e-4, (n, 4, 3))
    Ra, ta, _, _ = fit_cluster_frames(x1)
    Rb, tb, _, _ = fit_cluster_frames(x2)
    fit = sara_axis(Ra, ta, Rb, tb)
    # Compare in cluster-1 coordinates: Q maps them onto the true frame-1 axes (constant up to
    # noise).
    Q = Rotation.from_matrix(np.einsum("nji,njk->nik", R1, Ra)).mean().as_matrix()
    d = fit["direction"][:3] / np.linalg.norm(fit["direction"][:3])
    angle = np.degrees(np.arccos(abs(Q @ d @ axis_1)))
    assert angle < 1.0, angle
    p_true = point_1 - TETRA.mean(axis=0)  # cluster-1 origin is the marker centroid
    off = Q @ fit["point"][:3] - p_true
    dist = np.linalg.norm(off - (off @ axis_1) * axis_1)
    assert dist < 1.5e-3, dist
    assert fit["singular_ratio"] < 0.05  # a clean hinge


def test_synthetic_arm_joint_centres_recovered(rng):
    """SYNTHETIC whole path: joint centres in the body frame within 2 mm, rigid segment frames along
    the bones."""
    markers, truth = synthetic_right_arm(rng)
    motion = mocap_to_joints(synthetic_trial(markers))
    assert isinstance(motion, ArmMotion) and not motion.mirrored
    n_static = int(STATIC_WINDOW_S * RATE)
    origin = truth["joints"][:n_static, 0].mean(axis=0)
    true_body = (truth["joints"] - origin) @ R_BODY_LAB.T
    err = np.linalg.norm(motion.joints - true_body, axis=-1)
    assert err.max() < 2e-3, err.max(axis=0)
    np.testing.assert_allclose(motion.info["body_frame"]["R_body_lab"], R_BODY_LAB, atol=1e-3)
    lengths = motion.info["segment_length_mm"]
    assert (
        abs(lengths["upperarm"] - 1000 * L_UA) < 1.5 and abs(lengths["forearm"] - 1000 * L_FA) < 1.5
    )
    assert motion.info["segment_length_std_mm"]["upperarm"] < 1.0
    # Segment x runs proximal -> distal joint; the frame is rigid with the true bone frame.
    for i, seg in enumerate(SEGMENTS):
        R_seg = Rotation.from_quat(motion.segment_orientation[seg]).as_matrix()
        bone = true_body[:, i + 1] - true_body[:, i]
        bone /= np.linalg.norm(bone, axis=1, keepdims=True)
        assert np.degrees(np.arccos(np.einsum("ni,ni->n", R_seg[:, :, 0], bone).min())) < 1.5, seg
        true_body_R = Rotation.from_matrix(np.einsum("ij,njk->nik", R_BODY_LAB, truth["R"][seg]))
        rel = true_body_R.inv() * Rotation.from_matrix(R_seg)
        drift = np.degrees((rel * rel.mean().inv()).magnitude())  # cluster-pose noise only
        assert drift.max() < 1.5 and drift.mean() < 0.5, (seg, drift.max(), drift.mean())
    # Upper-arm y is the flexion axis, pointing to body +y (left) at the start.
    R_ua = Rotation.from_quat(motion.segment_orientation["upperarm"][0]).as_matrix()
    assert R_ua[1, 1] > 0.9


@pytest.mark.parametrize("pronation_deg, method", [(0.0, "sara_shoulder_foot"), (60.0, "score")])
def test_synthetic_elbow_centre_with_and_without_forearm_rotation(rng, pronation_deg, method):
    """SYNTHETIC: a pure hinge places the elbow by the shoulder foot; forearm rotation (as the
    UE-ADL forearm cluster shows) makes the SCoRE point observable, and either way the centre is
    found."""
    markers, truth = synthetic_right_arm(rng, pronation_deg=pronation_deg)
    trial = synthetic_trial(markers)
    model = fit_joint_centres(trial)
    assert model.quality["elbow_method"] == method, model.quality
    assert (model.quality["elbow_sara_singular_ratio"] >= 0.2) == (pronation_deg > 0)
    motion = mocap_to_joints(trial, model=model)
    n_static = int(STATIC_WINDOW_S * RATE)
    true_body = (truth["joints"] - truth["joints"][:n_static, 0].mean(axis=0)) @ R_BODY_LAB.T
    err = np.linalg.norm(motion.joints[:, 1] - true_body[:, 1], axis=-1)
    assert err.max() < 2e-3, err.max()


def test_synthetic_left_arm_mirrors_onto_right(rng):
    """SYNTHETIC: the mirror-image left-arm trial reconstructs to the very same right-arm motion."""
    markers, _ = synthetic_right_arm(rng)
    right = mocap_to_joints(synthetic_trial(markers, "R"))
    left = mocap_to_joints(synthetic_trial(mirror_to_left(markers), "L"))
    assert left.mirrored and not right.mirrored
    np.testing.assert_allclose(left.joints, right.joints, atol=1e-9)
    for seg in SEGMENTS:
        diff = (
            Rotation.from_quat(left.segment_orientation[seg]).inv()
            * Rotation.from_quat(right.segment_orientation[seg])
        ).magnitude()
        assert diff.max() < 1e-6, seg
    # Both trials share one anatomical body frame (y = participant's left), before the mirror.
    np.testing.assert_allclose(left.info["body_frame"]["R_body_lab"], R_BODY_LAB, atol=1e-3)


def test_bad_trial_input(rng):
    markers, _ = synthetic_right_arm(rng, duration_s=2.0)
    gappy = dict(markers)
    gappy["RLAR2"] = markers["RLAR2"].copy()
    gappy["RLAR2"][70:80] = np.nan
    with pytest.raises(
        DataError, match=r"synthetic_DR1\.csv: marker 'RLAR2', frame 71: missing samples"
    ):
        mocap_to_joints(synthetic_trial(gappy))
    missing = {k: v for k, v in markers.items() if k != "LSHO3"}
    with pytest.raises(DataError, match=r"marker 'LSHO3'.*marker missing"):
        mocap_to_joints(synthetic_trial(missing))
    short = {k: v[:20] for k, v in markers.items()}
    with pytest.raises(DataError, match="only 20 frames"):
        mocap_to_joints(synthetic_trial(short))


# ---------------------------------------------------------------- real UE-ADL trials

Result = collections.namedtuple("Result", "trial motion")


@pytest.fixture(scope="module")
def real(ue_adl_root) -> list[Result]:
    """Every real drinking trial, reconstructed with one pooled joint-centre model per arm."""
    info = read_adl_info(ue_adl_root / "ADLinfo.xlsx")
    trials = [read_vicon_csv(path) for path in find_trials(ue_adl_root)]
    return [Result(tr, m) for tr, m in zip(trials, reconstruct_trials(trials, info))]


def cup_and_mouth(joints: np.ndarray, rate_hz: float) -> tuple[int, int]:
    """Test-side landmarks: mouth = highest hand node; cup = lowest-speed hand sample before it
    among samples in the forward half of the pre-mouth excursion and within 5 cm of the start
    height."""
    hand = joints[:, 3]
    n0 = int(STATIC_WINDOW_S * rate_hz)
    start = hand[:n0].mean(axis=0)
    mouth = int(np.argmax(hand[:, 2]))
    pre = np.arange(mouth)
    fwd = hand[pre, 0] >= start[0] + 0.5 * (hand[pre, 0].max() - start[0])
    low = hand[pre, 2] < start[2] + 0.05
    cand = pre[fwd & low]
    return int(cand[np.argmin(speed(hand, rate_hz)[cand])]), mouth


def test_real_body_frame_cup_in_front_mouth_above(real):
    for trial, motion in real:
        j = motion.joints
        assert j.shape == (trial.n_frames, 4, 3)
        n0 = int(STATIC_WINDOW_S * trial.rate_hz)
        np.testing.assert_allclose(j[:n0, 0].mean(axis=0), 0.0, atol=1e-9)
        cup, mouth = cup_and_mouth(j, trial.rate_hz)
        hand = j[:, 3]
        start = hand[:n0].mean(axis=0)
        sp = speed(hand, trial.rate_hz)
        name = trial.path.name
        assert sp[cup] < 0.25 * sp.max(), name  # a real stop at the cup
        assert hand[cup, 0] > 0.25, name  # cup 0.34-0.47 m in front of the shoulder
        assert hand[cup, 0] - start[0] > 0.03, name  # ... and beyond the start position
        assert hand[cup, 1] < 0.0, name  # in front of the acting (right) hand
        assert hand[mouth, 2] - hand[cup, 2] > 0.2, name  # mouth 0.29-0.70 m above the cup
        assert hand[mouth, 2] > 0.0, name  # hand above shoulder height at the mouth


def test_real_segment_lengths_constant_and_agree_with_adlinfo(real):
    std = np.array([[m.info["segment_length_std_mm"][s] for s in SEGMENTS] for _, m in real])
    # Measured over all 121 trials: upper arm <= 7.2 mm, forearm <= 5.0 mm, hand <= 1.2 mm.
    assert (std[:, 0] < 8).all() and (std[:, 1] < 6).all() and (std[:, 2] < 2).all()
    assert np.median(std[:, 0]) < 4 and np.median(std[:, 1]) < 3
    err = np.array(
        [[m.info["length_error_mm"][s] for s in ("upperarm", "forearm")] for _, m in real]
    )
    # Forearm (elbow centre -> wrist centre) vs the tape-measured lower arm: median -3 mm, range
    # -20..+29.
    assert abs(np.median(err[:, 1])) < 10 and (np.abs(err[:, 1]) < 35).all()
    # Upper arm is systematically shorter (median -31 mm, range -80..-9): the functional shoulder
    # centre lies below the acromion that a tape measure starts from.
    assert -45 < np.median(err[:, 0]) < -20 and (err[:, 0] < 0).all() and (err[:, 0] > -90).all()
    # One model per arm: a participant's trials agree on their segment lengths (measured <= 4.0 mm).
    by_arm = collections.defaultdict(list)
    for trial, m in real:
        lengths = m.info["segment_length_mm"]
        by_arm[trial.participant, trial.hand].append([lengths["upperarm"], lengths["forearm"]])
    assert max(np.ptp(np.array(v), axis=0).max() for v in by_arm.values()) < 6
    q = np.array(
        [
            [
                m.info["joint_centre_quality"][k]
                for k in ("shoulder_score_rms_mm", "wrist_score_rms_mm")
            ]
            for _, m in real
        ]
    )
    assert (q < 12).all()
    assert all(m.info["joint_centre_quality"]["model_trials"] >= 5 for _, m in real)


def test_real_pooled_model_beats_per_trial_fit(ue_adl_root):
    """ADL002's right arm: per-trial forearm lengths spread 7.7 mm, pooled 1.1 mm (measured)."""
    trials = [read_vicon_csv(p) for p in sorted((ue_adl_root / "ADL002").glob("ADL002DR[0-9].csv"))]
    model = fit_joint_centres(trials)
    assert model.n_frames == sum(tr.n_frames for tr in trials) and len(model.sources) == 5
    pooled = [
        mocap_to_joints(tr, model=model).info["segment_length_mm"]["forearm"] for tr in trials
    ]
    single = [mocap_to_joints(tr).info["segment_length_mm"]["forearm"] for tr in trials]
    assert np.ptp(pooled) < 3 and np.ptp(single) > 3 * np.ptp(pooled), (pooled, single)
    with pytest.raises(
        DataError, match=r"ADL002DL1\.csv: participant/hand ADL002/L; expected ADL002/R"
    ):
        fit_joint_centres(trials + [read_vicon_csv(ue_adl_root / "ADL002" / "ADL002DL1.csv")])
    left = read_vicon_csv(ue_adl_root / "ADL002" / "ADL002DL1.csv")
    with pytest.raises(
        DataError,
        match=r"ADL002DL1\.csv: joint-centre model of ADL002/R; expected a model of ADL002/L",
    ):
        mocap_to_joints(left, model=model)


def test_real_mirroring_left_trials(real):
    cups = collections.defaultdict(list)
    for trial, motion in real:
        assert motion.mirrored == (trial.hand == "L")
        # The elbow stays lateral (right, -y) of the shoulder for right and mirrored left arms
        # alike, but for a moment of horizontal adduction at the mouth: ADL010DL5 crosses by 1.0 cm
        # (the static trial's epicondyle midpoint, 16.5 mm from this centre, crosses by 1.5 cm).
        y = motion.joints[:, 1, 1]
        assert (y < 0).mean() > 0.8 and y.max() < 0.02, trial.path.name
        cup, _ = cup_and_mouth(motion.joints, trial.rate_hz)
        cups[trial.participant, trial.hand].append(motion.joints[cup, 3])
    # Cups were placed in front of each hand: mirrored left cups land on the right ones (measured <=
    # 87 mm).
    for participant in {p for p, _ in cups}:
        gap = np.linalg.norm(
            np.mean(cups[participant, "L"], 0) - np.mean(cups[participant, "R"], 0)
        )
        assert gap < 0.1, participant


def test_real_segment_orientation_follows_bones(real):
    for trial, motion in real[::10]:
        for i, seg in enumerate(SEGMENTS):
            q = motion.segment_orientation[seg]
            assert q.shape == (trial.n_frames, 4)
            np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-9)
            bone = np.diff(motion.joints[:, i : i + 2], axis=1)[:, 0]
            bone /= np.linalg.norm(bone, axis=1, keepdims=True)
            x_axis = Rotation.from_quat(q).as_matrix()[:, :, 0]
            angle = np.degrees(np.arccos(np.clip(np.einsum("ni,ni->n", x_axis, bone), -1, 1)))
            assert np.median(angle) < 3.0, (trial.path.name, seg)


def test_real_info_without_adlinfo(ue_adl_root):
    trial = read_vicon_csv(ue_adl_root / "ADL004" / "ADL004DL2.csv")
    motion = mocap_to_joints(trial)
    assert "length_error_mm" not in motion.info
    assert motion.info["side"] == "L" and motion.info["hand_node"] == "LHAN cluster centroid"
    unknown = read_adl_info(ue_adl_root / "ADLinfo.xlsx")["ADL020"]  # listed, never measured
    assert "length_error_mm" not in mocap_to_joints(trial, unknown).info
