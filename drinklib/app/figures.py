"""``drinklib figures``: regenerate the paper's figures (PNG at 2x, SVG, HTML) and their index.

Every figure is made by the library functions the notebooks use, from one trained run (a run
directory and the dataset it was trained on) or, when none is given, from a default run trained
on the SYNTHETIC protocol (:func:`drinklib.app.workflows.default_run`, the settings of
``drinklib demo``; ``smoke=True`` makes it tiny). Figures:

* ``fig1_human_space`` / ``fig1_robot_space`` / ``fig1_speed`` -- the pipeline overview panels
  of Lee & Spiers Fig. 1 for the centre bottle: the whole motion (reach + drink) that a
  landmarks run (:mod:`drinklib.learn.landmarks`, trained on the same data, cached next to the
  default run) generates from the bottle and mouth, as the sliders app shows it
  (:mod:`drinklib.app.bottle_app`), the retargeted UR5e motion, and the speed profiles; the
  skeleton poses coloured in time order and named.
* ``fig2_architecture`` -- Fig. 2 as a block diagram: encoder and decoder layers with the tensor
  shapes recorded by forward hooks on the run's model (not typed in) and the 4x rollout loop.
* ``fig3_gnn_vs_joint_space`` -- Fig. 3 as side projections (sagittal, frontal): the drink hand
  paths of the human demonstration, the GNN, joint-space IK and the straight line on several
  held-out trials, the hysteresis loops shaded and their median area in the legend.
* ``results_table`` -- MPJPE of the model and every baseline per held-out participant, with the
  mean and its 95 % interval (:func:`held_out_mpjpe`, from
  :func:`drinklib.learn.evaluate.evaluate_run`), of the run or of ``results_runs`` (e.g. a
  participant cross-fit on real data); the numbers in ``results_per_participant.json``.
* ``accuracy_vs_naturalness`` -- with ``crossval_json`` (a ``drinklib crossval`` result): MPJPE
  against the human-vs-method discriminator on unseen participants, the model's texture curve,
  the k-NN template with the same texture, every other method
  (:func:`drinklib.viz.evaluation_plots.tradeoff_figure`).
* ``ur5e_drinking_meshcat.html`` -- the Fig. 1b motion animated in meshcat, titled and labelled.

``figures/README.md`` lists each file, what it shows, the command that made it and whether the
data are synthetic.
"""

from __future__ import annotations

import contextlib
import json
import time
import warnings
from html import escape
from dataclasses import dataclass
from pathlib import Path

import kaleido
import numpy as np
import plotly.graph_objects as go
import torch

from drinklib.analysis.comparison import metrics_long
from drinklib.analysis.drink_paths import generate_held_out, human_space_paths
from drinklib.app.bottle_app import BottleApp
from drinklib.app.bottle_view import human_figure, robot_figure, speed_figure
from drinklib.app.workflows import cached_landmark_run, default_run
from drinklib.conventions import N_REACH
from drinklib.errors import DataError
from drinklib.fileio import atomic_write_text
from drinklib.learn.crossval import read_result
from drinklib.learn.evaluate import errors_mm, evaluate_run
from drinklib.learn.model import count_parameters
from drinklib.learn.run import load_run
from drinklib.prep.dataset import load_dataset
from drinklib.robot.meshcat_view import MeshcatServer, save_static_html, show_trajectory
from drinklib.viz import plots
from drinklib.viz.evaluation_plots import tradeoff_figure

DEFAULT_WORK_DIR = Path("outputs") / "figures_run"
"""Relative to the working directory (the repository root under ``make figures``)."""


@dataclass(frozen=True)
class FigureEntry:
    """One written figure.

    Attributes
    ----------
    stem : str
        File name without suffix (``<stem>.png`` and ``<stem>.html`` in the output directory).
    shows : str
        What it shows, one sentence.
    data : str
        ``"SYNTHETIC"`` or ``"real (UE-ADL)"``.
    png, html : Path
    seconds : float
        Time to build and write it.
    """

    stem: str
    shows: str
    data: str
    png: Path
    html: Path
    seconds: float


@contextlib.contextmanager
def _kaleido():
    """One kaleido Chromium for all PNGs (about 1-2 s a 3D PNG instead of a start per PNG)."""
    kaleido.start_sync_server(silence_warnings=True)
    try:
        with warnings.catch_warnings():
            # plotly warns that per-call Chromium options are ignored with a running server.
            warnings.filterwarnings("ignore", message="The kopts argument is ignored")
            yield
    finally:
        kaleido.stop_sync_server(silence_warnings=True)


def _write(fig, out: Path, stem: str, shows: str, data: str, start: float, *,
           width: int = 900, height: int = 700) -> FigureEntry:
    png, html = plots.write_figure(fig, out, stem, width=width, height=height)
    return FigureEntry(stem=stem, shows=shows, data=data, png=png, html=html,
                       seconds=time.perf_counter() - start)


def architecture_rows(run) -> list[list[str]]:
    """Tensor shapes through ``run``'s model during one ``generate``, from forward hooks.

    Parameters
    ----------
    run : drinklib.learn.train.TrainedRun

    Returns
    -------
    list of [module, input shape, output shape, calls, parameters] rows in first-call order
    (shapes of the first call; ``calls`` counts the autoregressive reuse), then a row for the
    whole ``generate``: one reach (1, 30, 4, 3) m in, the drink (1, 120, 4, 3) m out.
    """
    model = run.model
    rows: dict[str, list[str]] = {}
    calls: dict[str, int] = {}
    handles = []

    def hook(name):
        def record(module, inputs, output):
            calls[name] = calls.get(name, 0) + 1
            if name not in rows:
                rows[name] = [name, str(tuple(inputs[0].shape)), str(tuple(output.shape)),
                              f"{count_parameters(module):,}"]
        return record

    for name, module in model.named_modules():
        # Encoder / decoder layers and the whole network: the level the paper's diagram shows.
        depth = name.count(".")
        if name and (depth == 0 or (depth == 2 and name.split(".")[1] in ("encoder", "decoder"))):
            handles.append(module.register_forward_hook(hook(name)))
    cfg = model.config
    reach = torch.zeros(1, cfg.input_frames, cfg.n_nodes, 3)
    try:
        generated = model.generate(reach)
    finally:
        for h in handles:
            h.remove()
    table = [[*r[:3], str(calls[name]), r[3]] for name, r in rows.items()]
    table.append(["generate (metres in / out)", str(tuple(reach.shape)),
                  str(tuple(generated.shape)), "1", f"{count_parameters(model):,} total"])
    return table


def _box(fig, x0, x1, y0, y1, text, *, fill, line="#333333", size=12) -> None:
    fig.add_shape(type="rect", x0=x0, x1=x1, y0=y0, y1=y1, fillcolor=fill,
                  line={"color": line, "width": 1.5}, layer="below")
    fig.add_annotation(x=(x0 + x1) / 2, y=(y0 + y1) / 2, text=text, showarrow=False,
                       font={"size": size, "color": "#111111"})


def _arrow(fig, x0, y0, x1, y1, text: str = "") -> None:
    fig.add_annotation(x=x1, y=y1, ax=x0, ay=y0, xref="x", yref="y", axref="x", ayref="y",
                       showarrow=True, arrowhead=3, arrowsize=1.3, arrowwidth=2,
                       arrowcolor="#333333", text=text, font={"size": 11})


def _stage_panel(fig, x0: float, x1: float, title: str, labels: list[str], *, fill: str,
                 line: str) -> None:
    """One model stage of Fig. 2: a coloured panel from x0 to x1 titled ``title``, one white box
    per layer label stacked top to bottom inside it (axis units of the 100 x 60 canvas)."""
    fig.add_shape(type="rect", x0=x0, x1=x1, y0=14, y1=57, fillcolor=fill,
                  line={"color": line, "width": 2}, layer="below")
    fig.add_annotation(x=(x0 + x1) / 2, y=55, text=title, showarrow=False, font={"size": 12})
    step = 38 / max(1, len(labels))
    for k, text in enumerate(labels):
        y1 = 52 - k * step
        _box(fig, x0 + 2, x1 - 2, y1 - step + 1.2, y1, text, fill="#ffffff", line=line, size=10)


def architecture_figure(rows: list[list[str]], config, *, title: str):
    """Block diagram of the run's STS-GCN with the shapes :func:`architecture_rows` recorded:
    reach in, encoder layers, latent, decoder layers, frames out and, for the autoregressive
    model, the rollout loop that feeds each 30 generated frames back ``config.rollout_steps``
    times (Lee & Spiers Fig. 2); the one-shot model's decoder gives all 120 frames in one pass.

    Parameters
    ----------
    rows : output of :func:`architecture_rows` (module, input shape, output shape, calls,
        parameters).
    config : drinklib.learn.model.ModelConfig
        The run's model config (``name``, ``rollout_steps``, ``template``,
        ``dct_coefficients``).
    title : str

    Returns
    -------
    plotly Figure on a 100 x 60 canvas (axes hidden): shapes are boxes, annotations the text.
    """
    encoder = [r for r in rows if ".encoder." in r[0]]
    decoder = [r for r in rows if ".decoder." in r[0]]
    whole = rows[-1]
    autoregressive = config.name == "ar-stsgcn"
    rollout_steps = config.rollout_steps
    fig = go.Figure()
    fig.add_trace(go.Scatter(x=[0, 100], y=[0, 60], mode="markers", marker={"opacity": 0},
                             hoverinfo="skip", showlegend=False))
    _box(fig, 1, 14, 30, 42, f"<b>reach</b><br>30 frames<br>{whole[1]}<br>(B, T, V, xyz) m",
         fill="#f0f0f0")
    _arrow(fig, 14, 36, 18, 36)
    _stage_panel(fig, 18, 44, "<b>STS-GCN encoder</b> (space-time graph conv.)",
                 [f"GCN layer {k + 1}: {shape_in} -> {shape_out}<br>{params} parameters"
                  for k, (_, shape_in, shape_out, _, params) in enumerate(encoder)],
                 fill="#deebf7", line="#3182bd")
    _arrow(fig, 44, 36, 48, 36)
    _box(fig, 48, 58, 30, 42, f"<b>latent</b><br>{encoder[-1][2] if encoder else ''}<br>"
         "(B, C, T, V)", fill="#f0f0f0")
    _arrow(fig, 58, 36, 62, 36)
    _stage_panel(fig, 62, 84, "<b>TCN decoder</b> (time as channels)",
                 [f"TCN layer {k + 1}: {shape_out}<br>{params} parameters"
                  for k, (_, _, shape_out, _, params) in enumerate(decoder)],
                 fill="#fee6ce", line="#e6550d")
    _arrow(fig, 84, 36, 87, 36)
    if autoregressive:
        _box(fig, 87, 99, 30, 42, "<b>next 30 frames</b><br>(B, 30, V, xyz) m", fill="#f0f0f0")
        # The rollout loop: output back to the input, drawn below the blocks.
        fig.add_shape(type="path", path="M 93,30 L 93,7 L 7.5,7 L 7.5,29.5",
                      line={"color": "#333333", "width": 2, "dash": "dot"})
        _arrow(fig, 7.5, 20, 7.5, 29.5)
        fig.add_annotation(x=50, y=9.5, showarrow=False, font={"size": 12},
                           text=f"<b>autoregressive rollout x {rollout_steps}</b>: the 30 "
                                f"generated frames are the next input; {rollout_steps} x 30 = "
                                f"{30 * rollout_steps}-frame drink {whole[2]} m")
    else:
        _box(fig, 87, 99, 30, 42, f"<b>the drink</b><br>{whole[2]}<br>(B, T, V, xyz) m",
             fill="#f0f0f0")
        extras = [f"template: {config.template}"] if config.template != "none" else []
        extras += [f"{config.dct_coefficients} DCT coefficients"] if config.dct_coefficients else []
        fig.add_annotation(x=50, y=9.5, showarrow=False, font={"size": 12},
                           text="<b>one pass</b> (no rollout): the decoder gives all "
                                f"{whole[2].split(',')[1].strip()} frames at once"
                                + (f"; {', '.join(extras)} (ModelConfig)" if extras else ""))
    fig.add_annotation(x=50, y=3, showarrow=False, font={"size": 11, "color": "#555555"},
                       text=f"{whole[4].removesuffix(' total')} parameters in total; B batch, C channels, T frames, V = 4 joints "
                            "(shoulder, elbow, wrist, hand); shapes recorded with forward hooks")
    fig.update_xaxes(visible=False, range=[0, 100])
    fig.update_yaxes(visible=False, range=[0, 60])
    fig.update_layout(title=title, plot_bgcolor="white", margin={"l": 10, "r": 10, "t": 50, "b": 10},
                      height=620)
    return fig


FIG3_TRIALS = 3
"""Held-out trials drawn in Fig. 3 (spread over the held-out set)."""
METHOD_NAMES = {"ar-stsgcn": "AR STS-GCN", "stsgcn-oneshot": "one-shot STS-GCN", "simlpe": "siMLPe",
                "hold-last-pose": "hold last pose", "mean-template": "mean training drink",
                "knn-template": "k-NN template", "body-scaled-template": "body-scaled template",
                "nearest-neighbour": "nearest demonstration", "promp": "ProMP", "dmp": "DMP"}
"""Readable names of the method ids of :func:`drinklib.learn.evaluate.evaluate_run`."""


def drink_projections_figure(paths, *, title: str, note: str = "", frame: str = "body frame",
                             forward=(1.0, 0.0, 0.0)) -> go.Figure:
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
    return plots.projections_figure(groups, splits=splits, frame=frame, forward=forward,
                                    height=560, title=title, note=note)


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
        raise DataError(run.run_dir / "config.json", "no held-out trial in the dataset",
                        expected="a run trained on this dataset with a test set")
    # One trial per held-out participant first (their first trial), then further trials.
    firsts = [held[ds.participant[held] == p][0] for p in dict.fromkeys(ds.participant[held])]
    pick = np.array(list(dict.fromkeys([*firsts, *held]))[:FIG3_TRIALS])
    paths = human_space_paths(ds, generated[pick], index=pick, human_label="human demonstration")
    trials = ", ".join(str(t) for t in ds.trial_ids[pick])
    return drink_projections_figure(
        paths, title=f"Fig. 3: GNN vs joint-space IK vs straight line vs human; {tag}",
        note=f"<br>held-out trials {trials}; legend: median closed hysteresis of these trials")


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
            errors = errors_mm(pred, true).mean(axis=(1, 2))
            name = METHOD_NAMES.get(method, method)
            name += " (model)" if method == result["model"]["name"] else ""
            target = per_trial.setdefault(name, {})
            for person, e in zip(people[fresh], errors[fresh]):
                target.setdefault(str(person), []).append(float(e))
        seen |= set(people.tolist())
    return {m: {p: float(np.mean(v)) for p, v in sorted(by.items())} for m, by in per_trial.items()}


def make_figures(out_dir, run_dir=None, data_path=None, *, smoke: bool = False, seed: int = 0,
                 work_dir=None, results_runs=None, results_data=None,
                 crossval_json=None) -> list[FigureEntry]:
    """Write every figure and ``README.md`` (the index) into ``out_dir``.

    Parameters
    ----------
    out_dir : Path
    run_dir, data_path : Path, optional
        A trained run and the dataset NPZ it was trained on. Default: :func:`default_run` in
        ``work_dir``.
    smoke : bool
        Tiny default run (tests).
    seed : int
    work_dir : Path, optional
        Where the default run goes; default :data:`DEFAULT_WORK_DIR` (under ``outputs/``, which
        git ignores: the synthetic CSVs and the run do not belong in ``figures/``).
    results_runs : sequence of Path, optional
        Runs whose held-out participants the results figure shows (e.g. the folds of a
        participant cross-fit on UE-ADL); default ``[run_dir]``.
    results_data : Path, optional
        The dataset ``results_runs`` were trained on; default ``data_path``.
    crossval_json : Path, optional
        A ``crossval.json`` (:func:`drinklib.learn.crossval.crossval`): adds the accuracy /
        naturalness figure. Read before any figure is made, so a bad file writes nothing.

    Returns
    -------
    list of FigureEntry, in index order.
    """
    torch.set_num_threads(1)
    crossval_result = read_result(crossval_json) if crossval_json is not None else None
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    work = Path(work_dir) if work_dir else DEFAULT_WORK_DIR / ("smoke" if smoke else "full")
    if run_dir is None or data_path is None:
        run_dir, data_path = default_run(work, smoke=smoke, seed=seed)
    run = load_run(run_dir)
    synthetic = bool(load_dataset(data_path).synthetic.any())
    data = "SYNTHETIC" if synthetic else "real (UE-ADL)"
    tag = "SYNTHETIC data" if synthetic else "real UE-ADL data"
    # The motion source of Fig. 1 and 3 is the app's: a landmarks run on the same data.
    digest = load_dataset(data_path).data_hash[:12]
    app = BottleApp(cached_landmark_run(data_path, work / f"landmarks_run_{digest}",
                                        smoke=smoke, seed=seed))
    entries = []
    with _kaleido():
        start = time.perf_counter()
        state = app.update((0.0, 0.0))
        fig = human_figure(app, state)
        fig.update_layout(title_text=f"Fig. 1a: reach and drink generated from the landmarks, "
                                f"body frame; model trained on {tag}")
        entries.append(_write(fig, out, "fig1_human_space", "Centre bottle: the whole motion "
                              "the landmark generator makes from rest position, bottle, mouth "
                              "and segment lengths, arm skeleton at onset, grasp, mid-drink and "
                              "release (body frame).",
                              data, start))
        start = time.perf_counter()
        fig = robot_figure(app, state)
        verdict = state.robot.verdict.split(":")[0]
        fig.update_layout(title_text=f"Fig. 1b: retargeted UR5e motion, safety verdict {verdict}")
        entries.append(_write(fig, out, "fig1_robot_space", "The same motion retargeted onto the "
                              "UR5e (tool path, link chain at four frames) with the safety "
                              "verdict (robot base frame).", data, start))
        start = time.perf_counter()
        fig = speed_figure(state)
        fig.update_layout(title_text=f"Fig. 1c: speed profiles (human hand, UR5e tool point); {tag}")
        entries.append(_write(fig, out, "fig1_speed", "Hand speed of reach + generated drink "
                              "and tool-point speed of the retargeted UR5e motion.", data, start,
                              height=450))
        start = time.perf_counter()
        kind = ("autoregressive" if run.model.config.name == "ar-stsgcn" else "one-shot")
        fig = architecture_figure(architecture_rows(run), run.model.config,
                                  title=f"Fig. 2: the {kind} STS-GCN of run {run.name}")
        entries.append(_write(fig, out, "fig2_architecture", "Block diagram of the run's model: "
                              "encoder and decoder layers with the tensor shapes recorded by "
                              "forward hooks, and the 4x autoregressive rollout (or the "
                              "one-shot model's single pass).", data, start, width=1200,
                              height=620))
        start = time.perf_counter()
        fig = fig3_projections(run, load_dataset(data_path), tag=tag)
        entries.append(_write(fig, out, "fig3_gnn_vs_joint_space", "Drink hand paths (grasp -> "
                              "mouth -> release) of several held-out trials: the human "
                              "demonstration, the GNN, joint-space IK interpolation and the "
                              "straight line through the same key poses, in the sagittal and "
                              "frontal planes, the hysteresis loop shaded and its median area "
                              "in the legend (body frame).", data, start, width=1200,
                              height=int(fig.layout.height)))
        meshcat_html = _meshcat_animation(app, state, out, tag=tag)
        start = time.perf_counter()
        runs = list(results_runs) if results_runs else [run_dir]
        results_path = Path(results_data) if results_data else Path(data_path)
        per_participant = held_out_mpjpe(runs, results_path)
        # The numbers behind the figure, for the README and anyone re-plotting them.
        atomic_write_text(out / "results_per_participant.json", json.dumps(
            {"data": str(results_path), "runs": [str(r) for r in runs],
             "unit": "mm, MPJPE over the 120-frame drink, mean over each participant's held-out "
                     "trials", "mpjpe_mm": per_participant}, indent=2) + "\n")
        results_tag = ("SYNTHETIC data" if load_dataset(results_path).synthetic.any()
                       else "real UE-ADL data")
        n_people = len(next(iter(per_participant.values())))
        fig = plots.spread_figure(per_participant, y_title="MPJPE (mm), 120-frame drink",
                                  title=f"Results: held-out MPJPE per participant ({n_people} "
                                        f"participants, {len(runs)} run(s)); {results_tag}")
        entries.append(_write(fig, out, "results_table", "MPJPE of the model and every baseline "
                              "on held-out trials: one point per held-out participant (mean "
                              "over their trials), the mean and its 95 % t-interval across "
                              f"participants ({results_path.name}, {len(runs)} run(s)).",
                              "SYNTHETIC" if results_tag.startswith("SYN") else "real (UE-ADL)",
                              start, width=1100, height=520))
        if crossval_result is not None:
            start = time.perf_counter()
            synthetic_cv = crossval_result["data"].get("synthetic", True)
            entries.append(_write(
                tradeoff_figure(crossval_result), out, "accuracy_vs_naturalness",
                "Accuracy against naturalness on unseen participants: MPJPE and the "
                "human-vs-method discriminator of the model at each texture weight (same "
                "weights), of the k-NN template with the same texture, and of every other "
                f"method (`{Path(crossval_json)}`).",
                "SYNTHETIC" if synthetic_cv else "real (UE-ADL)", start, width=1000, height=650))
    write_index(entries, out, run_dir=Path(run_dir), data_path=Path(data_path), smoke=smoke,
                meshcat_html=meshcat_html, results_runs=runs, results_data=results_path)
    return entries


MESHCAT_HTML = "ur5e_drinking_meshcat.html"


def _meshcat_animation(app, state, out: Path, *, tag: str) -> Path:
    """The retargeted UR5e motion of ``state`` as meshcat's self-contained animation page,
    titled, with the data label (``tag``) and a legend of what is drawn.

    The meshcat server is started on 127.0.0.1 only for the export and stopped right after.
    """
    trajectory = state.robot.retarget.trajectory
    with MeshcatServer() as server:
        vis = server.visualizer()
        show_trajectory(vis, app.robot, app.scene, trajectory.t, trajectory.q,
                        bottle=state.robot.bottle_grasp_xyz,
                        paths={"generated tool path": (state.robot.retarget.tool_xyz, 0x1f77b4)})
        path = save_static_html(vis, out, MESHCAT_HTML)
    title = "UR5e drinking motion (Fig. 1b animated)"
    legend = (f"<b>{escape(title)}</b><br>{escape(tag)}; {escape(state.generator_label)}<br>"
              "<span style='color:#1f77b4'>&#9644;</span> generated tool path &nbsp; "
              "bottle: the blue cylinder (grey: the other grid positions) &nbsp; red: the mouth "
              "&nbsp; press play in the Animations panel")
    page = path.read_text()
    page = page.replace("<head>", f"<head><title>{escape(title)}</title>", 1)
    page = page.replace("<body>", "<body><div style='position:fixed;top:8px;left:8px;z-index:10;"
                        "background:rgba(255,255,255,0.85);padding:6px 10px;font:14px sans-serif;"
                        f"border-radius:4px'>{legend}</div>", 1)
    atomic_write_text(path, page)
    print(f"{path}  (meshcat animation)")
    return path


def notebook_sources(stem: str, notebooks_dir=None) -> list[str]:
    """Names of the notebooks (``notebooks/*.py``) whose source mentions ``stem``.

    Parameters
    ----------
    stem : str
        A figure file name without suffix.
    notebooks_dir : Path, optional
        Default: ``notebooks/`` beside the ``drinklib`` package (a source checkout).
    """
    root = Path(notebooks_dir) if notebooks_dir else Path(__file__).resolve().parents[1] / "notebooks"
    return sorted(nb.name for nb in root.glob("[0-9][0-9]_*.py")
                  if stem in nb.read_text(encoding="utf-8"))


def write_index(entries, out_dir, *, run_dir: Path, data_path: Path, smoke: bool,
                notebooks_dir=None, meshcat_html: Path | None = None, results_runs=(),
                results_data: Path | None = None) -> Path:
    """Write ``<out_dir>/README.md``: one row per figure (file, what it shows, maker, data).

    Figures in ``out_dir`` that :func:`make_figures` did not write (notebooks write theirs there
    through their ``FIGURES_DIR`` parameter) get a second table naming the notebook whose source
    mentions the file, so the index covers the whole directory.
    """
    out = Path(out_dir)
    lines = ["# Figures", "",
             "Regenerate with `make figures` (= `drinklib figures --out figures`; the `Makefile` "
             "shows the arguments that made the committed ones). Made from run "
             f"`{run_dir}` trained on `{data_path}`" + (" (smoke setting: tiny run)" if smoke else "")
             + (f"; the results figure from {len(results_runs)} run(s) "
                f"(`{'`, `'.join(str(r) for r in results_runs)}`) on `{results_data}`"
                if results_runs else "")
             + ". Each figure exists as PNG (2x scale), SVG (vector) and interactive HTML, which "
             "loads `plotly.min.js` from this directory (works offline). The numbers behind the "
             "results figure: `results_per_participant.json`.", "",
             "| file | shows | made by | data |", "|---|---|---|---|"]
    for e in entries:
        lines.append(f"| `{e.stem}.png`, `.svg`, `.html` | {e.shows} | `drinklib figures` "
                     f"(`drinklib.app.figures.make_figures`) | {e.data} |")
    if meshcat_html is not None:
        lines.append(f"| `{Path(meshcat_html).name}` | The retargeted UR5e drinking motion of "
                     "Fig. 1b animated in meshcat (UR5e meshes, table, bottle, tool path); a "
                     "self-contained page. | `drinklib figures` (`drinklib.robot.meshcat_view`) "
                     f"| {entries[0].data if entries else ''} |")
    ours = {e.stem for e in entries}
    others = sorted(p.stem for p in out.glob("*.png") if p.stem not in ours)
    if others:
        lines += ["", "Figures the notebooks write here (run the notebook with "
                  "`FIGURES_DIR` set to this directory to regenerate them; see the notebook for "
                  "what each shows and on which data):", "", "| file | made by |", "|---|---|"]
        for stem in others:
            makers = notebook_sources(stem, notebooks_dir)
            maker = ", ".join(f"`notebooks/{m}`" for m in makers) or "not known to this index"
            lines.append(f"| `{stem}.png` | {maker} |")
    lines += ["", "The interactive version of Fig. 1 is `notebooks/06_interactive_bottle.py`.", ""]
    path = out / "README.md"
    atomic_write_text(path, "\n".join(lines))
    return path


def png_size(path) -> tuple[int, int]:
    """(width, height) in pixels from a PNG file's IHDR chunk.

    Raises
    ------
    DataError
        Not a PNG (signature or IHDR missing).
    """
    head = Path(path).read_bytes()[:24]
    if head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise DataError(path, "not a PNG file (bad signature / no IHDR chunk)",
                        expected="a PNG written by kaleido")
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
