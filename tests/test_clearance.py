"""Robot volumes, the user's body model and the clearance checks (issue 21)."""

from __future__ import annotations

import dataclasses
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import torch
from drinklib.errors import DataError, SafetyError
from drinklib.robot.body import PART_NAMES, user_body
from drinklib.robot.clearance import ClearanceLimits, body_limits, check_clearance, clearance
from drinklib.robot.scene import Scene
from drinklib.robot.ur5e import UR5e, urdf_path, urdf_text
from drinklib.robot.volumes import (
    ROBOT_CAPSULES,
    robot_capsule_set,
    robot_capsules_world,
    segment_distance,
)
from scipy.spatial.transform import Rotation


@pytest.fixture(scope="module")
def robot():
    return UR5e()


def _mesh_points(link: str) -> np.ndarray:
    """Vertices of ``link``'s collision mesh in the link frame (m)."""
    root = ET.fromstring(urdf_text())
    for el in root.findall("link"):
        if el.get("name") != link:
            continue
        for col in el.findall("collision"):
            mesh = col.find("geometry/mesh")
            if mesh is None:
                continue
            o = col.find("origin")
            R = Rotation.from_euler("xyz", [float(v) for v in o.get("rpy").split()]).as_matrix()
            lines = (urdf_path().parent / mesh.get("filename")).read_text().splitlines()
            V = np.array(
                [[float(x) for x in ln.split()[1:4]] for ln in lines if ln.startswith("v ")]
            )
            return V @ R.T + np.array([float(v) for v in o.get("xyz").split()])
    raise KeyError(link)


@pytest.mark.parametrize(
    "link",
    [
        "shoulder_link",
        "upper_arm_link",
        "forearm_link",
        "wrist_1_link",
        "wrist_2_link",
        "wrist_3_link",
    ],
)
def test_link_capsules_contain_the_collision_mesh(link):
    V = torch.as_tensor(_mesh_points(link))
    rows = [r for r in ROBOT_CAPSULES if r[1] == link]
    assert rows
    inside = (
        torch.stack(
            [
                segment_distance(
                    V, V, torch.tensor(a, dtype=V.dtype), torch.tensor(b, dtype=V.dtype)
                )
                - r
                for _, _, a, b, r in rows
            ]
        )
        .min(dim=0)
        .values
    )
    assert float(inside.max()) < 1e-3  # every vertex within 1 mm of the capsules' union


@pytest.mark.parametrize(
    "p0,p1,q0,q1,want",
    [
        ((0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), 1.0),  # parallel
        ((0, 0, 0), (1, 0, 0), (0.5, -1, 1), (0.5, 1, 1), 1.0),  # crossing above
        ((0, 0, 0), (1, 0, 0), (2, 0, 0), (3, 0, 0), 1.0),  # collinear, apart
        ((0, 0, 0), (0, 0, 0), (0, 2, 0), (0, 2, 0), 2.0),  # two points
    ],
)
def test_segment_distance_table(p0, p1, q0, q1, want):
    t = [torch.tensor(v, dtype=torch.float64) for v in (p0, p1, q0, q1)]
    assert float(segment_distance(*t)) == pytest.approx(want, abs=1e-9)


def test_bottle_capsule_follows_the_tool(robot):
    scene = Scene()
    q = np.array([scene.home_q])
    a, b, r = robot_capsules_world(q, scene, robot)
    k = robot_capsule_set(scene).index("bottle")
    T = robot.fk_np(q)[0]
    tool = T[:3, 3] + scene.tcp_offset * T[:3, 2]
    axis = (b[0, k] - a[0, k]) / np.linalg.norm(b[0, k] - a[0, k])
    assert np.allclose(axis, -T[:3, 1])  # bottle up = tool -y
    assert np.linalg.norm(b[0, k] - a[0, k]) + 2 * r[k] == pytest.approx(scene.bottle_height)
    assert (
        np.linalg.norm(np.cross(tool - a[0, k], axis)) < 1e-9
    )  # the axis passes through the tool point


def test_body_parts_placed_from_mouth_and_forward():
    scene = Scene()
    body = user_body(scene)
    assert body.names == PART_NAMES
    head = body.names.index("head")
    # The mouth lies on the head's surface, the head behind it.
    d = segment_distance(
        *[
            torch.as_tensor(v)
            for v in (scene.mouth_xyz, scene.mouth_xyz, body.a[head], body.b[head])
        ]
    )
    assert float(d) == pytest.approx(body.r[head], abs=1e-9)
    assert body.a[head][0] < scene.mouth_xyz[0]
    turned = dataclasses.replace(scene, user_forward=(0.0, -1.0, 0.0))
    b2 = user_body(turned)
    assert b2.a[head][1] > scene.mouth_xyz[1]  # facing -y: the head lies at +y of the mouth
    big = user_body(dataclasses.replace(scene, body_size=1.2))
    assert np.allclose(big.r, 1.2 * body.r)


@pytest.mark.parametrize(
    "key,value,words",
    [
        ("body_size", 3.0, "body_size"),
        ("body_size", True, "body_size"),
        ("user_shoulder", [0.0, 0.5], "user_shoulder"),
        ("user_body", "yes", "user_body"),
    ],
)
def test_scene_body_fields_validated(tmp_path, key, value, words):
    path = tmp_path / "scene.json"
    path.write_text(json.dumps({key: value}))
    with pytest.raises(DataError) as err:
        Scene.from_json(path)
    assert words in str(err.value) and "scene.json" in str(err.value)


def test_mouth_tools_exempt_from_head_only():
    scene = Scene()
    caps, body = robot_capsule_set(scene), user_body(scene)
    lim = body_limits(caps.names, body.names)
    head, neck = body.names.index("head"), body.names.index("neck")
    for name in ("fingers", "bottle"):
        assert lim[caps.index(name), head] == -np.inf and lim[caps.index(name), neck] == 0.0
    assert lim[caps.index("wrist_2"), head] == ClearanceLimits().body


def test_clearance_refusal_names_link_and_part(robot):
    """The user sits where the arm is: the check names the sample, the link and the body part."""
    scene = Scene()
    q = np.array([scene.home_q] * 3)
    c = clearance(q, scene, robot)
    links = robot.fk_links_np(q[:1])
    wrist = links[0, 4, :3, 3]
    # Put the shoulder line on the wrist-2 link.
    crowded = dataclasses.replace(scene, user_shoulder=tuple(wrist + np.array([0.0, -0.2, 0.0])))
    c = clearance(q, crowded, robot)
    tool_z = np.full(3, 0.3)
    with pytest.raises(SafetyError) as err:
        check_clearance(c, np.array([0.0, 0.1, 0.2]), tool_z, crowded, where="streamed sample")
    msg = str(err.value)
    assert "streamed sample 0" in msg and "the user's" in msg and "m from" in msg
    assert err.value.value < err.value.limit


@pytest.fixture(scope="module")
def toy():
    from drinklib.prep.dataset import toy_dataset

    return toy_dataset(np.random.default_rng(3), 1, 2).joints.astype(float)


def test_without_body_model_every_frame_on_target(robot, toy):
    from drinklib.robot.retarget import retarget

    res = retarget(toy[0], Scene(user_body=False), robot=robot)
    assert res.pos_error_m.max() < 1e-3 and np.rad2deg(res.rot_error_rad).max() < 0.5


def test_retarget_keeps_clearance_on_the_streamed_path(robot, toy):
    from drinklib.robot.retarget import retarget
    from drinklib.robot.safety import check_trajectory

    scene = Scene()
    res = retarget(toy[0], scene, robot=robot)
    assert res.trajectory.grasp_frame == res.grasp
    rep = check_trajectory(res.trajectory, scene, robot=robot)
    assert rep.body_clearance >= ClearanceLimits().body
    assert rep.gripper_head_clearance >= ClearanceLimits().gripper_head
    assert rep.desk_clearance >= -1e-3 and rep.self_clearance >= 0.0


def _verdict(c, t, tool_z, scene, limits):
    try:
        return check_clearance(c, t, tool_z, scene, limits, where="streamed sample")
    except SafetyError as exc:
        return str(exc)


@pytest.mark.parametrize("stride", [16, 3])
def test_sparse_clearance_gives_the_same_verdicts_margins_and_row_minima(robot, toy, stride):
    """check_clearance_of (exact only where a distance can matter) against the exact clearance
    of a streamed path: the same refusal message or margins, under limits raised until refusals
    fall elsewhere, and the same per-capsule minima (the law's: head left out for the tools)."""
    from drinklib.robot.clearance import check_clearance_of
    from drinklib.robot.retarget import retarget
    from drinklib.robot.separation import MOUTH_TOOLS
    from drinklib.robot.timing import servo_path

    scene = Scene()
    path = servo_path(retarget(toy[0], scene, robot=robot).trajectory)
    held = np.arange(len(path.t)) >= len(path.t) // 3
    tool = robot.fk_np(path.q)
    tool_z = tool[:, 2, 3] + scene.tcp_offset * tool[:, 2, 2]
    full = clearance(path.q, scene, robot, holding=held)
    head = np.array(full.body_names) == "head"
    no_head = np.isin(full.robot_names, MOUTH_TOOLS)[:, None] & head[None]
    refusals = 0
    for limits in (
        ClearanceLimits(),
        ClearanceLimits(body=0.12),
        ClearanceLimits(body=0.3, gripper_head=0.2),
        ClearanceLimits(self_=0.06),
        ClearanceLimits(desk=0.3, lift_zone=0.0),
    ):
        sparse = check_clearance_of(path.q, scene, robot, held, MOUTH_TOOLS, limits, stride)
        want, got = (_verdict(c, path.t, tool_z, scene, limits) for c in (full, sparse))
        if isinstance(want, str):
            refusals += 1
            assert got == want
        else:
            assert got == pytest.approx(want, abs=1e-12, rel=0)
        rows = [np.where(no_head[None], np.inf, c.body).min(axis=2) for c in (full, sparse)]
        assert np.array_equal(np.isinf(rows[0]), np.isinf(rows[1]))
        fin = np.isfinite(rows[0])
        assert np.abs(rows[0][fin] - rows[1][fin]).max() < 1e-12
        known = np.isfinite(sparse.body)
        assert np.abs(sparse.body[known] - full.body[known]).max() < 1e-12
        assert stride < 16 or np.isinf(sparse.body).mean() > 0.5  # most never computed
    assert refusals >= 3


def test_user_in_the_way_gets_a_detour_or_a_refusal(robot, toy):
    """The user's shoulder moved onto the path the arm takes without a body model: the motion
    must change (a detour that keeps every limit) or be refused naming a body part."""
    from drinklib.robot.retarget import retarget
    from drinklib.robot.safety import check_trajectory

    free = retarget(toy[0], Scene(user_body=False), robot=robot)
    links = robot.fk_links_np(free.trajectory.q)
    wrist = links[free.mouth - 20, 4, :3, 3]  # wrist 2 on the way to the mouth
    scene = Scene(user_shoulder=tuple(wrist - np.array([0.0, 0.0, 0.04])))
    before = clearance(free.trajectory.q, scene, robot).per_link_body()
    assert before[:, :9].min() < ClearanceLimits().body  # the old path breaks the limit
    try:
        res = retarget(toy[0], scene, robot=robot)
        rep = check_trajectory(res.trajectory, scene, robot=robot)
    except SafetyError as exc:
        assert "user's" in str(exc) or "out of reach" in str(exc)
        return
    assert rep.body_clearance >= ClearanceLimits().body
    assert np.abs(res.trajectory.q - free.trajectory.q).max() > 0.05  # a different motion


def test_capsule_mesh_lies_on_the_capsule_surface():
    from drinklib.viz.capsules import capsule_mesh

    a, b, r = np.array([0.1, 0.2, 0.3]), np.array([0.4, 0.0, 0.5]), 0.05
    v, f = capsule_mesh(a, b, r)
    d = segment_distance(
        torch.as_tensor(v), torch.as_tensor(v), torch.as_tensor(a), torch.as_tensor(b)
    )
    assert np.allclose(d.numpy(), r, atol=1e-9)
    assert f.min() == 0 and f.max() == len(v) - 1
