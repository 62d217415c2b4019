"""Cost and analytic gradient of the whole-trajectory solve
(:func:`drinklib.robot.retarget.solve_trajectory`).

The cost is the one documented there: tool point and orientation error, joint velocity and jerk,
the anchor to the warm start, the joint-limit barrier and (with the user's body) the clearance
barrier of :class:`drinklib.robot.keepout.ClearanceBarrier`. It is evaluated in NumPy and its
gradient is written out instead of taped by autograd (a few hundred small tensor operations per
evaluation were most of the solve's time):

* every pose-dependent term is a force on a point rigidly attached to a link frame (the tool point,
  the capsule end points) or a torque on ``tool0`` (the orientation terms); they are summed per
  link frame into a force ``F`` and a moment ``M`` about the base origin;
* revolute joint ``j`` (world axis ``z_j`` through ``o_j``) moves every frame after it, so
  ``dC/dq_j = z_j . sum_{l >= j} (M_l - o_j x F_l)`` (a reverse cumulative sum over the chain);
* a segment distance's gradient is the unit vector between its closest points, shared between
  each segment's end points by the closest point's parameter (the closest points are a minimum,
  so their own motion does not change the distance to first order).

``tests/test_robot_retarget.py`` compares value and gradient with autograd through
pytorch-kinematics' FK.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from drinklib.robot import lbfgs
from drinklib.robot.fk import SerialFK

if TYPE_CHECKING:
    from drinklib.robot.ur5e import UR5e

N_LINK_FRAMES = 7
"""Link frames of the UR5e FK (:data:`drinklib.robot.ur5e.LINK_FRAMES`)."""


def _adjoint_diff(r: np.ndarray) -> np.ndarray:
    """Transpose of ``np.diff(x, axis=0)`` applied to ``r`` (M, 6) -> (M + 1, 6)."""
    g = np.zeros((r.shape[0] + 1,) + r.shape[1:])
    g[:-1] -= r
    g[1:] += r
    return g


class TrajectoryCost:
    """``cost, grad = TrajectoryCost(...)(q)`` for joint paths q (N, 6) rad (module docstring).

    Parameters
    ----------
    fk : :class:`drinklib.robot.fk.SerialFK` of :data:`drinklib.robot.ur5e.LINK_FRAMES`.
    xyz : (N, 3) m, rot : (N, 3, 3), tool point targets; q0 : (N, 6) rad, the warm start.
    lo, hi : (6,) rad, the joint-limit barrier's bounds.
    barrier : :class:`drinklib.robot.keepout.ClearanceBarrier` or None. The remaining parameters
        are :func:`drinklib.robot.retarget.solve_trajectory`'s.
    """

    def __init__(
        self,
        fk: SerialFK,
        xyz,
        rot,
        q0,
        lo,
        hi,
        *,
        tcp_offset: float,
        pos_sigma: float,
        rot_sigma: float,
        vel_weight: float,
        jerk_weight: float,
        anchor_weight: float,
        barrier=None,
        yaw_weight: float = 1e-3,
    ):
        self.fk, self.barrier = fk, barrier
        self.xyz, self.rot, self.q0 = (np.asarray(v, dtype=float) for v in (xyz, rot, q0))
        self.lo, self.hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        self.tcp = tcp_offset
        self.wp, self.wr = 1.0 / pos_sigma**2, 1.0 / rot_sigma**2
        self.vel, self.jerk, self.anchor, self.yaw = (
            vel_weight,
            jerk_weight,
            anchor_weight,
            yaw_weight,
        )

    def _pose(self, links: np.ndarray):
        """Tool point and orientation cost, and their force / moment on ``tool0`` (N, 3) each."""
        R, o = links[:, 6, :3, :3], links[:, 6, :3, 3]
        p = o + self.tcp * R[:, :, 2]
        e = p - self.xyz
        cost = self.wp * (e * e).sum()
        dR = R - self.rot
        if self.barrier is None:
            cost += self.wr * (dR * dR).sum()
            G = 2.0 * self.wr * dR
        else:
            dy = dR[:, :, 1]
            cost += self.wr * (dy * dy).sum() + self.yaw * self.wr * (dR * dR).sum()
            G = 2.0 * self.yaw * self.wr * dR
            G[:, :, 1] += 2.0 * self.wr * dy
        F = 2.0 * self.wp * e
        # d/dq of a rotation's column R_k about axis z is z x R_k: the torque is sum_k R_k x G_k.
        torque = np.cross(R, G, axis=1).sum(axis=-1)
        return cost, F, np.cross(p, F) + torque

    def _joint_terms(self, q: np.ndarray):
        """Smoothness, anchor and joint-limit cost and gradient (N, 6)."""
        dq = np.diff(q, axis=0)
        cost = self.vel * (dq * dq).sum()
        grad = 2.0 * self.vel * _adjoint_diff(dq)
        if len(q) > 3:
            r3 = np.diff(q, n=3, axis=0)
            cost += self.jerk * (r3 * r3).sum()
            grad += 2.0 * self.jerk * _adjoint_diff(_adjoint_diff(_adjoint_diff(r3)))
        da = q - self.q0
        cost += self.anchor * (da * da).sum()
        grad += 2.0 * self.anchor * da
        up, down = np.maximum(q - self.hi, 0.0), np.maximum(self.lo - q, 0.0)
        cost += 1e9 * ((up * up).sum() + (down * down).sum())
        grad += 2e9 * (up - down)
        return cost, grad

    def __call__(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        q = np.asarray(q, dtype=float)
        links = self.fk.links_np(q)
        n_frames = links.shape[1]
        F = np.zeros((len(q), n_frames, 3))
        M = np.zeros((len(q), n_frames, 3))
        cost, F[:, -1], M[:, -1] = self._pose(links)
        if self.barrier is not None:
            c_bar, F_link, M_link = self.barrier.link_forces(links)
            cost += c_bar
            F += F_link
            M += M_link
        # Joint j moves frames j.. (frame j is its child link; tool0 follows the last joint).
        Fc = np.cumsum(F[:, ::-1], axis=1)[:, ::-1]
        Mc = np.cumsum(M[:, ::-1], axis=1)[:, ::-1]
        nj = q.shape[1]
        z, o = links[:, :nj, :3, 2], links[:, :nj, :3, 3]
        grad = (z * (Mc[:, :nj] - np.cross(o, Fc[:, :nj]))).sum(-1)
        c_joint, g_joint = self._joint_terms(q)
        return float(cost + c_joint), grad + g_joint


def link_wrench(
    f: np.ndarray, frame: np.ndarray, x: np.ndarray, g: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """Sum point forces ``g`` (K, 3) at points ``x`` (K, 3) m on link frame ``frame`` (K,) of
    sample ``f`` (K,) into a force and a moment about the base origin per (sample, link frame),
    (n, 7, 3) each; a negative ``frame`` (the fixed base) is dropped."""
    keep = frame >= 0
    f, frame, x, g = f[keep], frame[keep], x[keep], g[keep]
    idx = f * N_LINK_FRAMES + frame
    m = np.cross(x, g)
    size = n * N_LINK_FRAMES
    cols = [np.bincount(idx, weights=v[:, k], minlength=size) for v in (g, m) for k in range(3)]
    out = np.stack(cols, axis=-1).reshape(n, N_LINK_FRAMES, 6)
    return out[..., :3], out[..., 3:]


def tool0_targets(xyz: np.ndarray, rot: np.ndarray, tcp_offset: float) -> np.ndarray:
    """(N, 4, 4) ``tool0`` poses putting the tool point (``tcp_offset`` m along tool z) at
    ``xyz`` (N, 3) with orientation ``rot`` (N, 3, 3)."""
    T = np.tile(np.eye(4), (len(xyz), 1, 1))
    T[:, :3, :3] = rot
    T[:, :3, 3] = xyz - tcp_offset * rot[:, :, 2]
    return T


def tool_point(robot: UR5e, q: np.ndarray, tcp_offset: float) -> tuple[np.ndarray, np.ndarray]:
    """Tool point (N, 3) m and orientation (N, 3, 3) of joint configurations q (N, 6) rad."""
    T = robot.fk_np(q)
    return T[:, :3, 3] + tcp_offset * T[:, :3, 2], T[:, :3, :3]


def solve_trajectory(
    robot: UR5e,
    xyz: np.ndarray,
    rot: np.ndarray,
    q_init: np.ndarray,
    *,
    tcp_offset: float,
    pos_sigma: float = 2e-4,
    rot_sigma: float = 2e-3,
    vel_weight: float = 1e-2,
    jerk_weight: float = 1e3,
    anchor_weight: float = 1e-3,
    limit_margin: float = 0.05,
    max_iter: int = 10,
    barrier=None,
    yaw_weight: float = 1e-3,
) -> np.ndarray:
    """Optimise all frames' joint angles jointly (:mod:`drinklib.robot.retarget`, step 3).

    Cost (summed over frames)::

        |p - p*|^2 / pos_sigma^2 + |R - R*|_F^2 / rot_sigma^2
        + vel_weight |dq|^2 + jerk_weight |d^3 q|^2
        + anchor_weight |q - q_init|^2 + 1e9 relu(|q - mid| - (half_range - margin))^2

    where d is the frame-to-frame difference (rad per frame). With a ``barrier``
    (:class:`drinklib.robot.keepout.ClearanceBarrier`) its clearance penalty is added and the
    orientation term splits: the bottle axis (tool y) keeps ``1 / rot_sigma^2``, the rest of the
    rotation (the grip's turn about the bottle axis, which the drink does not care about) only
    ``yaw_weight / rot_sigma^2``.

    Parameters
    ----------
    xyz : (N, 3) m, rot : (N, 3, 3), tool point targets in the robot base frame.
    q_init : (N, 6) rad, warm start.

    Returns
    -------
    (N, 6) rad, clipped to the joint limits.
    """
    cost = TrajectoryCost(
        robot.link_fk,
        xyz,
        rot,
        q_init,
        robot.lower + limit_margin,
        robot.upper - limit_margin,
        tcp_offset=tcp_offset,
        pos_sigma=pos_sigma,
        rot_sigma=rot_sigma,
        vel_weight=vel_weight,
        jerk_weight=jerk_weight,
        anchor_weight=anchor_weight,
        barrier=barrier,
        yaw_weight=yaw_weight,
    )
    q = lbfgs.minimize(
        cost,
        np.asarray(q_init, dtype=float),
        max_iter=max_iter,
        history_size=10,
        tolerance_grad=1e-9,
        tolerance_change=1e-12,
    )
    # The barrier is a penalty; where targets pull past a limit the clip makes it hard (the
    # pose error this leaves shows in the result's errors).
    return np.clip(q, robot.lower, robot.upper)
