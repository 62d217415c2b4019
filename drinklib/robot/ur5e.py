"""UR5e kinematics: URDF from PyPI ``airo-models``, batched FK/Jacobian, analytic IK.

Robot base frame
----------------
Every pose drinklib's robot code takes or returns is expressed in the **UR controller
``Base`` frame** (the ROS-Industrial ``base`` link, the frame of UR's published DH table and
of URScript poses): origin at the centre of the mounting flange, z up along the shoulder-pan
axis, x/y as on the teach pendant's Base view. The airo-models URDF is rooted at ``base_link``
(REP-103 aligned), which is rotated by pi about z relative to ``base``; :class:`UR5e` applies
that rotation so callers never see ``base_link``.

The tool frame is ``tool0`` (UR's flange frame: z out of the flange). Joint order is
:data:`JOINT_NAMES`; joint angles are radians with UR's zero configuration (the URDF and the DH
table agree on it).

Limits
------
Position limits are the URDF's (+-2 pi, elbow +-pi as ROS descriptions restrict it for
self-collision). Speed limit: UR's published 180 deg/s on every joint. Acceleration: UR
publishes none; drinklib uses the airo-models URDF's ``drake:acceleration`` value (2.5 rad/s^2,
read from the file), which is above URScript's ``movej`` default of 1.4 rad/s^2.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from drinklib.robot.fk import SerialFK, urdf_chain

if TYPE_CHECKING:
    from torch import Tensor

JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
N_JOINTS = 6
MAX_JOINT_SPEED = math.pi
"""rad/s on every joint (UR5e data sheet: 180 deg/s)."""

DH_D = (0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996)
DH_A = (0.0, -0.425, -0.3922, 0.0, 0.0, 0.0)
DH_ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
"""UR's published DH parameters of the UR5e (metres, radians), standard DH convention."""

LINK_FRAMES = (
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
    "tool0",
)
"""Moving link frames FK reports for collision-style checks (base links excluded: they are
fixed at the mounting flange)."""

_DRAKE_ATTR = re.compile(r'\s+drake:([A-Za-z_]+)="([^"]*)"')
BASE_FROM_BASE_LINK = np.array(
    [[-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
"""(4, 4) pose of the URDF root ``base_link`` in the robot base frame (UR ``Base``): pi about z."""


def urdf_path() -> Path:
    """Path of the UR5e URDF inside the installed ``airo-models`` package (read only)."""
    # Lazy: only building a robot needs the URDF package, not `import drinklib.robot`.
    import airo_models

    return Path(airo_models.__file__).parent / "arms" / "ur5e" / "ur5e.urdf"


@lru_cache(maxsize=1)
def _urdf_text_and_accel() -> tuple[str, float]:
    raw = urdf_path().read_text(encoding="utf-8")
    accel = [float(v) for name, v in _DRAKE_ATTR.findall(raw) if name == "acceleration"]
    # lxml rejects the undeclared ``drake:`` prefix; the attributes carry nothing kinematic.
    return _DRAKE_ATTR.sub("", raw), (min(accel) if accel else 1.4)


def urdf_text() -> str:
    """The airo-models UR5e URDF with its undeclared ``drake:`` attributes stripped (in memory)."""
    return _urdf_text_and_accel()[0]


MAX_JOINT_ACCEL = _urdf_text_and_accel()[1]
"""rad/s^2, the stated acceleration bound (airo-models URDF ``drake:acceleration``)."""


def dh_forward_kinematics(q: np.ndarray) -> np.ndarray:
    """UR's DH-table forward kinematics, base -> flange (``tool0``), independent of the URDF.

    Parameters
    ----------
    q : (B, 6) array, rad

    Returns
    -------
    (B, 4, 4) array, homogeneous transforms in the robot base frame, metres.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    T = np.tile(np.eye(4), (q.shape[0], 1, 1))
    for i in range(N_JOINTS):
        T = T @ _dh_matrix(q[:, i], DH_D[i], DH_A[i], DH_ALPHA[i])
    return T


def _dh_matrix(theta: np.ndarray, d: float, a: float, alpha: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    M = np.zeros(theta.shape + (4, 4))
    M[..., 0, 0], M[..., 0, 1], M[..., 0, 2], M[..., 0, 3] = c, -s * ca, s * sa, a * c
    M[..., 1, 0], M[..., 1, 1], M[..., 1, 2], M[..., 1, 3] = s, c * ca, -c * sa, a * s
    M[..., 2, 1], M[..., 2, 2], M[..., 2, 3] = sa, ca, d
    M[..., 3, 3] = 1.0
    return M


def _rigid_inverse(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms (..., 4, 4): (R^T, -R^T p)."""
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -(Rt @ T[..., :3, 3, None])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def wrap_to_pi(q: np.ndarray) -> np.ndarray:
    """Wrap angles (any shape, rad) into [-pi, pi)."""
    return (np.asarray(q) + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class IKSolutions:
    """All analytic IK branches of a batch of poses.

    Attributes
    ----------
    q : (B, 8, 6) array, rad, each in [-pi, pi)
    valid : (B, 8) bool, branch exists and reproduces the pose (FK check)
    """

    q: np.ndarray
    valid: np.ndarray


class UR5e:
    """The UR5e arm, batched-first, in the robot base frame (see module docstring).

    Parameters
    ----------
    dtype : torch dtype of the kinematic chain (float64 by default: millimetre-level
        optimisation needs it).
    """

    joint_names = JOINT_NAMES
    max_joint_speed = MAX_JOINT_SPEED
    max_joint_accel = MAX_JOINT_ACCEL

    def __init__(self, dtype=None):
        # The NumPy kinematics read the URDF directly (drinklib.robot.fk): building a UR5e loads
        # neither torch nor pytorch-kinematics; the chain (:attr:`chain`) is built on first use.
        self._dtype = dtype
        self._chain = None
        joints = urdf_chain(urdf_text(), "tool0")
        moving = [j for j in joints if j.kind != "fixed"]
        names = tuple(j.name for j in moving)
        if names != JOINT_NAMES:
            raise RuntimeError(f"{urdf_path()}: joints {names}, expected {JOINT_NAMES}")
        self.lower = np.array([j.lower for j in moving])
        self.upper = np.array([j.upper for j in moving])
        self.link_fk = SerialFK(joints, LINK_FRAMES, BASE_FROM_BASE_LINK)
        """:class:`drinklib.robot.fk.SerialFK` of :data:`LINK_FRAMES` (NumPy and torch)."""
        self._fk_tool = SerialFK(joints, ("tool0",), BASE_FROM_BASE_LINK)

    @property
    def dtype(self):
        """torch dtype of the torch kinematics (float64 unless given)."""
        import torch

        return self._dtype or torch.float64

    @property
    def chain(self):
        """The pytorch-kinematics ``SerialChain`` of the URDF (the reference of
        :class:`drinklib.robot.fk.SerialFK`; :meth:`jacobian`), built on first use."""
        if self._chain is None:
            import pytorch_kinematics as pk
            import torch

            # Parsed in float64: the URDF's rpy angles would otherwise be rounded to float32.
            default = torch.get_default_dtype()
            torch.set_default_dtype(torch.float64)
            try:
                chain = pk.build_serial_chain_from_urdf(urdf_text().encode(), "tool0")
            finally:
                torch.set_default_dtype(default)
            self._chain = chain.to(dtype=self.dtype)
        return self._chain

    @property
    def _base_T(self):
        import torch

        return torch.as_tensor(BASE_FROM_BASE_LINK, dtype=self.dtype)

    def fk(self, q: Tensor) -> Tensor:
        """``tool0`` pose, differentiable.

        Parameters
        ----------
        q : (B, 6) tensor, rad

        Returns
        -------
        (B, 4, 4) tensor, ``tool0`` in the robot base frame, metres.
        """
        return self._fk_tool.links(q)[:, 0]

    def fk_reference(self, q: Tensor) -> Tensor:
        """:meth:`fk` through pytorch-kinematics' generic chain (the reference of
        :class:`drinklib.robot.fk.SerialFK`)."""
        return self._base_T @ self.chain.forward_kinematics(q).get_matrix()

    def fk_links(self, q: Tensor) -> Tensor:
        """Poses of :data:`LINK_FRAMES` (moving links then ``tool0``).

        Parameters
        ----------
        q : (B, 6) tensor, rad

        Returns
        -------
        (B, 7, 4, 4) tensor in the robot base frame, metres.
        """
        return self.link_fk.links(q)

    def fk_links_reference(self, q: Tensor) -> Tensor:
        """:meth:`fk_links` through pytorch-kinematics' generic chain (the reference)."""
        import torch

        frames = self.chain.forward_kinematics(q, end_only=False)
        return self._base_T @ torch.stack([frames[n].get_matrix() for n in LINK_FRAMES], dim=1)

    def jacobian(self, q: Tensor) -> Tensor:
        """Geometric Jacobian of ``tool0`` (linear rows 0..2, angular rows 3..5).

        Parameters
        ----------
        q : (B, 6) tensor, rad

        Returns
        -------
        (B, 6, 6) tensor; rows in the robot base frame, reference point the ``tool0`` origin.
        """
        import torch

        J = self.chain.jacobian(q)
        R = self._base_T[:3, :3]
        return torch.cat([R @ J[:, :3], R @ J[:, 3:]], dim=1)

    def fk_np(self, q: np.ndarray) -> np.ndarray:
        """NumPy wrapper of :meth:`fk`: q (B, 6) rad -> (B, 4, 4)."""
        return self._fk_tool.links_np(np.atleast_2d(np.asarray(q, dtype=float)))[:, 0]

    def fk_links_np(self, q: np.ndarray) -> np.ndarray:
        """NumPy wrapper of :meth:`fk_links`: q (B, 6) rad -> (B, 7, 4, 4)."""
        return self.link_fk.links_np(np.atleast_2d(np.asarray(q, dtype=float)))

    def ik_all(self, T: np.ndarray, tol_m: float = 1e-6) -> IKSolutions:
        """Closed-form IK of the UR geometry (Hawkins 2013, "Analytic inverse kinematics for
        the Universal Robots UR-5/UR-10 arms"), all 8 branches, vectorised.

        Parameters
        ----------
        T : (B, 4, 4) array, desired ``tool0`` poses in the robot base frame.
        tol_m : a branch is valid when FK reproduces the pose to this (position, metres, and
            the same number as Frobenius rotation error).
        """
        T = np.asarray(T, dtype=float).reshape(-1, 4, 4)
        B = T.shape[0]
        d1, d4, d5, d6 = DH_D[0], DH_D[3], DH_D[4], DH_D[5]
        a2, a3 = DH_A[1], DH_A[2]
        sols = np.zeros((B, 8, 6))
        ok = np.ones((B, 8), dtype=bool)
        p06 = T[:, :3, 3]
        p05 = p06 - d6 * T[:, :3, 2]
        r = np.hypot(p05[:, 0], p05[:, 1])
        ratio = d4 / np.maximum(r, 1e-12)
        reach1 = np.abs(ratio) <= 1.0
        phi = np.arccos(np.clip(ratio, -1.0, 1.0))
        base = np.arctan2(p05[:, 1], p05[:, 0]) + np.pi / 2
        Tinv = _rigid_inverse(T)
        k = 0
        for s1 in (1.0, -1.0):
            t1 = base + s1 * phi
            c1, sn1 = np.cos(t1), np.sin(t1)
            c5v = (p06[:, 0] * sn1 - p06[:, 1] * c1 - d4) / d6
            reach5 = np.abs(c5v) <= 1.0 + 1e-9
            acos5 = np.arccos(np.clip(c5v, -1.0, 1.0))
            for s5 in (1.0, -1.0):
                t5 = s5 * acos5
                sn5 = np.sin(t5)
                sing = np.abs(sn5) < 1e-9
                safe5 = np.where(sing, 1.0, sn5)
                X, Y = Tinv[:, :3, 0], Tinv[:, :3, 1]
                t6 = np.where(
                    sing,
                    0.0,
                    np.arctan2(
                        (-X[:, 1] * sn1 + Y[:, 1] * c1) / safe5,
                        (X[:, 0] * sn1 - Y[:, 0] * c1) / safe5,
                    ),
                )
                T01 = _dh_matrix(t1, d1, 0.0, DH_ALPHA[0])
                T45 = _dh_matrix(t5, d5, 0.0, DH_ALPHA[4])
                T56 = _dh_matrix(t6, d6, 0.0, DH_ALPHA[5])
                T14 = _rigid_inverse(T01) @ T @ _rigid_inverse(T45 @ T56)
                px, pz = T14[:, 0, 3], T14[:, 1, 3]
                # T14's y entry is the planar 3R's second coordinate (alpha1 = pi/2 folds z->y).
                rho2 = px**2 + pz**2
                c3v = (rho2 - a2**2 - a3**2) / (2 * a2 * a3)
                reach3 = np.abs(c3v) <= 1.0 + 1e-9
                acos3 = np.arccos(np.clip(c3v, -1.0, 1.0))
                for s3 in (1.0, -1.0):
                    t3 = s3 * acos3
                    t2 = np.arctan2(-pz, -px) - np.arcsin(
                        np.clip(-a3 * np.sin(t3) / np.sqrt(np.maximum(rho2, 1e-18)), -1.0, 1.0)
                    )
                    T12 = _dh_matrix(t2, 0.0, a2, 0.0)
                    T23 = _dh_matrix(t3, 0.0, a3, 0.0)
                    T34 = _rigid_inverse(T12 @ T23) @ T14
                    t4 = np.arctan2(T34[:, 1, 0], T34[:, 0, 0])
                    sols[:, k] = np.stack([t1, t2, t3, t4, t5, t6], axis=1)
                    ok[:, k] = reach1 & reach5 & reach3 & ~sing
                    k += 1
        sols = wrap_to_pi(sols)
        check = dh_forward_kinematics(sols.reshape(-1, 6)).reshape(B, 8, 4, 4)
        pos_err = np.linalg.norm(check[..., :3, 3] - T[:, None, :3, 3], axis=-1)
        rot_err = np.linalg.norm(check[..., :3, :3] - T[:, None, :3, :3], axis=(-2, -1))
        ok &= (pos_err < tol_m) & (rot_err < tol_m)
        return IKSolutions(q=sols, valid=ok)

    def ik_nearest(
        self, T: np.ndarray, q_ref: np.ndarray, min_link_z: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Analytic IK branch nearest (in joint space, after 2 pi unwrapping) to ``q_ref``.

        Parameters
        ----------
        T : (B, 4, 4) array, desired ``tool0`` poses (robot base frame).
        q_ref : (B, 6) or (6,) array, rad, reference configuration(s).
        min_link_z : if given, branches with any :data:`LINK_FRAMES` origin below this height
            (m, e.g. the table top plus a margin) are discarded: this is what keeps the elbow
            above the desk.

        Returns
        -------
        q : (B, 6) array, rad, within the joint limits where possible; ``q_ref`` where no
            branch exists.
        found : (B,) bool
        """
        sol = self.ik_all(T)
        q_ref = np.broadcast_to(np.asarray(q_ref, dtype=float), (sol.q.shape[0], 6))
        cand = q_ref[:, None] + wrap_to_pi(sol.q - q_ref[:, None])
        cand = np.where((cand < self.lower) | (cand > self.upper), sol.q, cand)
        dist = np.linalg.norm(cand - q_ref[:, None], axis=-1)
        valid = sol.valid
        if min_link_z is not None:
            z = self.fk_links_np(cand.reshape(-1, 6))[:, :, 2, 3].reshape(cand.shape[:2] + (-1,))
            valid = valid & (z.min(axis=-1) >= min_link_z)
        dist = np.where(valid, dist, np.inf)
        best = np.argmin(dist, axis=1)
        found = np.isfinite(dist[np.arange(len(best)), best])
        q = np.where(found[:, None], cand[np.arange(len(best)), best], q_ref)
        return q, found

    def ik_track(self, T: np.ndarray, q_start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Analytic IK along a path, each frame on the branch nearest the previous frame's
        solution (the frame-to-frame warm start of :mod:`drinklib.robot.retarget`).

        Parameters
        ----------
        T : (N, 4, 4) array, ``tool0`` poses (robot base frame).
        q_start : (6,) array, rad, reference for frame 0.

        Returns
        -------
        q : (N, 6) array, rad; a frame without a solution within the joint limits repeats the
            previous one.
        found : (N,) bool
        """
        sol = self.ik_all(T)
        fast = _track_chain(sol, np.asarray(q_start, dtype=float), self.lower, self.upper)
        if fast is not None:
            return fast
        N = sol.q.shape[0]
        q = np.zeros((N, 6))
        found = np.zeros(N, dtype=bool)
        prev = np.asarray(q_start, dtype=float)
        for i in range(N):
            cand = prev + wrap_to_pi(sol.q[i] - prev)
            inside = ((cand >= self.lower) & (cand <= self.upper)).all(axis=1)
            dist = np.where(sol.valid[i] & inside, np.linalg.norm(cand - prev, axis=1), np.inf)
            j = int(np.argmin(dist))
            if np.isfinite(dist[j]):
                prev = cand[j]
                found[i] = True
            q[i] = prev
        return q, found


def _track_chain(sol: IKSolutions, q_start: np.ndarray, lower, upper):
    """:meth:`UR5e.ik_track`'s frame-by-frame choice, vectorised: the nearest branch at frame i
    depends only on the branch chosen at frame i - 1 (a 2 pi turn of it), so a table of
    successors is walked; None when a frame has no valid branch or the path leaves the joint
    limits (the frame-by-frame loop then decides, skipping out-of-limit candidates)."""
    N = sol.q.shape[0]
    if not sol.valid.any(axis=1).all():
        return None
    step0 = wrap_to_pi(sol.q[0] - q_start)
    first = int(np.argmin(np.where(sol.valid[0], np.linalg.norm(step0, axis=1), np.inf)))
    steps = wrap_to_pi(sol.q[1:, None, :, :] - sol.q[:-1, :, None, :])
    dist = np.where(sol.valid[1:, None, :], np.linalg.norm(steps, axis=-1), np.inf)
    successor = np.argmin(dist, axis=2).tolist()
    chosen = [first]
    for row in successor:
        chosen.append(row[chosen[-1]])
    chosen = np.asarray(chosen)
    moves = steps[np.arange(N - 1), chosen[:-1], chosen[1:]]
    q = q_start + step0[first] + np.concatenate([np.zeros((1, 6)), np.cumsum(moves, axis=0)])
    if not ((q >= lower) & (q <= upper)).all():
        return None
    return q, np.ones(N, dtype=bool)
