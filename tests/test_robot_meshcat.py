"""meshcat viewer: loopback-only server, the UR5e drawn in headless Chromium, clean stop."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

sys.path.insert(0, str(Path(__file__).parent))
from drinklib.robot.meshcat_view import (
    MeshcatServer,
    link_meshes,
    save_static_html,  # noqa: E402
    show_trajectory,
)
from drinklib.robot.scene import Scene  # noqa: E402
from drinklib.robot.ur5e import LINK_FRAMES, UR5e  # noqa: E402

from browser_util import chromium, listening_addresses  # noqa: E402

torch.set_num_threads(1)


def _ss_listeners(port: int) -> list[str]:
    """Local addresses ``ss -ltnH`` reports listening on ``port``."""
    lines = subprocess.run(["ss", "-ltnH"], capture_output=True, text=True, check=True).stdout
    return [
        f.rsplit(":", 1)[0]
        for line in lines.splitlines()
        for f in line.split()[3:4]
        if f.rsplit(":", 1)[1] == str(port)
    ]


def _shot(page) -> np.ndarray:
    from io import BytesIO

    import matplotlib.image as mpimg

    return mpimg.imread(BytesIO(page.screenshot()), format="png")[..., :3]


def test_link_meshes_cover_every_link():
    meshes = link_meshes()
    assert set(meshes) == {"base_link_inertia", *LINK_FRAMES[:-1]}
    for name, (path, T) in meshes.items():
        assert path.suffix == ".obj" and path.is_file(), name
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
    assert meshes["shoulder_link"][0].parent.name == "collision"
    assert link_meshes("visual")["shoulder_link"][0].parent.name == "visual"


@pytest.mark.timeout(120)
def test_viewer_draws_robot_and_stops(tmp_path, chromium_path):
    robot, scene = UR5e(), Scene()
    q = np.tile(np.asarray(scene.home_q), (20, 1))
    q[:, 0] += np.linspace(0.0, 0.5, 20)
    server = MeshcatServer()
    with server:
        assert server.web_url.startswith("http://127.0.0.1:")
        assert listening_addresses(server.port) == {"127.0.0.1"}
        assert _ss_listeners(server.port) == ["127.0.0.1"]
        zmq_port = int(server.zmq_url.rsplit(":", 1)[1])
        assert _ss_listeners(zmq_port) == ["127.0.0.1"]
        vis = server.visualizer()
        with chromium() as browser:
            page = browser.new_page(viewport={"width": 480, "height": 360})
            page.goto(server.web_url)
            page.wait_for_selector("canvas", timeout=30_000)
            page.wait_for_timeout(2500)
            empty = _shot(page)
            show_trajectory(
                vis,
                robot,
                scene,
                np.linspace(0.0, 2.0, 20),
                q,
                bottle=scene.bottles[1],
                paths={"tool": (np.array([[0.3, 0.3, 0.1], [0.1, 0.5, 0.4]]), 0xFF0000)},
            )
            page.wait_for_timeout(4000)
            drawn = _shot(page)
            html = save_static_html(vis, tmp_path / "figures")
            static = browser.new_page(viewport={"width": 480, "height": 360})
            static.goto(html.as_uri())
            static.wait_for_selector("canvas", timeout=30_000)
            static.wait_for_timeout(4000)
            offline = _shot(static)
    changed = np.abs(drawn - empty).max(axis=-1) > 0.05
    assert changed.mean() > 0.01, f"only {changed.mean():.4f} of the pixels changed"
    # the robot/table are grey/brown: low-saturation pixels appear where the sky/floor were blue
    sat_drawn = (drawn.max(-1) - drawn.min(-1) < 0.12).mean()
    sat_empty = (empty.max(-1) - empty.min(-1) < 0.12).mean()
    assert sat_drawn > sat_empty + 0.005
    assert server.proc.poll() is not None
    assert listening_addresses(server.port) == set()
    assert _ss_listeners(server.port) == []
    assert html.parent.name == "figures" and html.stat().st_size > 100_000
    # the static page (no server) shows the scene too
    assert (np.abs(offline - empty).max(axis=-1) > 0.05).mean() > 0.01
