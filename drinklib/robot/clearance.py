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
    flat_segments,
    robot_capsule_set,
    segment_distances_flat,
    segments_to_fixed,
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


def _sq(u: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", u, u)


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
        d = segments_to_fixed(a, b, body.a, body.b)
        d -= caps.r[None, :, None] + body.r[None, None]
        return d
    K = where.shape[-1]
    flat = np.flatnonzero(where)
    n, k = np.divmod(flat, K)  # n: sample * L + capsule
    c = n % a.shape[1]
    out = np.full(where.shape, np.inf)
    p, d, aa = flat_segments(a, b)
    bp, bd, be = flat_segments(body.a, body.b)
    take = np.take  # (3, n) columns: np.take is several times faster than [:, n] here
    dist = segment_distances_flat(
        take(p, n, 1), take(d, n, 1), aa[n], take(bp, k, 1), take(bd, k, 1), be[k]
    )
    dist -= caps.r[c] + body.r[k]
    out.reshape(-1)[flat] = dist
    return out


def distances_np(a, b, caps: CapsuleSet, body: Body, table_height: float, body_where=None):
    """Distances (NumPy) of capsule end points a, b (B, L, 3) m: body (B, L, K; with the mask
    ``body_where`` only there, inf elsewhere), desk (B, L), self (B, P), all m."""
    rr = caps.r
    d_body = body_distances_np(a, b, caps, body, body_where)
    d_desk = np.minimum(a[..., 2], b[..., 2]) - rr[None] - table_height
    return d_body, d_desk, self_distances(a, b, caps)


def self_distances(a, b, caps: CapsuleSet, f=None, k=None) -> np.ndarray:
    """(B, P) m, the distances of the self-collision pairs (:meth:`CapsuleSet.self_pairs`) of
    end points a, b (B, L, 3) m; with sample and pair indices ``f, k`` (n,), only those, (n,)."""
    P = caps.self_pairs()
    if f is None:
        f, k = np.repeat(np.arange(len(a)), len(P)), np.tile(np.arange(len(P)), len(a))
        return self_distances(a, b, caps, f, k).reshape(len(a), len(P))
    i, j = P[k, 0], P[k, 1]
    p, d, aa = flat_segments(a, b)
    ni, nj = f * a.shape[1] + i, f * a.shape[1] + j
    take = np.take
    dist = segment_distances_flat(
        take(p, ni, 1), take(d, ni, 1), aa[ni], take(p, nj, 1), take(d, nj, 1), aa[nj]
    )
    return dist - caps.r[i] - caps.r[j]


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


BOUND_TOLERANCE_M = 1e-9
"""m; a distance bound within this of a threshold counts as reaching it (the bounds' own rounding
is about 1e-15 m), so :func:`check_clearance_of` computes that distance exactly."""


def _anchor_bounds(a, b, stride: int):
    """Anchor samples (every ``stride``-th and the last) of end points a, b (M, L, 3) m, and for
    every sample its two neighbouring anchors (M,) and how far each capsule moved from them,
    (M, L) m each: the largest move of either end point, which bounds the move of every point of
    the segment (each is the same blend of the two)."""
    M = len(a)
    anc = np.unique(np.r_[np.arange(0, M, stride), M - 1])
    k0 = np.searchsorted(anc, np.arange(M), side="right") - 1
    k1 = np.minimum(k0 + 1, len(anc) - 1)

    def moved(k):
        da, db = a - a[anc[k]], b - b[anc[k]]
        return np.sqrt(np.maximum(_sq(da), _sq(db)))

    return anc, (k0, moved(k0)), (k1, moved(k1))


def _bounds(d_anc, near0, near1, spread=lambda m: m[..., None]):
    """Lower and upper bounds (M, ...) of distances known exactly at the anchors ``d_anc``
    (A, ...): a distance changes by at most how far its capsules moved (``spread`` of the moves)."""
    (k0, m0), (k1, m1) = near0, near1
    s0, s1 = spread(m0), spread(m1)
    d0, d1 = np.take(d_anc, k0, axis=0), np.take(d_anc, k1, axis=0)
    lo = np.maximum(d0 - s0, d1 - s1)
    d0 += s0
    d1 += s1
    return lo, np.minimum(d0, d1, out=d0)


def _needed_body(lo, hi, caps: CapsuleSet, body: Body, limits: ClearanceLimits, law_tools):
    """(M, L, K) bool, the body distances :func:`check_clearance_of` computes exactly: any that
    may be below its limit, may be the smallest of its robot capsule's row (all parts; the head
    left out for ``law_tools``), of its row within a :func:`margins` group (the head left out for
    the mouth tools and the gripper) or, gripper to head, the smallest of its kind."""
    tol = BOUND_TOLERANCE_M
    need = lo < body_limits(caps.names, body.names, limits)[None] + tol
    head = list(body.names).index("head")
    law = np.ones((len(caps.names), len(body.names)), dtype=bool)
    law[np.isin(caps.names, law_tools), head] = False
    group = np.ones_like(law)
    group[np.isin(caps.names, limits.mouth_tools + ("gripper",)), head] = False
    for row in (law,) if np.array_equal(law, group) else (law, group):
        row_hi = np.where(row[None], hi, np.inf).min(axis=2, keepdims=True)
        need |= row[None] & (lo <= row_hi + tol)
    if "gripper" in caps.names:
        g = caps.index("gripper")
        need[:, g, head] |= lo[:, g, head] <= hi[:, g, head].min() + tol
    return need


def check_clearance_of(
    q: np.ndarray,
    scene: Scene,
    robot,
    holding: np.ndarray,
    law_tools: tuple[str, ...] = (),
    limits: ClearanceLimits = ClearanceLimits(),
    stride: int = 16,
) -> Clearance:
    """:func:`clearance` of a sampled path ``q`` (M, 6) rad for :func:`check_clearance`, exact
    where it can matter and inf where it provably cannot.

    The distances of every ``stride``-th sample (the anchors) are computed exactly; elsewhere a
    capsule has moved at most so far from its nearest anchors, which bounds its distances from
    below and above (:func:`_bounds`). Exact are then every body distance that may be below its
    limit, may be the nearest body part of its robot capsule (the head left out for
    ``law_tools``: the per-capsule clearance of
    :func:`drinklib.robot.separation.law_clearance_from`) or, gripper to head, the smallest of
    those; every desk distance; every self distance that may be below ``limits.self_`` or the
    smallest. So :func:`check_clearance` refuses the same sample with the same message and returns
    the same :func:`margins`, and every row minimum is that of :func:`clearance`.
    """
    from drinklib.robot.ur5e import UR5e

    robot = robot or UR5e()
    q = np.atleast_2d(np.asarray(q, dtype=float))
    caps, body = robot_capsule_set(scene, holding=True), user_body(scene)
    a, b = capsules_from_links_np(robot.fk_links_np(q), caps)
    off = ~np.asarray(holding, dtype=bool)
    bottle = caps.index("bottle")
    anc, near0, near1 = _anchor_bounds(a, b, stride)
    d_anc = body_distances_np(a[anc], b[anc], caps, body)
    lo, hi = _bounds(d_anc, near0, near1)
    need = _needed_body(lo, hi, caps, body, limits, law_tools)
    need[anc] = False
    need[off, bottle] = False
    d_body = body_distances_np(a, b, caps, body, where=need)
    d_body[anc] = d_anc
    pairs = caps.self_pairs()
    i, j = pairs[:, 0], pairs[:, 1]
    s_anc = self_distances(a[anc], b[anc], caps)
    lo, hi = _bounds(s_anc, near0, near1, lambda m: m[:, i] + m[:, j])
    with_bottle = off[:, None] & (pairs == bottle).any(axis=1)[None]
    hi[with_bottle] = np.inf
    smallest = hi.min() if hi.size else np.inf
    need = (lo < limits.self_ + BOUND_TOLERANCE_M) | (lo <= smallest + BOUND_TOLERANCE_M)
    need[anc] = False
    need &= ~with_bottle
    d_self = np.full(lo.shape, np.inf)
    f, k = np.nonzero(need)
    d_self[f, k] = self_distances(a, b, caps, f, k)
    d_self[anc] = s_anc
    d_desk = np.minimum(a[..., 2], b[..., 2]) - caps.r[None] - scene.table_height
    d_body[off, bottle] = np.inf
    d_desk[off, bottle] = np.inf
    d_self[with_bottle] = np.inf
    return Clearance(caps.names, body.names, d_body, d_desk, pairs, d_self)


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
