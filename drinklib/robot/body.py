"""The seated user's body as capsules and spheres, in the robot base frame.

Parts: head, neck, torso, shoulders (one capsule between the two acromia, as thick as the
deltoids), both upper arms (acromion -> elbow) and both forearms resting on the desk
(elbow -> the middle of the hand, hands together in front of the belly). Sizes are a large adult
(:data:`BODY_FIGURES`), scaled by ``Scene.body_size`` about the mouth; placement is from the
scene's mouth and ``user_forward`` (and, if given, ``Scene.user_shoulder``, the middle of the
shoulder line).

Figures (millimetres) and where they come from
---------------------------------------------
ANSUR II, men, 95th percentile (Gordon et al. 2014, *2012 Anthropometric Survey of U.S. Army
Personnel: Methods and Summary Statistics*, NATICK/TR-15/007; percentiles of the public male
file, n = 4082): biacromial breadth 447, bideltoid breadth 567, chest breadth 320, chest depth
298, stature 1870. ANSUR II men, **mean** (same survey): head breadth 154, head length 199, neck
circumference 395; for these three the 95th percentile was not read, so each radius gets
:data:`UNREAD_MARGIN_M` on top. Forearm radius and the posture lengths (mouth to acromion
height, chest front behind the mouth, elbow placement, elbow to mid-hand) are drinklib's own
estimates for an upright seated adult, listed in :data:`POSTURE`; docs/body_and_clearance.md
has the table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drinklib.robot.scene import Scene

BODY_FIGURES = {
    # name: (mm, source)
    "biacromial_breadth": (447.0, "ANSUR II men P95"),
    "bideltoid_breadth": (567.0, "ANSUR II men P95"),
    "chest_breadth": (320.0, "ANSUR II men P95"),
    "chest_depth": (298.0, "ANSUR II men P95"),
    "head_breadth": (154.0, "ANSUR II men mean (+ UNREAD_MARGIN_M on the radius)"),
    "head_length": (199.0, "ANSUR II men mean (+ UNREAD_MARGIN_M on the radius)"),
    "neck_circumference": (395.0, "ANSUR II men mean (+ UNREAD_MARGIN_M on the radius)"),
    "forearm_diameter": (100.0, "estimate (flexed forearm girth ~ 315 mm / pi)"),
}
"""Body dimensions (mm) and their source (module docstring)."""
UNREAD_MARGIN_M = 0.01
"""m added to the radius of the parts whose 95th percentile was not read (head, neck)."""
POSTURE = {
    "acromion_below_mouth": 0.14,  # m, upright sitting: mouth about 14 cm above the acromia
    "chest_front_behind_mouth": 0.07,  # m, horizontally: the face is ahead of the chest
    "mouth_below_head_centre": 0.05,  # m, the head's widest section is at about eye level
    "neck_top_behind_head_centre": 0.06,  # m, the throat is well behind the chin
    "neck_top_below_head_centre": 0.12,  # m, the neck starts under the jaw
    "elbow_ahead_of_torso_axis": 0.05,  # m, elbows beside the torso, a little forward
    "elbow_outside_acromion": 0.03,  # m, laterally
    "elbow_to_mid_hand": 0.34,  # m, forearm plus half the hand
    "forearm_inward_deg": 50.0,  # forearms point forward and 50 deg inward
}
"""Posture of the seated user (m, deg): drinklib's estimates, not table values."""
PART_NAMES = (
    "head",
    "neck",
    "torso",
    "shoulders",
    "right_upper_arm",
    "left_upper_arm",
    "right_forearm",
    "left_forearm",
)


@dataclass(frozen=True)
class Body:
    """The user's body parts as capsules (a sphere is a capsule with ``a == b``).

    Attributes
    ----------
    names : (K,) part names (:data:`PART_NAMES`).
    a, b : (K, 3) m, segment end points, robot base frame.
    r : (K,) m, radii.
    """

    names: tuple[str, ...]
    a: np.ndarray
    b: np.ndarray
    r: np.ndarray


def _radius(name: str, kind: str = "breadth") -> float:
    mm = BODY_FIGURES[name][0]
    r = mm / (2 * np.pi) if kind == "circumference" else mm / 2
    return r / 1000.0 + (UNREAD_MARGIN_M if "mean" in BODY_FIGURES[name][1] else 0.0)


def _frame(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    f = np.asarray(scene.user_forward, dtype=float).copy()
    f[2] = 0.0
    f /= np.linalg.norm(f)
    up = np.array([0.0, 0.0, 1.0])
    return f, np.cross(up, f), up


def user_body(scene: Scene) -> Body:
    """The user's body of ``scene`` (module docstring), robot base frame.

    Returns
    -------
    :class:`Body` with the parts of :data:`PART_NAMES`, (8, 3) end points (m) and (8,) radii (m).
    """
    k = float(scene.body_size)
    f, left, up = _frame(scene)
    m = scene.mouth_xyz
    P = {key: v * k for key, v in POSTURE.items() if key != "forearm_inward_deg"}
    r_head = _radius("head_breadth") * k
    half_len = max(_radius("head_length") * k - r_head, 0.0)
    drop = P["mouth_below_head_centre"]
    head_front = m + drop * up - np.sqrt(max(r_head**2 - drop**2, 0.0)) * f
    head_back = head_front - 2 * half_len * f
    r_torso = max(_radius("chest_breadth"), _radius("chest_depth")) * k
    if scene.user_shoulder is not None:
        mid = np.asarray(scene.user_shoulder, dtype=float)
    else:
        mid = m - P["acromion_below_mouth"] * up - (P["chest_front_behind_mouth"] + r_torso) * f
    half_acromion = _radius("biacromial_breadth") * k
    r_deltoid = (
        (BODY_FIGURES["bideltoid_breadth"][0] - BODY_FIGURES["biacromial_breadth"][0]) / 2000 * k
    )
    right, left_sh = mid - half_acromion * left, mid + half_acromion * left
    desk = scene.table_height
    torso_bottom = mid.copy()
    torso_bottom[2] = desk + r_torso
    torso_top = mid - r_torso * up
    if torso_top[2] < torso_bottom[2]:
        torso_top = torso_bottom
    r_forearm = BODY_FIGURES["forearm_diameter"][0] / 2000 * k
    names, a, b, r = (
        ["head", "neck", "torso", "shoulders"],
        [
            head_front,
            (head_front + head_back) / 2
            - P["neck_top_behind_head_centre"] * f
            - P["neck_top_below_head_centre"] * up,
            torso_bottom,
            right,
        ],
        [head_back, mid, torso_top, left_sh],
        [r_head, _radius("neck_circumference", "circumference") * k, r_torso, r_deltoid],
    )
    inward = np.deg2rad(POSTURE["forearm_inward_deg"])
    for side, shoulder, sign in (("right", right, -1.0), ("left", left_sh, 1.0)):
        elbow = (
            shoulder
            + sign * P["elbow_outside_acromion"] * left
            + P["elbow_ahead_of_torso_axis"] * f
        )
        elbow[2] = desk + r_forearm
        hand = elbow + P["elbow_to_mid_hand"] * (np.cos(inward) * f - sign * np.sin(inward) * left)
        names += [f"{side}_upper_arm", f"{side}_forearm"]
        a += [shoulder, elbow]
        b += [elbow, hand]
        r += [r_deltoid, r_forearm]
    order = [names.index(n) for n in PART_NAMES]
    return Body(names=PART_NAMES, a=np.array(a)[order], b=np.array(b)[order], r=np.array(r)[order])
