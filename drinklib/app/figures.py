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
data are synthetic. The table of figures (:data:`FIGURES`: stem, caption, builder) and what they
are built from live in :mod:`drinklib.app.figure_specs`; this module loads the inputs, builds
and writes the figures and the index.
"""

from __future__ import annotations

import contextlib
import json
import time
import warnings
from dataclasses import dataclass
from html import escape
from pathlib import Path

import kaleido
import torch

from drinklib.app.bottle_app import BottleApp
from drinklib.app.figure_specs import (
    FIG3_TRIALS,
    FIGURES,
    METHOD_NAMES,
    FigureInputs,
    FigureSpec,
    data_label,
    drink_projections_figure,
    fig3_projections,
    held_out_mpjpe,
)
from drinklib.app.workflows import cached_landmark_run, default_run
from drinklib.errors import DataError
from drinklib.fileio import FileSet, atomic_write_text, check_writable_target
from drinklib.learn.run import load_run
from drinklib.prep.dataset import load_dataset
from drinklib.robot.meshcat_view import MeshcatServer, save_static_html, show_trajectory
from drinklib.studies.results import read_crossval
from drinklib.viz import plots

__all__ = [
    "DEFAULT_WORK_DIR",
    "FIG3_TRIALS",
    "FIGURES",
    "MESHCAT_HTML",
    "METHOD_NAMES",
    "FigureEntry",
    "FigureInputs",
    "FigureSpec",
    "drink_projections_figure",
    "fig3_projections",
    "held_out_mpjpe",
    "make_figures",
    "notebook_sources",
    "png_size",
    "write_index",
]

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
    data, tag = data_label(ds)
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
    built = _build_all(inputs)
    with FileSet() as files:
        entries = _write_outputs(files, built, inputs, out, smoke=smoke)
    print(f"{out / MESHCAT_HTML}  (meshcat animation)")
    return entries


def _build_all(inputs: FigureInputs) -> list[tuple[FigureSpec, object, float]]:
    """``(spec, figure, seconds to build it)`` of every wanted figure of :data:`FIGURES`."""
    built = []
    for spec in FIGURES:
        if spec.wanted(inputs):
            start = time.perf_counter()
            built.append((spec, spec.build(inputs), time.perf_counter() - start))
    return built


def _write_outputs(
    files: FileSet, built: list, inputs: FigureInputs, out: Path, *, smoke: bool
) -> list[FigureEntry]:
    """Stage every file of ``out`` in ``files``: the figures, the meshcat page,
    ``results_per_participant.json`` and the index; returns the figures' entries."""
    stage = files.stage_directory(out)
    entries = _write_all(built, inputs, stage, out)
    meshcat_html = _meshcat_animation(inputs.app, inputs.state, stage, tag=inputs.tag)
    files.write(
        out / "results_per_participant.json",
        json.dumps(
            {
                "data": str(inputs.results_path),
                "runs": [str(r) for r in inputs.runs],
                "unit": "mm, MPJPE over the 120-frame drink, mean over each participant's "
                "held-out trials",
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
    lines = _index_header(run_dir, data_path, smoke, results_runs, results_data)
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
    lines += _other_files_lines({e.stem for e in entries}, listed, notebooks_dir)
    lines += ["", "The interactive version of Fig. 1 is `notebooks/06_interactive_bottle.py`.", ""]
    path = out / "README.md"
    atomic_write_text(path, "\n".join(lines))
    return path


def _index_header(run_dir, data_path, smoke: bool, results_runs, results_data) -> list[str]:
    """The index's title, what made the figures, and the head of its table."""
    return [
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


def _other_files_lines(ours: set[str], listed: Path, notebooks_dir) -> list[str]:
    """Index lines for the PNGs in ``listed`` this call did not write: figures of an earlier
    call, then a table of the notebooks' figures with the notebook that mentions each."""
    lines = []
    known = {spec.stem for spec in FIGURES}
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
    return lines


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
