# ---
# jupyter:
#   jupytext:
#     cell_metadata_filter: tags,-all
#     formats: ipynb,py:percent
#     notebook_metadata_filter: kernelspec,jupytext,-jupytext.text_representation.jupytext_version
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 06 Interactive bottle: move the bottle, watch the generated drinking motion
#
# Drag the bottle on the desk (the paper's 2-by-3 grid is marked; any other position is an
# *unseen* bottle position), move the user's mouth, pick a participant. No human reach is
# observed here, as at deployment: **what the model is given** is four things in the body frame
# -- the hand at rest, the hand at the grasp (the bottle), the hand at the mouth, and the
# upper-arm, forearm and hand lengths. The landmark generator of a
# `drinklib train --condition landmarks` run turns them into the whole motion (reach 30 + drink
# 120 frames) and the reach and drink durations; the participant choice sets the rest position,
# the segment lengths and where the grid centre and the mouth are for that person (the run's
# training participants, or the population median). The generator is a learned correction of the
# mean motion warped onto these landmarks, plus a share (the run's texture weight, 0.45 by
# default) of what it misses of the training motion with the nearest landmarks: the average
# alone is smoother and smaller than any person's drink. That share comes from one
# demonstration, so the motion can change shape where the nearest demonstration changes as the
# bottle moves. The motion is retargeted onto the UR5e and
# safety-checked; the robot side follows a short moment after the last change (retargeting takes
# longer than the human side). `drinklib retarget --run RUN --bottle X Y --mouth X Y Z` gives
# the same motion for the same inputs (its `--bottle` in the robot base frame, see below).
#
# The export button writes the checked robot files into `OUTPUT_DIR/export`, one set per input:
# `drink_x<bottle x>_y<bottle y>_mouth<x>_<y>_<z>_<participant>_joints.csv` and so on (the status
# line under the readouts says where); a refused motion writes nothing and says why, until the
# next change. The streamed motion starts and ends at rest (first and last 8 ms step under
# `drinklib.robot.timing.REST_SPEED`).
#
# **Style.** The *style* menu chooses whose drink it is: the run's person-blind motion; one of
# `STYLE_SAMPLES` sampled human styles (a draw from how people differ, with the variation of a
# real trial; the same sample reaches the same landmarks); or one person's style, pace, rest
# position and segment lengths from one to three of their own drinks (`DEMOS`: a dataset `.npz`
# from `drinklib preprocess`, or a folder of MetaMotion / UE-ADL / C3D recordings, preprocessed
# here), and the first `SHARED_ARMS` arms of the UE-ADL participants when the real data are
# found (`drinklib generate --demos`, `drinklib retarget --demos` and `--style-seed` give the
# same motions). The robot keeps a styled motion's pace where its limits allow.
#
# `RUN_DIR` is a landmarks run. Left at `None`, the notebook uses a landmarks run on the real
# UE-ADL data when they are found (`UE_ADL_DATA`; trained here on first use, a few minutes, then
# cached in `OUTPUT_DIR`), else the SYNTHETIC demo run (`make demo` writes
# `outputs/demo/landmarks_run`), else one trained here on the SYNTHETIC protocol (`SMOKE = True`:
# a tiny one, seconds, a poor model for checking the notebook, not for looking at motions). The
# generator line below and the readouts say which one it is.
#
# **Frames.** The bottle sliders are the desk frame (origin at the grid centre, x forward, y to
# the user's left); the mouth sliders the robot base frame. `drinklib retarget --bottle X Y`
# takes the bottle in the robot base frame: the readout *same motion from the CLI* gives the
# arguments for the bottle shown. Both start on the same bottle (the grid's near row, centre
# column). Typed values (the box beside each slider, then Enter) out of range or not numbers
# are refused with a message, never clamped.

# %% tags=["parameters"]
SMOKE = False
OUTPUT_DIR = "../outputs/notebooks/06_interactive_bottle"
RUN_DIR = None
DEMO_RUN_DIR = "../outputs/demo/landmarks_run"
BOTTLE_XY = None
PARTICIPANT = "population"
SHOW_MESHCAT = False
STYLE_SAMPLES = 5
DEMOS = None
DEMOS_SOURCE = "ue-adl"
SHARED_ARMS = 4
UE_ADL_DATA = "../outputs/ue_adl.npz"

# %%
from pathlib import Path

import torch
from drinklib.app.bottle_app import BottleApp
from drinklib.app.bottle_view import BottleView
from drinklib.app.workflows import (
    cached_landmark_run,
    default_landmark_run,
    demos_dataset,
    first_arms,
    notebook_dataset,
)
from IPython.display import display

# Two CPU cores are shared with the rest of the machine: one thread keeps the UI responsive.
torch.set_num_threads(1)
shared = notebook_dataset(SMOKE, UE_ADL_DATA, OUTPUT_DIR, progress=False)
if RUN_DIR is not None:
    run = RUN_DIR
elif not shared.synthetic:
    run = cached_landmark_run(shared.path, Path(OUTPUT_DIR) / "ue_adl_landmarks_run")
elif (Path(DEMO_RUN_DIR) / "model.pt").is_file():
    run = DEMO_RUN_DIR
else:
    run = default_landmark_run(Path(OUTPUT_DIR) / "default_run", smoke=SMOKE)[0]
app = BottleApp(run)
app.add_style_samples(STYLE_SAMPLES)
if DEMOS is not None:
    print(
        "your demonstrations:",
        app.add_demos(demos_dataset(DEMOS, OUTPUT_DIR, source=DEMOS_SOURCE), label="yours"),
    )
print(
    "demonstrations offered:",
    app.add_demos(
        first_arms(shared.dataset, SHARED_ARMS), label=f"{shared.label}{shared.dataset.source}"
    ),
)
view = BottleView(app, BOTTLE_XY, PARTICIPANT, export_dir=Path(OUTPUT_DIR) / "export")
print(f"generator: {app.generator_label}")
display(view.widget)

# %% [markdown]
# The same state without the widgets (what the readouts show):

# %%
for label, value in view.state.readouts().items():
    print(f"{label:>28}: {value}")

# %% [markdown]
# The same bottle in the style of the first demonstrations offered, then of a sampled style:
# how long the person takes and how their hand travels.

# %%
for style in [list(app.styles)[-1], "sampled style 0"]:
    state = app.update(view.state.bottle_desk_xy, None, PARTICIPANT, robot=False, style=style)
    print(
        f"{style:>40}: drink {state.readouts()['durations (generated)']}, "
        f"path {state.readouts()['hand path length (drink)']}"
    )

# %% [markdown]
# ## The UR5e with its meshes (meshcat)
#
# Set `SHOW_MESHCAT = True` to open the shown trajectory in a meshcat viewer (a server bound to
# 127.0.0.1, started by `drinklib.robot.meshcat_view.MeshcatServer`). It keeps running while
# this notebook is open: stop it with `meshcat_server.stop()`.

# %%
if SHOW_MESHCAT:
    from drinklib.robot.meshcat_view import MeshcatServer, show_trajectory
    from IPython.display import IFrame, display

    meshcat_server = MeshcatServer().start()
    robot_state = app.with_robot(view.state).robot
    show_trajectory(
        meshcat_server.visualizer(),
        app.robot,
        app.scene,
        robot_state.retarget.trajectory.t,
        robot_state.retarget.trajectory.q,
        bottle=robot_state.bottle_grasp_xyz,
    )
    display(IFrame(meshcat_server.web_url, width=900, height=600))
else:
    print("meshcat view off (SHOW_MESHCAT = False)")
