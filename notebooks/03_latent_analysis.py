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
# # 03 What the encoder learned: latent space, linear probes, adjacencies
#
# The STS-GCN encoder of a trained run turns the 30-frame reach into a latent graph (3 x 30 x 4
# numbers) that the decoder reads to generate the drink. This notebook
#
# 1. embeds every trial's reach and projects the latents with PCA and t-SNE, coloured by
#    participant, bottle position, hand (mirrored left-hand trials) and train/test split;
# 2. embeds sliding 30-frame windows along reach, drink and return to colour by movement phase;
# 3. fits cross-validated linear probes: bottle position (ridge R^2, folds grouped by
#    participant), participant identity (logistic regression accuracy vs chance
#    1 / n_participants), hand and phase -- each with a shuffled-label control that must land at
#    chance;
# 4. shows the learned spatial (V x V per frame) and temporal (T x T per joint) adjacencies and
#    reads them with `drinklib.analysis.latent.describe_adjacencies` (computed, not
#    hand-written), next to the same numbers for the run's own initial weights (what random
#    initialisation alone gives) and how much training moved them.
#
# All logic lives in `drinklib.analysis.latent`; the set-up is `drinklib.app.workflows`. The run
# is trained on first use (about half a minute on UE-ADL, with a progress bar) and cached in
# `RUN_DIR`. With `SMOKE = True`, or when no UE-ADL database is found, it uses a **SYNTHETIC toy
# stand-in** dataset (a tiny two-epoch model under `SMOKE`), so its numbers mean nothing.

# %% tags=["parameters"]
SMOKE = False
OUTPUT_DIR = "../outputs/notebooks/03_latent_analysis"
DATA = "../outputs/ue_adl.npz"  # preprocessed UE-ADL dataset; built on first use if missing
RUN_DIR = None  # a run of drinklib train; None: trained on first use, cached in OUTPUT_DIR/run
HOLDOUT = ("ADL011", "ADL012")  # participants the run never sees (the last two if not in the data)
SEED = 0
WINDOW_STRIDE = 10
PHASE_WINDOW_STEP = 4  # the phase probe fits every 4th window (1: all, about 4x its time)
WRITE_PNG = False  # True: also PNG + SVG of every figure (kaleido, ~10 s each); HTML always

# %%
import json
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from drinklib.analysis import latent as L
from drinklib.app.workflows import cached_run, notebook_dataset, tiny_train_config
from drinklib.fileio import atomic_write_text
from drinklib.learn.run import TrainConfig, load_run
from drinklib.viz.analysis_plots import adjacency_figure, latent_figure
from drinklib.viz.plots import write_figure
from IPython.display import Markdown, display
from tqdm.std import tqdm  # text bars: a saved notebook keeps the final state, not "0 %"

torch.set_num_threads(1)
out = Path(OUTPUT_DIR)
figures = out / "figures"
figures.mkdir(parents=True, exist_ok=True)
rng = np.random.default_rng(SEED)

data = notebook_dataset(SMOKE, DATA, out, seed=SEED, toy_participants=4, toy_trials=6)
DATA, ds, label = data.path, data.dataset, data.label
tag = label or "real UE-ADL: "  # every title says which data it shows
png = WRITE_PNG and not SMOKE
people = sorted(set(ds.participant))
holdout = (
    tuple(HOLDOUT)
    if set(HOLDOUT) <= set(people)
    else tuple(people[-2:] if len(people) > 3 else people[-1:])
)
if RUN_DIR is None:
    config = (tiny_train_config if SMOKE else TrainConfig)(holdout_participants=holdout, seed=SEED)
    cache = out / ("run_" + "_".join(holdout))
    if not (cache / "model.pt").is_file() and not SMOKE:
        print(f"training the run on first use (about 30 s on 2 quiet cores), cached in {cache}")
    RUN_DIR = cached_run(config, DATA, cache, progress=not SMOKE)
run = load_run(RUN_DIR)
tc = run.record.train_config
print(data.description)
print(
    f"run {RUN_DIR}: {run.name}, {tc.epochs} epochs max, best epoch {run.record.best_epoch}, "
    f"best validation MPJPE {run.record.best_val_mm:.1f} mm, "
    f"held out {', '.join(tc.holdout_participants)}"
)

# %% [markdown]
# ## Trial latents (the reach the decoder reads)

# %%
z = L.trial_embeddings(run, ds.joints)
ids = ds.trial_ids
split = np.where(
    np.isin(ids, run.record.test.ids),
    "test (held out)",
    np.where(np.isin(ids, run.record.validation.ids), "validation", "train"),
)
colourings = {
    "participant": ds.participant,
    "bottle x (m)": ds.bottle[:, 0].astype(float),
    "bottle y (m)": ds.bottle[:, 1].astype(float),
    "hand": np.where(ds.mirrored, "left (mirrored)", "right"),
    "split": split,
}
projections = {}
for method in ("pca", "tsne"):
    coords, info = L.project(z, method, rng)
    projections[method] = info
    names = ("PC1", "PC2") if method == "pca" else ("t-SNE 1", "t-SNE 2")
    fig = latent_figure(
        coords,
        colourings,
        hover=ids,
        axis_names=names,
        title=f"{tag}encoder latent of the reach, {method.upper()}",
    )
    write_figure(fig, figures, f"latent_trials_{method}", height=fig.layout.height, png=png)
    fig.show()
print(
    "PCA explained variance ratio (PC1, PC2):",
    np.round(projections["pca"]["explained_variance_ratio"], 3),
)

# %% [markdown]
# ## Window latents coloured by phase
# Sliding 30-frame windows (stride `WINDOW_STRIDE`) over reach + drink + return; a window's
# phase is that of its centre frame (the mouth event splits the drink).

# %%
win = L.window_embeddings(run, ds.joints, stride=WINDOW_STRIDE, return_joints=ds.return_joints)
win_colours = {
    "phase": win.phase,
    "participant": ds.participant[win.trial],
    "window centre frame": win.centre.astype(float),
}
for method in ("pca", "tsne"):
    coords, _ = L.project(win.latent, method, rng)
    names = ("PC1", "PC2") if method == "pca" else ("t-SNE 1", "t-SNE 2")
    fig = latent_figure(
        coords,
        win_colours,
        axis_names=names,
        title=f"{tag}encoder latent of sliding windows, {method.upper()}",
    )
    write_figure(fig, figures, f"latent_windows_{method}", height=fig.layout.height, png=png)
    fig.show()

# %% [markdown]
# ## Linear probes with shuffled-label controls
# Bottle position and hand use folds grouped by participant (the probe must generalise to
# unseen people); participant identity needs every participant in training, so its folds are
# stratified by participant. The bottle position (the hand at the grasp) is the last frame of
# the reach itself, so the same probe on the raw reach coordinates is the reference for how much
# of it the encoder keeps linear. Phase uses the window latents, grouped by participant.

# %%
groups = ds.participant
raw = np.asarray(ds.joints[:, :30], dtype=float).reshape(len(ds), -1)
# (probe, features, target, keyword arguments); every PHASE_WINDOW_STEP-th window: neighbours
# overlap by 20 of 30 frames, and the shuffled-label fits on all ~2000 windows take minutes.
step = PHASE_WINDOW_STEP
specs = [
    (L.ridge_probe, z, ds.bottle, {"groups": groups, "name": "bottle position (latent)"}),
    (L.ridge_probe, raw, ds.bottle, {"groups": groups, "name": "bottle position (raw reach)"}),
    (L.classification_probe, z, ds.participant, {"name": "participant (latent)"}),
    (L.classification_probe, raw, ds.participant, {"name": "participant (raw reach)"}),
    (
        L.classification_probe,
        win.latent[::step],
        win.phase[::step],
        {"groups": ds.participant[win.trial[::step]], "name": "phase (window latent)"},
    ),
]
if len(set(ds.mirrored.tolist())) == 2:  # the toy stand-in has right-hand trials only
    specs.append(
        (L.classification_probe, z, ds.mirrored, {"groups": groups, "name": "hand (latent)"})
    )
probes = [
    probe(x, y, rng=rng, **kwargs)
    for probe, x, y, kwargs in tqdm(specs, desc="linear probes", unit="probe")
]
probe_table = pd.DataFrame([p.as_row() for p in probes])
display(probe_table.round(3))

# %% [markdown]
# ## Learned adjacencies

# %%
summary = L.adjacency_summary(run.adjacencies())
initial = L.untrained_adjacencies(run)  # the run's own weights before training
untrained = L.adjacency_summary(initial)
reading = L.describe_adjacencies(summary, reference=untrained)
change = pd.DataFrame(L.adjacency_change(run.adjacencies(), initial))
display(Markdown("\n".join(f"* {line}" for line in reading)))
display(
    Markdown(
        "**Trained vs initial adjacencies** (correlation 1 = pattern unchanged; "
        "scale < 1 = shrunk):"
    )
)
display(change.round(3))
fig = adjacency_figure(summary, title=f"{tag}learned STS-GCN adjacencies ({run.name})")
write_figure(fig, figures, "adjacencies", height=320 * len(summary), png=png)
fig.show()

# %%
results = {
    "synthetic": bool(ds.synthetic.any()),
    "data": str(DATA),
    "run": str(RUN_DIR),
    "n_trials": len(ds),
    "n_participants": int(len(set(ds.participant))),
    "pca_explained_variance_ratio": projections["pca"]["explained_variance_ratio"].tolist(),
    "probes": [
        {k: (v if not isinstance(v, np.floating) else float(v)) for k, v in p.as_row().items()}
        for p in probes
    ],
    "adjacency_reading": reading,
    "adjacency_change": change.to_dict(orient="records"),
}
atomic_write_text(out / "latent_results.json", json.dumps(results, indent=2, default=float) + "\n")
atomic_write_text(out / "probes.csv", probe_table.to_csv(index=False))
print("wrote", out / "latent_results.json")
