"""MJCF collision geometry of drinklib's volumes and MuJoCo's distances between them, for the
physics check (:mod:`drinklib.robot.physics`, which re-exports these names).
"""

from __future__ import annotations

import numpy as np

from drinklib.robot.ur5e import DH_A, DH_ALPHA, DH_D, N_JOINTS

DIST_MAX_M = 5.0
"""m, ``mj_geomDistance``'s search bound (beyond it a distance reads as this value)."""


def _vec(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.ravel(v))


def dh_from_link_frames(robot=None) -> np.ndarray:
    """Constant pose of each URDF link frame in the DH frame of the same link.

    :data:`drinklib.robot.ur5e.LINK_FRAMES` ``i`` (``shoulder_link`` .. ``wrist_3_link``,
    ``tool0``) moves with DH frame ``min(i + 1, 6)``; the offset is read at q = 0 from drinklib's
    URDF FK and UR's DH chain.

    Returns
    -------
    (7, 4, 4) homogeneous transforms, metres.
    """
    from drinklib.robot.ur5e import UR5e, _dh_matrix

    robot = robot or UR5e()
    links = robot.fk_links_np(np.zeros((1, N_JOINTS)))[0]
    T, dh = np.eye(4), []
    for i in range(N_JOINTS):
        T = T @ _dh_matrix(np.zeros(1), DH_D[i], DH_A[i], DH_ALPHA[i])[0]
        dh.append(T)
    return np.stack([np.linalg.inv(dh[min(i, N_JOINTS - 1)]) @ links[i] for i in range(len(links))])


def _capsule_geom(name: str, a, b, r: float) -> str:
    common = f'name="{name}" contype="0" conaffinity="0" group="3"'
    if np.linalg.norm(np.subtract(a, b)) < 1e-9:
        return f'<geom {common} type="sphere" pos="{_vec(a)}" size="{r:.9g}"/>'
    return f'<geom {common} type="capsule" fromto="{_vec(a)} {_vec(b)}" size="{r:.9g}"/>'


def collision_geoms(scene, robot=None) -> tuple[dict[int, str], str]:
    """MJCF geoms of drinklib's volumes: robot capsules per DH body, and the world's.

    Robot capsules (:func:`drinklib.robot.volumes.robot_capsule_set`, the bottle held) are named
    ``robot:<capsule>``, moved from their URDF link frame into the DH body frame; the base
    capsule is fixed in the world. The user's body parts (:func:`drinklib.robot.body.user_body`)
    are ``body:<part>``; the desk top is the plane ``desk`` at ``scene.table_height``.

    Returns
    -------
    link_geoms : DH body index 1..6 -> MJCF text; world_geoms : MJCF text.
    """
    from drinklib.robot.body import user_body
    from drinklib.robot.volumes import robot_capsule_set

    caps = robot_capsule_set(scene, holding=True)
    offsets = dh_from_link_frames(robot)
    link_geoms: dict[int, str] = {}
    world = [
        f'<geom name="desk" type="plane" pos="0 0 {scene.table_height:.9g}" size="0 0 1" '
        f'contype="0" conaffinity="0" group="3"/>'
    ]
    for name, f, a, b, r in zip(caps.names, caps.frame, caps.a, caps.b, caps.r):
        if f < 0:
            world.append(_capsule_geom(f"robot:{name}", a, b, r))
            continue
        C = offsets[f]
        a_dh, b_dh = C[:3, :3] @ a + C[:3, 3], C[:3, :3] @ b + C[:3, 3]
        body = min(int(f) + 1, N_JOINTS)
        link_geoms[body] = link_geoms.get(body, "") + _capsule_geom(f"robot:{name}", a_dh, b_dh, r)
    person = user_body(scene)
    world += [
        _capsule_geom(f"body:{n}", a, b, r)
        for n, a, b, r in zip(person.names, person.a, person.b, person.r)
    ]
    return link_geoms, "".join(world)


def mujoco_distances(model, q: np.ndarray, pairs) -> np.ndarray:
    """``mj_geomDistance`` (m, negative = overlap) of geom pairs at each configuration.

    Parameters
    ----------
    model : from :func:`arm_xml` with :func:`collision_geoms`.
    q : (M, 6) rad.
    pairs : (P,) of (geom name, geom name), e.g. ``("robot:wrist_2", "body:shoulders")``.

    Returns
    -------
    (M, P) m.
    """
    import mujoco

    data = mujoco.MjData(model)
    ids = [(model.geom(a).id, model.geom(b).id) for a, b in pairs]
    out = np.zeros((len(np.atleast_2d(q)), len(ids)))
    for k, qk in enumerate(np.atleast_2d(q)):
        data.qpos[:] = qk
        mujoco.mj_kinematics(model, data)
        out[k] = [mujoco.mj_geomDistance(model, data, i, j, DIST_MAX_M, None) for i, j in ids]
    return out
