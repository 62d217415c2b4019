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
#    reads them with `drinklib.analysis.latent.describe_adjacencies` (computed, not hand-written), next
#    to the same numbers for the run's own initial weights (what random initialisation alone
#    gives) and how much training moved them.
#
# All logic lives in `drinklib.analysis.latent`. With `SMOKE = True` it trains a tiny model for two
# epochs on a **SYNTHETIC toy stand-in** dataset, so its numbers mean nothing.

# %% tags=["parameters"]
SMOKE = False
OUTPUT_DIR = "../outputs/notebooks/03_latent_analysis"
DATA = "../outputs/ue_adl.npz"   # real UE-ADL dataset; built from ../shared on first use if missing
RUN_DIR = "../outputs/analysis/crossfit/ADL011_ADL012"   # None or missing: train one here
HOLDOUT = ("ADL011", "ADL012")                        # used only when a run is trained here
SEED = 0
WINDOW_STRIDE = 10

# %%
import json
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from IPython.display import Markdown, display

from drinklib.analysis import latent as L
from drinklib.viz.plots import write_figure
from drinklib.prep.pipeline import ensure_ue_adl_dataset
from drinklib.prep.dataset import load_dataset, save_dataset, toy_dataset
from drinklib.fileio import atomic_write_text
from drinklib.learn.train import TrainConfig, load_run, train

torch.set_num_threads(1)
out = Path(OUTPUT_DIR)
figures = out / "figures"
figures.mkdir(parents=True, exist_ok=True)
rng = np.random.default_rng(SEED)

if SMOKE:
    DATA = save_dataset(out / "toy_synthetic.npz",
                        **toy_dataset(np.random.default_rng(SEED), 4, 6).arrays())
    HOLDOUT, RUN_DIR = ("TOY004",), None
if not SMOKE:
    DATA = ensure_ue_adl_dataset(DATA)
ds = load_dataset(DATA)
label = "SYNTHETIC " if ds.synthetic.any() else ""
if RUN_DIR is None or not (Path(RUN_DIR) / "model.pt").is_file():
    cfg = TrainConfig(holdout_participants=tuple(HOLDOUT), seed=SEED)
    if SMOKE:
        cfg = TrainConfig(epochs=2, batch_size=8, holdout_participants=tuple(HOLDOUT),
                          model_config={"channels": (3, 8, 4, 8, 3), "decoder_layers": 2})
    RUN_DIR = train(cfg, DATA, out / "run", progress=False)
run = load_run(RUN_DIR)
tc = run.config["train_config"]
print(f"{label}dataset {DATA}: {len(ds)} trials, {len(set(ds.participant))} participants")
print(f"run {RUN_DIR}: {run.name}, {tc['epochs']} epochs max, best epoch {run.config['best_epoch']}, "
      f"best val MPJPE {run.config['best_val_mm']:.1f} mm, held out {tc['holdout_participants']}")

# %% [markdown]
# ## Trial latents (the reach the decoder reads)

# %%
z = L.trial_embeddings(run, ds.joints)
ids = ds.trial_ids
split = np.where(np.isin(ids, run.config["test_trials"]["ids"]), "test (held out)",
                 np.where(np.isin(ids, run.config["validation_trials"]["ids"]), "validation",
                          "train"))
colourings = {"participant": ds.participant, "bottle x (m)": ds.bottle[:, 0].astype(float),
              "bottle y (m)": ds.bottle[:, 1].astype(float),
              "hand": np.where(ds.mirrored, "left (mirrored)", "right"), "split": split}
projections = {}
for method in ("pca", "tsne"):
    coords, info = L.project(z, method, rng)
    projections[method] = info
    names = (("PC1", "PC2") if method == "pca" else ("t-SNE 1", "t-SNE 2"))
    fig = L.latent_figure(coords, colourings, hover=ids, axis_names=names,
                          title=f"{label}encoder latent of the reach, {method.upper()}")
    write_figure(fig, figures, f"latent_trials_{method}", png=not SMOKE)
    fig.show()
print("PCA explained variance ratio (PC1, PC2):",
      np.round(projections["pca"]["explained_variance_ratio"], 3))

# %% [markdown]
# ## Window latents coloured by phase
# Sliding 30-frame windows (stride `WINDOW_STRIDE`) over reach + drink + return; a window's
# phase is that of its centre frame (the mouth event splits the drink).

# %%
mouth = L.mouth_frames_normalised(ds.events)
win = L.window_embeddings(run, ds.joints, mouth, stride=WINDOW_STRIDE,
                          return_joints=ds.return_joints)
win_colours = {"phase": win.phase, "participant": ds.participant[win.trial],
               "window centre frame": win.centre.astype(float)}
for method in ("pca", "tsne"):
    coords, _ = L.project(win.latent, method, rng)
    names = (("PC1", "PC2") if method == "pca" else ("t-SNE 1", "t-SNE 2"))
    fig = L.latent_figure(coords, win_colours, axis_names=names,
                          title=f"{label}encoder latent of sliding windows, {method.upper()}")
    write_figure(fig, figures, f"latent_windows_{method}", png=not SMOKE)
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
probes = [
    L.ridge_probe(z, ds.bottle, groups=groups, rng=rng, name="bottle position (latent)"),
    L.ridge_probe(raw, ds.bottle, groups=groups, rng=rng, name="bottle position (raw reach)"),
    L.classification_probe(z, ds.participant, rng=rng, name="participant (latent)"),
    L.classification_probe(raw, ds.participant, rng=rng, name="participant (raw reach)"),
    # Every other window: neighbours overlap by 20 of 30 frames, and the shuffled-label fits
    # on all ~2000 windows take minutes.
    L.classification_probe(win.latent[::2], win.phase[::2], rng=rng,
                           groups=ds.participant[win.trial[::2]], name="phase (window latent)"),
]
if len(set(ds.mirrored.tolist())) == 2:   # the toy stand-in has right-hand trials only
    probes.append(L.classification_probe(z, ds.mirrored, rng=rng, groups=groups,
                                         name="hand (latent)"))
probe_table = pd.DataFrame([p.as_row() for p in probes])
display(probe_table.round(3))

# %% [markdown]
# ## Learned adjacencies

# %%
summary = L.adjacency_summary(run.adjacencies())
initial = L.untrained_adjacencies(run)      # the run's own weights before training
untrained = L.adjacency_summary(initial)
reading = L.describe_adjacencies(summary, reference=untrained)
change = pd.DataFrame(L.adjacency_change(run.adjacencies(), initial))
display(Markdown("\n".join(f"* {line}" for line in reading)))
display(Markdown("**Trained vs initial adjacencies** (correlation 1 = pattern unchanged; "
                 "scale < 1 = shrunk):"))
display(change.round(3))
fig = L.adjacency_figure(summary, title=f"{label}learned STS-GCN adjacencies ({run.name})")
write_figure(fig, figures, "adjacencies", height=320 * len(summary), png=not SMOKE)
fig.show()

# %%
results = {
    "synthetic": bool(ds.synthetic.any()), "data": str(DATA), "run": str(RUN_DIR),
    "n_trials": len(ds), "n_participants": int(len(set(ds.participant))),
    "pca_explained_variance_ratio": projections["pca"]["explained_variance_ratio"].tolist(),
    "probes": [{k: (v if not isinstance(v, np.floating) else float(v)) for k, v in p.as_row().items()}
               for p in probes],
    "adjacency_reading": reading,
    "adjacency_change": change.to_dict(orient="records"),
}
atomic_write_text(out / "latent_results.json", json.dumps(results, indent=2, default=float) + "\n")
atomic_write_text(out / "probes.csv", probe_table.to_csv(index=False))
print("wrote", out / "latent_results.json")
