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
# # 07 Personalisation: a new person's style and pace from one to three of their drinks
#
# Drinks repeat closely within a person's arm and differ between people, so a person-blind
# generator trained on twelve people cannot get far past a template (notebook 02's headroom
# tables). An assistive arm is set up for one user, though: a carer records one to three of
# their drinks (three IMUs or mocap), and from then on the robot should move in that person's
# style and at their pace, for any bottle and mouth position.
#
# `drinklib.learn.personalise` treats a drink as the person-blind generator's output plus the
# arm's style plus trial noise. Given K demonstrations it moves each demo to the new condition
# (reach runs: a ridge map, learned on pairs of drinks of the *same arm* of the training people,
# of how one person's drink changes when their reach changes; landmark runs: the demo warped
# onto the new landmarks, and the pace in log-seconds), averages them and shrinks the result
# toward the population by a factor chosen, per K, on the training participants only. Without
# demonstrations it samples a human style from the spread between the training arms.
#
# The numbers below are the K-shot study, `drinklib crossval --shots 0 1 2 3` on participant
# folds: for each held-out arm, K of its trials are the demonstrations (3 random draws) and the
# others are generated, beside the person-blind run, its template, the naive use of the demos
# and the oracle that knows all the arm's other trials. `SHOTS_DIR` holds a finished study
# (`drinklib crossval --data outputs/final/ue_adl.npz --out outputs/final/shots --folds 4
# --seeds 2 --shots 0 1 2 3 --jobs 2`, about 40 min on 2 cores); without one, a small study is
# run here on the data found (`SMOKE = True`: a SYNTHETIC toy dataset and tiny models).

# %% tags=["parameters"]
SMOKE = False
OUTPUT_DIR = "../outputs/notebooks/07_personalisation"
SHOTS_DIR = "../outputs/final/shots"
UE_ADL_DATA = "../outputs/ue_adl.npz"

# %%
import json
from pathlib import Path

from drinklib.app.workflows import notebook_dataset, tiny_train_config
from drinklib.learn.landmark_train import LandmarkConfig
from drinklib.studies.shots import shots_study
from drinklib.studies.shots_report import shots_markdown
from drinklib.viz.personal_plots import error_vs_k_figure
from drinklib.viz.plots import show_figure
from IPython.display import Markdown, display

finished = Path(SHOTS_DIR) / "shots.json"
if not SMOKE and finished.is_file():
    summary = json.loads(finished.read_text())
    print(f"the K-shot study in {SHOTS_DIR}")
else:
    data = notebook_dataset(SMOKE, UE_ADL_DATA, OUTPUT_DIR, progress=False)
    print(f"{finished} not found: a small study on {data.description}")
    # Leave-one-participant-out on the few toy people (each training fold keeps two of them).
    summary = shots_study(
        data.path,
        Path(OUTPUT_DIR) / "shots",
        folds=None if SMOKE else 2,
        seeds=1,
        draws=1,
        train=tiny_train_config(),
        landmark=LandmarkConfig(epochs=20),
        discriminator_repeats=1 if SMOKE else 5,
    )
display(Markdown(shots_markdown(summary)))

# %% [markdown]
# Error against the number of demonstrations (mean over held-out participants, +- 1 SE; dotted:
# the person-blind methods, dashed: the oracle). One drink of the same arm halves the error of
# any person-blind method; the learned transfer and shrinkage beat the naive use of the same
# demonstrations for most participants (the paired tests under each table), by a margin that
# is small next to the gain over the person-blind methods.

# %%
# The SMOKE run shows the figure without writing its PNG / SVG / HTML files (kaleido).
figures = None if SMOKE else Path(OUTPUT_DIR) / "figures"
show_figure(error_vs_k_figure(summary), "error_vs_k", export_dir=figures)
