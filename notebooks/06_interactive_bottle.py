# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 06 Interactive bottle: move the bottle, watch the generated drinking motion
#
# Drag the bottle on the desk (the paper's 2-by-3 grid is marked; any other position is an
# *unseen* bottle position), move the user's mouth, pick a participant style. The app
# synthesises the reach-to-grasp for that bottle (the reach heuristic of
# `drinklib.app.bottle_app`: SYNTHETIC), lets the trained autoregressive STS-GCN generate the
# 120-frame drink, retargets it onto the UR5e and runs the safety check. The robot side follows
# a short moment after the last change (retargeting takes a few hundred ms).
#
# `RUN_DIR` is a run written by `drinklib train` (`make demo` writes `outputs/demo/run`).
# Without one, `SMOKE = True` trains a tiny run on a small SYNTHETIC protocol first (seconds,
# a poor model: for checking the notebook, not for looking at motions); otherwise the app
# still runs, showing the synthetic reference drink and saying **NO MODEL** everywhere.

# %% tags=["parameters"]
SMOKE = False
OUTPUT_DIR = "../outputs/notebooks/06_interactive_bottle"
RUN_DIR = "../outputs/demo/run"
BOTTLE_XY = (0.0, 0.0)
STYLE = 0
SHOW_MESHCAT = False

# %%
from pathlib import Path

import torch

from drinklib.app.figures import default_run
from drinklib.app.bottle_app import BottleApp, BottleView

# Two CPU cores are shared with the rest of the machine: one thread keeps the UI responsive.
torch.set_num_threads(1)
run = RUN_DIR if (Path(RUN_DIR) / "config.json").is_file() else None
if run is None and SMOKE:
    run, _ = default_run(Path(OUTPUT_DIR) / "default_run", smoke=True)
app = BottleApp(run)
view = BottleView(app, BOTTLE_XY, STYLE, export_dir=Path(OUTPUT_DIR) / "export")
print(f"generator: {app.generator_label}")
view.widget

# %% [markdown]
# The same state without the widgets (what the readouts show):

# %%
for label, value in view.state.readouts().items():
    print(f"{label:>28}: {value}")

# %% [markdown]
# ## The UR5e with its meshes (meshcat)
#
# Set `SHOW_MESHCAT = True` to open the shown trajectory in a meshcat viewer (a server bound to
# 127.0.0.1, started by `drinklib.robot.meshcat_view.MeshcatServer`). It keeps running while
# this notebook is open: stop it with `meshcat_server.stop()`.

# %%
if SHOW_MESHCAT:
    from IPython.display import IFrame, display

    from drinklib.robot.meshcat_view import MeshcatServer, show_trajectory

    meshcat_server = MeshcatServer().start()
    robot_state = app.with_robot(view.state).robot
    show_trajectory(meshcat_server.visualizer(), app.robot, app.scene,
                    robot_state.retarget.trajectory.t, robot_state.retarget.trajectory.q,
                    bottle=robot_state.bottle_xyz)
    display(IFrame(meshcat_server.web_url, width=900, height=600))
else:
    print("meshcat view off (SHOW_MESHCAT = False)")
