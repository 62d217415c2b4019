"""meshcat viewer of the UR5e drinking scene: robot OBJ meshes, table, bottles, mouth, animation.

meshcat 0.3.2's server makes its tornado web server listen on every interface;
:class:`MeshcatServer` runs it in a subprocess whose ``tornado.web.Application.listen`` is
forced onto 127.0.0.1 (zmq is already loopback-only), and stops it by terminating that process
(``Visualizer.close()`` is broken in 0.3.2). :func:`save_static_html` writes meshcat's
self-contained ``static_html()`` page of the scene and its animation.

Meshes: the airo-models URDF's visual OBJ files are several MB; by default (``detail=
"collision"``) the lighter collision OBJ of each link is drawn where the package has one (the
base has no collision mesh and keeps its visual one). Link poses come from
:meth:`UR5e.fk_links` in the robot base frame; each mesh is placed with its URDF ``<visual>``
origin.
"""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
from pathlib import Path

import numpy as np
from lxml import etree
from scipy.spatial.transform import Rotation

from drinklib.fileio import atomic_write_text
from drinklib.robot.scene import Scene
from drinklib.robot.ur5e import LINK_FRAMES, UR5e, urdf_path, urdf_text

LOOPBACK = "127.0.0.1"
ROOT = "drinklib"
"""meshcat path of the scene group (robot base frame)."""
_LAUNCHER = """
import sys
import tornado.web
_listen = tornado.web.Application.listen
def _loopback_listen(self, port, address=None, **kwargs):
    return _listen(self, port, address="127.0.0.1", **kwargs)
tornado.web.Application.listen = _loopback_listen
from meshcat.servers import zmqserver
sys.argv = ["meshcat-server"]
zmqserver.main()
"""


class MeshcatServer:
    """A meshcat server subprocess bound to 127.0.0.1. Use as a context manager.

    Attributes
    ----------
    zmq_url, web_url : str, set once started.
    proc : subprocess.Popen
    """

    def __init__(self, startup_timeout_s: float = 30.0):
        self.timeout = startup_timeout_s
        self.proc: subprocess.Popen | None = None
        self.zmq_url = self.web_url = ""

    def start(self) -> MeshcatServer:
        self.proc = subprocess.Popen(
            [sys.executable, "-u", "-c", _LAUNCHER],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
            text=True,
        )
        for _ in range(20):
            line = self.proc.stdout.readline().strip()
            if line.startswith("zmq_url="):
                self.zmq_url = line.split("=", 1)[1]
            elif line.startswith("web_url="):
                self.web_url = line.split("=", 1)[1]
                break
            elif not line and self.proc.poll() is not None:
                break
        if not (self.zmq_url and self.web_url):
            self.stop()
            raise RuntimeError("meshcat server did not start (no zmq_url / web_url printed)")
        if f"//{LOOPBACK}:" not in self.web_url:
            self.stop()
            raise RuntimeError(f"meshcat web server at {self.web_url}; expected {LOOPBACK}")
        return self

    @property
    def port(self) -> int:
        """The web server's TCP port."""
        return int(self.web_url.rsplit(":", 1)[1].split("/")[0])

    def visualizer(self):
        """A ``meshcat.Visualizer`` connected to this server.

        meshcat prints the viewer URL on connecting; it is swallowed here because callers show
        :attr:`web_url` while the server runs (a URL printed after an export has stopped the
        server is a dead link).
        """
        # Lazy: meshcat pulls in zmq and tornado; only a viewer needs it, not every CLI start.
        import meshcat

        with contextlib.redirect_stdout(io.StringIO()):
            return meshcat.Visualizer(zmq_url=self.zmq_url)

    def stop(self) -> None:
        """Terminate the server process (kill after 5 s) and close its pipe."""
        if self.proc is None:
            return
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc.stdout:
            self.proc.stdout.close()

    def __enter__(self) -> MeshcatServer:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def _origin(el) -> np.ndarray:
    T = np.eye(4)
    if el is not None:
        xyz = [float(v) for v in el.get("xyz", "0 0 0").split()]
        rpy = [float(v) for v in el.get("rpy", "0 0 0").split()]
        T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
        T[:3, 3] = xyz
    return T


def link_meshes(detail: str = "collision") -> dict[str, tuple[Path, np.ndarray]]:
    """Per link (``base_link_inertia`` and :data:`LINK_FRAMES` links): OBJ path and the (4, 4)
    mesh -> link transform from the URDF's ``<visual><origin>``."""
    if detail not in ("collision", "visual"):
        raise ValueError(f"detail {detail!r}; expected 'collision' or 'visual'")
    root = etree.fromstring(urdf_text().encode())
    folder = urdf_path().parent
    out = {}
    for link in root.findall("link"):
        visual = link.find("visual")
        if visual is None or visual.find("geometry/mesh") is None:
            continue
        rel = visual.find("geometry/mesh").get("filename")
        path = folder / rel
        if detail == "collision" and (folder / "collision" / Path(rel).name).exists():
            path = folder / "collision" / Path(rel).name
        out[link.get("name")] = (path, _origin(visual.find("origin")))
    return out


def build_scene(
    vis, scene: Scene, *, bottle: np.ndarray | None = None, detail: str = "collision"
) -> None:
    """Draw table, bottle grid (the active ``bottle`` (3,) m highlighted), mouth, the UR5e
    meshes (posed later by :func:`set_configuration` / :func:`animate`) and a gripper box."""
    # Lazy: meshcat pulls in zmq and tornado; only drawing needs it, not every CLI start.
    import meshcat.geometry as g
    import meshcat.transformations as tf

    root = vis[ROOT]
    # Everything is drawn in the robot base frame, placed at the robot's pose in the room.
    T_room = tf.translation_matrix(scene.robot_base_xyz) @ tf.rotation_matrix(
        scene.robot_base_yaw, [0, 0, 1]
    )
    root.set_transform(T_room)
    x0, x1, y0, y1 = scene.table_extent
    root["table"].set_object(g.Box([x1 - x0, y1 - y0, 0.02]), g.MeshLambertMaterial(color=0x8B6F47))
    root["table"].set_transform(
        tf.translation_matrix([(x0 + x1) / 2, (y0 + y1) / 2, scene.table_height - 0.01])
    )
    # The active bottle full size and blue; the other grid positions as slim, faint markers
    # (full-size grey bottles on a grid tighter than the view's depth overlap into one blob). A
    # bottle off the grid (the app's sliders) gets its own cylinder.
    on_grid = [
        bottle is not None and np.allclose(b[:2], np.asarray(bottle)[:2]) for b in scene.bottles
    ]
    places = [
        (f"bottles/{i}", b, active) for i, (b, active) in enumerate(zip(scene.bottles, on_grid))
    ]
    if bottle is not None and not any(on_grid):
        places.append(("bottles/active", np.asarray(bottle, dtype=float), True))
    for key, b, active in places:
        cyl = g.Cylinder(
            scene.bottle_height if active else scene.bottle_height / 2,
            scene.bottle_radius if active else scene.bottle_radius / 3,
        )
        root[key].set_object(
            cyl,
            g.MeshLambertMaterial(
                color=0x2E86DE if active else 0x7F8C8D,
                opacity=1.0 if active else 0.35,
                transparent=not active,
            ),
        )
        # meshcat cylinders run along their y axis; stand them up on the desk.
        height = scene.bottle_height if active else scene.bottle_height / 2
        T = tf.translation_matrix([b[0], b[1], scene.table_height + height / 2])
        root[key].set_transform(T @ tf.rotation_matrix(np.pi / 2, [1, 0, 0]))
    root["mouth"].set_object(g.Sphere(0.02), g.MeshLambertMaterial(color=0xE74C3C))
    root["mouth"].set_transform(tf.translation_matrix(scene.mouth_xyz))
    # Look at the workspace (between robot, bottles and mouth) from in front of the user and
    # to the right; the camera offset lives in meshcat's y-up "rotated" frame: (x, z, -y).
    centre = T_room @ np.r_[np.vstack([scene.bottles, scene.mouth_xyz]).mean(axis=0), 1.0]
    vis["/Cameras/default"].set_transform(tf.translation_matrix(centre[:3]))
    vis["/Cameras/default/rotated/<object>"].set_property("position", [1.1, 0.6, 0.9])
    meshes = link_meshes(detail)
    for name, (path, T_mesh) in meshes.items():
        root[f"ur5e/{name}/mesh"].set_object(
            g.ObjMeshGeometry.from_file(str(path)), g.MeshLambertMaterial(color=0xAAB7C4)
        )
        root[f"ur5e/{name}/mesh"].set_transform(T_mesh)
    if scene.user_body:
        _draw_body(root["user"], scene)
    # The gripper is not in the URDF: a box from tool0 to the tool point stands in for it.
    root["ur5e/tool0/gripper"].set_object(
        g.Box([0.06, 0.03, scene.tcp_offset]), g.MeshLambertMaterial(color=0x34495E)
    )
    root["ur5e/tool0/gripper"].set_transform(tf.translation_matrix([0, 0, scene.tcp_offset / 2]))


def _draw_body(node, scene: Scene) -> None:
    """The user's body capsules (:func:`drinklib.robot.body.user_body`): a sphere at each end and
    a cylinder between (meshcat has no capsule)."""
    import meshcat.geometry as g
    import meshcat.transformations as tf

    from drinklib.robot.body import user_body

    body = user_body(scene)
    skin = g.MeshLambertMaterial(color=0xE59866, opacity=0.6, transparent=True)
    for name, a, b, r in zip(body.names, body.a, body.b, body.r):
        for end, p in (("a", a), ("b", b)):
            node[f"{name}/{end}"].set_object(g.Sphere(float(r)), skin)
            node[f"{name}/{end}"].set_transform(tf.translation_matrix(p))
        length = float(np.linalg.norm(b - a))
        if length < 1e-9:
            continue
        # meshcat cylinders run along their y axis: turn y onto a -> b.
        u = (b - a) / length
        axis = np.cross([0.0, 1.0, 0.0], u)
        angle = float(np.arccos(np.clip(u[1], -1.0, 1.0)))
        R = (
            tf.rotation_matrix(angle, axis)
            if np.linalg.norm(axis) > 1e-9
            else tf.rotation_matrix(0.0 if u[1] > 0 else np.pi, [1, 0, 0])
        )
        node[f"{name}/body"].set_object(g.Cylinder(length, float(r)), skin)
        node[f"{name}/body"].set_transform(tf.translation_matrix((a + b) / 2) @ R)


def _link_poses(robot: UR5e, q: np.ndarray) -> np.ndarray:
    return robot.fk_links_np(np.atleast_2d(q))


def set_configuration(vis, robot: UR5e, q: np.ndarray) -> None:
    """Pose the drawn robot at ``q`` (6,) rad."""
    poses = _link_poses(robot, q)[0]
    for k, name in enumerate(LINK_FRAMES):
        vis[f"{ROOT}/ur5e/{name}"].set_transform(poses[k])


def draw_path(vis, name: str, xyz: np.ndarray, color: int) -> None:
    """A path (N, 3) m (robot base frame) under ``drinklib/paths/<name>``: a polyline plus 8 mm
    points on it (browsers draw WebGL lines 1 pixel wide whatever ``linewidth`` says, a hairline
    in a figure)."""
    # Lazy: meshcat pulls in zmq and tornado; only drawing needs it, not every CLI start.
    import meshcat.geometry as g

    points = g.PointsGeometry(np.asarray(xyz, dtype=np.float32).T)
    vis[f"{ROOT}/paths/{name}/line"].set_object(
        g.Line(points, g.LineBasicMaterial(color=color, linewidth=3))
    )
    vis[f"{ROOT}/paths/{name}/points"].set_object(
        g.Points(points, g.PointsMaterial(color=color, size=0.008))
    )


def animate(vis, robot: UR5e, t: np.ndarray, q: np.ndarray, fps: float = 25.0) -> None:
    """Set a meshcat animation of the joint trajectory ``q`` (N, 6) rad at times ``t`` (N,) s."""
    # Lazy: meshcat pulls in zmq and tornado; only drawing needs it, not every CLI start.
    import meshcat.animation

    t = np.asarray(t, dtype=float)
    times = np.arange(0.0, t[-1] + 1e-9, 1.0 / fps)
    q_s = np.column_stack([np.interp(times, t, q[:, j]) for j in range(q.shape[1])])
    poses = _link_poses(robot, q_s)
    anim = meshcat.animation.Animation(default_framerate=fps)
    for i in range(len(times)):
        with anim.at_frame(vis, i) as frame:
            for k, name in enumerate(LINK_FRAMES):
                frame[f"{ROOT}/ur5e/{name}"].set_transform(poses[i, k])
    vis.set_animation(anim, play=True, repetitions=0)


def show_trajectory(
    vis,
    robot: UR5e,
    scene: Scene,
    t: np.ndarray,
    q: np.ndarray,
    *,
    bottle: np.ndarray | None = None,
    paths: dict | None = None,
    detail: str = "collision",
) -> None:
    """Scene + robot at ``q[0]`` + optional tool paths ({name: ((N, 3), colour)}) + animation."""
    build_scene(vis, scene, bottle=bottle, detail=detail)
    set_configuration(vis, robot, q[0])
    for name, (xyz, color) in (paths or {}).items():
        draw_path(vis, name, xyz, color)
    animate(vis, robot, t, q)


def save_static_html(vis, figures_dir, name: str = "ur5e_drinking.html") -> Path:
    """Write the viewer's self-contained ``static_html()`` page into ``figures_dir``."""
    path = Path(figures_dir) / name
    atomic_write_text(path, vis.static_html())
    return path
