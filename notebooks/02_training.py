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
# # 02 Training the autoregressive STS-GCN
#
# Trains the paper's model (Lee & Spiers: STS-GCN encoder + 5-layer TCN decoder, 30 -> 30 frames,
# rolled out 4 times to a 120-frame drink, MPJPE loss through the rollout) and the one-shot
# ablation on the preprocessed dataset, holding out participants the model never sees, then
# compares with the baselines fitted on the same training trials (hold last pose, nearest
# demonstration, ProMP, DMP).
#
# All logic is in `drinklib.learn.train` / `drinklib.learn.evaluate`; this notebook only calls and plots.
# With `SMOKE = True` it trains a tiny model for two epochs on a **SYNTHETIC toy stand-in**
# dataset (`drinklib.prep.dataset.toy_dataset`), so its numbers mean nothing.

# %% tags=["parameters"]
SMOKE = False
OUTPUT_DIR = "../outputs/notebooks/02_training"
DATA = "../outputs/ue_adl.npz"   # real UE-ADL dataset; built from ../shared on first use if missing
HOLDOUT = None          # participants to hold out; None = the last one in sorted order
SEED = 0

# %%
from dataclasses import replace
from pathlib import Path

import numpy as np
from IPython.display import Markdown, display

from drinklib.prep.pipeline import ensure_ue_adl_dataset
from drinklib.prep.dataset import load_dataset, save_dataset, toy_dataset
from drinklib.learn.evaluate import (errors_mm, evaluate_run, loss_figure, markdown_table,
                               trajectory_figure)
from drinklib.learn.train import TrainConfig, train

out = Path(OUTPUT_DIR)
out.mkdir(parents=True, exist_ok=True)
if SMOKE:
    DATA = save_dataset(out / "toy_synthetic.npz",
                        **toy_dataset(np.random.default_rng(SEED), 3, 5).arrays())
if not SMOKE:
    DATA = ensure_ue_adl_dataset(DATA)
ds = load_dataset(DATA)
holdout = tuple(HOLDOUT) if HOLDOUT else (sorted(set(ds.participant))[-1],)
label = "SYNTHETIC " if ds.synthetic.any() else ""
print(f"{label}dataset {DATA}: {len(ds)} trials, {len(set(ds.participant))} participants, "
      f"held out: {holdout}")

# %% [markdown]
# ## Train
# The validation participants (chosen by the seed among the training participants) drive early
# stopping; the held-out participants are only used in the evaluation below.

# %%
config = TrainConfig(seed=SEED, holdout_participants=holdout)
if SMOKE:
    config = replace(config, epochs=2, batch_size=8,
                     model_config={"channels": (3, 16, 8, 16, 3), "decoder_layers": 2})
ar_dir = train(config, DATA, out / "ar", progress=not SMOKE)
one_dir = train(replace(config, model="stsgcn-oneshot"), DATA, out / "oneshot",
                progress=not SMOKE)
loss_figure({"AR STS-GCN": ar_dir, "one-shot": one_dir}).show()

# %% [markdown]
# ## Evaluation on the held-out participant(s)
# MPJPE in mm over the 120 generated frames, per 30-frame chunk (each chunk's own frames) and per
# joint.

# %%
result = evaluate_run(ar_dir, DATA, extra_runs=[one_dir], return_predictions=True)
preds, index = result.pop("_predictions"), result.pop("_index")
display(Markdown(markdown_table(result)))

# %% [markdown]
# ## Generated vs real drinking motion (hand path, 3D)

# %%
true = ds.joints[index, 30:]
reach = ds.joints[index, :30]
ids = ds.trial_ids[index]
shown = ["ar-stsgcn", "stsgcn-oneshot", "nearest-neighbour"]
for i in range(min(2, len(index))):
    trajectory_figure(true[i], {k: preds[k][i] for k in shown}, reach[i],
                      title=f"{label}{ids[i]}: generated vs true (unseen participant)").show()

# %% [markdown]
# ## Failure cases
# The held-out trials where the AR model is worst, with the best baseline's error on the same
# trial for comparison.

# %%
per_trial = {k: errors_mm(p, true).mean(axis=(1, 2)) for k, p in preds.items()}
best_baseline = min(result["baselines"], key=lambda k: result["baselines"][k]["mpjpe_mm"])
worst = np.argsort(per_trial["ar-stsgcn"])[::-1][:3]
for i in worst:
    print(f"{ids[i]}: AR {per_trial['ar-stsgcn'][i]:.1f} mm, "
          f"{best_baseline} {per_trial[best_baseline][i]:.1f} mm")
i = worst[0]
trajectory_figure(true[i], {k: preds[k][i] for k in ("ar-stsgcn", best_baseline)}, reach[i],
                  title=f"{label}worst AR trial {ids[i]}").show()
