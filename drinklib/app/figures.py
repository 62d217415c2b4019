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
from collections.abc import Callable
from dataclasses import dataclass
from html import escape
from pathlib import Path

import kaleido
import numpy as np
import plotly.graph_objects as go
import torch

from drinklib.analysis.comparison import metrics_long
from drinklib.analysis.drink_paths import generate_held_out, human_space_paths
from drinklib.app.architecture_figure import architecture_figure, architecture_rows
from drinklib.app.bottle_app import BottleApp
from drinklib.app.bottle_view import human_figure, robot_figure, speed_figure
from drinklib.app.workflows import cached_landmark_run, default_run
from drinklib.conventions import N_REACH
from drinklib.errors import DataError
from drinklib.fileio import FileSet, atomic_write_text, check_writable_target
from drinklib.learn.evaluate import evaluate_run, mpjpe_mm
from drinklib.learn.run import load_run
from drinklib.prep.dataset import load_dataset
from drinklib.robot.meshcat_view import MeshcatServer, save_static_html, show_trajectory
from drinklib.studies.results import CrossvalResult, read_crossval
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


def _write(
    fig,
    out: Path,
    stem: str,
    shows: str,
    data: str,
    start: float,
    *,
    width: int = 900,
    height: int = 700,
) -> FigureEntry:
    png, html = plots.write_figure(fig, out, stem, width=width, height=height)
    return FigureEntry(
        stem=stem, shows=shows, data=data, png=png, html=html, seconds=time.perf_counter() - start
    )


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


def _label(ds) -> tuple[str, str]:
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
        f"{_label(f.results_ds)[1]}",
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
        data=lambda f: _label(f.results_ds)[0],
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


def _inputs(
    run_dir,
    data_path,
    *,
    smoke: bool,
    seed: int,
    work: Path,
    results_runs,
    results_data,
    crossval_json,
) -> FigureInputs:
    """Load and check every input; the cheap checks (the crossval file, the held-out trials)
    come before the landmarks run for the app is trained."""
    crossval = read_crossval(crossval_json) if crossval_json is not None else None
    if run_dir is None or data_path is None:
        run_dir, data_path = default_run(work, smoke=smoke, seed=seed)
    run_dir, data_path = Path(run_dir), Path(data_path)
    ds = load_dataset(data_path)
    runs = list(results_runs) if results_runs else [run_dir]
    results_path = Path(results_data) if results_data else data_path
    data, tag = _label(ds)
    return FigureInputs(
        run=load_run(run_dir),
        run_dir=run_dir,
        data_path=data_path,
        ds=ds,
        data=data,
        tag=tag,
        runs=runs,
        results_path=results_path,
        results_ds=ds if results_path == data_path else load_dataset(results_path),
        per_participant=held_out_mpjpe(runs, results_path),
        crossval=crossval,
        crossval_json=Path(crossval_json) if crossval_json else None,
    )


def _with_app(inputs: FigureInputs, work: Path, *, smoke: bool, seed: int) -> None:
    """The motion source of Fig. 1: the app's landmarks run on the same data, centre bottle."""
    digest = inputs.ds.data_hash[:12]
    inputs.app = BottleApp(
        cached_landmark_run(
            inputs.data_path, work / f"landmarks_run_{digest}", smoke=smoke, seed=seed
        )
    )
    inputs.state = inputs.app.update((0.0, 0.0))


def make_figures(
    out_dir,
    run_dir=None,
    data_path=None,
    *,
    smoke: bool = False,
    seed: int = 0,
    work_dir=None,
    results_runs=None,
    results_data=None,
    crossval_json=None,
) -> list[FigureEntry]:
    """Write every figure of :data:`FIGURES` and ``README.md`` (the index) into ``out_dir``.

    All or nothing: every input is checked and every figure built before anything is written;
    the files (PNG, SVG, HTML, the meshcat page, ``results_per_participant.json``, the index)
    are then written into a hidden staging folder and moved into ``out_dir`` as one
    :class:`drinklib.fileio.FileSet`.

    Parameters
    ----------
    out_dir : Path
    run_dir, data_path : Path, optional
        A trained run and the dataset NPZ it was trained on. Default: :func:`default_run` in
        ``work_dir``.
    smoke : bool, tiny default run (tests).
    seed : int
    work_dir : Path, optional
        Where the default run goes; default :data:`DEFAULT_WORK_DIR` (under ``outputs/``, which
        git ignores: the synthetic CSVs and the run do not belong in ``figures/``).
    results_runs : sequence of Path, optional
        Runs whose held-out participants the results figure shows (e.g. the folds of a
        participant cross-fit on UE-ADL); default ``[run_dir]``.
    results_data : Path, optional, the dataset ``results_runs`` were trained on; default
        ``data_path``.
    crossval_json : Path, optional
        A ``crossval.json`` (:func:`drinklib.studies.crossval.crossval`): adds the accuracy /
        naturalness figure.

    Returns
    -------
    list of FigureEntry, in index order (paths in ``out_dir``).

    Raises
    ------
    DataError
        A bad input (a crossval.json without what the figure reads, a run without held-out
        trials in the dataset, ...); nothing is written then.
    """
    torch.set_num_threads(1)
    out = Path(out_dir)
    check_writable_target(out, folder=True)
    work = Path(work_dir) if work_dir else DEFAULT_WORK_DIR / ("smoke" if smoke else "full")
    inputs = _inputs(
        run_dir,
        data_path,
        smoke=smoke,
        seed=seed,
        work=work,
        results_runs=results_runs,
        results_data=results_data,
        crossval_json=crossval_json,
    )
    _with_app(inputs, work, smoke=smoke, seed=seed)
    built = []
    for spec in FIGURES:
        if spec.wanted(inputs):
            start = time.perf_counter()
            built.append((spec, spec.build(inputs), time.perf_counter() - start))
    with FileSet() as files:
        stage = files.stage_directory(out)
        entries = _write_all(built, inputs, stage, out)
        meshcat_html = _meshcat_animation(inputs.app, inputs.state, stage, tag=inputs.tag)
        files.write(
            out / "results_per_participant.json",
            json.dumps(
                {
                    "data": str(inputs.results_path),
                    "runs": [str(r) for r in inputs.runs],
                    "unit": "mm, MPJPE over the 120-frame drink, mean over each participant's held-out "
                    "trials",
                    "mpjpe_mm": inputs.per_participant,
                },
                indent=2,
            )
            + "\n",
        )
        write_index(
            entries,
            stage,
            run_dir=inputs.run_dir,
            data_path=inputs.data_path,
            smoke=smoke,
            meshcat_html=meshcat_html,
            results_runs=inputs.runs,
            results_data=inputs.results_path,
            listed_dir=out,
        )
    print(f"{out / MESHCAT_HTML}  (meshcat animation)")
    return entries


def _write_all(built: list, inputs: FigureInputs, stage: Path, out: Path) -> list[FigureEntry]:
    """Write the built figures into ``stage`` (one kaleido Chromium for all PNGs); the entries
    name their paths in ``out``, where the file set moves them."""
    entries = []
    with _kaleido():
        for spec, fig, seconds in built:
            start = time.perf_counter()
            height = spec.height if spec.height is not None else int(fig.layout.height)
            png, html = plots.write_figure(fig, stage, spec.stem, width=spec.width, height=height)
            entries.append(
                FigureEntry(
                    stem=spec.stem,
                    shows=spec.caption(inputs),
                    data=spec.data(inputs),
                    png=out / png.name,
                    html=out / html.name,
                    seconds=seconds + time.perf_counter() - start,
                )
            )
    return entries


MESHCAT_HTML = "ur5e_drinking_meshcat.html"


def _meshcat_animation(app, state, out: Path, *, tag: str) -> Path:
    """The retargeted UR5e motion of ``state`` as meshcat's self-contained animation page in
    ``out``, titled, with the data label (``tag``) and a legend of what is drawn.

    The meshcat server is started on 127.0.0.1 only for the export and stopped right after.
    """
    trajectory = state.robot.retarget.trajectory
    with MeshcatServer() as server:
        vis = server.visualizer()
        show_trajectory(
            vis,
            app.robot,
            app.scene,
            trajectory.t,
            trajectory.q,
            bottle=state.robot.bottle_grasp_xyz,
            paths={"generated tool path": (state.robot.retarget.tool_xyz, 0x1F77B4)},
        )
        path = save_static_html(vis, out, MESHCAT_HTML)
    title = "UR5e drinking motion (Fig. 1b animated)"
    legend = (
        f"<b>{escape(title)}</b><br>{escape(tag)}; {escape(state.generator_label)}<br>"
        "<span style='color:#1f77b4'>&#9644;</span> generated tool path &nbsp; "
        "bottle: the blue cylinder (grey: the other grid positions) &nbsp; red: the mouth "
        "&nbsp; press play in the Animations panel"
    )
    page = path.read_text()
    page = page.replace("<head>", f"<head><title>{escape(title)}</title>", 1)
    page = page.replace(
        "<body>",
        "<body><div style='position:fixed;top:8px;left:8px;z-index:10;"
        "background:rgba(255,255,255,0.85);padding:6px 10px;font:14px sans-serif;"
        f"border-radius:4px'>{legend}</div>",
        1,
    )
    atomic_write_text(path, page)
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
    root = (
        Path(notebooks_dir) if notebooks_dir else Path(__file__).resolve().parents[1] / "notebooks"
    )
    return sorted(
        nb.name for nb in root.glob("[0-9][0-9]_*.py") if stem in nb.read_text(encoding="utf-8")
    )


def write_index(
    entries,
    out_dir,
    *,
    run_dir: Path,
    data_path: Path,
    smoke: bool,
    notebooks_dir=None,
    meshcat_html: Path | None = None,
    results_runs=(),
    results_data: Path | None = None,
    listed_dir=None,
) -> Path:
    """Write ``<out_dir>/README.md``: one row per figure (file, what it shows, maker, data).

    Figures in ``listed_dir`` (default ``out_dir``; the final folder when ``out_dir`` is a
    staging folder) that :func:`make_figures` did not write (notebooks write theirs there
    through their ``FIGURES_DIR`` parameter) get a second table naming the notebook whose source
    mentions the file, so the index covers the whole directory.
    """
    out = Path(out_dir)
    listed = Path(listed_dir) if listed_dir is not None else out
    lines = [
        "# Figures",
        "",
        "Regenerate with `make figures` (= `drinklib figures --out figures`; the `Makefile` "
        "shows the arguments that made the committed ones). Made from run "
        f"`{run_dir}` trained on `{data_path}`"
        + (" (smoke setting: tiny run)" if smoke else "")
        + (
            f"; the results figure from {len(results_runs)} run(s) "
            f"(`{'`, `'.join(str(r) for r in results_runs)}`) on `{results_data}`"
            if results_runs
            else ""
        )
        + ". Each figure exists as PNG (2x scale), SVG (vector) and interactive HTML, which "
        "loads `plotly.min.js` from this directory (works offline). The numbers behind the "
        "results figure: `results_per_participant.json`.",
        "",
        "| file | shows | made by | data |",
        "|---|---|---|---|",
    ]
    for e in entries:
        lines.append(
            f"| `{e.stem}.png`, `.svg`, `.html` | {e.shows} | `drinklib figures` "
            f"(`drinklib.app.figures.make_figures`) | {e.data} |"
        )
    if meshcat_html is not None:
        lines.append(
            f"| `{Path(meshcat_html).name}` | The retargeted UR5e drinking motion of "
            "Fig. 1b animated in meshcat (UR5e meshes, table, bottle, tool path); a "
            "self-contained page. | `drinklib figures` (`drinklib.robot.meshcat_view`) "
            f"| {entries[0].data if entries else ''} |"
        )
    ours, known = {e.stem for e in entries}, {spec.stem for spec in FIGURES}
    stale = sorted(p.stem for p in listed.glob("*.png") if p.stem in known - ours)
    if stale:  # e.g. the trade-off figure of an earlier call with --crossval
        lines += [
            "",
            "Left from an earlier `drinklib figures` call and not remade by this one "
            "(its inputs were not given this time; run, data and caption are the earlier "
            "call's): " + ", ".join(f"`{stem}.png`" for stem in stale) + ".",
        ]
    others = sorted(p.stem for p in listed.glob("*.png") if p.stem not in known)
    if others:
        lines += [
            "",
            "Figures the notebooks write here (run the notebook with "
            "`FIGURES_DIR` set to this directory to regenerate them; see the notebook for "
            "what each shows and on which data):",
            "",
            "| file | made by |",
            "|---|---|",
        ]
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
        raise DataError(
            path,
            "not a PNG file (bad signature / no IHDR chunk)",
            expected="a PNG written by kaleido",
        )
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
