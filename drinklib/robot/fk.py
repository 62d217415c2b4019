"""Hand-written batched forward kinematics of a serial revolute chain (the UR5e), in torch.

pytorch-kinematics' generic chain evaluates a tree level by level with a 4 x 4 transform per frame
and an axis-angle conversion per joint; for the UR5e's six revolute joints about their own z axes
that is many small tensor operations per call, which dominates the whole-trajectory solve of
:mod:`drinklib.robot.retarget` (tens of FK calls through autograd). :class:`SerialFK` reads the
same chain's fixed offsets once (each joint's static transform, fixed frames folded into the
next joint) and composes them with the joint rotations directly: per joint one constant 4 x 4
product and a mix of two columns (a rotation about z). pytorch-kinematics stays the reference:
``tests/test_robot_kinematics.py`` compares both to 1e-9.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class UrdfJoint:
    """One URDF joint: its type, parent and child links, static origin (4, 4), axis (3,) and
    limits (rad; +-inf where none)."""

    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float


def _rpy_matrix(xyz, rpy) -> np.ndarray:
    """URDF ``<origin>``: translation ``xyz`` and rotation Rz(yaw) Ry(pitch) Rx(roll), (4, 4)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    T = np.eye(4)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = xyz
    return T


def urdf_chain(text: str, tip: str) -> list[UrdfJoint]:
    """The joints from the URDF's root link to link ``tip``, root first (float64 throughout)."""
    root = ET.fromstring(text)
    by_child = {}
    for j in root.iter("joint"):
        if j.find("parent") is None:  # <transmission> joints have no parent
            continue
        o = j.find("origin")
        xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        ax = j.find("axis")
        lim = j.find("limit")
        child = j.find("child").get("link")
        by_child[child] = UrdfJoint(
            name=j.get("name"),
            kind=j.get("type"),
            parent=j.find("parent").get("link"),
            child=child,
            origin=_rpy_matrix(xyz, rpy),
            axis=np.array(
                [float(v) for v in (ax.get("xyz") if ax is not None else "1 0 0").split()]
            ),
            lower=float(lim.get("lower", "-inf")) if lim is not None else -np.inf,
            upper=float(lim.get("upper", "inf")) if lim is not None else np.inf,
        )
    chain, link = [], tip
    while link in by_child:
        chain.append(by_child[link])
        link = by_child[link].parent
    return chain[::-1]


class SerialFK:
    """Forward kinematics of a serial chain of revolute z-axis and fixed joints.

    Parameters
    ----------
    joints : the chain, root first (:func:`urdf_chain`).
    frames : names of the links whose poses :meth:`links` returns, in that order.
    root : (4, 4) pose of the chain's root link in the output frame.

    Raises
    ------
    NotImplementedError for a joint that is neither fixed nor revolute about its frame's +z.
    """

    def __init__(self, joints: list[UrdfJoint], frames: tuple[str, ...], root: np.ndarray):
        pending = np.asarray(root, dtype=float).copy()  # fixed transforms since the last joint
        self.steps: list[tuple[np.ndarray, int | None, str]] = []
        self.joint_names = []
        for j in joints:
            pending = pending @ j.origin
            if j.kind in ("revolute", "continuous"):
                if not np.allclose(j.axis, [0.0, 0.0, 1.0]):
                    raise NotImplementedError(
                        f"joint {j.name}: axis {j.axis.tolist()}, expected +z"
                    )
                self.steps.append((pending, len(self.joint_names), j.child))
                self.joint_names.append(j.name)
            elif j.kind == "fixed":
                self.steps.append((pending, None, j.child))
            else:
                raise NotImplementedError(f"joint {j.name}: type {j.kind}")
            pending = np.eye(4)
        names = [s[2] for s in self.steps]
        self.frames = tuple(frames)
        self.n_joints = len(self.joint_names)
        # Fold runs of fixed steps into the following step (only their poses may be reported).
        self._plan_np = self._fold(self.steps, {names.index(f) for f in self.frames})
        self._plan_torch = {}

    @staticmethod
    def _fold(steps, wanted: set[int]):
        """(static, joint index or None, report) triples with unreported fixed steps merged."""
        plan, carry = [], None
        for k, (static, joint, _) in enumerate(steps):
            static = static if carry is None else carry @ static
            carry = None
            if joint is None and k not in wanted:
                carry = static
                continue
            plan.append((static, joint, k in wanted))
        return plan

    def links(self, q):
        """(B, F, 4, 4) poses of ``frames`` at joint angles ``q`` (B, n_joints) rad, a torch
        tensor, differentiable."""
        import torch

        if not q.requires_grad and q.device.type == "cpu":
            # No gradient wanted: NumPy is faster per operation (same float64 arithmetic).
            return torch.from_numpy(self.links_np(q.numpy().astype(float))).to(q.dtype)
        B = q.shape[0]
        c, s = torch.cos(q), torch.sin(q)
        T = None
        out = []
        if q.dtype not in self._plan_torch:
            self._plan_torch[q.dtype] = [
                (torch.as_tensor(S, dtype=q.dtype), j, rep) for S, j, rep in self._plan_np
            ]
        for S, joint, report in self._plan_torch[q.dtype]:
            T = S.expand(B, 4, 4) if T is None else T @ S
            if joint is not None:
                ci, si = c[:, joint, None], s[:, joint, None]
                x, y = T[..., 0], T[..., 1]
                T = torch.stack([x * ci + y * si, y * ci - x * si, T[..., 2], T[..., 3]], dim=-1)
            if report:
                out.append(T)
        return torch.stack(out, dim=1)

    def links_np(self, q: np.ndarray) -> np.ndarray:
        """:meth:`links` in NumPy (float64): q (B, n_joints) rad -> (B, F, 4, 4)."""
        q = np.asarray(q, dtype=float)
        c, s = np.cos(q), np.sin(q)
        n_out = sum(report for _, _, report in self._plan_np)
        out = np.empty((len(q), n_out, 4, 4))
        T, k = None, 0
        for S, joint, report in self._plan_np:
            # (B, 4, 4) @ (4, 4) as one (4B, 4) @ (4, 4) product (a stacked matmul is slower).
            T = (
                np.broadcast_to(S, (len(q), 4, 4)).copy()
                if T is None
                else (T.reshape(-1, 4) @ S).reshape(-1, 4, 4)
            )
            if joint is not None:
                # T @ Rz(q): only the first two columns change; rotate them in place.
                ci, si = c[:, joint, None], s[:, joint, None]
                x, y = T[..., 0].copy(), T[..., 1]
                T[..., 0] = x * ci + y * si
                T[..., 1] = y * ci - x * si
            if report:
                out[:, k] = T
                k += 1
        return out
