"""``drinklib figures``: regenerate the paper's figures (PNG + HTML) and their index.

Every figure is made by the library functions the notebooks use, from one trained run (a run
directory and the dataset it was trained on) or, when none is given, from a default run trained
on the SYNTHETIC protocol with the public commands (``synth`` -> ``preprocess`` -> ``train``,
as ``drinklib demo`` does; ``smoke=True`` makes it tiny). Figures:

* ``fig1_human_space`` / ``fig1_robot_space`` / ``fig1_speed`` -- the pipeline overview panels
  of Lee & Spiers Fig. 1 for the centre bottle: reach (synthetic reach heuristic of
  :mod:`drinklib.app.bottle_app`) and generated drink in the body frame, the retargeted UR5e motion,
  and the speed profiles.
* ``fig2_architecture`` -- the tensor shapes through the autoregressive STS-GCN (Fig. 2),
  recorded with forward hooks on the run's model (not typed in).
* ``fig3_gnn_vs_joint_space`` -- Fig. 3: the GNN tool path vs joint-space IK interpolation with
  a trapezoidal velocity profile between the same key poses, UR5e base frame.
* ``results_table`` -- MPJPE of the model and the baselines on the run's held-out trials
  (:func:`drinklib.learn.evaluate.evaluate_run`).

``figures/README.md`` lists each file, what it shows, the command that made it and whether the
data are synthetic.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass
from pathlib import Path

from drinklib.fileio import atomic_write_text

SMOKE_PROTOCOL = {"participants": 2, "demos": 1, "epochs": 2}
FULL_PROTOCOL = {"participants": 5, "demos": 10, "epochs": 60}
DEFAULT_WORK_DIR = Path("outputs") / "figures_run"
"""Relative to the working directory (the repository root under ``make figures``)."""
HELD_OUT_BOTTLE = 4
"""The default run holds out this bottle grid index, like ``drinklib demo``."""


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


def default_run(work_dir, *, smoke: bool = False, seed: int = 0) -> tuple[Path, Path]:
    """Train the default run on the SYNTHETIC protocol (skipped when it is already there).

    Parameters
    ----------
    work_dir : Path
        Receives ``synthetic/``, ``synth.npz`` and ``run/``.
    smoke : bool
        Tiny protocol and 2 epochs (seconds, for tests): :data:`SMOKE_PROTOCOL`.
    seed : int

    Returns
    -------
    (run directory, dataset NPZ)
    """
    from drinklib.cli import main

    work = Path(work_dir)
    p = SMOKE_PROTOCOL if smoke else FULL_PROTOCOL
    data, run = work / "synth.npz", work / "run"
    steps = []
    if not data.is_file():
        steps += [["synth", "--out", str(work / "synthetic"), "--seed", str(seed),
                   "--participants", str(p["participants"]), "--demos", str(p["demos"])],
                  ["preprocess", "--source", "metamotion", "--input", str(work / "synthetic"),
                   "--out", str(data), "--no-progress"]]
    if not (run / "model.pt").is_file():
        steps.append(["train", "--data", str(data), "--out", str(run), "--seed", str(seed),
                      "--epochs", str(p["epochs"]), "--holdout-bottles", str(HELD_OUT_BOTTLE),
                      "--quiet"])
    for step in steps:
        code = main(step)
        if code:
            raise RuntimeError(f"'drinklib {' '.join(step)}' exited with {code}")
    return run, data


@contextlib.contextmanager
def _kaleido():
    """One kaleido Chromium for all PNGs (about 1-2 s a 3D PNG instead of a start per PNG)."""
    import warnings

    import kaleido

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
    from drinklib.viz.plots import write_figure

    png, html = write_figure(fig, out, stem, width=width, height=height)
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
    import torch

    from drinklib.learn.model import count_parameters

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


def make_figures(out_dir, run_dir=None, data_path=None, *, smoke: bool = False, seed: int = 0,
                 work_dir=None) -> list[FigureEntry]:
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

    Returns
    -------
    list of FigureEntry, in index order.
    """
    import torch

    from drinklib.viz import plots
    from drinklib.analysis.comparison import fig3_figure
    from drinklib.prep.dataset import load_dataset
    from drinklib.learn.evaluate import evaluate_run
    from drinklib.app.bottle_app import BottleApp
    from drinklib.robot.ik_baselines import joint_space_baseline
    from drinklib.learn.train import load_run

    torch.set_num_threads(1)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if run_dir is None or data_path is None:
        work = Path(work_dir) if work_dir else DEFAULT_WORK_DIR / ("smoke" if smoke else "full")
        run_dir, data_path = default_run(work, smoke=smoke, seed=seed)
    run = load_run(run_dir)
    synthetic = bool(load_dataset(data_path).synthetic.any())
    data = "SYNTHETIC" if synthetic else "real (UE-ADL)"
    tag = "SYNTHETIC data" if synthetic else "real UE-ADL data"
    app = BottleApp(run)
    entries = []
    with _kaleido():
        start = time.perf_counter()
        state = app.update((0.0, 0.0))
        fig = app.human_figure(state)
        fig.update_layout(title=f"Fig. 1a: reach (synthetic heuristic) and generated drink, "
                                f"body frame; model trained on {tag}")
        entries.append(_write(fig, out, "fig1_human_space", "Centre bottle: the SYNTHETIC "
                              "reach heuristic and the drink the model generates from it, arm "
                              "skeleton at onset, grasp, mid-drink and release (body frame).",
                              data, start))
        start = time.perf_counter()
        fig = app.robot_figure(state)
        verdict = state.robot.verdict.split(":")[0]
        fig.update_layout(title=f"Fig. 1b: retargeted UR5e motion, safety verdict {verdict}")
        entries.append(_write(fig, out, "fig1_robot_space", "The same motion retargeted onto the "
                              "UR5e (tool path, link chain at four frames) with the safety "
                              "verdict (robot base frame).", data, start))
        start = time.perf_counter()
        fig = app.speed_figure(state)
        fig.update_layout(title=f"Fig. 1c: speed profiles (human hand, UR5e tool point); {tag}")
        entries.append(_write(fig, out, "fig1_speed", "Hand speed of reach + generated drink "
                              "and tool-point speed of the retargeted UR5e motion.", data, start,
                              height=450))
        start = time.perf_counter()
        rows = architecture_rows(run)
        fig = plots.table_figure(["module", "input shape", "output shape", "calls", "parameters"],
                                 rows,
                                 title=f"Fig. 2: tensor shapes through {run.name} "
                                       "(forward hooks, one reach in)")
        entries.append(_write(fig, out, "fig2_architecture", "Tensor shapes (B, C, T, V) through "
                              "encoder and decoder layers of the trained model, recorded by "
                              "forward hooks.", data, start, width=1000,
                              height=int(fig.layout.height)))
        start = time.perf_counter()
        result = state.robot.retarget
        ik = joint_space_baseline(result, app.scene, app.robot)
        fig = fig3_figure(result.tool_xyz, ik.tool_xyz, frame="robot base frame",
                          markers={"bottle": state.robot.bottle_xyz,
                                   "mouth": state.robot.mouth_xyz},
                          title=f"Fig. 3: GNN vs joint-space IK (trapezoid) tool path; {tag}")
        entries.append(_write(fig, out, "fig3_gnn_vs_joint_space", "Tool path of the retargeted "
                              "GNN drink vs joint-space interpolation (trapezoidal velocity) "
                              "between the same key poses (robot base frame).", data, start))
        meshcat_html = _meshcat_animation(app, state, out)
        start = time.perf_counter()
        result = evaluate_run(run_dir, data_path)
        table = [[result["model"]["name"], f"{result['model']['mpjpe_mm']:.1f}"]]
        table += [[name, f"{v['mpjpe_mm']:.1f}"] for name, v in result["baselines"].items()]
        fig = plots.table_figure(["method", "MPJPE (mm, 120-frame drink)"], table,
                                 title=f"Results: {result['n_trials']} held-out trials; {tag}")
        entries.append(_write(fig, out, "results_table", "MPJPE over the whole generated drink "
                              "of the model and the baselines on the run's held-out trials.",
                              data, start, width=800, height=int(fig.layout.height)))
    write_index(entries, out, run_dir=Path(run_dir), data_path=Path(data_path), smoke=smoke,
                meshcat_html=meshcat_html)
    return entries


MESHCAT_HTML = "ur5e_drinking_meshcat.html"


def _meshcat_animation(app, state, out: Path) -> Path:
    """The retargeted UR5e motion of ``state`` as meshcat's self-contained animation page.

    The meshcat server is started on 127.0.0.1 only for the export and stopped right after.
    """
    from drinklib.robot.meshcat_view import MeshcatServer, save_static_html, show_trajectory

    trajectory = state.robot.retarget.trajectory
    with MeshcatServer() as server:
        vis = server.visualizer()
        show_trajectory(vis, app.robot, app.scene, trajectory.t, trajectory.q,
                        bottle=state.robot.bottle_xyz,
                        paths={"GNN tool path": (state.robot.retarget.tool_xyz, 0x1f77b4)})
        path = save_static_html(vis, out, MESHCAT_HTML)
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
                notebooks_dir=None, meshcat_html: Path | None = None) -> Path:
    """Write ``<out_dir>/README.md``: one row per figure (file, what it shows, maker, data).

    Figures in ``out_dir`` that :func:`make_figures` did not write (notebooks write theirs there
    through their ``FIGURES_DIR`` parameter) get a second table naming the notebook whose source
    mentions the file, so the index covers the whole directory.
    """
    out = Path(out_dir)
    lines = ["# Figures", "",
             "Regenerate with `make figures` (= `drinklib figures --out figures`). Made from run "
             f"`{run_dir}` trained on `{data_path}`" + (" (smoke setting: tiny run)" if smoke else "")
             + ". Each figure exists as PNG and as interactive HTML, which loads `plotly.min.js` "
             "from this directory (works offline).", "",
             "| file | shows | made by | data |", "|---|---|---|---|"]
    for e in entries:
        lines.append(f"| `{e.stem}.png`, `{e.stem}.html` | {e.shows} | `drinklib figures` "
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
    from drinklib.errors import DataError

    head = Path(path).read_bytes()[:24]
    if head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise DataError(path, "not a PNG file (bad signature / no IHDR chunk)",
                        expected="a PNG written by kaleido")
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
