"""Human-likeness of drinking motions: humans vs the GNN vs the paper's IK baselines.

Lee & Spiers compare the GNN's drinking path with a joint-space IK interpolation with a
trapezoidal velocity profile (and a task-space straight line) and claim that the GNN path,
like human reaching, is curved and shows hysteresis (the path to the mouth differs from the
path back). This module makes that measurable.

Paths compared (all on the **same trials**: same bottle, mouth and release points, same
duration and mouth timing as the human demonstration the trial comes from)
    The drink phase of the hand node, frames 29..149 of the time-normalised trial (grasp ->
    release, 121 samples spread uniformly over the trial's measured drink duration), metres,
    body frame (:mod:`drinklib.conventions`).

    * ``human`` -- the demonstration itself (real UE-ADL, or synthetic when the dataset is).
    * ``GNN`` -- the grasp frame followed by the 120 frames the trained run generates from the
      trial's reach (:meth:`drinklib.learn.train.TrainedRun.generate`); :func:`generate_held_out`
      takes each trial from a run that held its participant out. ``GNN (low-passed)``
      (optional) is that path low-passed: a diagnostic, not the model's output.
    * ``task-space line`` (:func:`straight_line_drink`) -- straight lines grasp point -> mouth
      point -> release point, each segment timed with the trapezoidal velocity profile of
      :func:`drinklib.robot.timing.trapezoidal_profile`, the mouth reached at the human's mouth
      frame.
    * ``joint-space IK`` (:func:`joint_space_drink`) -- the human-space analogue of the robot's
      joint-space baseline: a 4-DOF arm (3-DOF shoulder, 1-DOF elbow; upper arm shoulder ->
      elbow, forearm elbow -> hand node, the trial's mean segment lengths). At the three key
      poses its joint angles come from IK on the key hand position with the human's own swivel
      (elbow) plane (:func:`arm_ik`), then the angles are interpolated linearly per segment with
      the same trapezoidal timing and mapped back through FK (:func:`arm_fk`).
      *Choice*: building the analogue in human space keeps every method in one frame with the
      human's own arm geometry; mapping the robot's joint-space baseline back through the
      landmark scaling of :mod:`drinklib.robot.retarget` would need to invert its
      position-dependent blend. The robot-space comparison (:func:`robot_space_paths`) uses the
      robot module's baselines as they are.

The mouth event (the split between the outbound and the return path) is found by one rule for
the human and GNN paths (:func:`mouth_index`, the middle of the hand's highest stretch, as
:func:`drinklib.prep.segmentation.detect_events` defines the mouth event; on UE-ADL it lies within
one frame of the detected event); the baselines reach the mouth at their key frame, which is
the human path's mouth index. Hysteresis is measured twice: ``hysteresis_area_m2`` of
:func:`drinklib.analysis.metrics.trajectory_metrics`, and ``hysteresis_closed_m2`` after
:func:`close_return` removes the grasp-release gap that a straight line out and back would
otherwise count as hysteresis.

Outputs: :func:`metrics_long` / :func:`summary_table` (median and IQR of every
:func:`drinklib.analysis.metrics.trajectory_metrics` measure per method), :func:`hysteresis_test`
(paired Wilcoxon against the human paths), :func:`discriminate` (how well a classifier tells a
method's paths from real human ones; ~50 % = indistinguishable), :func:`rollout_discontinuity`
(steps at the rollout-chunk boundaries),
:func:`fig3_figure` + :func:`drinklib.viz.plots.write_figure` (the paper's Fig. 3: GNN vs joint-space IK in 3D,
PNG + HTML).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
from scipy import stats
from sklearn.ensemble import RandomForestClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import balanced_accuracy_score
from sklearn.model_selection import StratifiedGroupKFold
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from drinklib.conventions import MODEL_OUTPUT_FRAMES, N_DRINK, N_REACH, N_SAMPLES, NODE_NAMES
from drinklib.analysis.metrics import (dtw_to_nearest, frechet_distance, hysteresis_area,
                              resample_by_arc_length, trajectory_metrics)
from drinklib.robot.timing import trapezoidal_profile
from drinklib.prep.segmentation import MOUTH_BAND
from drinklib.signals import lowpass

SHOULDER, ELBOW, HAND = (NODE_NAMES.index(n) for n in ("shoulder", "elbow", "hand"))
GRASP_FRAME = N_REACH - 1
"""Frame of the time-normalised trial at the grasp (the drink path starts here)."""
ACCEL_FRACTION = 0.25
"""Share of each baseline segment spent accelerating (and decelerating), as the robot module."""

DISCRIMINATOR_FEATURES = (
    "path_length_m", "peak_speed_m_s", "peak_speed_relative_time", "n_speed_peaks", "sparc",
    "ldlj", "min_jerk_r2", "min_jerk_rms_m_s", "curvature_median_1_m", "straightness_outbound",
    "straightness_return", "hysteresis_area_m2", "frechet_outbound_return_m",
    "hysteresis_closed_m2", "frechet_closed_m")
"""Per-path features the discriminator reads: every :func:`trajectory_metrics` measure except
``duration_s`` (identical by construction within a trial), ``split_index`` (bookkeeping) and the
whole-path ``straightness`` (infinite for a path that returns exactly to its start); plus the
endpoint-gap-free hysteresis measures of :func:`metrics_long`."""


@dataclass(frozen=True)
class DrinkPath:
    """One drink-phase path of one method.

    Attributes
    ----------
    method : str
    trial : int, index of the source trial in its dataset.
    participant : str
    t : ndarray (N,), seconds from the grasp, uniform.
    positions : ndarray (N, 3), metres (body frame in human space, robot base frame in robot
        space).
    split : int, the mouth event (outbound = ``positions[:split + 1]``, return =
        ``positions[split:]``).
    synthetic : bool, the source data are synthetic.
    """

    method: str
    trial: int
    participant: str
    t: np.ndarray
    positions: np.ndarray
    split: int
    synthetic: bool = False


# --- the mouth event --------------------------------------------------------------------------


def mouth_index(path: np.ndarray, *, band: float = MOUTH_BAND) -> int:
    """Mouth event of a drink path: the middle of its highest stretch.

    The samples within ``band`` (10 %) of the lift (top height minus the mean of the start and
    end heights) of the top form runs; the run around the highest sample is the drinking pause
    and its middle the mouth event -- the rule of :func:`drinklib.prep.segmentation.detect_events`,
    here applied to a path that already starts at the grasp and ends at the release.

    Parameters
    ----------
    path : ndarray (N, 3), metres, z up.
    band : float

    Returns
    -------
    int in [1, N - 2].
    """
    z = np.asarray(path, dtype=float)[:, 2]
    top = int(np.argmax(z))
    lift = z[top] - 0.5 * (z[0] + z[-1])
    high = z >= z[top] - band * max(lift, 0.0)
    lo = top
    while lo > 0 and high[lo - 1]:
        lo -= 1
    hi = top
    while hi < len(z) - 1 and high[hi + 1]:
        hi += 1
    return int(np.clip((lo + hi) // 2, 1, len(z) - 2))


# --- human-space baselines -------------------------------------------------------------------


def _segment_timing(n: int, keys: Sequence[int], accel_fraction: float):
    """Per frame the segment index (n,) and the trapezoidal path parameter in [0, 1] (n,)."""
    keys = np.asarray(keys, dtype=int)
    if keys[0] != 0 or keys[-1] != n - 1 or np.any(np.diff(keys) <= 0):
        raise ValueError(f"key frames {keys.tolist()} must increase from 0 to {n - 1}")
    seg = np.clip(np.searchsorted(keys, np.arange(n), side="right") - 1, 0, len(keys) - 2)
    s = np.zeros(n)
    for k in range(len(keys) - 1):
        idx = np.arange(keys[k], keys[k + 1] + 1)
        s[idx] = trapezoidal_profile(idx - keys[k], float(keys[k + 1] - keys[k]), accel_fraction)[0]
    return seg, s


def straight_line_drink(key_points: np.ndarray, key_frames: Sequence[int], n: int, *,
                        accel_fraction: float = ACCEL_FRACTION) -> np.ndarray:
    """Task-space straight-line path through key points, trapezoidal timing per segment.

    Parameters
    ----------
    key_points : ndarray (K, 3), metres (e.g. grasp, mouth, release hand positions).
    key_frames : sequence of K int, frames at which they are reached (0 and n - 1 at the ends).
    n : int, frames.
    accel_fraction : float, see :func:`drinklib.robot.timing.trapezoidal_profile`.

    Returns
    -------
    ndarray (n, 3), metres.
    """
    p = np.asarray(key_points, dtype=float)
    seg, s = _segment_timing(n, key_frames, accel_fraction)
    return p[seg] + s[:, None] * (p[seg + 1] - p[seg])


def _perpendicular_basis(u: np.ndarray):
    """Polar angle from +y (across the chest, where the right upper arm does not point), azimuth
    in the x-z plane; e1 = d u / d polar, e2 = u x e1. u: (..., 3) unit vectors."""
    polar = np.arccos(np.clip(u[..., 1], -1.0, 1.0))
    azimuth = np.arctan2(u[..., 2], u[..., 0])
    e1 = np.stack([np.cos(polar) * np.cos(azimuth), -np.sin(polar),
                   np.cos(polar) * np.sin(azimuth)], axis=-1)
    e2 = np.cross(u, e1)
    return polar, azimuth, e1, e2


def arm_angles(shoulder, elbow, hand) -> np.ndarray:
    """Joint angles of the 4-DOF arm (module docstring) from its three points.

    Angles: upper-arm polar angle from body +y and azimuth in the x-z plane (from +x toward +z),
    humeral rotation psi of the elbow plane about the upper arm (from e1 = d u / d polar), elbow
    flexion beta (0 = straight). All radians.

    Parameters
    ----------
    shoulder, elbow, hand : ndarray (..., 3), metres.

    Returns
    -------
    ndarray (..., 4): polar, azimuth, psi, beta.
    """
    s, e, h = (np.asarray(x, dtype=float) for x in (shoulder, elbow, hand))
    u = (e - s) / np.linalg.norm(e - s, axis=-1, keepdims=True)
    f = (h - e) / np.linalg.norm(h - e, axis=-1, keepdims=True)
    polar, azimuth, e1, e2 = _perpendicular_basis(u)
    cos_beta = np.sum(f * u, axis=-1)
    normal = f - cos_beta[..., None] * u
    psi = np.arctan2(np.sum(normal * e2, axis=-1), np.sum(normal * e1, axis=-1))
    return np.stack([polar, azimuth, psi, np.arccos(np.clip(cos_beta, -1.0, 1.0))], axis=-1)


def arm_fk(angles, shoulder, upper_m: float, fore_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Forward kinematics of the 4-DOF arm (inverse of :func:`arm_angles`).

    Parameters
    ----------
    angles : ndarray (..., 4), radians (polar, azimuth, psi, beta).
    shoulder : ndarray (..., 3), metres.
    upper_m, fore_m : shoulder -> elbow and elbow -> hand lengths, metres.

    Returns
    -------
    elbow, hand : ndarray (..., 3), metres.
    """
    a = np.asarray(angles, dtype=float)
    polar, azimuth, psi, beta = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    u = np.stack([np.sin(polar) * np.cos(azimuth), np.cos(polar),
                  np.sin(polar) * np.sin(azimuth)], axis=-1)
    _, _, e1, e2 = _perpendicular_basis(u)
    normal = np.cos(psi)[..., None] * e1 + np.sin(psi)[..., None] * e2
    f = np.cos(beta)[..., None] * u + np.sin(beta)[..., None] * normal
    elbow = np.asarray(shoulder, dtype=float) + upper_m * u
    return elbow, elbow + fore_m * f


def arm_ik(shoulder, hand, elbow_hint, upper_m: float, fore_m: float) -> np.ndarray:
    """Elbow position that puts the hand of the 2-link arm on ``hand``, in the swivel plane of
    ``elbow_hint`` (the human's own elbow).

    The elbow lies on the circle of points ``upper_m`` from the shoulder and ``fore_m`` from the
    hand; the point chosen is the one nearest the hint. A target out of reach is pulled onto
    the reachable sphere (arm straight).

    Parameters
    ----------
    shoulder, hand, elbow_hint : ndarray (3,), metres.
    upper_m, fore_m : float, metres.

    Returns
    -------
    ndarray (3,), metres.
    """
    s, h, hint = (np.asarray(x, dtype=float) for x in (shoulder, hand, elbow_hint))
    axis = h - s
    d = float(np.clip(np.linalg.norm(axis), abs(upper_m - fore_m) + 1e-9, upper_m + fore_m))
    axis = axis / np.linalg.norm(axis)
    along = (upper_m ** 2 - fore_m ** 2 + d ** 2) / (2.0 * d)
    radius = math.sqrt(max(upper_m ** 2 - along ** 2, 0.0))
    side = (hint - s) - np.dot(hint - s, axis) * axis
    side = side / np.linalg.norm(side)
    return s + along * axis + radius * side


def joint_space_drink(key_joints: np.ndarray, key_frames: Sequence[int], n: int, *,
                      accel_fraction: float = ACCEL_FRACTION) -> tuple[np.ndarray, np.ndarray]:
    """Joint-space interpolation of the 4-DOF human arm between key poses, trapezoidal timing.

    Segment lengths are the key poses' mean shoulder -> elbow and elbow -> hand distances; the
    key configurations are :func:`arm_ik` of the key hand positions with the human's elbow as
    swivel hint, so the hand passes exactly through the key hand positions. Angles are unwrapped
    along the keys (shortest way round); the shoulder point moves on the straight line between
    its key positions with the same timing.

    Parameters
    ----------
    key_joints : ndarray (K, 4, 3), the human's joints at the key frames, metres.
    key_frames : sequence of K int (0 and n - 1 at the ends).
    n : int, frames.
    accel_fraction : float

    Returns
    -------
    hand : ndarray (n, 3), metres; elbow : ndarray (n, 3), metres.
    """
    kj = np.asarray(key_joints, dtype=float)
    upper = float(np.mean(np.linalg.norm(kj[:, ELBOW] - kj[:, SHOULDER], axis=1)))
    fore = float(np.mean(np.linalg.norm(kj[:, HAND] - kj[:, ELBOW], axis=1)))
    elbows = np.stack([arm_ik(j[SHOULDER], j[HAND], j[ELBOW], upper, fore) for j in kj])
    q = arm_angles(kj[:, SHOULDER], elbows, kj[:, HAND])
    q = np.unwrap(q, axis=0)
    seg, s = _segment_timing(n, key_frames, accel_fraction)
    q_path = q[seg] + s[:, None] * (q[seg + 1] - q[seg])
    shoulder = kj[seg, SHOULDER] + s[:, None] * (kj[seg + 1, SHOULDER] - kj[seg, SHOULDER])
    elbow, hand = arm_fk(q_path, shoulder, upper, fore)
    return hand, elbow


# --- assembling the paths ---------------------------------------------------------------------


def drink_time(drink_duration_s: float, n: int = N_DRINK + 1) -> np.ndarray:
    """(n,) seconds: the grasp .. release frames spread uniformly over the drink duration."""
    return np.linspace(0.0, float(drink_duration_s), n)


def generate_held_out(runs: Sequence, ds) -> tuple[np.ndarray, np.ndarray]:
    """GNN drinks for the trials each run held out as its test set (cross-fitting).

    Every trial is generated by a run whose ``config.json`` lists it among its
    ``test_trials`` (held-out participants: neither trained nor early-stopped on); with
    several such runs the first is used.

    Parameters
    ----------
    runs : sequence of drinklib.learn.train.TrainedRun (trained on the dataset ``ds``).
    ds : Dataset

    Returns
    -------
    generated : ndarray (N, 120, 4, 3), metres, body frame; NaN for trials no run held out.
    covered : ndarray bool (N,), trials that got a held-out generation.
    """
    ids = ds.trial_ids
    generated = np.full((len(ds), N_DRINK, len(NODE_NAMES), 3), np.nan)
    covered = np.zeros(len(ds), bool)
    for run in runs:
        test = np.isin(ids, np.asarray(run.config["test_trials"]["ids"], dtype=str)) & ~covered
        if test.any():
            generated[test] = run.generate(np.asarray(ds.joints[test, :N_REACH], dtype=float))
            covered |= test
    return generated, covered


def human_space_paths(ds, generated: np.ndarray | None = None, *, index=None,
                      human_label: str | None = None,
                      smooth_cutoff_hz: float | None = None) -> list[DrinkPath]:
    """Drink-phase hand paths of every method on the trials of a dataset (module docstring).

    Parameters
    ----------
    ds : drinklib.prep.dataset.Dataset
    generated : ndarray (M, 120, 4, 3), optional
        GNN drinks for the trials ``index`` (same order), metres, body frame; left out -> no GNN
        paths.
    index : array_like of int (M,), optional; default every trial.
    human_label : str, optional; default ``"human (synthetic)"`` for synthetic data,
        ``"human"`` otherwise.
    smooth_cutoff_hz : float, optional
        Also add ``GNN (low-passed)``: the GNN hand path through
        :func:`drinklib.signals.lowpass` (zero-phase 4th-order Butterworth at this cut-off, at
        the trial's drink sampling rate), first frame kept at the grasp. A diagnostic that
        separates the gross path shape (hysteresis) from frame-to-frame jitter and jumps
        between the 30-frame rollout chunks; not the model's output.

    Returns
    -------
    list of DrinkPath: per trial, ``human``, ``GNN`` (if given), ``GNN (low-passed)`` (if
    asked), ``joint-space IK``, ``task-space line``.
    """
    index = np.arange(len(ds)) if index is None else np.asarray(index, dtype=int)
    if generated is not None and np.asarray(generated).shape[:2] != (len(index), N_DRINK):
        raise ValueError(f"generated shape {np.asarray(generated).shape}; expected "
                         f"({len(index)}, {N_DRINK}, 4, 3)")
    out = []
    for k, i in enumerate(index):
        synthetic = bool(ds.synthetic[i])
        label = human_label or ("human (synthetic)" if synthetic else "human")
        joints = np.asarray(ds.joints[i], dtype=float)
        drink = joints[GRASP_FRAME:N_SAMPLES]
        t = drink_time(ds.phase_durations_s[i, 1], len(drink))
        split = mouth_index(drink[:, HAND])
        keys = [0, split, len(drink) - 1]
        common = dict(trial=int(i), participant=str(ds.participant[i]), t=t, synthetic=synthetic)
        out.append(DrinkPath(method=label, positions=drink[:, HAND], split=split, **common))
        if generated is not None:
            gnn = np.concatenate([drink[:1], np.asarray(generated[k], dtype=float)])[:, HAND]
            out.append(DrinkPath(method="GNN", positions=gnn, split=mouth_index(gnn), **common))
            if smooth_cutoff_hz is not None:
                rate = (len(t) - 1) / t[-1]
                smooth = lowpass(gnn - gnn[0], rate, smooth_cutoff_hz) + gnn[0]
                out.append(DrinkPath(method="GNN (low-passed)", positions=smooth,
                                     split=mouth_index(smooth), **common))
        # The baselines reach the mouth at a known key frame: that is their mouth event.
        joint_path, _ = joint_space_drink(drink[keys], keys, len(drink))
        out.append(DrinkPath(method="joint-space IK", positions=joint_path, split=split, **common))
        line = straight_line_drink(drink[keys, HAND], keys, len(drink))
        out.append(DrinkPath(method="task-space line", positions=line, split=split, **common))
    return out


def robot_space_paths(ds, generated: np.ndarray, index, scene=None, *, robot=None,
                      **retarget_kwargs) -> list[DrinkPath]:
    """Drink-phase UR5e tool-point paths: human and GNN retargeted, and the robot baselines.

    Both the human demonstration (150 frames) and the GNN motion (the trial's reach + the
    generated drink) are retargeted with :func:`drinklib.robot.retarget.retarget` (wrist path,
    landmark-scaled to the robot bottle and mouth); the robot module's
    :func:`~drinklib.robot.ik_baselines.joint_space_baseline` and
    :func:`~drinklib.robot.ik_baselines.task_space_baseline` use the key poses of the human's
    retargeted motion. The paths are the achieved tool points from the grasp frame to the last
    frame. Time: the frames spread uniformly over the trial's human drink duration (the limit
    retiming of the robot module stretches all methods alike and is left out so that speeds
    compare with the human-space ones).

    Parameters
    ----------
    ds : Dataset
    generated : ndarray (M, 120, 4, 3), GNN drinks of the trials ``index``, metres, body frame.
    index : array_like of int (M,)
    scene : drinklib.robot.scene.Scene, optional (default layout).
    robot : drinklib.robot.ur5e.UR5e, optional.
    retarget_kwargs : forwarded to ``retarget``.

    Returns
    -------
    list of DrinkPath (robot base frame): ``human (robot)``, ``GNN (robot)``,
    ``joint-space IK (robot)``, ``task-space line (robot)`` per trial.
    """
    from drinklib.robot.ik_baselines import joint_space_baseline, task_space_baseline
    from drinklib.robot.retarget import retarget
    from drinklib.robot.scene import Scene
    from drinklib.robot.ur5e import UR5e

    scene = scene or Scene()
    robot = robot or UR5e()
    out = []
    for k, i in enumerate(np.asarray(index, dtype=int)):
        human = np.asarray(ds.joints[i], dtype=float)
        gnn = np.concatenate([human[:N_REACH], np.asarray(generated[k], dtype=float)])
        res_h = retarget(human, scene, robot=robot, **retarget_kwargs)
        res_g = retarget(gnn, scene, robot=robot, **retarget_kwargs)
        paths = {"human (robot)": res_h.tool_xyz, "GNN (robot)": res_g.tool_xyz,
                 "joint-space IK (robot)": joint_space_baseline(res_h, scene, robot).tool_xyz,
                 "task-space line (robot)": task_space_baseline(res_h, scene, robot).tool_xyz}
        t = drink_time(ds.phase_durations_s[i, 1], N_SAMPLES - GRASP_FRAME)
        for name, xyz in paths.items():
            p = np.asarray(xyz, dtype=float)[GRASP_FRAME:]
            out.append(DrinkPath(method=name, trial=int(i), participant=str(ds.participant[i]),
                                 t=t, positions=p, split=mouth_index(p),
                                 synthetic=bool(ds.synthetic[i])))
    return out


def rollout_discontinuity(paths: np.ndarray, chunk: int = MODEL_OUTPUT_FRAMES) -> dict:
    """Frame-to-frame steps of generated drink paths at and between rollout-chunk boundaries.

    The autoregressive model emits the drink in chunks of ``chunk`` frames; a path that jumps
    where one chunk hands over to the next (or from the observed grasp frame to the first
    generated frame) shows it here.

    Parameters
    ----------
    paths : ndarray (N, 1 + k * chunk, 3), metres: the grasp frame then the generated frames
        (e.g. ``DrinkPath.positions`` of the GNN stacked).
    chunk : int

    Returns
    -------
    dict with ``boundary_step_mm`` (median step across a boundary: grasp -> first generated
    frame and between consecutive chunks), ``within_step_mm`` (median of the other steps) and
    their ``ratio``; millimetres.
    """
    p = np.asarray(paths, dtype=float)
    if p.ndim != 3 or (p.shape[1] - 1) % chunk:
        raise ValueError(f"paths shape {p.shape}; expected (N, 1 + k * {chunk}, 3)")
    step = 1000.0 * np.linalg.norm(np.diff(p, axis=1), axis=2)
    boundary = np.zeros(step.shape[1], bool)
    boundary[np.arange(0, step.shape[1], chunk)] = True
    b, w = float(np.median(step[:, boundary])), float(np.median(step[:, ~boundary]))
    return {"boundary_step_mm": b, "within_step_mm": w, "ratio": b / w if w > 0 else math.inf}


# --- metrics table ----------------------------------------------------------------------------


def close_return(positions: np.ndarray, split: int) -> np.ndarray:
    """The path with its return part bent so that it ends where the outbound part started.

    The release point is rarely exactly the grasp point, and :func:`hysteresis_area` /
    Frechet then count the gap between the two as 'hysteresis' (a straight line out and a
    straight line back to a point 2 cm off give a band of area > 0). Adding to the return part
    the offset ``start - end`` weighted by its arc-length fraction (0 at the mouth, 1 at the
    end) removes that: a straight line back becomes the outbound line retraced, area 0.

    Parameters
    ----------
    positions : ndarray (N, 3), metres; split : int, the mouth event.

    Returns
    -------
    ndarray (N, 3), metres; equal to ``positions`` up to ``split``.
    """
    p = np.array(positions, dtype=float)
    back = p[split:]
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(back, axis=0), axis=1))))
    w = s / s[-1] if s[-1] > 0 else np.linspace(0.0, 1.0, len(back))
    p[split:] = back + w[:, None] * (p[0] - p[-1])
    return p


def metrics_long(paths: Sequence[DrinkPath], *, reference_method: str | None = None,
                 dtw_points: int = 50) -> pd.DataFrame:
    """One row per path with every :func:`drinklib.analysis.metrics.trajectory_metrics` measure.

    Also ``hysteresis_closed_m2`` and ``frechet_closed_m``: the hysteresis area and the
    outbound/return Frechet distance after :func:`close_return` (endpoint gap removed, so they
    measure only that the way back differs in shape from the way out).

    Parameters
    ----------
    paths : DrinkPath sequence (any methods)
    reference_method : str, optional
        With it, ``dtw_nearest_reference_m``: the DTW distance
        (:func:`drinklib.analysis.metrics.dtw_to_nearest`, mean per point, m) from each path to the
        nearest path of this method (e.g. the human demonstrations) of *another* participant,
        so a human trial is never matched with itself or its own participant's other trials.
    dtw_points : int
        Points each path is resampled to for the DTW (time-uniform).

    Returns
    -------
    DataFrame with columns ``method``, ``trial``, ``participant``, ``synthetic`` and the
    measures (``split_index`` is the mouth event used).
    """
    references = [p for p in paths if p.method == reference_method] if reference_method else []
    rows = []
    for p in paths:
        m = trajectory_metrics(p.t, p.positions, outbound_return_split=p.split)
        closed = close_return(p.positions, p.split)
        out, back = closed[:p.split + 1], closed[p.split:]
        m["hysteresis_closed_m2"] = hysteresis_area(out, back)
        m["frechet_closed_m"] = frechet_distance(resample_by_arc_length(out),
                                                 resample_by_arc_length(back[::-1]))
        if references:
            others = [r.positions for r in references if r.participant != p.participant]
            m["dtw_nearest_reference_m"] = (dtw_to_nearest(p.positions, others, n=dtw_points)[0]
                                            if others else math.nan)
        rows.append({"method": p.method, "trial": p.trial, "participant": p.participant,
                     "synthetic": p.synthetic, **m})
    return pd.DataFrame(rows)


def summary_table(long: pd.DataFrame, metrics: Sequence[str] | None = None) -> pd.DataFrame:
    """Median and interquartile range of each measure per method.

    Parameters
    ----------
    long : output of :func:`metrics_long` (several may be concatenated).
    metrics : measures to keep; default every numeric measure except ``split_index``.

    Returns
    -------
    DataFrame indexed by (method, metric) with columns ``median``, ``q25``, ``q75``, ``n``
    (finite values used); methods in order of first appearance.
    """
    skip = {"trial", "split_index", "synthetic"}
    metrics = list(metrics) if metrics is not None else [
        c for c in long.columns if c not in skip and pd.api.types.is_numeric_dtype(long[c])]
    rows = []
    for method in pd.unique(long["method"]):
        part = long[long["method"] == method]
        for metric in metrics:
            v = part[metric].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            q25, med, q75 = np.percentile(v, [25, 50, 75]) if len(v) else (np.nan,) * 3
            rows.append({"method": method, "metric": metric, "median": med, "q25": q25,
                         "q75": q75, "n": len(v)})
    return pd.DataFrame(rows).set_index(["method", "metric"])


def wide_table(summary: pd.DataFrame, *, digits: int = 3) -> pd.DataFrame:
    """``median [q25, q75]`` strings, metrics as rows and methods as columns."""
    text = summary.apply(lambda r: f"{r['median']:.{digits}g} [{r['q25']:.{digits}g}, "
                                   f"{r['q75']:.{digits}g}]", axis=1)
    wide = text.unstack(level=0)
    return wide[list(pd.unique(summary.index.get_level_values(0)))]


# --- discriminator ----------------------------------------------------------------------------


@dataclass(frozen=True)
class DiscriminatorResult:
    """How well a classifier tells a method's paths from human ones.

    Attributes
    ----------
    method : str
    accuracy : float, mean balanced accuracy over all test folds (0.5 = chance, i.e. the
        method's paths cannot be told from human ones by these features).
    ci_low, ci_high : float, 95 % t-interval of the fold accuracies (half-width per repeat,
        averaged over repeats), clipped to [0, 1].
    fold_accuracies : ndarray (R, K), per repeat and fold.
    n_human, n_method : int
    classifier : str
    features : tuple of str
    """

    method: str
    accuracy: float
    ci_low: float
    ci_high: float
    fold_accuracies: np.ndarray
    n_human: int
    n_method: int
    classifier: str
    features: tuple

    def as_row(self) -> dict:
        return {"method": self.method, "accuracy": self.accuracy, "ci_low": self.ci_low,
                "ci_high": self.ci_high, "n_human": self.n_human, "n_method": self.n_method,
                "classifier": self.classifier}


def _classifier(kind: str, rng: np.random.Generator):
    if kind == "logistic":
        return make_pipeline(StandardScaler(), LogisticRegression(C=1.0, max_iter=2000))
    if kind == "forest":
        return RandomForestClassifier(n_estimators=200, min_samples_leaf=2,
                                      random_state=int(rng.integers(2**31 - 1)))
    raise ValueError(f"classifier {kind!r}; expected 'logistic' or 'forest'")


def discriminate(human: np.ndarray, other: np.ndarray, *, rng: np.random.Generator,
                 human_groups=None, other_groups=None, method: str = "method",
                 classifier: str = "logistic", n_splits: int = 5, n_repeats: int = 5,
                 features: Sequence[str] = DISCRIMINATOR_FEATURES) -> DiscriminatorResult:
    """Cross-validated human-vs-method classification on per-path features.

    Folds: ``StratifiedGroupKFold`` (shuffled with ``rng``), grouped so that all paths of one
    group (e.g. participant: a human trial and the GNN path generated from its reach share it)
    are on the same side; without groups every path is its own group. Repeated ``n_repeats``
    times with fresh shuffles. Score: balanced accuracy on each test fold.

    Parameters
    ----------
    human, other : ndarray (N_h, F), (N_o, F), feature rows (e.g.
        ``long[features].to_numpy()``); non-finite values are replaced by the training folds'
        median of that feature.
    rng : numpy Generator (fold shuffles, forest seed).
    human_groups, other_groups : ndarray (N_h,), (N_o,), optional.
    method : str, name for the result.
    classifier : ``"logistic"`` (standardised L2 logistic regression) or ``"forest"``
        (random forest, 200 trees).
    n_splits, n_repeats : int
    features : names of the F columns (recorded in the result).

    Returns
    -------
    DiscriminatorResult
    """
    h = np.asarray(human, dtype=float)
    o = np.asarray(other, dtype=float)
    if h.ndim != 2 or o.ndim != 2 or h.shape[1] != o.shape[1]:
        raise ValueError(f"feature arrays {h.shape} and {o.shape} must be (N, F) with one F")
    x = np.concatenate([h, o])
    y = np.r_[np.zeros(len(h), int), np.ones(len(o), int)]
    if human_groups is None or other_groups is None:
        groups = np.arange(len(x)).astype(str)
    else:
        groups = np.r_[np.asarray(human_groups, str), np.asarray(other_groups, str)]
    k = min(n_splits, len(np.unique(groups)))
    acc = np.empty((n_repeats, k))
    for r in range(n_repeats):
        cv = StratifiedGroupKFold(n_splits=k, shuffle=True,
                                  random_state=int(rng.integers(2**31 - 1)))
        for f, (train, test) in enumerate(cv.split(x, y, groups)):
            xt, xs = x[train].copy(), x[test].copy()
            fill = np.nanmedian(np.where(np.isfinite(xt), xt, np.nan), axis=0)
            fill = np.where(np.isfinite(fill), fill, 0.0)
            xt = np.where(np.isfinite(xt), xt, fill)
            xs = np.where(np.isfinite(xs), xs, fill)
            model = _classifier(classifier, rng).fit(xt, y[train])
            acc[r, f] = balanced_accuracy_score(y[test], model.predict(xs))
    half = stats.t.ppf(0.975, k - 1) * acc.std(axis=1, ddof=1) / math.sqrt(k)
    mean = float(acc.mean())
    return DiscriminatorResult(method=method, accuracy=mean,
                               ci_low=max(0.0, mean - float(half.mean())),
                               ci_high=min(1.0, mean + float(half.mean())), fold_accuracies=acc,
                               n_human=len(h), n_method=len(o), classifier=classifier,
                               features=tuple(features))


def discriminate_methods(long: pd.DataFrame, reference: str, *, rng: np.random.Generator,
                         classifier: str = "logistic", n_splits: int = 5, n_repeats: int = 5,
                         features: Sequence[str] = DISCRIMINATOR_FEATURES
                         ) -> list[DiscriminatorResult]:
    """:func:`discriminate` of every other method in ``long`` against the ``reference`` method's
    paths (e.g. ``"human"``), grouped by participant.

    Returns
    -------
    list of DiscriminatorResult, methods in order of first appearance.
    """
    ref = long[long["method"] == reference]
    if ref.empty:
        raise ValueError(f"no paths of the reference method {reference!r}")
    out = []
    for method in pd.unique(long["method"]):
        if method == reference:
            continue
        part = long[long["method"] == method]
        out.append(discriminate(ref[list(features)].to_numpy(float),
                                part[list(features)].to_numpy(float), rng=rng,
                                human_groups=ref["participant"].to_numpy(),
                                other_groups=part["participant"].to_numpy(), method=method,
                                classifier=classifier, n_splits=n_splits, n_repeats=n_repeats,
                                features=features))
    return out


# --- hysteresis -------------------------------------------------------------------------------


def hysteresis_test(long: pd.DataFrame, method: str, reference: str, *,
                    metric: str = "hysteresis_closed_m2", threshold: float = 1e-4) -> dict:
    """Paired comparison of a hysteresis measure of ``method`` and ``reference`` on the same
    trials (Wilcoxon signed-rank test), each one's median, and the share of ``method``'s paths
    above ``threshold`` (default 1 cm^2; a path retraced exactly gives 0).

    Returns
    -------
    dict with ``method``, ``reference``, ``metric``, ``median``, ``reference_median``,
    ``ratio`` (median of the per-trial ratio method / reference), ``share_above``,
    ``wilcoxon_p``, ``n``.
    """
    a = long[long["method"] == method].set_index("trial")[metric]
    b = long[long["method"] == reference].set_index("trial")[metric]
    both = pd.concat([a, b], axis=1, join="inner", keys=["m", "r"]).dropna()
    differs = len(both) > 0 and bool(np.any(both["m"] != both["r"]))
    p = float(stats.wilcoxon(both["m"], both["r"]).pvalue) if differs else float("nan")
    return {"method": method, "reference": reference, "metric": metric,
            "median": float(both["m"].median()), "reference_median": float(both["r"].median()),
            "ratio": float((both["m"] / both["r"]).median()),
            "share_above": float(np.mean(both["m"] > threshold)), "wilcoxon_p": p,
            "n": int(len(both))}


# --- the paper's Fig. 3 -----------------------------------------------------------------------


def fig3_figure(gnn_path: np.ndarray, ik_path: np.ndarray, *, markers: Mapping | None = None,
                frame: str, title: str, extra: Mapping[str, np.ndarray] | None = None):
    """The paper's Fig. 3: the GNN drinking path vs the joint-space IK trapezoid path, in 3D.

    Parameters
    ----------
    gnn_path, ik_path : ndarray (N, 3), metres, both in ``frame``.
    markers : mapping name -> (3,), optional (bottle, mouth).
    frame : str, the frame's name (axes titles).
    title : str (say SYNTHETIC where the data are).
    extra : further named paths, optional (e.g. the human demonstration).

    Returns
    -------
    plotly Figure (:func:`drinklib.viz.plots.paths_figure`, cube axes).
    """
    from drinklib.viz.plots import cube_ranges, paths_figure

    paths = {"GNN": np.asarray(gnn_path, float), "joint-space IK (trapezoid)":
             np.asarray(ik_path, float), **{k: np.asarray(v, float) for k, v in (extra or {}).items()}}
    ranges = cube_ranges(*paths.values(), margin=0.02)
    return paths_figure(paths, markers=markers, frame=frame, title=title, ranges=ranges)
