"""The figures of ``drinklib figures`` as a table (:data:`FIGURES`: file stem, caption, builder)
and what they are built from (:class:`FigureInputs`, loaded once by :mod:`drinklib.app.figures`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import plotly.graph_objects as go

from drinklib.analysis.comparison import metrics_long
from drinklib.analysis.drink_paths import generate_held_out, human_space_paths
from drinklib.app.architecture_figure import architecture_figure, architecture_rows
from drinklib.app.bottle_view import human_figure, robot_figure, speed_figure
from drinklib.conventions import N_REACH
from drinklib.errors import DataError
from drinklib.learn.evaluate import evaluate_run
from drinklib.learn.mpjpe import mpjpe_mm
from drinklib.prep.dataset import load_dataset
from drinklib.studies.results import CrossvalResult
from drinklib.viz import plots
from drinklib.viz.evaluation_plots import tradeoff_figure

FIG3_TRIALS = 3
"""Held-out trials drawn in Fig. 3 (spread over the held-out set)."""
METHOD_NAMES = {
    "ar-stsgcn": "AR STS-GCN",
    "stsgcn-oneshot": "one-shot STS-GCN",
    "simlpe": "siMLPe",
    "hold-last-pose": "hold last pose",
    "mean-template": "mean training drink",
    "knn-template": "k-NN template",
    "body-scaled-template": "body-scaled template",
    "nearest-neighbour": "nearest demonstration",
    "promp": "ProMP",
    "dmp": "DMP",
}
"""Readable names of the method ids of :func:`drinklib.learn.evaluate.evaluate_run`."""


def drink_projections_figure(
    paths, *, title: str, note: str = "", frame: str = "body frame", forward=(1.0, 0.0, 0.0)
) -> go.Figure:
    """Side projections (sagittal, frontal) of drink paths of several methods and trials, each
    method in one colour, its hysteresis loops shaded and its median ``hysteresis_closed_m2``
    (:func:`drinklib.analysis.comparison.metrics_long`, in cm²) in the legend.

    Parameters
    ----------
    paths : sequence of drinklib.analysis.drink_paths.DrinkPath
        Positions (N, 3) m in ``frame``.
    title, note, frame : str
        ``note`` is appended to the subtitle.
    forward : array_like (3,), the person's forward direction in ``frame``.

    Returns
    -------
    plotly Figure (:func:`drinklib.viz.plots.projections_figure`).
    """
    hysteresis_cm2 = metrics_long(paths).groupby("method")["hysteresis_closed_m2"].median() * 1e4
    groups, splits = {}, {}
    for p in paths:
        name = f"{p.method} ({hysteresis_cm2[p.method]:.1f} cm²)"
        groups.setdefault(name, []).append(p.positions)
        splits.setdefault(name, []).append(p.split)
    return plots.projections_figure(
        groups, splits=splits, frame=frame, forward=forward, height=560, title=title, note=note
    )


def fig3_projections(run, ds, *, tag: str) -> go.Figure:
    """Fig. 3 as side projections: human, GNN, joint-space IK and straight-line drink paths of
    :data:`FIG3_TRIALS` trials ``run`` held out (:func:`drink_projections_figure`).

    Raises
    ------
    DataError
        The run holds no trial of ``ds`` out.
    """
    generated, covered = generate_held_out([run], ds)
    held = np.flatnonzero(covered)
    if not len(held):
        raise DataError(
            run.run_dir / "config.json",
            "no held-out trial in the dataset",
            expected="a run trained on this dataset with a test set",
        )
    # One trial per held-out participant first (their first trial), then further trials.
    firsts = [held[ds.participant[held] == p][0] for p in dict.fromkeys(ds.participant[held])]
    pick = np.array(list(dict.fromkeys([*firsts, *held]))[:FIG3_TRIALS])
    paths = human_space_paths(ds, generated[pick], index=pick, human_label="human demonstration")
    trials = ", ".join(str(t) for t in ds.trial_ids[pick])
    return drink_projections_figure(
        paths,
        title=f"Fig. 3: GNN vs joint-space IK vs straight line vs human; {tag}",
        note=f"<br>held-out trials {trials}; legend: median closed hysteresis of these trials",
    )


def held_out_mpjpe(run_dirs, data_path) -> dict[str, dict[str, float]]:
    """MPJPE (mm, 120 frames x 4 joints) of the model and every baseline per held-out
    participant, over the runs' held-out trials (:func:`drinklib.learn.evaluate.evaluate_run`).

    Returns
    -------
    dict method name (:data:`METHOD_NAMES`; the runs' own model marked ``(model)``) ->
    participant -> mean MPJPE over that participant's held-out trials, mm. A participant held
    out by several runs counts once (the first run).
    """
    ds = load_dataset(data_path)
    per_trial: dict[str, dict[str, list[float]]] = {}
    seen: set[str] = set()
    for run_dir in run_dirs:
        result = evaluate_run(run_dir, data_path, return_predictions=True)
        index = result["_index"]
        true = np.asarray(ds.joints[index, N_REACH:], float)
        people = ds.participant[index]
        fresh = ~np.isin(people, sorted(seen))
        for method, pred in result["_predictions"].items():
            errors = mpjpe_mm(pred, true)
            name = METHOD_NAMES.get(method, method)
            name += " (model)" if method == result["model"]["name"] else ""
            target = per_trial.setdefault(name, {})
            for person, e in zip(people[fresh], errors[fresh]):
                target.setdefault(str(person), []).append(float(e))
        seen |= set(people.tolist())
    return {m: {p: float(np.mean(v)) for p, v in sorted(by.items())} for m, by in per_trial.items()}


@dataclass
class FigureInputs:
    """Everything the figures are made from, loaded and checked once before any is built.

    Attributes
    ----------
    run : TrainedRun; run_dir, data_path : Path; ds : Dataset (the run's, loaded once).
    data : ``"SYNTHETIC"`` or ``"real (UE-ADL)"``; tag : the same for titles.
    app : BottleApp on the landmarks run of the same data; state : its centre-bottle state.
    runs, results_path : the results figure's runs and their dataset; results_ds : that dataset.
    per_participant : :func:`held_out_mpjpe` of ``runs``.
    crossval : CrossvalResult or None; crossval_json : its path.
    """

    run: object
    run_dir: Path
    data_path: Path
    ds: object
    data: str
    tag: str
    runs: list
    results_path: Path
    results_ds: object
    per_participant: dict
    crossval: CrossvalResult | None
    crossval_json: Path | None
    app: object = None
    state: object = None


def data_label(ds) -> tuple[str, str]:
    """(data label of the index, tag of the titles) of a dataset."""
    synthetic = bool(ds.synthetic.any())
    return ("SYNTHETIC", "SYNTHETIC data") if synthetic else ("real (UE-ADL)", "real UE-ADL data")


def _fig1_human(f: FigureInputs) -> go.Figure:
    fig = human_figure(f.app, f.state)
    fig.update_layout(
        title_text=f"Fig. 1a: reach and drink generated from the landmarks, "
        f"body frame; model trained on {f.tag}"
    )
    return fig


def _fig1_robot(f: FigureInputs) -> go.Figure:
    fig = robot_figure(f.app, f.state)
    verdict = f.state.robot.verdict.split(":")[0]
    fig.update_layout(title_text=f"Fig. 1b: retargeted UR5e motion, safety verdict {verdict}")
    return fig


def _fig1_speed(f: FigureInputs) -> go.Figure:
    fig = speed_figure(f.state)
    fig.update_layout(title_text=f"Fig. 1c: speed profiles (human hand, UR5e tool point); {f.tag}")
    return fig


def _fig2(f: FigureInputs) -> go.Figure:
    kind = "autoregressive" if f.run.model.config.name == "ar-stsgcn" else "one-shot"
    return architecture_figure(
        architecture_rows(f.run),
        f.run.model.config,
        title=f"Fig. 2: the {kind} STS-GCN of run {f.run.name}",
    )


def _results(f: FigureInputs) -> go.Figure:
    n_people = len(next(iter(f.per_participant.values())))
    return plots.spread_figure(
        f.per_participant,
        y_title="MPJPE (mm), 120-frame drink",
        title=f"Results: held-out MPJPE per participant ({n_people} "
        f"participants, {len(f.runs)} run(s)); "
        f"{data_label(f.results_ds)[1]}",
    )


@dataclass(frozen=True)
class FigureSpec:
    """One figure of :data:`FIGURES`: file stem, what it shows (``caption(inputs)``), how it is
    built (``build(inputs)`` -> plotly Figure), its size in CSS pixels (``height`` None: the
    figure's own) and which data it shows (``data(inputs)``)."""

    stem: str
    caption: Callable[[FigureInputs], str]
    build: Callable[[FigureInputs], go.Figure]
    width: int = 900
    height: int | None = 700
    data: Callable[[FigureInputs], str] = lambda f: f.data
    wanted: Callable[[FigureInputs], bool] = lambda f: True


FIGURES = (
    FigureSpec(
        "fig1_human_space",
        lambda f: (
            "Centre bottle: the whole motion the landmark generator makes from rest position, "
            "bottle, mouth and segment lengths, arm skeleton at onset, grasp, mid-drink and "
            "release (body frame)."
        ),
        _fig1_human,
    ),
    FigureSpec(
        "fig1_robot_space",
        lambda f: (
            "The same motion retargeted onto the UR5e (tool path, link chain at four frames) with "
            "the safety verdict (robot base frame)."
        ),
        _fig1_robot,
    ),
    FigureSpec(
        "fig1_speed",
        lambda f: (
            "Hand speed of reach + generated drink and tool-point speed of the retargeted UR5e "
            "motion."
        ),
        _fig1_speed,
        height=450,
    ),
    FigureSpec(
        "fig2_architecture",
        lambda f: (
            "Block diagram of the run's model: encoder and decoder layers with the tensor shapes "
            "recorded by forward hooks, and the 4x autoregressive rollout (or the one-shot model's "
            "single pass)."
        ),
        _fig2,
        width=1200,
        height=620,
    ),
    FigureSpec(
        "fig3_gnn_vs_joint_space",
        lambda f: (
            "Drink hand paths (grasp -> mouth -> release) of several held-out trials: the human "
            "demonstration, the GNN, joint-space IK interpolation and the straight line through "
            "the same key poses, in the sagittal and frontal planes, the hysteresis loop shaded "
            "and its median area in the legend (body frame)."
        ),
        lambda f: fig3_projections(f.run, f.ds, tag=f.tag),
        width=1200,
        height=None,
    ),
    FigureSpec(
        "results_table",
        lambda f: (
            "MPJPE of the model and every baseline on held-out trials: one point per held-out "
            "participant (mean over their trials), the mean and its 95 % t-interval across "
            f"participants ({f.results_path.name}, {len(f.runs)} run(s))."
        ),
        _results,
        width=1100,
        height=520,
        data=lambda f: data_label(f.results_ds)[0],
    ),
    FigureSpec(
        "accuracy_vs_naturalness",
        lambda f: (
            "Accuracy against naturalness on unseen participants: MPJPE and the human-vs-method "
            "discriminator of the model at each texture weight (same weights), of the k-NN "
            "template with the same texture, and of every other method "
            f"(`{f.crossval_json}`)."
        ),
        lambda f: tradeoff_figure(f.crossval.to_json()),
        width=1000,
        height=650,
        data=lambda f: "SYNTHETIC" if f.crossval.data["synthetic"] else "real (UE-ADL)",
        wanted=lambda f: f.crossval is not None,
    ),
)
"""Every figure of ``drinklib figures``, in index order."""
