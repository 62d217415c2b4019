"""UE-ADL marker clusters -> arm joint centres and segment orientations in the body frame.

Method
------
1. Zero-phase low-pass of every marker (4th-order Butterworth, 10 Hz by default, as the UE-ADL
   authors filter; :func:`drinklib.signals.lowpass`).
2. Cluster frames: each 4-marker cluster (shoulder/acromion ``SHO``, upper arm ``UAR``, forearm
   ``LAR``, hand ``HAN``) gets a reference shape (Procrustes mean over the fitted frames, centred,
   expressed on its principal axes) and per-frame rotation + translation by SVD/Kabsch (Arun et
   al. 1987; the geometry is in :mod:`drinklib.reconstruct.functional`).
3. Functional joint centres from the relative motion of two clusters, fitted once per arm
   (:func:`fit_joint_centres`): on the trial itself (:func:`mocap_to_joints` default) or pooled
   over the trials of a participant's arm that agree with each other (:func:`fit_pooled`,
   :mod:`drinklib.reconstruct.pooling`; :func:`reconstruct_trials`, recommended: a participant's
   segment lengths then agree across trials far more closely than with per-trial fits; the
   measured spreads are in ``docs/data.md``):

   * shoulder (glenohumeral) centre: SCoRE (Ehrig et al. 2006, J Biomech 39:2798) of the upper-arm
     cluster relative to the acromion cluster;
   * elbow: SARA flexion axis (Ehrig et al. 2007, J Biomech 40:2150) of forearm vs upper arm
     (it sets the segment frames' y axis).  The centre: the forearm cluster turns with the
     forearm's pronation as well as with flexion, and both rotation axes pass close to the elbow
     centre, so when the recording shows forearm rotation (SARA ``singular_ratio`` at least
     ``FOREARM_ROTATION_RATIO``: the SCoRE system is determined in every direction) the centre is
     the SCoRE point of forearm vs upper arm.  For a pure hinge (ratio below it) the centre's
     place along the axis is not observable and the axis point nearest the glenohumeral centre
     is used instead (the humeral long axis runs from the glenohumeral centre perpendicular to
     the flexion axis); on real arms that foot is far off, as a few degrees of axis tilt move it
     along the axis by the humerus' lever (the anatomical check,
     :mod:`drinklib.reconstruct.anatomy`; its numbers: ``docs/data.md``);
   * wrist: SCoRE of the hand cluster relative to the forearm cluster.

   Each centre is a fixed point in both clusters' frames; per frame, the joint is the mean of the
   two clusters' estimates (their distance is the SCoRE/SARA residual reported in ``info``).
4. Hand node: the hand-cluster centroid (markers on the back of the hand, ~2 cm above the
   metacarpal bones), a point rigid with the hand.
5. Body frame (:mod:`drinklib.conventions`): origin = acting shoulder centre averaged over the first
   ``STATIC_WINDOW_S``; z = lab Z (up in these Vicon recordings); y = horizontal direction from the
   right to the left shoulder-cluster centroid over the same window (the participant's left);
   x = y x z (forward).  Left-hand trials: the left arm is reconstructed from the L markers with
   the left shoulder as origin in the same anatomical frame, then mirrored y -> -y
   (``mirrored=True``) so it reads as a right arm.

Segment frames (``ArmMotion.segment_orientation``)
-------------------------------------------------
Each segment frame is rigidly attached to its cluster (constant rotation offset from the cluster
frame), so it moves exactly as an IMU strapped to that segment would:

* x: proximal -> distal joint centre (upper arm: shoulder -> elbow, forearm: elbow -> wrist,
  hand: wrist -> hand node);
* y: the elbow flexion axis, orthogonalised to x, signed to point to the participant's left
  (body +y) in the start pose; the upper arm and forearm carry their own copy of the SARA axis,
  the hand takes the axis as it lies in the start pose;
* z = x X y.

Mirrored trials use ``M R M`` with ``M = diag(1, -1, 1)``; this keeps the frames right-handed and
keeps segment +y pointing to body +y, so mirrored and right-arm segment frames share one convention.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from drinklib.conventions import SEGMENTS, STATIC_WINDOW_S
from drinklib.errors import DataError
from drinklib.io.mocap_trial import CLUSTER_SIZE, CLUSTERS, MocapTrial
from drinklib.io.ue_adl import ParticipantInfo
from drinklib.reconstruct import MIRROR, ArmMotion
from drinklib.reconstruct.functional import fit_cluster_frames, pair_rms, sara_axis, score_centre
from drinklib.reconstruct.mocap_info import (
    adlinfo_lengths,
    checked_lengths_mm,
    joint_centre_quality,
    trial_info,
)
from drinklib.reconstruct.pooling import disagreements, pair_disagrees, pool_features
from drinklib.signals import lowpass

FOREARM_ROTATION_RATIO = 0.2
"""SARA singular ratio from which the elbow centre is the SCoRE point (forearm rotation seen);
below it the elbow moved as a hinge and the centre is the axis point nearest the shoulder centre."""


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _segment_offset(x_local: np.ndarray, y_hint_local: np.ndarray) -> np.ndarray:
    """(3, 3) segment -> cluster rotation: x along ``x_local``, y = ``y_hint_local`` made
    orthogonal."""
    x = _unit(x_local)
    y = _unit(y_hint_local - (y_hint_local @ x) * x)
    return np.stack([x, y, np.cross(x, y)], axis=1)


@dataclass(frozen=True)
class JointCentreModel:
    """Functional joint centres of one arm, fixed in its cluster frames (fitted by
    :func:`fit_joint_centres`).

    Attributes
    ----------
    participant, side : str
        Whose arm (``side`` ``"R"``/``"L"``, the acting arm).
    shapes : dict[str, ndarray]
        Cluster (``SHO``, ``UAR``, ``LAR``, ``HAN``) -> (4, 3) marker positions in its cluster
        frame, m.
    centres : dict[str, dict[str, ndarray]]
        Joint (``shoulder``, ``elbow``, ``wrist``) -> {cluster: (3,) centre in that cluster
        frame, m} for the two clusters either side of the joint.
    flexion_axis : dict[str, ndarray]
        ``UAR`` and ``LAR`` -> (3,) unit elbow flexion axis in that cluster frame (SARA), sign
        arbitrary.
    quality : dict
        Residuals over the fitting frames: ``shoulder_score_rms_mm``, ``elbow_sara_rms_mm`` (RMS
        distance of the two clusters' elbow estimates, whichever method placed it),
        ``wrist_score_rms_mm``, ``elbow_sara_singular_ratio``, and ``elbow_method``
        (``"score"`` or ``"sara_shoulder_foot"``, see the module docstring).
    sources : tuple of str
        The trial files fitted.
    n_frames : int
        Frames pooled.
    """

    participant: str
    side: str
    shapes: dict[str, np.ndarray]
    centres: dict[str, dict[str, np.ndarray]]
    flexion_axis: dict[str, np.ndarray]
    quality: dict
    sources: tuple[str, ...]
    n_frames: int


def _smoothed_clusters(trial: MocapTrial, cutoff_hz: float) -> dict[str, np.ndarray]:
    """Low-passed clusters of the acting arm plus the other shoulder: cluster -> (N, 4, 3) m, lab.

    Keys ``SHO``, ``UAR``, ``LAR``, ``HAN`` (acting side) and ``other_SHO``. DataError for a rate
    the low-pass cannot filter at ``cutoff_hz``, too few frames, or a missing / incomplete marker.
    """
    side = trial.hand
    other = {"R": "L", "L": "R"}[side]
    n = trial.n_frames
    if not 0 < cutoff_hz < trial.rate_hz / 2:
        raise DataError(
            trial.path,
            f"rate {trial.rate_hz:g} Hz",
            expected=f"a rate above {2 * cutoff_hz:g} Hz for the {cutoff_hz:g} Hz marker low-pass",
        )
    min_frames = max(2 * int(round(STATIC_WINDOW_S * trial.rate_hz)), 30)
    if n < min_frames:
        raise DataError(trial.path, f"only {n} frames", expected=f"at least {min_frames} frames")
    prefixes = [f"{side}{c}" for c in CLUSTERS] + [f"{other}SHO"]
    raw = []
    for prefix in prefixes:
        for i in range(1, CLUSTER_SIZE + 1):
            name = f"{prefix}{i}"
            x = trial.markers.get(name)
            if x is None:
                raise DataError(
                    trial.path,
                    "marker missing",
                    marker=name,
                    expected="the 4 markers of each cluster",
                )
            if np.isnan(x).any():
                k = int(np.flatnonzero(np.isnan(x).any(axis=1))[0])
                raise DataError(
                    trial.path,
                    "missing samples after gap filling",
                    marker=name,
                    frame=int(trial.frame[k]),
                    expected="a complete trajectory",
                )
            raw.append(x)
    smooth = lowpass(np.stack(raw, axis=1), trial.rate_hz, cutoff_hz).reshape(
        n, len(prefixes), CLUSTER_SIZE, 3
    )
    out = {c: smooth[:, k] for k, c in enumerate(CLUSTERS)}
    out["other_SHO"] = smooth[:, 4]
    return out


def fit_joint_centres(trials, *, cutoff_hz: float = 10.0) -> JointCentreModel:
    """Fit shoulder (SCoRE), elbow (SARA) and wrist (SCoRE) centres of one arm in its cluster
    frames.

    The frames of all ``trials`` are pooled into one least-squares system: the centres are fixed in
    the clusters for as long as the markers stay on, so more trials mean more range of motion.
    Pass trials of one participant, one acting hand and one marker placement (one session).

    Parameters
    ----------
    trials : MocapTrial or sequence of MocapTrial
    cutoff_hz : float
        Marker low-pass cut-off, Hz.

    Returns
    -------
    JointCentreModel

    Raises
    ------
    DataError
        No trials, trials of different participants or hands (names the first odd file), or the
        marker problems :func:`mocap_to_joints` reports.
    """
    trials = [trials] if isinstance(trials, MocapTrial) else list(trials)
    _check_one_arm(trials)
    return _fit_model(trials, [_smoothed_clusters(tr, cutoff_hz) for tr in trials])[0]


def _check_one_arm(trials: list[MocapTrial]) -> None:
    """DataError for no trials or trials of different participants or hands (names the first odd
    file)."""
    if not trials:
        raise DataError(
            ".", "no trials to fit joint centres on", expected="at least one MocapTrial"
        )
    first = trials[0]
    for tr in trials[1:]:
        if (tr.participant, tr.hand) != (first.participant, first.hand):
            raise DataError(
                tr.path,
                f"participant/hand {tr.participant}/{tr.hand}",
                expected=f"{first.participant}/{first.hand} like {first.path.name}",
            )


@dataclass(frozen=True)
class PooledFit:
    """One arm's pooled joint-centre fit (:func:`fit_pooled`).

    Attributes
    ----------
    model : JointCentreModel or None
        Fitted on ``used``; None when no pooled fit can be trusted (the fit failed, or two trials
        disagree and there is no majority): each trial is then fitted alone.
    used : list of MocapTrial
        The trials that agree, in input order (the ones to reconstruct).
    excluded : list of (MocapTrial, DataError)
        Trials left out, in input order, each with the reason: a marker problem that stops its
        reconstruction, or its disagreement with the arm's other trials
        (:mod:`drinklib.reconstruct.pooling`).
    """

    model: JointCentreModel | None
    used: list
    excluded: list


def fit_pooled(trials, *, cutoff_hz: float = 10.0) -> PooledFit:
    """Fit one arm's joint centres on those of its ``trials`` that agree with each other.

    A trial that cannot be smoothed (missing marker, too short, a rate the low-pass cannot take)
    or whose cluster shapes or spacing disagree with the arm's other trials
    (:func:`drinklib.reconstruct.pooling.disagreements`) is left out with the reason, so one bad
    trial neither stops nor moves the others. ``trials``: one participant's, one acting hand's
    (:func:`fit_joint_centres` checks it).
    """
    trials = list(trials)
    usable, smooth, excluded = [], [], []
    for tr in trials:
        try:
            smooth.append(_smoothed_clusters(tr, cutoff_hz))
            usable.append(tr)
        except DataError as exc:
            excluded.append((tr, exc))
    features = [pool_features(s) for s in smooth]
    odd = disagreements(features)
    for d in odd:
        tr = usable[d.index]
        excluded.append(
            (
                tr,
                DataError(
                    tr.path,
                    f"left out of the pooled joint-centre fit of {tr.participant}/{tr.hand}: "
                    f"{d.describe(len(usable))}",
                    expected="cluster shapes and spacing like the arm's other trials "
                    "(coordinates in another unit, or marker labels swapped?)",
                ),
            )
        )
    keep = [i for i in range(len(usable)) if i not in {d.index for d in odd}]
    used = [usable[i] for i in keep]
    model = None
    if used and not pair_disagrees(features):
        try:
            _check_one_arm(used)
            model = _fit_model(used, [smooth[i] for i in keep])[0]
        except (DataError, ValueError, np.linalg.LinAlgError):  # each trial is then fitted alone
            model = None
    order = {id(tr): i for i, tr in enumerate(trials)}
    excluded.sort(key=lambda item: order[id(item[0])])
    return PooledFit(model=model, used=used, excluded=excluded)


def _fit_model(trials: list[MocapTrial], smooth: list[dict]) -> tuple[JointCentreModel, dict]:
    """The :func:`fit_joint_centres` fit on smoothed clusters; also returns the pooled cluster
    poses."""
    first = trials[0]
    poses = {c: fit_cluster_frames(np.concatenate([sm[c] for sm in smooth])) for c in CLUSTERS}
    (R_s, t_s, *_), (R_u, t_u, *_), (R_l, t_l, *_), (R_h, t_h, *_) = (poses[c] for c in CLUSTERS)

    gh_s, gh_u, gh_rms = score_centre(R_s, t_s, R_u, t_u)
    axis = sara_axis(R_u, t_u, R_l, t_l)
    d = axis["direction"]
    if axis["singular_ratio"] >= FOREARM_ROTATION_RATIO:
        el = np.concatenate(score_centre(R_u, t_u, R_l, t_l)[:2])
        elbow_method = "score"
    else:
        # Slide along the axis to the foot of the glenohumeral centre (upper-arm cluster
        # coordinates).
        step = (gh_u - axis["point"][:3]) @ d[:3] / (d[:3] @ d[:3])
        el = axis["point"] + step * d
        elbow_method = "sara_shoulder_foot"
    el_rms = pair_rms(R_u, t_u, el[:3], R_l, t_l, el[3:])
    wr_l, wr_h, wr_rms = score_centre(R_l, t_l, R_h, t_h)
    model = JointCentreModel(
        participant=first.participant,
        side=first.hand,
        shapes={c: poses[c][2] for c in CLUSTERS},
        centres={
            "shoulder": {"SHO": gh_s, "UAR": gh_u},
            "elbow": {"UAR": el[:3], "LAR": el[3:]},
            "wrist": {"LAR": wr_l, "HAN": wr_h},
        },
        flexion_axis={"UAR": _unit(d[:3]), "LAR": _unit(d[3:])},
        quality={
            "shoulder_score_rms_mm": gh_rms * 1000.0,
            "elbow_sara_rms_mm": el_rms * 1000.0,
            "wrist_score_rms_mm": wr_rms * 1000.0,
            "elbow_sara_singular_ratio": axis["singular_ratio"],
            "elbow_method": elbow_method,
        },
        sources=tuple(str(tr.path) for tr in trials),
        n_frames=len(t_s),
    )
    return model, poses


def mocap_to_joints(
    trial: MocapTrial,
    info: ParticipantInfo | None = None,
    *,
    cutoff_hz: float = 10.0,
    model: JointCentreModel | None = None,
) -> ArmMotion:
    """Reconstruct the acting arm of a UE-ADL trial (method in the module docstring).

    Parameters
    ----------
    trial : MocapTrial
        From :func:`drinklib.io.ue_adl.read_vicon_csv`; needs the acting side's SHO/UAR/LAR/HAN
        clusters and the other side's SHO cluster, complete (gaps filled).
    info : ParticipantInfo, optional
        ADLinfo row of the participant; adds the segment-length check against its measured
        upper-arm / lower-arm lengths.
    cutoff_hz : float
        Low-pass cut-off applied to the markers, Hz (4th order, zero phase).
    model : JointCentreModel, optional
        Joint centres fitted beforehand (e.g. on all trials of the participant's arm,
        :func:`fit_joint_centres`); default: fitted on this trial alone.

    Returns
    -------
    ArmMotion
        ``joints`` (N, 4, 3) metres in the body frame, ``NODE_NAMES`` order (shoulder, elbow, wrist
        centre, hand-cluster centroid); ``segment_orientation`` upperarm/forearm/hand -> (N, 4) xyzw
        quaternions, segment -> body; ``mirrored`` for left-hand trials.  ``info`` holds:

        * ``segment_length_mm``: median over the trial of shoulder-elbow, elbow-wrist, wrist-hand
          node distance per segment, mm;
        * ``segment_length_std_mm``: their standard deviation over the trial, mm;
        * ``adlinfo_length_mm`` / ``length_error_mm`` (measured median - ADLinfo) for ``upperarm``
          and ``forearm`` when ``info`` is given and has the lengths;
        * ``joint_centre_quality``: on this trial, RMS distance between the two clusters'
          estimates of each joint centre (``shoulder_score_rms_mm``, ``elbow_sara_rms_mm``,
          ``wrist_score_rms_mm``), per-cluster rigid-fit RMS (``cluster_fit_rms_mm``), and the
          model's fit (``model``: its quality dict, ``model_trials``);
        * ``body_frame``: ``origin_lab_m`` (3,) and ``R_body_lab`` (3, 3) (lab -> body, before
          mirroring);
        * ``side``, ``participant``, ``trial``, ``path``, ``cutoff_hz``, ``hand_node``.

    Raises
    ------
    DataError
        A required marker is missing or still has NaN, the trial is shorter than the static
        window plus filter padding, the model belongs to another participant/arm, or the
        geometry is degenerate (shoulder clusters coincide).
    """
    side = trial.hand
    n_static = max(1, int(round(STATIC_WINDOW_S * trial.rate_hz)))
    smooth = _smoothed_clusters(trial, cutoff_hz)
    model, poses = _trial_poses(trial, smooth, model)
    R = {c: poses[c][0] for c in CLUSTERS}
    t = {c: poses[c][1] for c in CLUSTERS}
    joints_lab, residual_mm = _lab_joints(model, R, t)
    R_bl = _body_rotation(trial, t["SHO"], smooth["other_SHO"].mean(axis=1), n_static)
    origin = joints_lab[:n_static, 0].mean(axis=0)
    joints = (joints_lab - origin) @ R_bl.T
    segment_R = _segment_rotations(model, R, R_bl, n_static)

    mirrored = side == "L"
    if mirrored:
        joints = joints @ MIRROR
        segment_R = {seg: MIRROR @ Rs @ MIRROR for seg, Rs in segment_R.items()}
    segment_orientation = {seg: Rotation.from_matrix(segment_R[seg]).as_quat() for seg in SEGMENTS}
    lengths = checked_lengths_mm(trial, joints)
    quality = joint_centre_quality(residual_mm, poses, model)
    out_info = trial_info(
        trial, cutoff_hz, lengths, quality, {"origin_lab_m": origin, "R_body_lab": R_bl}
    )
    out_info.update(adlinfo_lengths(info, side, out_info["segment_length_mm"]))
    return ArmMotion(
        joints=joints,
        rate_hz=trial.rate_hz,
        mirrored=mirrored,
        segment_orientation=segment_orientation,
        info=out_info,
    )


def _trial_poses(
    trial: MocapTrial, smooth: dict, model: JointCentreModel | None
) -> tuple[JointCentreModel, dict]:
    """The joint-centre model (``model``, or fitted on this trial alone) and the trial's cluster
    poses in its cluster frames: cluster -> :func:`fit_cluster_frames` tuple."""
    if model is None:
        return _fit_model([trial], [smooth])
    if (model.participant, model.side) != (trial.participant, trial.hand):
        raise DataError(
            trial.path,
            f"joint-centre model of {model.participant}/{model.side}",
            expected=f"a model of {trial.participant}/{trial.hand}",
        )
    return model, {c: fit_cluster_frames(smooth[c], local=model.shapes[c]) for c in CLUSTERS}


def _lab_joints(model: JointCentreModel, R: dict, t: dict) -> tuple[np.ndarray, dict]:
    """(N, 4, 3) joint centres and hand node in the lab frame, m (each centre the mean of its two
    clusters' estimates), and the RMS distance between those estimates per joint, mm."""
    joints_lab, residual_mm = [], {}
    for joint, key in (
        ("shoulder", "shoulder_score_rms_mm"),
        ("elbow", "elbow_sara_rms_mm"),
        ("wrist", "wrist_score_rms_mm"),
    ):
        (ca, pa), (cb, pb) = model.centres[joint].items()
        a, b = R[ca] @ pa + t[ca], R[cb] @ pb + t[cb]
        joints_lab.append(0.5 * (a + b))
        residual_mm[key] = float(np.sqrt(((a - b) ** 2).sum(axis=-1).mean()) * 1000.0)
    joints_lab.append(t["HAN"])
    return np.stack(joints_lab, axis=1), residual_mm


def _body_rotation(
    trial: MocapTrial, acting_sho: np.ndarray, other_sho: np.ndarray, n_static: int
) -> np.ndarray:
    """(3, 3) lab -> body rotation from the static window: y the anatomical left (right -> left
    shoulder-cluster centroid, horizontal), z lab Z, x = y x z. ``acting_sho`` / ``other_sho``:
    (N, 3) shoulder-cluster centroids of the acting and the other side, lab, m."""
    right_sho, left_sho = (acting_sho, other_sho) if trial.hand == "R" else (other_sho, acting_sho)
    across = (left_sho - right_sho)[:n_static].mean(axis=0)
    across[2] = 0.0
    if np.linalg.norm(across) < 0.05:
        raise DataError(
            trial.path,
            f"shoulder clusters only {np.linalg.norm(across) * 1000:.0f} mm apart horizontally",
            marker="RSHO/LSHO",
            expected="shoulders at least 50 mm apart in the start pose",
        )
    y = _unit(across)
    z = np.array([0.0, 0.0, 1.0])
    return np.stack([np.cross(y, z), y, z])


def _segment_rotations(model: JointCentreModel, R: dict, R_bl: np.ndarray, n_static: int) -> dict:
    """Segment -> body rotations, segment -> (N, 3, 3): constant offsets in each cluster frame
    (module docstring), before mirroring."""
    y = R_bl[1]
    flex_u, flex_l = model.flexion_axis["UAR"], model.flexion_axis["LAR"]
    flex_lab_static = _unit((R["UAR"][:n_static] @ flex_u).mean(axis=0))
    if flex_lab_static @ y < 0:
        flex_u, flex_l, flex_lab_static = -flex_u, -flex_l, -flex_lab_static
    flex_h = _unit(np.einsum("nji,j->ni", R["HAN"][:n_static], flex_lab_static).mean(axis=0))
    c = model.centres
    offsets = {
        "upperarm": (R["UAR"], _segment_offset(c["elbow"]["UAR"] - c["shoulder"]["UAR"], flex_u)),
        "forearm": (R["LAR"], _segment_offset(c["wrist"]["LAR"] - c["elbow"]["LAR"], flex_l)),
        "hand": (R["HAN"], _segment_offset(-c["wrist"]["HAN"], flex_h)),
    }
    return {seg: np.einsum("ij,njk,kl->nil", R_bl, Rc, off) for seg, (Rc, off) in offsets.items()}


def reconstruct_trials(
    trials, info: dict[str, ParticipantInfo] | None = None, *, cutoff_hz: float = 10.0
) -> list[ArmMotion]:
    """Reconstruct many trials with one joint-centre model per participant and acting hand.

    All trials of a (participant, hand) pair are pooled in :func:`fit_pooled` (more range
    of motion, one consistent set of centres), then each trial goes through
    :func:`mocap_to_joints` with that model (or alone, where two trials disagree). This narrows
    the spread of a participant's per-trial median segment lengths against per-trial fits
    (measured on the UE-ADL drinking trials: ``docs/data.md``); it assumes the markers stayed on
    between the trials of one hand (one session), as in UE-ADL.

    Parameters
    ----------
    trials : sequence of MocapTrial
    info : dict[str, ParticipantInfo], optional
        :func:`drinklib.io.ue_adl.read_adl_info`; participants missing from it get no length check.
    cutoff_hz : float
        Marker low-pass cut-off, Hz.

    Returns
    -------
    list of ArmMotion, in the order of ``trials``.

    Raises
    ------
    DataError
        The first trial :func:`fit_pooled` leaves out (it disagrees with its arm's other trials,
        or cannot be reconstructed), or a reconstruction problem of :func:`mocap_to_joints`.
    """
    trials = list(trials)
    groups: dict[tuple[str, str], list[MocapTrial]] = {}
    for tr in trials:
        groups.setdefault((tr.participant, tr.hand), []).append(tr)
    pooled = {key: fit_pooled(group, cutoff_hz=cutoff_hz) for key, group in groups.items()}
    for fit in pooled.values():
        if fit.excluded:
            raise fit.excluded[0][1]
    info = info or {}
    return [
        mocap_to_joints(
            tr,
            info.get(tr.participant),
            cutoff_hz=cutoff_hz,
            model=pooled[tr.participant, tr.hand].model,
        )
        for tr in trials
    ]
