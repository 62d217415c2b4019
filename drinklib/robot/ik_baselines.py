"""The paper's comparison motions: joint-space IK interpolation and a task-space straight line.

Both use the key poses of a retargeted motion (start, bottle grasp, mouth, back at the bottle
at the end) and its key-frame times, so they have the same key poses, the same number of
frames, the same segment durations and the same total duration as the retargeted (GNN /
human) motion they are compared with.

* :func:`joint_space_baseline`: IK solution at each key pose (analytic, the branch nearest the
  retargeted solution there), then per segment a straight line in joint space
  (:func:`drinklib.robot.timing.interpolate_key_frames`) timed by the trapezoidal velocity
  profile of :func:`drinklib.robot.timing.trapezoidal_profile` (constant
  acceleration for ``accel_fraction`` of the segment, cruise, symmetric deceleration; every
  joint shares the profile, so all joints start and stop together).
* :func:`task_space_baseline`: per segment the tool point moves on the Cartesian straight line
  between key poses with the same trapezoidal timing, the orientation is slerped, and each frame
  is solved by analytic IK on the branch nearest the previous frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from drinklib.robot.retarget import RetargetResult, tool0_targets, tool_point
from drinklib.robot.scene import Scene
from drinklib.robot.timing import (
    BASELINE_ACCEL_FRACTION,
    JointTrajectory,
    interpolate_key_frames,
    key_frame_parameter,
    timed,
)
from drinklib.robot.ur5e import UR5e


@dataclass(frozen=True)
class BaselineMotion:
    """A baseline joint trajectory.

    Attributes
    ----------
    name : "joint-space IK" or "task-space line"
    trajectory : timed joint trajectory, N frames
    tool_xyz : (N, 3) m, tool point (robot base frame); tool_rot : (N, 3, 3)
    key_frames : (K,) int, frame indices of the key poses
    ik_found : (N,) bool
    """

    name: str
    trajectory: JointTrajectory
    tool_xyz: np.ndarray
    tool_rot: np.ndarray
    key_frames: np.ndarray
    ik_found: np.ndarray


def key_frame_indices(result: RetargetResult) -> np.ndarray:
    """(K,) int: start, grasp (omitted for a drink-only trajectory), mouth, last frame."""
    n = len(result.trajectory.t)
    keys = [0, result.grasp, result.mouth, n - 1]
    return np.unique(np.asarray(keys, dtype=int))


def _key_times(result: RetargetResult, keys: np.ndarray) -> np.ndarray:
    """(N,) s: the retargeted motion's key-frame times, frames evenly spaced in between (the
    retargeted timing may be stretched near the face; the baselines keep its segment
    durations)."""
    n = len(result.trajectory.t)
    return np.interp(np.arange(n), keys, result.trajectory.t[keys])


def joint_space_baseline(
    result: RetargetResult,
    scene: Scene,
    robot: UR5e | None = None,
    *,
    accel_fraction: float = BASELINE_ACCEL_FRACTION,
) -> BaselineMotion:
    """Joint-space interpolation between key-pose IK solutions, trapezoidal timing.

    Parameters
    ----------
    result : the retargeted motion whose key poses, frame count and duration are reused.
    accel_fraction : share of each segment spent accelerating (and decelerating).
    """
    robot = robot or UR5e()
    keys = key_frame_indices(result)
    T = tool0_targets(result.target_xyz[keys], result.target_rot[keys], scene.tcp_offset)
    q_keys, found = robot.ik_nearest(T, result.trajectory.q[keys])
    n = len(result.trajectory.t)
    q = interpolate_key_frames(q_keys, keys, n, accel_fraction)
    xyz, rot = tool_point(robot, q, scene.tcp_offset)
    return BaselineMotion(
        name="joint-space IK",
        trajectory=timed(q, _key_times(result, keys)),
        tool_xyz=xyz,
        tool_rot=rot,
        key_frames=keys,
        ik_found=np.repeat(found.all(), n),
    )


def task_space_baseline(
    result: RetargetResult,
    scene: Scene,
    robot: UR5e | None = None,
    *,
    accel_fraction: float = BASELINE_ACCEL_FRACTION,
) -> BaselineMotion:
    """Cartesian straight lines between key poses (slerped orientation), IK per frame.

    Parameters
    ----------
    result : the retargeted motion whose key poses, frame count and duration are reused.
    accel_fraction : share of each segment spent accelerating (and decelerating).
    """
    robot = robot or UR5e()
    keys = key_frame_indices(result)
    p_keys = result.target_xyz[keys]
    r_keys = Rotation.from_matrix(result.target_rot[keys])
    n = len(result.trajectory.t)
    xyz = interpolate_key_frames(p_keys, keys, n, accel_fraction)
    seg, s = key_frame_parameter(n, keys, accel_fraction)
    rot = np.empty((n, 3, 3))
    for k in range(len(keys) - 1):
        idx = np.flatnonzero(seg == k)
        slerp = Slerp([0.0, 1.0], r_keys[[k, k + 1]])
        rot[idx] = slerp(s[idx]).as_matrix()
    q, found = robot.ik_track(tool0_targets(xyz, rot, scene.tcp_offset), result.trajectory.q[0])
    xyz_a, rot_a = tool_point(robot, q, scene.tcp_offset)
    return BaselineMotion(
        name="task-space line",
        trajectory=timed(q, _key_times(result, keys)),
        tool_xyz=xyz_a,
        tool_rot=rot_a,
        key_frames=keys,
        ik_found=found,
    )
