"""Functional joint centres checked against anatomy: the static trial's epicondyles and styloids.

A UE-ADL participant's static calibration trial (``ADLxxx_static.csv``) carries anatomical
markers the task trials lack: the lateral and medial humeral epicondyles (``RLEP``, ``RMEP``) and
the radial and ulnar styloids (``RSPR``, ``RSPU``), ``L...`` for the left side.  The midpoint of
the epicondyles is the standard anatomical elbow centre and the midpoint of the styloids the
wrist centre (ISB recommendation, Wu et al. 2005, J Biomech 38:981).

Method (:func:`anatomical_landmarks`, :func:`anatomical_check`)
---------------------------------------------------------------
1. In every frame of the static trial where all markers used are recorded, each cluster's pose
   is fitted by SVD/Kabsch against the cluster shape of the participant's joint-centre model
   (:func:`drinklib.reconstruct.mocap.fit_cluster_frames` with ``local=model.shapes[c]``), so
   the static pose is expressed in the very cluster frames the functional centres live in.
2. The two landmarks' midpoint is taken to each cluster frame (``R^T (p - t)``), and the median
   over the frames is the anatomical centre in that cluster (the participant stands still; the
   median ignores a few jittery frames).
3. The check compares the functional centre with the anatomical one in the proximal cluster of
   the joint -- elbow in the upper-arm cluster ``UAR``, wrist in the forearm cluster ``LAR`` --
   where both are fixed points; their distance does not depend on the lab frame or on
   mirroring.  The distance in the distal cluster (``LAR`` / ``HAN``) is reported beside it.

This assumes the markers stayed on between the static and the task trials (one session).

What the check showed, and why the centres are what they are (the measured distances on the
shared UE-ADL participants, which ``tests/test_anatomy.py`` checks: ``docs/data.md``):

* Elbow: the SARA axis line passes close to the epicondyle midpoint but is tilted from the
  epicondyle line, so the axis point nearest the shoulder centre (the former construction) lay
  far off along the axis; the elbow centre is therefore the SCoRE point
  (:mod:`drinklib.reconstruct.mocap`).
* Wrist: the functional centre lies volar of the styloid midpoint on every arm, in the hand
  cluster as in the forearm cluster and with the combing trials pooled in, so it is not scatter,
  cluster choice or pooling, and swapped ``SPR``/``SPU`` labels would not move a midpoint. The
  likely reason: the hand rotates about the carpus (capitate head), inside the wrist, while the
  styloid markers sit on the skin over the dorsally placed ulnar styloid and the radial styloid:
  a landmark convention for the forearm frame's origin, not the rotation centre. The functional
  centre is kept; ``--centres anatomical`` uses the midpoints instead.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from drinklib.errors import DataError
from drinklib.io.mocap_trial import CLUSTER_SIZE, MocapTrial
from drinklib.reconstruct.functional import fit_cluster_frames
from drinklib.reconstruct.mocap import JointCentreModel

LANDMARKS = {"elbow": ("LEP", "MEP"), "wrist": ("SPR", "SPU")}
"""Joint -> the two anatomical markers (without the side letter) whose midpoint is its centre."""

JOINT_CLUSTERS = {"elbow": ("UAR", "LAR"), "wrist": ("LAR", "HAN")}
"""Joint -> (proximal, distal) cluster; the check's distance is taken in the proximal one."""

TARGET_MM = {"elbow": 20.0, "wrist": 15.0}
"""Median distance (mm) the project aims for between functional and anatomical centres (issue
14)."""


@dataclass(frozen=True)
class AnatomicalLandmarks:
    """Anatomical elbow and wrist centres of one arm, fixed in its cluster frames.

    Attributes
    ----------
    participant, side : str
        Whose arm (``side`` ``"R"``/``"L"``).
    centres : dict[str, dict[str, ndarray]]
        Joint (``elbow``, ``wrist``) -> {cluster: (3,) landmark midpoint in that cluster frame, m}
        for both clusters of :data:`JOINT_CLUSTERS`; cluster frames those of the model passed to
        :func:`anatomical_landmarks`.
    directions : dict[str, ndarray]
        Joint -> (3,) unit vector from the first to the second landmark of :data:`LANDMARKS`
        (lateral -> medial epicondyle; radial -> ulnar styloid) in the joint's proximal cluster
        frame.
    n_frames : int
        Static-trial frames used (all markers recorded).
    source : str
        The static trial file.
    """

    participant: str
    side: str
    centres: dict[str, dict[str, np.ndarray]]
    directions: dict[str, np.ndarray]
    n_frames: int
    source: str


def anatomical_landmarks(static: MocapTrial, model: JointCentreModel) -> AnatomicalLandmarks:
    """Epicondyle and styloid midpoints of the model's arm in its cluster frames (module docstring).

    Parameters
    ----------
    static : MocapTrial
        The participant's static trial, markers in the lab frame (m), read with
        :func:`drinklib.io.ue_adl.read_static_trial`; gaps may remain (NaN frames are skipped).
    model : JointCentreModel
        The arm's functional joint-centre model (its ``side`` picks the markers, its cluster
        shapes fix the cluster frames).

    Returns
    -------
    AnatomicalLandmarks

    Raises
    ------
    DataError
        A marker the check needs is not in the static trial (names it), or no frame has all of
        them recorded.
    """
    side = model.side
    clusters = sorted({c for pair in JOINT_CLUSTERS.values() for c in pair})
    names = {c: [f"{side}{c}{i}" for i in range(1, CLUSTER_SIZE + 1)] for c in clusters}
    landmarks = {j: [f"{side}{m}" for m in pair] for j, pair in LANDMARKS.items()}
    needed = [n for group in (*names.values(), *landmarks.values()) for n in group]
    for name in needed:
        if name not in static.markers:
            wanted = ", ".join(sum(landmarks.values(), []))
            raise DataError(
                static.path,
                "marker not in the static trial",
                marker=name,
                expected=f"the {side} arm's UAR/LAR/HAN clusters and {wanted}",
            )
    complete = np.all([np.isfinite(static.markers[n]).all(axis=1) for n in needed], axis=0)
    if not complete.any():
        raise DataError(
            static.path,
            f"no frame has all of {', '.join(needed)} recorded",
            expected="at least one complete frame of the static pose",
        )
    poses = {
        c: fit_cluster_frames(
            np.stack([static.markers[n][complete] for n in names[c]], axis=1), local=model.shapes[c]
        )
        for c in clusters
    }
    centres, directions = {}, {}
    for joint, (a, b) in landmarks.items():
        pa, pb = static.markers[a][complete], static.markers[b][complete]
        centres[joint] = {}
        for c in JOINT_CLUSTERS[joint]:
            R, t = poses[c][0], poses[c][1]
            centres[joint][c] = np.median(np.einsum("nji,nj->ni", R, 0.5 * (pa + pb) - t), axis=0)
        R = poses[JOINT_CLUSTERS[joint][0]][0]
        directions[joint] = _unit(np.median(np.einsum("nji,nj->ni", R, pb - pa), axis=0))
    return AnatomicalLandmarks(
        participant=model.participant,
        side=side,
        centres=centres,
        directions=directions,
        n_frames=int(complete.sum()),
        source=str(static.path),
    )


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def anatomical_check(model: JointCentreModel, landmarks: AnatomicalLandmarks) -> list[dict]:
    """Distances between the functional and the anatomical elbow and wrist centres.

    Parameters
    ----------
    model : JointCentreModel
    landmarks : AnatomicalLandmarks
        Of the same arm (from :func:`anatomical_landmarks` with this ``model``).

    Returns
    -------
    list of dict
        One per joint (``elbow``, ``wrist``): ``participant``, ``arm`` (``"R"``/``"L"``),
        ``joint``, ``distance_mm`` (in the proximal cluster, :data:`JOINT_CLUSTERS`),
        ``distal_distance_mm`` (same in the distal cluster), ``static_frames``, and where the
        difference lies (functional minus anatomical centre, mm):

        * elbow: ``axis_angle_deg`` between the SARA flexion axis and the epicondyle line,
          ``off_axis_mm`` (distance of the anatomical midpoint from the SARA axis line) and
          ``along_axis_mm`` (|offset| along the axis: where on the axis the centre was placed);
        * wrist, in an anatomical forearm frame (x anatomical elbow -> wrist centre, y radial ->
          ulnar styloid made orthogonal, z = volar for either arm): ``proximodistal_mm`` (+ =
          distal), ``radioulnar_mm`` (+ = ulnar), ``volar_mm`` (+ = volar).
    """
    rows = []
    for joint, (proximal, distal) in JOINT_CLUSTERS.items():
        functional = model.centres[joint][proximal]
        offset = functional - landmarks.centres[joint][proximal]
        distal_offset = model.centres[joint][distal] - landmarks.centres[joint][distal]
        row = {
            "participant": model.participant,
            "arm": model.side,
            "joint": joint,
            "distance_mm": float(np.linalg.norm(offset) * 1000.0),
            "distal_distance_mm": float(np.linalg.norm(distal_offset) * 1000.0),
            "static_frames": landmarks.n_frames,
        }
        if joint == "elbow":
            axis = _unit(model.flexion_axis[proximal])
            along = float(offset @ axis)
            row.update(
                axis_angle_deg=float(
                    np.degrees(np.arccos(min(1.0, abs(axis @ landmarks.directions[joint]))))
                ),
                off_axis_mm=float(np.linalg.norm(offset - along * axis) * 1000.0),
                along_axis_mm=abs(along) * 1000.0,
            )
        else:
            x = _unit(landmarks.centres["wrist"][proximal] - landmarks.centres["elbow"][proximal])
            y = _unit(landmarks.directions["wrist"] - (landmarks.directions["wrist"] @ x) * x)
            # x (distal) cross y (ulnar) points volar on a right arm and dorsal on a left one.
            z = np.cross(x, y) * (1.0 if model.side == "R" else -1.0)
            row.update(
                proximodistal_mm=float(offset @ x * 1000.0),
                radioulnar_mm=float(offset @ y * 1000.0),
                volar_mm=float(offset @ z * 1000.0),
            )
        rows.append(row)
    return rows


def with_anatomical_centres(
    model: JointCentreModel, landmarks: AnatomicalLandmarks
) -> JointCentreModel:
    """The model with its elbow and wrist centres replaced by the anatomical midpoints.

    The shoulder (SCoRE) centre, the cluster shapes and the SARA flexion axis (which sets the
    segment frames' y axis) stay functional: the static trial has no landmark for them.
    ``quality`` gains ``centres = "anatomical"``.
    """
    centres = dict(model.centres)
    for joint, per_cluster in landmarks.centres.items():
        centres[joint] = {c: np.asarray(p, dtype=float) for c, p in per_cluster.items()}
    return replace(
        model,
        centres=centres,
        quality={**model.quality, "centres": "anatomical", "static_trial": landmarks.source},
    )


def summarise_check(rows: list[dict]) -> dict:
    """Per joint over the arms checked: ``median_mm``, ``max_mm``, ``n``, ``target_mm``,
    ``meets_target``, and the median of every decomposition key of :func:`anatomical_check`
    (``median_<key>``)."""
    out = {}
    for joint in LANDMARKS:
        sel = [r for r in rows if r["joint"] == joint]
        if not sel:
            continue
        d = [r["distance_mm"] for r in sel]
        med = float(np.median(d))
        out[joint] = {
            "median_mm": med,
            "max_mm": float(np.max(d)),
            "n": len(d),
            "target_mm": TARGET_MM[joint],
            "meets_target": bool(med <= TARGET_MM[joint]),
        }
        for key in sel[0]:
            if key.endswith(("_mm", "_deg")) and key != "distance_mm":
                out[joint][f"median_{key}"] = float(np.median([r[key] for r in sel]))
    return out
