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
# # 02 Training the drinking model, and whether it earns its place
#
# Trains the **default model** and the **paper's configuration** on the preprocessed dataset,
# holding out participants the models never see, and compares both with every baseline fitted
# on the same training trials.
#
# * Default (`drinklib train`): a one-shot STS-GCN (the paper's encoder, a decoder that predicts
#   all 120 frames at once) that predicts the *residual* over a k-nearest-neighbour template of
#   the training drinks (the mean displacement from the grasp pose of the k trials with the
#   closest reaches, rescaled by the trial's arm length), in a 16-coefficient DCT basis so that
#   frame-to-frame jitter cannot be expressed. Chosen on validation participants inside the
#   training folds (`drinklib.learn.run.DEFAULT_MODEL_CONFIG` lists the ablation numbers).
#   At generation a share (the *texture* weight, 0.45 by default) of the nearest training
#   drink's deviation from that template is added back: the error-optimal average is smaller
#   and straighter than any person's drink (about half the human hysteresis), so without it a
#   classifier tells the model's drinks from human ones 91 % of the time. The weight trades
#   accuracy for naturalness; `drinklib crossval --select-texture` chooses it per fold on the
#   training participants alone and draws the whole trade-off.
# * Paper (`drinklib train --paper-config`): Lee & Spiers' autoregressive STS-GCN (30 -> 30
#   frames rolled out 4 times, BatchNorm, MPJPE loss only).
# * Baselines: hold last pose, the mean template, the k-NN template, the body-size-scaled
#   template, nearest demonstration, ProMP, DMP.
#
# All logic is in `drinklib.learn`; this notebook only calls and plots. The statistics across
# all 12 participants (several seeds, Wilcoxon tests, bootstrap CIs, naturalness, the
# human-vs-generated discriminator) come from `drinklib crossval`; its table is shown at the end
# when `CROSSVAL` exists. With `SMOKE = True` tiny models train for two epochs on a **SYNTHETIC
# toy stand-in** dataset (`drinklib.prep.dataset.toy_dataset`), so its numbers mean nothing.

# %% tags=["parameters"]
SMOKE = False
OUTPUT_DIR = "../outputs/notebooks/02_training"
DATA = "../outputs/ue_adl.npz"  # real UE-ADL dataset; built from ../shared on first use if missing
HOLDOUT = None  # participants to hold out; None = the last one in sorted order
SEED = 0
CROSSVAL = "../outputs/final/crossval/crossval.json"  # from drinklib crossval (docs/results.md)
RECORDED = "../figures/results_per_participant.json"  # committed: the seed-0 crossval runs
HEADROOM = "../outputs/final/headroom_d4/headroom.json"  # from drinklib headroom

# %%
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
from drinklib.app.results_doc import (
    SOURCES,
    crossval_section,
    headroom_section,
    per_participant_file,
)
from drinklib.app.workflows import TINY_MODEL, notebook_dataset, tiny_train_config
from drinklib.learn.evaluate import errors_mm, evaluate_run, markdown_table
from drinklib.learn.run import DEFAULT_MODEL_CONFIG, TrainConfig, paper_config
from drinklib.learn.train import train
from drinklib.viz.evaluation_plots import loss_figure, tradeoff_figure, trajectory_figure
from drinklib.viz.plots import spread_figure
from IPython.display import Markdown, display

out = Path(OUTPUT_DIR)
data = notebook_dataset(SMOKE, DATA, out, seed=SEED)
DATA, ds, label = data.path, data.dataset, data.label
tag = label or "real UE-ADL: "  # every title says which data it shows
command = {s.flag: s.command for s in SOURCES}
holdout = tuple(HOLDOUT) if HOLDOUT else (sorted(set(ds.participant))[-1],)
print(f"{data.description}; held out: {', '.join(holdout)}")

# %% [markdown]
# ## Train
# The validation participants (chosen by the seed among the training participants) drive early
# stopping; the held-out participants are only used in the evaluation below.

# %%
config = TrainConfig(seed=SEED, holdout_participants=holdout)
paper = paper_config(config)
if SMOKE:
    config = tiny_train_config(
        seed=SEED,
        holdout_participants=holdout,
        model_config=TINY_MODEL | DEFAULT_MODEL_CONFIG[config.model],
    )
    paper = replace(paper, epochs=2, batch_size=8, model_config=paper.model_config | TINY_MODEL)
model_dir = train(config, DATA, out / "default", progress=not SMOKE)
paper_dir = train(paper, DATA, out / "paper", progress=not SMOKE)
loss_figure(
    {"default (one-shot, k-NN residual, DCT)": model_dir, "paper (AR STS-GCN)": paper_dir}
).show()

# %% [markdown]
# ## Evaluation on the held-out participant(s)
# MPJPE in mm over the 120 generated frames, per 30-frame chunk (each chunk's own frames) and per
# joint. The k-NN template is the strongest non-learned baseline on UE-ADL; the default model is
# that template plus a learned, smooth correction, so the two are close — read the difference,
# not one number.

# %%
result = evaluate_run(model_dir, DATA, extra_runs=[paper_dir], return_predictions=True)
preds, index = result.pop("_predictions"), result.pop("_index")
display(Markdown(markdown_table(result)))
model_name = result["model"]["name"]
mine = result["model"]["mpjpe_mm"]
templates = {k: v["mpjpe_mm"] for k, v in result["baselines"].items() if "template" in k}
better = [k for k, v in templates.items() if v < mine]
print(
    f"{tag}default model {mine:.1f} mm on {', '.join(holdout)}; templates: "
    + ", ".join(f"{k} {v:.1f}" for k, v in templates.items())
    + (
        f". Here {len(better)} of {len(templates)} templates beat the model: one held-out "
        "participant is one draw, and people differ more than methods do (see the "
        "cross-validation below)."
        if better
        else ". The model beats every template here."
    )
)

# %% [markdown]
# **Read this table as one draw.** It scores the models on the trials of one held-out person.
# On UE-ADL the error of every method varies more between people (about 33 to 166 mm for the
# model across the 12) than between the model and the templates on one person, so on a single
# held-out participant the default can come out worse than all three templates (the line under
# the table says how it went here) and better on the next. Whether the model earns its
# place is a question for all 12 participants at once: the cross-validation at the end of this
# notebook.

# %% [markdown]
# ## Generated vs real drinking motion (hand path, 3D)

# %%
true = ds.joints[index, 30:]
reach = ds.joints[index, :30]
ids = ds.trial_ids[index]
shown = [model_name, "ar-stsgcn", "knn-template", "mean-template"]
for i in range(min(2, len(index))):
    trajectory_figure(
        true[i],
        {k: preds[k][i] for k in shown},
        reach[i],
        title=f"{tag}{ids[i]}: generated vs true (unseen participant)",
    ).show()

# %% [markdown]
# ## Failure cases
# The held-out trials where the default model is worst, with the error of the best other method
# on the same trial for comparison.

# %%
per_trial = {k: errors_mm(p, true).mean(axis=(1, 2)) for k, p in preds.items()}
best_other = min((v["mpjpe_mm"], k) for k, v in result["baselines"].items())[1]
worst = np.argsort(per_trial[model_name])[::-1][:3]
for i in worst:
    print(
        f"{ids[i]}: default {per_trial[model_name][i]:.1f} mm, "
        f"{best_other} {per_trial[best_other][i]:.1f} mm"
    )
i = worst[0]
trajectory_figure(
    true[i],
    {k: preds[k][i] for k in (model_name, best_other)},
    reach[i],
    title=f"{tag}worst trial of the default model: {ids[i]}",
).show()

# %% [markdown]
# ## All participants: `drinklib crossval`
# Every trial generated by models that never saw its participant, all methods on the same
# participant folds and seeds; per-participant means, paired Wilcoxon tests and cluster-bootstrap
# CIs against the default model; naturalness (raw output) beside the human interquartile range;
# the participant-grouped discriminator (0.5 = indistinguishable from human). Produce it with
# `drinklib crossval --data outputs/final/ue_adl.npz --out outputs/final/crossval --folds 4
# --seeds 2 --select-texture`. The second table and the figure after it are the accuracy /
# naturalness trade-off: the same model weights at each texture weight, beside every other
# method. On the
# 12 UE-ADL participants no point reaches both targets: the texture that brings the
# discriminator under 0.75 (0.8) costs the model its accuracy lead over the plain k-NN template.
# The third and fourth tables, and the dotted curve, put the same texture on the k-NN template
# itself: at every weight the learned model is the more accurate (at 0.8, where both are about
# equally human-like, by 4.5 mm, 10 of 12 participants), so learning pays once both are made
# equally natural.

# %%
crossval_path = Path(CROSSVAL)
if crossval_path.is_file() and not SMOKE:
    display(Markdown(crossval_section(crossval_path)))
    cv = json.loads(crossval_path.read_text())
    model_cv, best = cv["model"], cv["baselines"][cv["best_non_learned"]]
    print(
        f"default model {model_cv['mpjpe_mm']:.1f} mm vs {cv['best_non_learned']} "
        f"{best['mpjpe_mm']:.1f} mm: ratio {cv['ratio_to_best_non_learned']:.3f} (target 0.75); "
        f"participants where the model is better: {best['participants_model_better']}/"
        f"{len(cv['data']['participants'])}, Wilcoxon p = {best['wilcoxon_p']:.3g}"
    )
    tradeoff_figure(cv).show()
else:
    print(
        f"{crossval_path} is not there{' (smoke run)' if SMOKE else ''}. To make it (real "
        "UE-ADL data, about 7 min on 2 cores), from the repository root:\n"
        "    drinklib preprocess --source ue-adl --input ../shared/data/ue-adl "
        "--out outputs/final/ue_adl.npz\n"
        f"    {command['crossval']}\n"
        f"Meanwhile, the committed result of its seed-0 runs ({RECORDED}):"
    )
    recorded = Path(RECORDED)
    display(Markdown(per_participant_file(recorded)))
    spread_figure(
        json.loads(recorded.read_text())["mpjpe_mm"],
        y_title="MPJPE (mm), 120-frame drink",
        title="real UE-ADL (recorded seed-0 crossval runs): held-out MPJPE per participant",
    ).show()

# %% [markdown]
# ## What the data allow: `drinklib headroom`
# Why the 0.75x target is not reached: oracles that know what no generator can know, leave one
# participant out, and the error on each held-out participant against the number of training
# participants. A person's drinks repeat closely (the mean of their own other trials is at about
# 24 mm) and the other people's drinks, mixed in the right proportions chosen in hindsight,
# would be at about 33 mm; but from the reach every method stays within a few percent of the
# k-NN template, and the model's ratio to it does not fall from 5 to 11 training people.
# Produce it with `drinklib headroom --data outputs/final/ue_adl.npz --out
# outputs/final/headroom_d4 --draws 4 --model-epochs 40 --landmark-epochs 400 --jobs 2`.

# %%
headroom_path = Path(HEADROOM)
if headroom_path.is_file() and not SMOKE:
    display(Markdown(headroom_section(headroom_path)))
else:
    print(
        f"{headroom_path} is not there{' (smoke run)' if SMOKE else ''}. To make it (real "
        "UE-ADL data, about 22 min on 2 cores), from the repository root, after the "
        f"preprocess command above:\n    {command['headroom']}\nIts tables as recorded: "
        "docs/studies.md, 'What the data allow'."
    )
