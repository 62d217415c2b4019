"""How the retargeting keeps the arm out of the user's space (:mod:`drinklib.robot.retarget`).

Three pieces, cheapest first:

1. :func:`push_out_of_body`: the tool point targets are pushed (softly,
   :func:`drinklib.robot.retarget.lift_above`
   on the distance) out of every body part but the head, inflated by the finger radius plus the
   clearance limit plus :data:`TARGET_MARGIN_M`: the human hand starts in the lap or on the desk
   in front of the user, exactly where the user's own forearms are; the robot's tool must not.
   The head is left to the mouth stand-off push. A grasp point inside an inflated part is refused
   (the fingers could not reach the bottle without touching the user), naming the part.
2. :func:`choose_branch`: of the 8 analytic IK branches (shoulder left/right, elbow up/down,
   wrist flip) the one whose whole path keeps the largest clearance to the body and the desk
   (nearest ``home_q`` among those that keep every limit and stay clear of the wrist singularity),
   each joint on the 2 pi turn that leaves the path the most room to its limits.
3. :class:`ClearanceBarrier`: a differentiable penalty in the whole-trajectory optimisation:
   ``weight * sum relu(limit + margin - d)^2`` over every capsule / body part, capsule / desk and
   self pair that came within ``margin + watch`` of its limit at the warm start (the others
   cannot reach it within one solve), with the capsule end points posed by the UR5e FK.
   The bottle is symmetric about its axis, so the solver may turn the gripper about it
   (:func:`drinklib.robot.retarget.solve_trajectory` weights the yaw of the grip weakly): that
   is the freedom the barrier uses to move the wrist and elbow away from the user.
"""

from __future__ import annotations

import numpy as np

from drinklib.errors import SafetyError
from drinklib.robot.body import Body
from drinklib.robot.clearance import (
    ClearanceLimits,
    body_distance_bounds,
    body_limits,
    distances_np,
)
from drinklib.robot.scene import Scene
from drinklib.robot.trajcost import N_LINK_FRAMES, link_wrench
from drinklib.robot.volumes import (
    FINGER_THICKNESS_M,
    CapsuleSet,
    capsules_from_links,
    capsules_from_links_np,
    segment_closest,
    segment_distance,
)

WRIST_SINGULARITY_SIN = 0.2
"""A branch whose wrist 2 comes within asin(0.2) = 11.5 deg of 0 or pi is avoided when another
keeps the clearance."""
TARGET_MARGIN_M = 0.01
"""m added to the tool targets' keep-out distance (the optimiser's slack)."""


def _closest_on_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return a + t[:, None] * ab


def push_out_of_body(
    xyz: np.ndarray,
    body: Body,
    scene: Scene,
    grasp: int,
    limits: ClearanceLimits = ClearanceLimits(),
    width: float = 0.02,
) -> np.ndarray:
    """Tool point targets (N, 3) m pushed out of the inflated body parts but the head (module
    docstring, 1); ``grasp`` is the grasp frame (its target must not move).

    Raises
    ------
    SafetyError when the grasp target lies inside an inflated part.
    """
    from drinklib.robot.retarget import lift_above

    out = np.asarray(xyz, dtype=float).copy()
    finger_r = scene.bottle_radius + FINGER_THICKNESS_M
    for k, name in enumerate(body.names):
        if name == "head":
            continue
        need = body.r[k] + finger_r + (0.0 if name == "neck" else limits.body) + TARGET_MARGIN_M
        c = _closest_on_segment(out, body.a[k], body.b[k])
        d = out - c
        r = np.linalg.norm(d, axis=1, keepdims=True)
        if r[grasp, 0] < need + width:
            raise SafetyError(
                f"the bottle grasp point {np.round(out[grasp], 4).tolist()} m is "
                f"{r[grasp, 0] - body.r[k]:.3f} m from the user's {name!r}; the gripper fingers "
                f"({finger_r:.3f} m around it) would come "
                f"within the {limits.body:.3f} m clearance; refused",
                frame=grasp,
                quantity=f"grasp point distance to the user's {name}",
                value=float(r[grasp, 0] - body.r[k]),
                limit=float(need + width - body.r[k]),
                unit="m",
            )
        r_new = lift_above(r, need, width)
        out = c + d * (r_new / np.maximum(r, 1e-12))
    return out


def _slack(
    q: np.ndarray, robot, caps: CapsuleSet, body: Body, scene: Scene, limits: ClearanceLimits
) -> np.ndarray:
    """(M,) m, each configuration's smallest clearance above its limit (body, desk but base,
    self)."""
    a, b = capsules_from_links_np(robot.fk_links_np(q), caps)
    lim = body_limits(caps.names, body.names, limits)
    # Exact distances only where a pair may hold a configuration's smallest slack.
    lo, hi = body_distance_bounds(a, b, caps, body)
    best = (hi - lim[None]).reshape(len(q), -1).min(axis=1)
    where = (lo - lim[None]) <= best[:, None, None]
    d_body, d_desk, d_self = distances_np(a, b, caps, body, scene.table_height, where)
    s_body = (d_body - lim[None]).reshape(len(q), -1).min(axis=1)
    desk_cols = [i for i, n in enumerate(caps.names) if n not in ("base", "bottle")]
    s_desk = d_desk[:, desk_cols].min(axis=1) - limits.desk
    s_self = d_self.min(axis=1) - limits.self_ if d_self.size else np.full(len(q), np.inf)
    return np.minimum(np.minimum(s_body, s_desk), s_self)


def choose_branch(
    robot,
    T_tool0: np.ndarray,
    scene: Scene,
    caps: CapsuleSet,
    body: Body,
    limits: ClearanceLimits = ClearanceLimits(),
    stride: int = 5,
) -> np.ndarray | None:
    """(6,) rad: frame 0 on the IK branch whose path (every ``stride``-th frame, each branch
    followed by its index) keeps the largest clearance; the one nearest ``home_q`` among those
    that keep every limit. None when no branch has a solution at frame 0."""
    idx = np.unique(np.r_[np.arange(0, len(T_tool0), stride), len(T_tool0) - 1])
    sol = robot.ik_all(T_tool0[idx])
    home = np.asarray(scene.home_q, dtype=float)
    ok = sol.valid[0]
    if not ok.any():
        return None
    slack = _slack(sol.q.reshape(-1, 6), robot, caps, body, scene, limits).reshape(len(idx), 8)
    slack = np.where(sol.valid, slack, -np.inf).min(axis=0)
    dist = np.linalg.norm(np.angle(np.exp(1j * (sol.q[0] - home))), axis=1)
    # Wrist singularity (wrist 2 at 0 or pi): a branch that passes it flips the wrist on the way.
    wrist = np.where(sol.valid, np.abs(np.sin(sol.q[..., 4])), np.inf).min(axis=0)
    good = ok & (slack >= 0.0) & (wrist > WRIST_SINGULARITY_SIN)
    if not good.any():
        good = ok & (slack >= 0.0)
    if good.any():
        k = int(np.argmin(np.where(good, dist, np.inf)))
    else:
        k = int(np.argmax(np.where(ok, slack, -np.inf)))
    return _roomiest_turn(sol.q[:, k], sol.valid[:, k], robot.lower, robot.upper, home)


def _roomiest_turn(
    path: np.ndarray, valid: np.ndarray, lower: np.ndarray, upper: np.ndarray, home: np.ndarray
) -> np.ndarray:
    """(6,) rad: the branch's first configuration, each joint shifted by a multiple of 2 pi so that
    the branch's whole (unwrapped) path ``path`` (M, 6) keeps the largest margin to the joint
    limits (ties: nearest ``home``); a path that runs into a limit would jump to another branch."""
    p = np.unwrap(path[valid], axis=0) if valid.sum() > 1 else path[:1]
    best = p[0].copy()
    for j in range(6):
        shifts = 2 * np.pi * np.arange(-2, 3)
        room = [
            min(float((p[:, j] + s - lower[j]).min()), float((upper[j] - p[:, j] - s).min()))
            for s in shifts
        ]
        room = np.array(room) - 1e-6 * np.abs(p[0, j] + shifts - home[j])
        best[j] = p[0, j] + shifts[int(np.argmax(room))]
    return best


class ClearanceBarrier:
    """Differentiable clearance penalty of a joint path (module docstring, 3).

    Parameters
    ----------
    caps, body : the robot capsules and the user's body (robot base frame).
    q_warm : (N, 6) rad, the warm start (selects the pairs watched).
    holding : (N,) bool, the bottle is held.
    margin : m kept above each limit; watch : m, pairs farther than margin + watch above their
        limit at the warm start are not watched; weight : penalty weight (per m^2).
    """

    def __init__(
        self,
        robot,
        caps: CapsuleSet,
        body: Body,
        scene: Scene,
        q_warm: np.ndarray,
        holding: np.ndarray,
        limits: ClearanceLimits = ClearanceLimits(),
        margin: float = 0.005,
        watch: float = 0.05,
        weight: float = 1e8,
    ):
        self.caps, self.body, self.weight = caps, body, weight
        self.table = scene.table_height
        lim = body_limits(caps.names, body.names, limits)
        a, b = capsules_from_links_np(robot.fk_links_np(q_warm), caps)
        # Exact distances only for pairs that may be within watch of their limit.
        where = body_distance_bounds(a, b, caps, body)[0] < lim[None] + margin + watch
        d_body, d_desk, d_self = distances_np(a, b, caps, body, self.table, where)
        held = np.asarray(holding, dtype=bool)
        bottle = caps.index("bottle")
        # Body pairs: (frame, capsule, part) within reach of their limit, the bottle only when held.
        near = (d_body < lim[None] + margin + watch) & np.isfinite(lim)[None]
        near[~held, bottle] = False
        self.body_idx = np.nonzero(near)
        self.body_need = (lim[None] + margin).repeat(len(q_warm), 0)[near]
        desk_lim = np.full(len(caps.names), limits.desk + margin)
        desk_lim[caps.index("base")] = -np.inf
        desk_lim[bottle] = 0.0005  # on the desk at the grasp and release (desk_limits: 0 there)
        near_d = (d_desk < desk_lim[None] + watch) & np.isfinite(desk_lim)[None]
        near_d[~held, bottle] = False
        self.desk_idx = np.nonzero(near_d)
        self.desk_need = np.broadcast_to(desk_lim, d_desk.shape)[near_d]
        self.pairs = caps.self_pairs()
        near_s = d_self < limits.self_ + margin + watch
        near_s[~held] &= ~(self.pairs == bottle).any(axis=1)[None]
        self.self_idx = np.nonzero(near_s)
        self.self_need = limits.self_ + margin

    def link_forces(self, links: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """Penalty of link poses ``links`` (N, 7, 4, 4) (NumPy, the value of :meth:`cost`) and its
        gradient as a force and a moment about the base origin on every link frame, (N, 7, 3)
        each (:mod:`drinklib.robot.trajcost`): a distance's gradient pushes its closest points
        apart."""
        a, b = capsules_from_links_np(links, self.caps)
        parts = [self._body_contacts(a, b), self._desk_contacts(a, b), self._self_contacts(a, b)]
        parts = [p for p in parts if p is not None]
        if not parts:
            z = np.zeros((len(links), N_LINK_FRAMES, 3))
            return 0.0, z, z.copy()
        total = sum(p[0] for p in parts)
        f, frame, x, g = (np.concatenate([p[k] for p in parts]) for k in range(1, 5))
        F, M = link_wrench(f, frame, x, g * self.weight, len(links))
        return self.weight * total, F, M

    def _body_contacts(self, a, b):
        """(cost, sample, link frame, point, force) of the watched capsule / body part pairs."""
        f, c, p = self.body_idx
        if not len(f):
            return None
        body, r = self.body, self.caps.r
        raw, s, _, diff = segment_closest(a[f, c], b[f, c], body.a[p], body.b[p])
        v = np.maximum(self.body_need - (raw - r[c] - body.r[p]), 0.0)
        x = a[f, c] + s[:, None] * (b[f, c] - a[f, c])
        g = (-2.0 * v / raw)[:, None] * diff
        return float((v * v).sum()), f, self.caps.frame[c], x, g

    def _desk_contacts(self, a, b):
        f, c = self.desk_idx
        if not len(f):
            return None
        az, bz = a[f, c, 2], b[f, c, 2]
        v = np.maximum(self.desk_need - (np.minimum(az, bz) - self.caps.r[c] - self.table), 0.0)
        wa = np.where(az < bz, 1.0, np.where(az > bz, 0.0, 0.5))
        x = wa[:, None] * a[f, c] + (1.0 - wa)[:, None] * b[f, c]
        g = np.zeros((len(f), 3))
        g[:, 2] = -2.0 * v
        return float((v * v).sum()), f, self.caps.frame[c], x, g

    def _self_contacts(self, a, b):
        f, k = self.self_idx
        if not len(f):
            return None
        i, j = self.pairs[k, 0], self.pairs[k, 1]
        raw, s, t, diff = segment_closest(a[f, i], b[f, i], a[f, j], b[f, j])
        v = np.maximum(self.self_need - (raw - self.caps.r[i] - self.caps.r[j]), 0.0)
        g = (-2.0 * v / raw)[:, None] * diff
        xi = a[f, i] + s[:, None] * (b[f, i] - a[f, i])
        xj = a[f, j] + t[:, None] * (b[f, j] - a[f, j])
        frames = np.concatenate([self.caps.frame[i], self.caps.frame[j]])
        return float((v * v).sum()), np.r_[f, f], frames, np.r_[xi, xj], np.r_[g, -g]

    @property
    def n_watched(self) -> int:
        return int(len(self.body_idx[0]) + len(self.desk_idx[0]) + len(self.self_idx[0]))

    def cost(self, links):
        """Penalty (scalar torch tensor) of link poses ``links`` (N, 7, 4, 4), robot base frame,
        by autograd-ready torch operations (the reference of :meth:`link_forces`)."""
        import torch

        def t(x):
            return torch.as_tensor(np.asarray(x), dtype=links.dtype)

        def ix(idx):
            return [torch.as_tensor(np.asarray(v, dtype=np.int64)) for v in idx]

        a, b = capsules_from_links(links, self.caps)
        r, br, ba, bb = t(self.caps.r), t(self.body.r), t(self.body.a), t(self.body.b)
        total = links.new_zeros(())
        f, c, p = ix(self.body_idx)
        if len(f):
            d = segment_distance(a[f, c], b[f, c], ba[p], bb[p]) - r[c] - br[p]
            total = total + (torch.relu(t(self.body_need) - d) ** 2).sum()
        f, c = ix(self.desk_idx)
        if len(f):
            d = torch.minimum(a[f, c, 2], b[f, c, 2]) - r[c] - self.table
            total = total + (torch.relu(t(self.desk_need) - d) ** 2).sum()
        f, k = ix(self.self_idx)
        if len(f):
            pairs = torch.as_tensor(self.pairs)
            i, j = pairs[k, 0], pairs[k, 1]
            d = segment_distance(a[f, i], b[f, i], a[f, j], b[f, j]) - r[i] - r[j]
            total = total + (torch.relu(self.self_need - d) ** 2).sum()
        return self.weight * total
