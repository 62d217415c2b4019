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
# # 04 Is the GNN path human-like? Hysteresis vs the IK baselines (Lee & Spiers, Fig. 3)
#
# The paper claims the GNN drinking path is curved and shows hysteresis (the way to the mouth
# differs from the way back), like human reaching, while joint-space IK interpolation with a
# trapezoidal velocity profile does not. Here, on the **same trials** (same bottle, mouth and
# release points, same durations and mouth timing as each human demonstration):
#
# * `human` -- the demonstrations (real UE-ADL; the synthetic protocol, labelled, as a second
#   reference where `SYNTH_DATA` exists);
# * `GNN` -- drinks generated from each trial's reach by a run that held that trial's
#   participant out (cross-fitting over `RUN_DIRS`); `GNN (low-passed)` is the same path
#   through a zero-phase `SMOOTH_HZ` low-pass -- a diagnostic that separates the gross path
#   shape from frame-to-frame jitter and jumps between rollout chunks, not the model's output;
# * `joint-space IK` / `task-space line` -- human-space analogues of the paper's baselines
#   (`drinklib.analysis.human_baselines` docstring: a 4-DOF arm interpolated in joint space, and
#   straight lines, both trapezoidal);
# * in robot space, the UR5e tool paths of the retargeted human and GNN motions and the robot
#   module's own two baselines (`drinklib.robot.ik_baselines`), on `N_ROBOT` trials.
#
# Then: median [IQR] of every measure per method, hysteresis between outbound and return (split
# at the mouth event), a human-vs-method discriminator, and Fig. 3 (GNN vs joint-space IK in
# side projections) as PNG + SVG + HTML. The cross-fitted runs are trained on first use (minutes
# on UE-ADL, with progress bars) and cached under `OUTPUT_DIR/crossfit`. With `SMOKE = True`, or
# when no UE-ADL database is found, everything runs on a **SYNTHETIC toy stand-in** (tiny
# 2-epoch models under `SMOKE`), so the numbers mean nothing.
#
# **Measures** (per path; `drinklib.analysis.metrics`, `drinklib.analysis.comparison`):
#
# (name: meaning; human-like values)
#
# * `hysteresis_closed_m2`: **the hysteresis**: area (m²) of the band between the way to the
#   mouth and the way back, after closing the grasp-release gap; a path that comes back the way
#   it went (e.g. a straight line out and back) gives 0. Human-like: > 0.
# * `hysteresis_area_m2`: the same band *without* closing the gap: counts the distance between
#   grasp and release points too, so it is not hysteresis alone (a straight line out and back to
#   another point gives > 0). Human-like: --.
# * `frechet_closed_m` / `frechet_outbound_return_m`: Fréchet distance (m) between the way out
#   and the way back, closed / not closed. Human-like: > 0.
# * `sparc`: spectral arc length of the speed profile (dimensionless, negative; closer to 0 =
#   smoother). Human-like: about -1.5 to -2.
# * `ldlj`: log dimensionless jerk, from the velocity (more negative = jerkier). Human-like: like
#   the human row.
# * `n_speed_peaks`: local maxima of the hand speed (1 per smooth movement segment). Human-like:
#   few.
# * `min_jerk_r2`: R² of the speed profile against the best-fitting minimum-jerk profile (1 = a
#   minimum-jerk movement). Human-like: high.
# * `straightness`: path length / distance start-to-end (1 = straight; inf for a closed path).
#   Human-like: > 1.
# * `curvature_median_1_m`: median curvature (1/m) along the path. Human-like: like the human
#   row.
# * `dtw_nearest_reference_m`: mean per-point DTW distance (m) to the nearest human
#   demonstration of *another* participant. Human-like: small (human space: with `DTW = True`).

# %% tags=["parameters"]
SMOKE = False
OUTPUT_DIR = "../outputs/notebooks/04_hysteresis_vs_ik"
FIGURES_DIR = None  # None: OUTPUT_DIR/figures
DATA = "../outputs/ue_adl.npz"  # preprocessed UE-ADL dataset; built on first use if missing
SYNTH_DATA = (
    "../outputs/demo/synth.npz"  # SYNTHETIC protocol reference row (written by `make demo`)
)
RUN_DIRS = (
    None  # run directories (globs) of a cross-fit; None: 6 folds trained on first use, cached
)
N_ROBOT = 24  # trials retargeted onto the UR5e
SMOOTH_HZ = 2.0  # cut-off of the 'GNN (low-passed)' diagnostic; None: leave it out
SEED = 0
WRITE_PNG = False  # True: also PNG + SVG of Fig. 3 (kaleido, ~10 s each); HTML always
DTW = False  # True: also dtw_nearest_reference_m in human space (~65k DTWs, minutes)
FOREST = False  # True: also a random-forest discriminator (about a minute more)

# %%
import functools
import glob
import json
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from drinklib.analysis import comparison as C
from drinklib.analysis import drink_paths
from drinklib.app.figures import drink_projections_figure
from drinklib.app.workflows import cached_run, notebook_dataset, tiny_train_config
from drinklib.fileio import atomic_write_text
from drinklib.learn.run import TrainConfig, load_run
from drinklib.prep.dataset import load_dataset, participant_splits
from drinklib.robot.scene import Scene
from drinklib.viz import plots
from drinklib.viz.analysis_plots import fig3_figure
from IPython.display import Markdown, display
from tqdm.std import tqdm  # text bars: a saved notebook keeps the final state, not "0 %"

torch.set_num_threads(1)
pd.set_option("display.width", 250)
out = Path(OUTPUT_DIR)
out.mkdir(parents=True, exist_ok=True)
figures = Path(FIGURES_DIR) if FIGURES_DIR else out / "figures"
rng = np.random.default_rng(SEED)

data = notebook_dataset(SMOKE, DATA, out, seed=SEED, toy_participants=3, toy_trials=4)
DATA, ds = data.path, data.dataset
print(data.description)
write_png = WRITE_PNG and not SMOKE
if SMOKE:
    N_ROBOT = 1
human_label = "human (SYNTHETIC toy)" if data.synthetic else f"human ({ds.source})"
if RUN_DIRS:
    run_dirs = [
        d
        for pattern in RUN_DIRS
        for d in sorted(glob.glob(str(pattern)))
        if (Path(d) / "model.pt").is_file()
    ]
else:  # cross-fit: every participant is held out by one run, trained on first use, then cached
    folds = participant_splits(ds, n_folds=min(6, len(set(ds.participant))))
    # SMOKE: the tiny model, but trained long enough (30 epochs, seconds on the toy data) that its
    # drinks reach the bottle and the mouth, so the robot-space cells have paths to compare.
    make_config = functools.partial(tiny_train_config, epochs=30) if SMOKE else TrainConfig
    todo = [f.name for f in folds if not (out / "crossfit" / f.name / "model.pt").is_file()]
    if todo and not SMOKE:
        print(
            f"training {len(todo)} of {len(folds)} cross-fit runs on first use (about 30 s "
            f"each on 2 quiet cores); later runs of this notebook reuse them"
        )
    run_dirs = [
        cached_run(
            make_config(seed=SEED, holdout_participants=fold.holdout_participants),
            DATA,
            out / "crossfit" / fold.name,
            progress=not SMOKE,
        )
        for fold in tqdm(folds, desc="cross-fit runs", unit="run")
    ]
runs = [load_run(d) for d in run_dirs]
display(
    pd.DataFrame(
        [
            {
                "run": str(r.run_dir),
                "held out": ", ".join(r.record.train_config.holdout_participants),
                "best validation MPJPE (mm)": round(r.record.best_val_mm, 1),
            }
            for r in runs
        ]
    )
)
generated, covered = drink_paths.generate_held_out(runs, ds)
index = np.flatnonzero(covered)
print(f"{human_label}: {len(ds)} trials; {len(index)} have a held-out GNN generation")

# %% [markdown]
# ## Human space: the hand path of the drink (grasp -> mouth -> release)

# %%
paths = drink_paths.human_space_paths(
    ds, generated[index], index=index, human_label=human_label, smooth_cutoff_hz=SMOOTH_HZ
)
if SYNTH_DATA and Path(SYNTH_DATA).is_file() and not SMOKE:
    synth = load_dataset(SYNTH_DATA)
    synth_paths = [
        p
        for p in drink_paths.human_space_paths(synth, human_label="human (synthetic)")
        if p.method == "human (synthetic)"
    ]
    synth_note = f"{SYNTH_DATA}: {len(synth)} SYNTHETIC trials (own bottle grid and durations)"
else:
    synth_paths = []
    synth_note = (
        f"{SYNTH_DATA} not found (run `make demo` to write it): no synthetic reference row"
        if not SMOKE
        else "left out in the SMOKE run"
    )
print("synthetic reference:", synth_note)
# The DTW to the nearest other person's demonstration compares every path with every human one
# (~110 x 600 alignments on UE-ADL): opt-in; the discriminator does not use it.
long = C.metrics_long(paths + synth_paths, reference_method=human_label if DTW else None)
summary = C.summary_table(long)
# Round-off residues (|x| < 1e-9, e.g. 1e-14 m² for a straight line) are zeros: show them so.
summary[["median", "q25", "q75"]] = summary[["median", "q25", "q75"]].mask(
    summary[["median", "q25", "q75"]].abs() < 1e-9, 0.0
)
median_table = summary["median"].unstack(level=0)[list(pd.unique(long["method"]))]
display(
    Markdown(
        "**Median [interquartile range] per method, human space** (3 significant "
        "figures; units in the measure's name; see the glossary above):"
    )
)
display(C.wide_table(summary))
gnn_stack = np.stack([p.positions for p in paths if p.method == "GNN"])
human_stack = np.stack([p.positions for p in paths if p.method == human_label])
jumps = {
    "GNN": C.rollout_discontinuity(gnn_stack),
    human_label: C.rollout_discontinuity(human_stack),
}
display(
    Markdown(
        "**Hand steps (mm per frame) at the 30-frame rollout-chunk boundaries vs within "
        "chunks** (the human row is the same frames of the demonstration):"
    )
)
display(pd.DataFrame(jumps).T.round(2))

# %% [markdown]
# ## Hysteresis: outbound (to the mouth) vs return (back to the table)
# `hysteresis_area_m2` is the band between the two paths as `drinklib.analysis.metrics` measures it;
# `hysteresis_closed_m2` removes the gap between grasp and release point first (a straight
# line out and back then gives exactly 0), so it measures only a way back that differs in shape.

# %%
methods = [m for m in pd.unique(long["method"]) if m != human_label]
hyst = pd.DataFrame(
    [
        C.hysteresis_test(long, m, human_label, metric=metric)
        for metric in ("hysteresis_closed_m2", "hysteresis_area_m2", "frechet_closed_m")
        for m in methods
        if m != "human (synthetic)"
    ]
)
# p as text ("< 1e-300" where it underflows, never "0.0"); m² / m, see the glossary:
# hysteresis_closed_m2 is the hysteresis
display(hyst.round(5).assign(wilcoxon_p=[plots.p_value_text(p) for p in hyst["wilcoxon_p"]]))

# %% [markdown]
# ## Can a classifier tell a method's paths from real human ones?
# Logistic regression (and, with `FOREST = True`, a random forest) on the per-path measures
# (`drinklib.analysis.comparison.DISCRIMINATOR_FEATURES`), 5-fold stratified CV grouped by
# participant, 5 repeats; balanced accuracy, 95 % CI across folds. 0.5 = indistinguishable.

# %%
disc = []
for classifier in ("logistic", "forest") if FOREST else ("logistic",):
    disc += [
        r.as_row()
        for r in C.discriminate_methods(long, human_label, rng=rng, classifier=classifier)
    ]
disc = pd.DataFrame(disc)
display(disc.round(3))

# %% [markdown]
# ## Robot space: UR5e tool paths
# Human and GNN motions retargeted with `drinklib.robot.retarget`; the robot baselines use the
# human's retargeted key poses. `N_ROBOT` trials, drawn per participant with the seed.

# %%
by_participant = {p: index[ds.participant[index] == p] for p in sorted(set(ds.participant[index]))}
per = max(1, N_ROBOT // max(1, len(by_participant)))
pick_rng = np.random.default_rng(
    [SEED, 1]
)  # own stream: the choice must not depend on the cells above
robot_index = np.sort(
    np.concatenate(
        [pick_rng.choice(v, size=min(per, len(v)), replace=False) for v in by_participant.values()]
    )
)[:N_ROBOT]
position = {int(i): k for k, i in enumerate(index)}
robot_paths = drink_paths.robot_space_paths(
    ds, generated[[position[int(i)] for i in robot_index]], robot_index
)
robot_long = C.metrics_long(robot_paths, reference_method="human (robot)")
robot_summary = C.summary_table(robot_long)
robot_summary[["median", "q25", "q75"]] = robot_summary[["median", "q25", "q75"]].mask(
    robot_summary[["median", "q25", "q75"]].abs() < 1e-9, 0.0
)
display(
    Markdown(
        f"**Median [interquartile range] per method, UR5e base frame, {len(robot_index)} trials:**"
    )
)
display(C.wide_table(robot_summary))
robot_hyst = pd.DataFrame(
    [
        C.hysteresis_test(robot_long, m, "human (robot)")
        for m in pd.unique(robot_long["method"])
        if m != "human (robot)"
    ]
)
display(
    robot_hyst.round(5).assign(wilcoxon_p=[plots.p_value_text(p) for p in robot_hyst["wilcoxon_p"]])
)
robot_disc = (
    pd.DataFrame(
        [
            r.as_row()
            for r in C.discriminate_methods(
                robot_long, "human (robot)", rng=rng, n_splits=min(5, len(robot_index))
            )
        ]
    )
    if len(robot_index) >= 4
    else pd.DataFrame()
)
display(robot_disc.round(3))

# %% [markdown]
# ## Fig. 3: the GNN drinking path vs the joint-space IK trapezoid path
# The robot-space trial whose GNN hysteresis is closest to the GNN median (a typical one).

# %%
gnn_rows = robot_long[robot_long["method"] == "GNN (robot)"]
typical = int(
    gnn_rows.iloc[
        int(
            np.argmin(
                np.abs(gnn_rows["hysteresis_closed_m2"] - gnn_rows["hysteresis_closed_m2"].median())
            )
        )
    ]["trial"]
)
pick = {p.method: p for p in robot_paths if p.trial == typical}
scene = Scene()
syn = "SYNTHETIC toy -- " if ds.synthetic.any() else "real UE-ADL -- "
fig = fig3_figure(
    pick["GNN (robot)"].positions,
    pick["joint-space IK (robot)"].positions,
    extra={"human demonstration": pick["human (robot)"].positions},
    markers={"bottle": scene.bottles[1], "mouth target": scene.mouth_target},
    frame="UR5e base frame",
    title=f"{syn}Fig. 3: GNN vs joint-space IK (trapezoid), UR5e tool path, "
    f"trial {ds.trial_ids[typical]}",
)
png, html = plots.write_figure(fig, figures, "fig3_gnn_vs_joint_ik_robot", png=write_png)
fig.show()
hp = {p.method: p for p in paths if p.trial == typical}
fig_h = fig3_figure(
    hp["GNN"].positions,
    hp["joint-space IK"].positions,
    extra={"human demonstration": hp[human_label].positions},
    markers={"bottle": ds.bottle[typical], "mouth": ds.mouth[typical]},
    frame="body frame",
    title=f"{syn}GNN vs joint-space IK (trapezoid), hand path, human space, "
    f"trial {ds.trial_ids[typical]}",
)
png_h, html_h = plots.write_figure(fig_h, figures, "fig3_gnn_vs_joint_ik_human", png=write_png)
fig_h.show()
print("wrote", png, html, png_h, html_h)

# %% [markdown]
# ### The same comparison as side projections, several trials
# In 3D the way back is hard to tell from the way out; the person's sagittal (forward / up) and
# frontal (left / up) planes show it. Each method in one colour over up to three trials (the
# typical one and two more, one per participant where possible), the loop between the way out
# and the way back shaded; the legend gives the median `hysteresis_closed_m2` of the drawn
# trials.

# %%
others = [int(i) for i in index if ds.participant[i] != ds.participant[typical]]
shown_trials = [typical] + list(dict.fromkeys(others[:: max(1, len(others) // 2)]))[:2]
fig_p = drink_projections_figure(
    [p for p in paths if p.trial in shown_trials and p.method != "GNN (low-passed)"],
    title=f"{syn}Drink hand paths, human space: trials "
    f"{', '.join(str(ds.trial_ids[t]) for t in shown_trials)}",
)
png_p, html_p = plots.write_figure(
    fig_p,
    figures,
    "fig3_projections_human",
    width=1200,
    height=int(fig_p.layout.height),
    png=write_png,
)
fig_p.show()

# %%
for table, name in (
    (long, "metrics_human_space.csv"),
    (summary, "summary_human_space.csv"),
    (robot_long, "metrics_robot_space.csv"),
    (robot_summary, "summary_robot_space.csv"),
):
    atomic_write_text(out / name, table.to_csv())
results = {
    "synthetic": bool(ds.synthetic.any()),
    "data": str(DATA),
    "synthetic_reference": synth_note,
    "runs": [str(r.run_dir) for r in runs],
    "n_trials_compared": int(len(index)),
    "robot_trials": [str(t) for t in ds.trial_ids[robot_index]],
    "median_human_space": {m: median_table[m].to_dict() for m in median_table.columns},
    "rollout_discontinuity": jumps,
    "hysteresis_human_space": hyst.to_dict(orient="records"),
    "discriminator_human_space": disc.to_dict(orient="records"),
    "hysteresis_robot_space": robot_hyst.to_dict(orient="records"),
    "discriminator_robot_space": robot_disc.to_dict(orient="records"),
    "fig3": [str(png), str(html), str(png_h), str(html_h), str(png_p), str(html_p)],
}
atomic_write_text(
    out / "comparison_results.json", json.dumps(results, indent=2, default=float) + "\n"
)
print("wrote", out / "comparison_results.json")
