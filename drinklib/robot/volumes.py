"""Robot volumes: capsules around every UR5e link, the gripper, its fingers and the held bottle.

A capsule is a segment ``a -> b`` (m) swept by a sphere of radius ``r`` (m): the set of points
within ``r`` of the segment. A sphere is a capsule with ``a == b``.

Link capsules (:data:`ROBOT_CAPSULES`)
--------------------------------------
Fitted to the **collision meshes of the URDF drinklib uses** (PyPI ``airo-models``,
``arms/ur5e/collision/*.obj``, posed by each ``<collision><origin>``): each mesh's surface was
sampled (its vertices plus 20,000 area-weighted points, seed 0) and, per capsule, the
smallest-volume capsule along a chosen axis containing every sample of its subset was found
(:func:`fit_capsule`, a radius scan with the end points pushed out just far enough). The upper
arm and the forearm each get two parallel capsules (their collision meshes are swept boxes,
~12 x 15 cm in cross-section, which one round capsule covers only with a radius of ~9.4 cm);
the shoulder, the three wrists and the base one each. The base (``base.obj``, rigid with the
robot base frame) is listed for self-collision only. ``tests/test_clearance.py`` checks that
the union of a link's capsules contains every sample of its mesh. Coordinates are in the link
frame (the pytorch-kinematics / URDF frame of that link), metres.

Tool capsules (:func:`tool_capsules`, in ``tool0``; z out of the flange)
--------------------------------------------------------------------------
* ``gripper``: the Robotiq 2F-85 base body (airo-models ``grippers/robotiq_2f_85``,
  ``robotiq_arg2f_base_link.obj``), fitted the same way: radius 0.0432 m around z from
  0.0246 to 0.0509 m (it spans z = -0.019 .. 0.094 m); cut at the tool point for short tools.
* ``fingers``: the two closed fingers around the bottle, one capsule along tool z from the end of
  the gripper body to :data:`FINGERTIP_BEYOND_M` past the tool point, radius the bottle radius
  plus :data:`FINGER_THICKNESS_M` (the finger pads on either side of the bottle).
* ``bottle``: the held bottle, rigid at the tool point and tilting with it: its axis is tool -y
  (:func:`drinklib.robot.retarget.orientation_targets`), its base ``grasp height`` below the tool
  point (the scene's grasp point height above the desk), its top ``bottle_height`` above the base;
  the capsule's end points are inset by the radius so the capsule spans exactly the bottle height.

Groups (:data:`GROUPS`) are the rigid bodies of the chain (base, shoulder, upper arm, forearm,
wrist 1, wrist 2, and wrist 3 with everything it carries); self-collision is checked between
capsules whose groups are at least two apart (non-adjacent links).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drinklib.robot.scene import Scene
from drinklib.robot.ur5e import LINK_FRAMES

FINGER_THICKNESS_M = 0.015
"""m, Robotiq 2F-85 finger (pad + link) thickness beside the held bottle (data sheet finger width
22 mm, pad ~7 mm thick plus the inner finger link; rounded up)."""
FINGERTIP_BEYOND_M = 0.02
"""m, how far the finger tips reach past the grasp centre along tool z (half the 2F-85 pad
length of ~38 mm, rounded up)."""
GRIPPER_BODY = ((0.0, 0.0, 0.0246), (0.0, 0.0, 0.0509), 0.0432)
"""Gripper body capsule in ``tool0`` (a, b m; r m), fitted to ``robotiq_arg2f_base_link.obj``."""
GRIPPER_BODY_END_M = 0.094
"""m along tool z, the end of the gripper body (top of the fitted capsule), where the fingers
start."""

ROBOT_CAPSULES = (
    # (name, frame, a (m), b (m), r (m)); frame "base" is the robot base frame.
    ("base", "base", (0.0, 0.0, 0.0265), (0.0, 0.0, 0.0439), 0.0801),
    ("shoulder", "shoulder_link", (0.0, -0.0071, -0.0036), (0.0, -0.0071, -0.0005), 0.0888),
    ("upper_arm_lower", "upper_arm_link", (-0.4249, 0.0, 0.0976), (0.0007, 0.0, 0.0976), 0.0701),
    ("upper_arm_upper", "upper_arm_link", (-0.4248, 0.0, 0.1725), (0.0005, 0.0, 0.1725), 0.0701),
    ("forearm_lower", "forearm_link", (-0.3806, 0.0, -0.0220), (-0.0108, 0.0, -0.0220), 0.0569),
    ("forearm_upper", "forearm_link", (-0.3727, 0.0, 0.0330), (0.0036, 0.0, 0.0330), 0.0640),
    ("wrist_1", "wrist_1_link", (0.0, 0.0014, -0.0196), (0.0, 0.0014, -0.0007), 0.0663),
    ("wrist_2", "wrist_2_link", (0.0, -0.0083, -0.0035), (0.0, 0.0132, -0.0035), 0.0568),
    ("wrist_3", "wrist_3_link", (0.0001, -0.0004, -0.0228), (0.0001, 0.0002, -0.0228), 0.0445),
)
"""UR5e link capsules fitted to the airo-models collision meshes (module docstring)."""

TOOL_NAMES = ("gripper", "fingers", "bottle")
GROUPS = {
    "base": 0,
    "shoulder": 1,
    "upper_arm_lower": 2,
    "upper_arm_upper": 2,
    "forearm_lower": 3,
    "forearm_upper": 3,
    "wrist_1": 4,
    "wrist_2": 5,
    "wrist_3": 6,
    "gripper": 6,
    "fingers": 6,
    "bottle": 6,
}
"""Rigid body (chain position) of every capsule; capsules two or more apart are non-adjacent."""
STRUCTURAL_PAIRS = (
    ("base", "upper_arm_lower"),
    ("base", "upper_arm_upper"),
    ("forearm_lower", "wrist_2"),
    ("forearm_upper", "wrist_2"),
)
"""Non-adjacent pairs left out of the self-collision check. The upper arm's shoulder end turns
about the shoulder-lift axis 3 mm above the base capsule in every configuration (the distance does
not depend on q). Wrist 1 is shorter than the capsule radii around it: the forearm's wrist-end
capsule and the wrist-2 capsule overlap in ordinary wrist-1 angles (about 100 deg and more), where
the real housings still clear; a known limitation of one-capsule-per-housing volumes."""
_FRAME_INDEX = {name: i for i, name in enumerate(LINK_FRAMES)}
_KNOWN: dict = {}
"""Self pairs and frame groups of the capsule layouts seen (a new set is made per call)."""


def _remember(key, value):
    if len(_KNOWN) > 256:  # layouts differ only by scene (tool, bottle); keep the memory bounded
        _KNOWN.clear()
    _KNOWN[key] = value
    return value


@dataclass(frozen=True)
class CapsuleSet:
    """Capsules rigidly attached to robot frames.

    Attributes
    ----------
    names : (L,) capsule names.
    frame : (L,) int, index into :data:`drinklib.robot.ur5e.LINK_FRAMES` (``tool0`` = 6), -1 for
        the robot base frame.
    a, b : (L, 3) m, segment end points in their frame.
    r : (L,) m, radii.
    """

    names: tuple[str, ...]
    frame: np.ndarray
    a: np.ndarray
    b: np.ndarray
    r: np.ndarray

    def index(self, name: str) -> int:
        return self.names.index(name)

    def self_pairs(self) -> np.ndarray:
        """(P, 2) int, capsule index pairs checked for self-collision (groups >= 2 apart)."""
        known = _KNOWN.get(self.names)  # they depend on the names only
        if known is None:
            known = _remember(self.names, self._make_self_pairs())
        return known.copy()

    def frame_groups(self) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """Per frame (-1: the robot base frame): the indices of its end points in ``a`` then
        ``b`` order (n,) and those points homogeneous, (4, n) m; made once per capsule layout."""
        key = (self.frame.tobytes(), self.a.tobytes(), self.b.tobytes())
        known = _KNOWN.get(key)
        if known is None:
            local, frame = np.concatenate([self.a, self.b]), np.r_[self.frame, self.frame]
            known = []
            for f in np.unique(frame):
                idx = np.flatnonzero(frame == f)
                known.append((int(f), idx, np.c_[local[idx], np.ones(len(idx))].T.copy()))
            _remember(key, known)
        return known

    def _make_self_pairs(self) -> np.ndarray:
        g = np.array([GROUPS[n] for n in self.names])
        i, j = np.triu_indices(len(self.names), 1)
        keep = np.abs(g[i] - g[j]) >= 2
        structural = {frozenset(p) for p in STRUCTURAL_PAIRS}
        keep &= np.array(
            [frozenset((self.names[a], self.names[b])) not in structural for a, b in zip(i, j)],
            dtype=bool,
        )
        return np.stack([i[keep], j[keep]], axis=1)


def grasp_height(scene: Scene) -> float:
    """m, height of the grasp point above the bottle base (the grid's mean grasp height above
    the desk), clipped so the tool point lies within the bottle."""
    h = float(scene.bottles[:, 2].mean() - scene.table_height)
    return float(np.clip(h, scene.bottle_radius, scene.bottle_height - scene.bottle_radius))


def tool_capsules(scene: Scene, holding: bool = True) -> list[tuple[str, str, tuple, tuple, float]]:
    """The gripper, finger and (``holding``) bottle capsules in ``tool0`` (module docstring),
    rows as :data:`ROBOT_CAPSULES`."""
    tcp = scene.tcp_offset
    (ga, gb, gr) = GRIPPER_BODY
    ga = (0.0, 0.0, min(ga[2], tcp))
    gb = (0.0, 0.0, min(gb[2], tcp))
    start = min(GRIPPER_BODY_END_M, tcp)
    rows = [
        ("gripper", "tool0", ga, gb, gr),
        (
            "fingers",
            "tool0",
            (0.0, 0.0, start),
            (0.0, 0.0, tcp + FINGERTIP_BEYOND_M),
            scene.bottle_radius + FINGER_THICKNESS_M,
        ),
    ]
    if holding:
        r = scene.bottle_radius
        below = grasp_height(scene) - r
        above = scene.bottle_height - grasp_height(scene) - r
        # Bottle axis (up) = tool -y: the base lies along +y, the top along -y.
        rows.append(("bottle", "tool0", (0.0, below, tcp), (0.0, -above, tcp), r))
    return rows


def robot_capsule_set(scene: Scene | None = None, holding: bool = True) -> CapsuleSet:
    """The link capsules plus the tool capsules of ``scene`` (default scene) as a
    :class:`CapsuleSet`."""
    rows = list(ROBOT_CAPSULES) + tool_capsules(scene or Scene(), holding)
    return CapsuleSet(
        names=tuple(r[0] for r in rows),
        frame=np.array([-1 if r[1] == "base" else _FRAME_INDEX[r[1]] for r in rows]),
        a=np.array([r[2] for r in rows], dtype=float),
        b=np.array([r[3] for r in rows], dtype=float),
        r=np.array([r[4] for r in rows], dtype=float),
    )


def capsules_from_links(links, caps: CapsuleSet):
    """Capsule end points in the robot base frame from link poses, differentiable.

    Parameters
    ----------
    links : (B, 7, 4, 4) tensor, :meth:`drinklib.robot.ur5e.UR5e.fk_links` (robot base frame).
    caps : the capsules.

    Returns
    -------
    a, b : (B, L, 3) tensors, m, robot base frame.
    """
    import torch

    if not links.requires_grad and links.device.type == "cpu":
        a, b = capsules_from_links_np(links.numpy().astype(float), caps)
        return torch.from_numpy(a).to(links.dtype), torch.from_numpy(b).to(links.dtype)
    B = links.shape[0]
    eye = torch.eye(4, dtype=links.dtype).expand(B, 1, 4, 4)
    frames = torch.cat([links, eye], dim=1)[:, torch.as_tensor(caps.frame)]  # -1 -> identity
    R, p = frames[..., :3, :3], frames[..., :3, 3]
    a = (R @ torch.as_tensor(caps.a, dtype=links.dtype)[..., None])[..., 0] + p
    b = (R @ torch.as_tensor(caps.b, dtype=links.dtype)[..., None])[..., 0] + p
    return a, b


def capsules_from_links_np(links: np.ndarray, caps: CapsuleSet) -> tuple[np.ndarray, np.ndarray]:
    """:func:`capsules_from_links` in NumPy: links (B, 7, 4, 4) -> a, b (B, L, 3) m.

    The capsules of one frame are posed together: that frame's (3B, 4) rows times the
    homogeneous end points (4, 2n), one matrix product per frame."""
    B, L = links.shape[0], len(caps.names)
    pts = np.empty((B, 2 * L, 3))
    for f, idx, homog in caps.frame_groups():
        if f < 0:  # the robot base frame
            pts[:, idx] = homog[:3].T
            continue
        pts[:, idx] = (
            (links[:, f, :3, :].reshape(3 * B, 4) @ homog).reshape(B, 3, -1).transpose(0, 2, 1)
        )
    return pts[:, :L], pts[:, L:]


def robot_capsules_world(
    q: np.ndarray, scene: Scene | None = None, robot=None, holding: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every robot capsule posed at joint configurations ``q``.

    Parameters
    ----------
    q : (B, 6) rad.
    scene : supplies the tool offset and the bottle (default scene).
    robot : a :class:`drinklib.robot.ur5e.UR5e` (built if None).
    holding : include the held bottle.

    Returns
    -------
    a, b : (B, L, 3) m, robot base frame; r : (L,) m. Capsule order: :func:`robot_capsule_set`.
    """
    from drinklib.robot.ur5e import UR5e

    robot = robot or UR5e()
    caps = robot_capsule_set(scene, holding)
    a, b = capsules_from_links_np(robot.fk_links_np(np.atleast_2d(q)), caps)
    return a, b, caps.r.copy()


def segment_distance(p0, p1, q0, q1, eps: float = 1e-12):
    """Distance between segments ``p0 -> p1`` and ``q0 -> q1`` (Ericson, *Real-Time Collision
    Detection*, 5.1.9), batched by broadcasting, differentiable almost everywhere.

    Parameters
    ----------
    p0, p1, q0, q1 : (..., 3) tensors (m), broadcastable.

    Returns
    -------
    (...) tensor, m.
    """
    import torch

    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = (d1 * d1).sum(-1)
    e = (d2 * d2).sum(-1)
    f = (d2 * r).sum(-1)
    c = (d1 * r).sum(-1)
    b = (d1 * d2).sum(-1)
    denom = a * e - b * b
    # Second segment a point (e = 0, e.g. a sphere): s is the first segment's nearest point to it.
    point_s = torch.where(a > eps, (-c / a.clamp_min(eps)).clamp(0.0, 1.0), torch.zeros_like(a))
    s = torch.where(
        denom > eps,
        ((b * f - c * e) / denom.clamp_min(eps)).clamp(0.0, 1.0),
        torch.where(e > eps, torch.zeros_like(denom), point_s),
    )
    t = torch.where(e > eps, (b * s + f) / e.clamp_min(eps), torch.zeros_like(e))
    # t outside [0, 1]: clamp it and recompute s for the clamped t.
    s = torch.where(t < 0.0, torch.where(a > eps, (-c / a.clamp_min(eps)).clamp(0.0, 1.0), s), s)
    s = torch.where(
        t > 1.0, torch.where(a > eps, ((b - c) / a.clamp_min(eps)).clamp(0.0, 1.0), s), s
    )
    t = t.clamp(0.0, 1.0)
    diff = (p0 + s[..., None] * d1) - (q0 + t[..., None] * d2)
    return torch.sqrt((diff * diff).sum(-1) + 1e-18)


def segment_closest(p0, p1, q0, q1, eps: float = 1e-12):
    """Closest points of segments ``p0 -> p1`` and ``q0 -> q1`` (NumPy twin of
    :func:`segment_distance`, same cases).

    Parameters
    ----------
    p0, p1, q0, q1 : (..., 3) m, broadcastable.

    Returns
    -------
    d : (...) m, distance; s, t : (...) parameters of the closest points on either segment;
    diff : (..., 3) m, closest point on the first minus closest point on the second.
    """
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f, c, b = _dot(d1, d1), _dot(d2, d2), _dot(d2, r), _dot(d1, r), _dot(d1, d2)
    s, t = closest_params(a, e, b, c, f, eps)
    diff = (p0 + s[..., None] * d1) - (q0 + t[..., None] * d2)
    return np.sqrt(_dot(diff, diff) + 1e-18), s, t, diff


def closest_params(a, e, b, c, f, eps: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """Parameters ``s, t`` of the closest points of two segments (:func:`segment_closest`) from
    the dot products ``a = d1.d1``, ``e = d2.d2``, ``b = d1.d2``, ``c = d1.r``, ``f = d2.r``
    (``d1, d2`` the segment directions, ``r`` first start minus second start), broadcastable.

    Ericson's cases in as few whole-array passes as possible: where every ``a`` and ``e`` exceeds
    ``eps`` (no point-like segment; checked on the operands, which broadcasting keeps small for
    many segments against few) the point-like branches are skipped, which select nothing then.
    """
    denom = a * e - b * b
    s = b * f
    s -= c * e
    s /= np.maximum(denom, eps)
    np.clip(s, 0.0, 1.0, out=s)
    a_ok, e_ok = a > eps, e > eps
    a_safe = np.maximum(a, eps)
    if np.all(a_ok) and np.all(e_ok):
        flat = denom <= eps
        if flat.any():
            np.putmask(s, flat, 0.0)
        t = b * s
        t += f
        t /= e
        # t outside [0, 1]: s again for the clamped t (b * 0 - c == -c, b * 1 - c == b - c).
        out = (t < 0.0) | (t > 1.0)
        np.clip(t, 0.0, 1.0, out=t)
        s_out = b * t
        s_out -= c
        s_out /= a_safe
        return np.where(out, np.clip(s_out, 0.0, 1.0, out=s_out), s), t
    point_s = np.where(a_ok, np.clip(-c / a_safe, 0.0, 1.0), 0.0)
    s = np.where(denom > eps, s, np.where(e_ok, 0.0, point_s))
    t = np.where(e_ok, (b * s + f) / np.maximum(e, eps), 0.0)
    s = np.where((t < 0.0) & a_ok, point_s, s)
    s = np.where((t > 1.0) & a_ok, np.clip((b - c) / a_safe, 0.0, 1.0), s)
    return s, np.clip(t, 0.0, 1.0)


def segment_distances_flat(p0, d1, a, q0, d2, e) -> np.ndarray:
    """(N,) m, :func:`segment_closest`'s distances of N segment pairs given by components:
    start points ``p0, q0`` and directions ``d1, d2`` (3, N) m, squared lengths ``a, e`` (N,) m^2
    (contiguous rows: every operation runs over whole rows)."""
    r = p0 - q0
    c = d1[0] * r[0] + d1[1] * r[1] + d1[2] * r[2]
    f = d2[0] * r[0] + d2[1] * r[1] + d2[2] * r[2]
    b = d1[0] * d2[0] + d1[1] * d2[1] + d1[2] * d2[2]
    s, t = closest_params(a, e, b, c, f)
    return _length_of((p0[i] + s * d1[i]) - (q0[i] + t * d2[i]) for i in range(3))


def flat_segments(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segments ``a -> b`` (..., 3) m as :func:`segment_distances_flat` takes them, flattened:
    start points and directions (3, n) m and squared lengths (n,) m^2, n = a.size // 3."""
    p = np.ascontiguousarray(np.moveaxis(a, -1, 0).reshape(3, -1))
    d = np.ascontiguousarray(np.moveaxis(b - a, -1, 0).reshape(3, -1))
    return p, d, d[0] * d[0] + d[1] * d[1] + d[2] * d[2]


def segments_to_fixed(a: np.ndarray, b: np.ndarray, qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """(..., K) m, the distances of every segment ``a -> b`` (..., 3) to each of K fixed segments
    ``qa -> qb`` (K, 3): :func:`segment_closest` of all pairs, its dot products with the fixed
    segments as matrix products and the closest points' difference by components."""
    d1, d2 = b - a, qb - qa
    aa = _dot(d1, d1)[..., None]
    e = _dot(d2, d2)
    bb = d1 @ d2.T
    c = _dot(d1, a)[..., None] - d1 @ qa.T
    f = a @ d2.T - _dot(d2, qa)
    s, t = closest_params(aa, e, bb, c, f)
    return _length_of(
        (a[..., i, None] + s * d1[..., i, None]) - (qa[:, i] + t * d2[:, i]) for i in range(3)
    )


def _length_of(components) -> np.ndarray:
    """:func:`segment_closest`'s distance from the three components of the closest points'
    difference (arrays, each used up in place): ``sqrt(x^2 + y^2 + z^2 + 1e-18)``."""
    total = None
    for di in components:
        di *= di
        total = di if total is None else np.add(total, di, out=total)
    total += 1e-18
    return np.sqrt(total, out=total)


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Dot product over the last axis (3) by components (faster than a reduction over it)."""
    return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1] + u[..., 2] * v[..., 2]


def fit_capsule(
    points: np.ndarray, axis, n_radii: int = 161, extra: float = 0.08
) -> tuple[np.ndarray, np.ndarray, float]:
    """Smallest-volume capsule along ``axis`` containing every point (how :data:`ROBOT_CAPSULES`
    were made).

    The axis line passes through the centre of the points' bounding rectangle across ``axis``; for
    each radius from the largest perpendicular distance up to ``extra`` m more, the end points are
    pushed out just far enough to contain every point, and the smallest volume is kept.

    Parameters
    ----------
    points : (N, 3) m; axis : (3,) direction.

    Returns
    -------
    a, b : (3,) m, segment end points; r : m.
    """
    P = np.asarray(points, dtype=float)
    u = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    s = P @ u
    perp = P - s[:, None] * u
    e1 = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    x, y = perp @ e1, perp @ e2
    c = (x.max() + x.min()) / 2 * e1 + (y.max() + y.min()) / 2 * e2
    rho = np.linalg.norm(perp - c, axis=1)
    best = None
    for r in np.linspace(rho.max(), rho.max() + extra, n_radii):
        h = np.sqrt(np.maximum(r * r - rho * rho, 0.0))
        t1, t0 = (s - h).max(), (s + h).min()
        if t1 < t0:
            t0 = t1 = (t0 + t1) / 2
        vol = np.pi * r * r * (t1 - t0) + 4.0 / 3.0 * np.pi * r**3
        if best is None or vol < best[0]:
            best = (vol, c + t0 * u, c + t1 * u, float(r))
    return best[1], best[2], best[3]
