"""Clearance of the robot's volumes to the user's body, the desk and itself.

Every robot capsule (:mod:`drinklib.robot.volumes`) against every body part
(:mod:`drinklib.robot.body`): surface-to-surface distance, segment distance minus both radii
(negative = overlap). The desk is the plane ``z = table_height``: a capsule's clearance is its
lowest end point's height minus its radius. Self: capsule pairs of non-adjacent links
(:meth:`drinklib.robot.volumes.CapsuleSet.self_pairs`).

Limits (:class:`ClearanceLimits`)
---------------------------------
* body: ``body`` m (5 cm) for every robot capsule and body part, except the gripper fingers and
  the bottle, which bring the drink to the mouth: against the head they are bounded by the mouth
  stand-off of the tool point (:mod:`drinklib.robot.safety`) instead, against the neck they must
  not touch (0 m), against every other part ``body`` m as the rest of the arm; the gripper body
  keeps ``gripper_head`` m (2.5 cm) from the head: it ends 2.6 cm behind the grasp centre, which
  the stand-off puts 5 cm from the mouth, so 5 cm would rule out every drink (3 cm: most);
* desk: ``desk`` m (2 cm) for every capsule except the base (mounted on it) and the bottle while
  the tool point is within ``lift_zone`` m above the grasp height (it is picked up from and put
  back on the desk): there the bottle must not go below the desk (0 m);
* self: ``self_`` m (0: the capsules are conservative, so no overlap).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drinklib.errors import SafetyError
from drinklib.robot.body import Body, user_body
from drinklib.robot.scene import Scene
from drinklib.robot.volumes import (
    CapsuleSet,
    capsules_from_links_np,
    robot_capsule_set,
    segment_closest,
)

BOTTLE_ON_DESK_TOLERANCE_M = 1e-3
"""m; the bottle standing on the desk at the grasp and release touches it (clearance 0)."""
EXEMPT = -np.inf
"""A limit that never binds (the pair is bounded by another check)."""


@dataclass(frozen=True)
class ClearanceLimits:
    """Minimum clearances (m), see the module docstring."""

    body: float = 0.05
    desk: float = 0.02
    self_: float = 0.0
    lift_zone: float = 0.05
    mouth_tools: tuple[str, ...] = ("fingers", "bottle")
    gripper_head: float = 0.025


def body_limits(robot_names, body_names, limits: ClearanceLimits = ClearanceLimits()) -> np.ndarray:
    """(L, K) m, the minimum clearance of every robot capsule to every body part (module
    docstring)."""
    lim = np.full((len(robot_names), len(body_names)), limits.body)
    for name in limits.mouth_tools:
        if name in robot_names:
            i = list(robot_names).index(name)
            lim[i, list(body_names).index("head")] = EXEMPT
            lim[i, list(body_names).index("neck")] = 0.0
    if "gripper" in robot_names:
        lim[list(robot_names).index("gripper"), list(body_names).index("head")] = (
            limits.gripper_head
        )
    return lim


@dataclass(frozen=True)
class Clearance:
    """Clearances of M robot configurations.

    Attributes
    ----------
    robot_names : (L,) robot capsule names; body_names : (K,) body part names.
    body : (M, L, K) m, robot capsule to body part (inf where a capsule is absent: the bottle
        before the grasp).
    desk : (M, L) m, robot capsule to the desk top.
    pairs : (P, 2) capsule index pairs; self_ : (M, P) m between them.
    """

    robot_names: tuple[str, ...]
    body_names: tuple[str, ...]
    body: np.ndarray
    desk: np.ndarray
    pairs: np.ndarray
    self_: np.ndarray

    def per_link_body(self) -> np.ndarray:
        """(M, L) m, each robot capsule's clearance to the nearest body part."""
        return self.body.min(axis=2)


def body_distance_bounds(a, b, caps: CapsuleSet, body: Body):
    """Cheap lower and upper bounds (B, L, K) m of :func:`distances_np`'s body distances: every
    point of a segment lies within half its length of its middle."""
    ma, mb = (a + b) / 2, (body.a + body.b) / 2
    ha = np.linalg.norm(b - a, axis=-1) / 2
    hb = np.linalg.norm(body.b - body.a, axis=-1) / 2
    centre = np.linalg.norm(ma[:, :, None] - mb[None, None], axis=-1) - caps.r[None, :, None]
    centre = centre - body.r[None, None]
    spread = ha[:, :, None] + hb[None, None]
    return centre - spread, centre + spread


def body_distances_np(a, b, caps: CapsuleSet, body: Body, where=None) -> np.ndarray:
    """(B, L, K) m, robot capsule (end points a, b (B, L, 3) m) to body part distances; with a
    mask ``where`` (B, L, K), only there (inf elsewhere)."""
    if where is None:
        pa, pb, qa, qb = a[:, :, None], b[:, :, None], body.a[None, None], body.b[None, None]
        d = segment_closest(pa, pb, qa, qb)[0]
        return d - caps.r[None, :, None] - body.r[None, None]
    f, c, k = np.nonzero(where)
    out = np.full(where.shape, np.inf)
    out[f, c, k] = (
        segment_closest(a[f, c], b[f, c], body.a[k], body.b[k])[0] - caps.r[c] - body.r[k]
    )
    return out


def distances_np(a, b, caps: CapsuleSet, body: Body, table_height: float, body_where=None):
    """Distances (NumPy) of capsule end points a, b (B, L, 3) m: body (B, L, K; with the mask
    ``body_where`` only there, inf elsewhere), desk (B, L), self (B, P), all m."""
    rr = caps.r
    d_body = body_distances_np(a, b, caps, body, body_where)
    d_desk = np.minimum(a[..., 2], b[..., 2]) - rr[None] - table_height
    P = caps.self_pairs()
    i, j = P[:, 0], P[:, 1]
    d_self = segment_closest(a[:, i], b[:, i], a[:, j], b[:, j])[0] - rr[i] - rr[j]
    return d_body, d_desk, d_self


def _distances(a, b, r, caps: CapsuleSet, body: Body, table_height: float):
    """:func:`distances_np` of torch end points, as torch tensors: body (B, L, K), desk (B, L),
    self (B, P), all m; not differentiable (``r`` is unused: the radii are ``caps.r``)."""
    import torch

    out = distances_np(a.detach().numpy(), b.detach().numpy(), caps, body, table_height)
    return tuple(torch.from_numpy(d) for d in out)


def clearance(
    q: np.ndarray, scene: Scene, robot=None, holding: np.ndarray | None = None, chunk: int = 4096
) -> Clearance:
    """Clearances of joint configurations ``q`` (M, 6) rad in ``scene``.

    ``holding`` : (M,) bool, the bottle is in the gripper (default: every configuration).
    """
    from drinklib.robot.ur5e import UR5e

    robot = robot or UR5e()
    q = np.atleast_2d(np.asarray(q, dtype=float))
    caps = robot_capsule_set(scene, holding=True)
    body = user_body(scene)
    out = []
    for s in range(0, len(q), chunk):
        a, b = capsules_from_links_np(robot.fk_links_np(q[s : s + chunk]), caps)
        out.append(distances_np(a, b, caps, body, scene.table_height))
    d_body, d_desk, d_self = (np.concatenate([o[k] for o in out]) for k in range(3))
    if holding is not None:
        k = caps.index("bottle")
        off = ~np.asarray(holding, dtype=bool)
        d_body[off, k] = np.inf
        d_desk[off, k] = np.inf
        d_self[off[:, None] & (caps.self_pairs() == k).any(axis=1)[None]] = np.inf
    return Clearance(
        robot_names=caps.names,
        body_names=body.names,
        body=d_body,
        desk=d_desk,
        pairs=caps.self_pairs(),
        self_=d_self,
    )


def desk_limits(
    c: Clearance, tool_z: np.ndarray, scene: Scene, limits: ClearanceLimits = ClearanceLimits()
) -> np.ndarray:
    """(M, L) m, the desk clearance every capsule must keep at each configuration (module
    docstring); ``tool_z`` (M,) m, the tool point heights."""
    lim = np.full(c.desk.shape, limits.desk)
    lim[:, c.robot_names.index("base")] = EXEMPT
    grasp_z = float(scene.bottles[:, 2].min())
    near = np.asarray(tool_z) < grasp_z + limits.lift_zone
    lim[near, c.robot_names.index("bottle")] = -BOTTLE_ON_DESK_TOLERANCE_M
    return lim


def check_clearance(
    c: Clearance,
    t: np.ndarray,
    tool_z: np.ndarray,
    scene: Scene,
    limits: ClearanceLimits = ClearanceLimits(),
    where: str = "frame",
    to_index=lambda i: i,
) -> dict[str, float]:
    """Refuse (SafetyError) the first configuration closer than a limit; else return
    :func:`margins`.

    The message names the sample (``where`` and its index ``to_index(i)``), its time ``t``, the
    robot capsule, the body part (or the desk, or the other robot capsule), the distance and the
    limit. ``tool_z`` (M,) m: the tool point heights (the bottle's desk exemption).
    """
    K = len(c.body_names)
    lim_body = np.broadcast_to(body_limits(c.robot_names, c.body_names, limits)[None], c.body.shape)
    lim_self = np.full(c.self_.shape, limits.self_)
    tests = [
        (
            c.body,
            lim_body,
            lambda j: (c.robot_names[j // K], f"the user's {c.body_names[j % K]!r}"),
        ),
        (c.desk, desk_limits(c, tool_z, scene, limits), lambda j: (c.robot_names[j], "the desk")),
        (
            c.self_,
            lim_self,
            lambda j: (
                c.robot_names[c.pairs[j, 0]],
                f"the robot's {c.robot_names[c.pairs[j, 1]]!r}",
            ),
        ),
    ]
    for dist, lim, name_of in tests:
        dist, lim = dist.reshape(len(dist), -1), lim.reshape(len(lim), -1)
        bad = dist < lim
        if bad.any():
            i = int(np.flatnonzero(bad.any(axis=1))[0])
            j = int(np.argmin(np.where(bad[i], dist[i] - lim[i], np.inf)))
            link, other = name_of(j)
            k = to_index(i)
            raise SafetyError(
                f"{where} {k} (t = {t[k]:.3f} s): robot {link!r} is {dist[i, j]:.4f} m from "
                f"{other}, "
                f"below the clearance limit {lim[i, j]:.4f} m; trajectory refused",
                frame=k,
                t=float(t[k]),
                quantity=f"clearance of {link} to {other}",
                value=float(dist[i, j]),
                limit=float(lim[i, j]),
                unit="m",
            )
    return margins(c, limits)


def margins(c: Clearance, limits: ClearanceLimits = ClearanceLimits()) -> dict[str, float]:
    """The smallest clearances (m): ``body`` (every capsule bound by the body limit, to every part),
    ``gripper_head``, ``mouth_tools`` (fingers and bottle to any part but the head), ``desk``
    (all but the base), ``self``."""
    names, parts = np.array(c.robot_names), np.array(c.body_names)
    tools = np.isin(names, limits.mouth_tools)
    head = parts == "head"
    strict = np.broadcast_to(~tools[:, None], c.body.shape[1:]).copy()
    strict[(names == "gripper")[:, None] & head[None]] = False
    body = c.body[:, strict]
    gripper_head = c.body[:, names == "gripper"][..., head]
    desk = c.desk[:, ~np.isin(names, ("base", "bottle"))]
    return {
        "body": float(body.min()),
        "gripper_head": float(gripper_head.min()) if gripper_head.size else np.inf,
        "mouth_tools": float(c.body[:, tools][..., ~head].min()),
        "desk": float(desk.min()),
        "self": float(c.self_.min()),
    }
