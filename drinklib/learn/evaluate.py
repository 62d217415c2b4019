"""Evaluation of trained runs against the baselines on unseen participants / bottle positions.

Errors are MPJPE in millimetres: the Euclidean distance between generated and true joint
positions (body frame), averaged over the 120 drink frames and 4 joints (``mpjpe_mm``), per
30-frame chunk (each chunk's own frames, *not* the running average up to that horizon — the
STS-GCN paper's "ms" numbers averaged up to the horizon), and per joint.

Protocols
---------
* :func:`evaluate_run` — one run on its held-out trials (or named participants); the baselines
  are fitted on exactly the run's training trials.
* :func:`cross_validate` — one AR run (+ the one-shot ablation) per split; splits from
  :func:`participant_splits` (leave-one-participant-out or k participant folds, for real
  UE-ADL data) or :func:`bottle_splits` (held-out bottle positions, for the synthetic grid).
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from drinklib.learn.baselines import TrainedRunBaseline, fit_baselines
from drinklib.conventions import MODEL_OUTPUT_FRAMES, N_REACH, NODE_NAMES, ROLLOUT_STEPS
from drinklib.prep.dataset import Dataset, load_dataset
from drinklib.errors import DataError
from drinklib.fileio import atomic_write, atomic_write_text
from drinklib.learn.train import TrainConfig, TrainedRun, load_run, train


def errors_mm(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """Per-trial, per-frame, per-joint Euclidean error.

    Parameters
    ----------
    pred, true : ndarray (B, 120, V, 3), metres.

    Returns
    -------
    ndarray (B, 120, V), millimetres.
    """
    return 1000.0 * np.linalg.norm(np.asarray(pred, float) - np.asarray(true, float), axis=-1)


def summarise(name: str, err: np.ndarray) -> dict:
    """JSON summary of an error array (B, 120, V) mm: overall, per 30-frame chunk, per joint."""
    chunks = err.reshape(len(err), ROLLOUT_STEPS, MODEL_OUTPUT_FRAMES, -1).mean(axis=(0, 2, 3))
    return {"name": name, "mpjpe_mm": float(err.mean()),
            "per_chunk_mm": [float(c) for c in chunks],
            "per_joint_mm": {n: float(e) for n, e in zip(NODE_NAMES, err.mean(axis=(0, 1)))}}


def _test_index(run: TrainedRun, ds: Dataset, participants) -> np.ndarray:
    if participants:
        present = set(ds.participant.tolist())
        absent = [p for p in participants if p not in present]
        if absent:
            raise DataError(ds.path, f"participant(s) {absent} not in the data",
                            column="participant", expected=f"some of {sorted(present)}")
        return np.flatnonzero(np.isin(ds.participant, list(participants)))
    index = np.asarray(run.config["test_trials"]["index"], dtype=np.int64)
    if len(index) == 0:
        raise DataError(run.run_dir / "config.json", "the run held out no trials",
                        column="test_trials",
                        expected="a run trained with held-out participants or bottles, "
                                 "or --participants")
    return index


def _training_dataset(run: TrainedRun) -> Dataset:
    """The dataset ``run`` was trained on, as its ``config.json`` records it (path + hash)."""
    recorded = run.config["data"]
    path = Path(recorded["path"])
    if not path.is_file():
        raise DataError(run.run_dir / "config.json", f"training dataset {path} not found",
                        column="data.path",
                        expected="the NPZ the run was trained on (the baselines are fitted on "
                                 "exactly its training trials)")
    train_ds = load_dataset(path)
    if train_ds.data_hash != recorded["hash"]:
        raise DataError(path, f"data hash {train_ds.data_hash[:12]}... differs from the one run "
                              f"{run.run_dir} was trained on ({recorded['hash'][:12]}...)",
                        expected="the unchanged training dataset")
    return train_ds


def evaluate_run(run_dir, data_path, participants=None, *, extra_runs=(),
                 return_predictions: bool = False) -> dict:
    """Evaluate a trained run and the baselines on held-out trials.

    Parameters
    ----------
    run_dir : str or Path
        Run directory from :func:`drinklib.learn.train.train`.
    data_path : str or Path
        The evaluation set: any NPZ of the dataset contract. When it is the run's own training
        dataset (same hash), the default test set is the run's held-out trials; any other
        dataset (e.g. recordings of people the run never saw) is evaluated whole. The baselines
        are always fitted on exactly the run's training trials, read from the training dataset
        the run recorded (``config.json`` ``data.path``, checked against ``data.hash``).
    participants : sequence of str, optional
        Evaluate on these participants' trials only.
    extra_runs : sequence of run directories
        Further trained runs reported as baselines (e.g. the one-shot ablation).
    return_predictions : bool
        Also return ``"_predictions"``: name -> (B, 120, 4, 3) metres, and ``"_index"``.

    Returns
    -------
    dict ``{"model": {"name", "mpjpe_mm", "per_chunk_mm", "per_joint_mm"},
    "baselines": {name: {...}}, "n_trials", "participants", "test_ids",
    "seen_in_training"}`` (``seen_in_training``: test trials the run trained on; 0 for an honest
    evaluation).

    Raises
    ------
    DataError
        The run's training dataset is missing or changed (when ``data_path`` is another
        dataset), or the test set is empty.
    """
    run = load_run(run_dir)
    ds = load_dataset(data_path)
    own_data = ds.data_hash == run.config["data"]["hash"]
    train_ds = ds if own_data else _training_dataset(run)
    train_idx = run.training_index
    if own_data:
        test = _test_index(run, ds, participants)
        seen = int(np.isin(test, train_idx).sum())
        test_set = (f"held-out bottle(s) {list(run.config['train_config']['holdout_bottles'])}"
                    if run.config["train_config"]["holdout_bottles"] and not participants
                    else "held-out participant(s)")
    else:
        test = _test_index(run, ds, participants) if participants else np.arange(len(ds))
        seen = int(np.isin(ds.trial_ids[test], train_ds.trial_ids[train_idx]).sum())
        test_set = f"dataset {ds.path.name} (not the run's training dataset)"
    reach, true = ds.joints[test, :N_REACH], ds.joints[test, N_REACH:]
    methods = {run.name: run.generate}
    for name, b in fit_baselines(train_ds.joints[train_idx], train_ds.events[train_idx]).items():
        methods[name] = b.predict
    for extra in extra_runs:
        b = TrainedRunBaseline(load_run(extra))
        methods[b.name] = b.predict
    preds = {name: f(reach) for name, f in methods.items()}
    scores = {name: summarise(name, errors_mm(p, true)) for name, p in preds.items()}
    result = {"model": scores.pop(run.name), "baselines": scores, "n_trials": int(len(test)),
              "participants": sorted(set(ds.participant[test].tolist())),
              "test_ids": ds.trial_ids[test].tolist(),
              "seen_in_training": seen, "test_set": test_set,
              "synthetic": bool(ds.synthetic[test].any())}
    if return_predictions:
        result["_predictions"] = preds
        result["_index"] = test
    return result


def participant_splits(ds: Dataset, n_folds: int | None = None) -> list[dict]:
    """Participant hold-out splits: leave-one-participant-out, or ``n_folds`` fixed folds.

    Folds are the sorted participants dealt round-robin (deterministic, no tuning on test).

    Returns
    -------
    list of {"name": str, "holdout_participants": tuple of str}
    """
    parts = sorted(set(ds.participant.tolist()))
    if n_folds is None or n_folds >= len(parts):
        return [{"name": p, "holdout_participants": (p,)} for p in parts]
    folds = [tuple(parts[i::n_folds]) for i in range(n_folds)]
    return [{"name": f"fold{i + 1}", "holdout_participants": f} for i, f in enumerate(folds)]


def bottle_splits(ds: Dataset) -> list[dict]:
    """One split per bottle grid position held out (synthetic 2-by-3 grid protocol).

    Raises
    ------
    DataError
        The dataset has no bottle grid (all ``bottle_index`` -1).
    """
    bottles = sorted(b for b in set(ds.bottle_index.tolist()) if b >= 0)
    if not bottles:
        raise DataError(ds.path, "no bottle grid positions", column="bottle_index",
                        expected="bottle indices >= 0")
    return [{"name": f"bottle{b}", "holdout_bottles": (b,)} for b in bottles]


def pool(results: list[dict]) -> dict:
    """Trial-weighted mean of several :func:`evaluate_run` results (same methods in each).

    Every trial has the same number of frames and joints, so the trial-weighted mean of per-split
    means equals the mean over all pooled test trials.
    """
    w = np.array([r["n_trials"] for r in results], float)
    w = w / w.sum()

    def avg(entries):
        return {"name": entries[0]["name"],
                "mpjpe_mm": float(sum(wi * e["mpjpe_mm"] for wi, e in zip(w, entries))),
                "per_chunk_mm": [float(x) for x in
                                 sum(wi * np.array(e["per_chunk_mm"]) for wi, e in zip(w, entries))],
                "per_joint_mm": {n: float(sum(wi * e["per_joint_mm"][n]
                                              for wi, e in zip(w, entries))) for n in NODE_NAMES}}

    return {"model": avg([r["model"] for r in results]),
            "baselines": {k: avg([r["baselines"][k] for r in results])
                          for k in results[0]["baselines"]},
            "n_trials": int(sum(r["n_trials"] for r in results)),
            "participants": sorted({p for r in results for p in r["participants"]}),
            "seen_in_training": int(sum(r["seen_in_training"] for r in results)),
            "synthetic": any(r["synthetic"] for r in results)}


def cross_validate(data_path, out_dir, config: TrainConfig, splits: list[dict], *,
                   ablation: bool = True, progress: bool = True) -> dict:
    """Train and evaluate one run per split; pool the results.

    Parameters
    ----------
    data_path : str or Path
        Dataset NPZ.
    out_dir : str or Path
        Gets ``<split>/ar`` (and ``<split>/oneshot``) run directories and ``cv.json``.
    config : TrainConfig
        Base config; each split overrides ``holdout_participants`` / ``holdout_bottles`` and
        ``model``.
    splits : list of dict
        From :func:`participant_splits` or :func:`bottle_splits`.
    ablation : bool
        Also train the one-shot STS-GCN per split and report it as a baseline.

    Returns
    -------
    dict {"splits": {name: evaluate_run result}, "pooled": pooled result, "protocol": ...}
    """
    out_dir = Path(out_dir)
    per_split = {}
    for split in splits:
        over = {k: split[k] for k in ("holdout_participants", "holdout_bottles") if k in split}
        ar_dir = train(replace(config, model="ar-stsgcn", **over), data_path,
                       out_dir / split["name"] / "ar", progress=progress)
        extra = []
        if ablation:
            extra.append(train(replace(config, model="stsgcn-oneshot", **over), data_path,
                               out_dir / split["name"] / "oneshot", progress=progress))
        per_split[split["name"]] = evaluate_run(ar_dir, data_path, extra_runs=extra)
    result = {"protocol": [{k: (list(v) if isinstance(v, tuple) else v) for k, v in s.items()}
                           for s in splits],
              "train_config": config.to_dict(), "splits": per_split,
              "pooled": pool(list(per_split.values()))}
    atomic_write_text(out_dir / "cv.json", json.dumps(result, indent=2))
    return result


def results_rows(result: dict) -> list[dict]:
    """Table rows (model first, then baselines by MPJPE) of an evaluate/pool result."""
    entries = [result["model"]] + sorted(result["baselines"].values(), key=lambda e: e["mpjpe_mm"])
    rows = []
    for e in entries:
        row = {"method": e["name"], "mpjpe_mm": e["mpjpe_mm"]}
        for i, c in enumerate(e["per_chunk_mm"]):
            row[f"frames {i * MODEL_OUTPUT_FRAMES + 1}-{(i + 1) * MODEL_OUTPUT_FRAMES} mm"] = c
        for n in NODE_NAMES:
            row[f"{n} mm"] = e["per_joint_mm"][n]
        rows.append(row)
    return rows


def write_results_table(result: dict, out_dir, stem: str = "results") -> tuple[Path, Path]:
    """Write ``<stem>.md`` (markdown) and ``<stem>.csv`` of :func:`results_rows` into ``out_dir``.

    Returns
    -------
    (markdown path, csv path)
    """
    out_dir = Path(out_dir)
    rows = results_rows(result)
    cols = list(rows[0])
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    w.writerows({k: (f"{v:.2f}" if isinstance(v, float) else v) for k, v in r.items()}
                for r in rows)
    csv_path = out_dir / f"{stem}.csv"
    atomic_write_text(csv_path, buf.getvalue())
    md_path = out_dir / f"{stem}.md"
    atomic_write_text(md_path, markdown_table(result))
    return md_path, csv_path


def markdown_table(result: dict) -> str:
    """Markdown table of :func:`results_rows` with a caption line naming the test set."""
    rows = results_rows(result)
    cols = list(rows[0])
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(f"{r[c]:.1f}" if isinstance(r[c], float) else str(r[c])
                                       for c in cols) + " |")
    label = "SYNTHETIC data; " if result.get("synthetic") else ""
    caption = (f"MPJPE (mm) over the 120 generated frames, {label}{result['n_trials']} test trials "
               f"({result.get('test_set', 'held-out trials')}) of participant(s) "
               f"{', '.join(result['participants'])}; {result['seen_in_training']} of them seen "
               "in training.")
    return caption + "\n\n" + "\n".join(lines) + "\n"


def plot_trajectories(true: np.ndarray, preds: dict[str, np.ndarray], reach: np.ndarray,
                      path, *, title: str, node: int = 3, max_trials: int = 3) -> Path:
    """Static PNG of generated vs true paths of one node (default: hand), 3D, a few trials.

    Parameters
    ----------
    true : ndarray (B, 120, V, 3), metres, body frame.
    preds : dict name -> ndarray (B, 120, V, 3).
    reach : ndarray (B, 30, V, 3), the observed input (drawn grey).
    path : str or Path
        Output PNG (written atomically).
    title : str
        Figure title (say "synthetic" for synthetic data).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = min(max_trials, len(true))
    fig = plt.figure(figsize=(5 * n, 5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i in range(n):
        ax = fig.add_subplot(1, n, i + 1, projection="3d")
        ax.plot(*reach[i, :, node].T, color="0.6", label="observed reach")
        ax.plot(*true[i, :, node].T, color="k", lw=2, label="true drink")
        for c, (name, p) in zip(colours, preds.items()):
            ax.plot(*p[i, :, node].T, color=c, label=name)
        ax.set_xlabel("x forward (m)")
        ax.set_ylabel("y left (m)")
        ax.set_zlabel("z up (m)")
        ax.set_title(f"trial {i + 1}, {NODE_NAMES[node]}")
        if i == 0:
            ax.legend(fontsize=7, loc="upper left")
    fig.suptitle(title)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    path = Path(path)
    with atomic_write(path, "wb") as f:
        f.write(buf.getvalue())
    return path


def evaluation_figures(run_dir, data_path, figures_dir, participants=None, *,
                       extra_runs=()) -> tuple[dict, list[Path]]:
    """:func:`evaluate_run` plus the results table and trajectory plot, written to ``figures_dir``.

    Returns
    -------
    (result without predictions, list of written paths)
    """
    res = evaluate_run(run_dir, data_path, participants, extra_runs=extra_runs,
                       return_predictions=True)
    preds, index = res.pop("_predictions"), res.pop("_index")
    ds = load_dataset(data_path)
    figures_dir = Path(figures_dir)
    md, csv_path = write_results_table(res, figures_dir)
    label = "SYNTHETIC data: " if res["synthetic"] else ""
    png = plot_trajectories(ds.joints[index, N_REACH:], preds, ds.joints[index, :N_REACH],
                            figures_dir / "trajectories.png",
                            title=f"{label}generated vs true hand paths, unseen "
                                  f"{', '.join(res['participants'])}")
    return res, [md, csv_path, png]


def loss_figure(run_dirs: dict):
    """Plotly figure of training / validation MPJPE (mm) per epoch from each run's ``log.csv``.

    Parameters
    ----------
    run_dirs : dict label -> run directory
    """
    import plotly.graph_objects as go

    fig = go.Figure()
    for label, run_dir in run_dirs.items():
        rows = list(csv.DictReader(open(Path(run_dir) / "log.csv", encoding="utf-8")))
        epoch = [int(r["epoch"]) for r in rows]
        for col, dash in (("train_loss_mm", "solid"), ("val_loss_mm", "dot")):
            fig.add_scatter(x=epoch, y=[float(r[col]) for r in rows], mode="lines",
                            line={"dash": dash}, name=f"{label} {col.split('_')[0]}")
    fig.update_layout(xaxis_title="epoch", yaxis_title="MPJPE (mm)", yaxis_type="log",
                      title="training curves (validation = held-out training participants)")
    return fig


def trajectory_figure(true: np.ndarray, preds: dict, reach: np.ndarray, *, title: str,
                      node: int = 3):
    """Plotly 3D figure of one trial: observed reach, true drink and each method's drink.

    Parameters
    ----------
    true : ndarray (120, V, 3), metres, body frame.
    preds : dict name -> ndarray (120, V, 3).
    reach : ndarray (30, V, 3).
    title : str
        Say "synthetic" for synthetic data.
    node : int
        Node drawn (3 = hand); the true arm is drawn at the mouth-most frame.
    """
    import plotly.graph_objects as go

    fig = go.Figure()

    def line(p, name, **kw):
        fig.add_scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines", name=name, **kw)

    line(reach[:, node], "observed reach", line={"color": "grey", "width": 4})
    line(true[:, node], "true drink", line={"color": "black", "width": 6})
    for name, p in preds.items():
        line(p[:, node], name, line={"width": 3})
    top = int(np.argmax(true[:, node, 2]))
    line(true[top], "true arm at highest hand", line={"color": "black", "width": 2, "dash": "dot"})
    fig.update_layout(title=title, scene={"xaxis_title": "x forward (m)",
                                          "yaxis_title": "y left (m)", "zaxis_title": "z up (m)",
                                          "aspectmode": "data"})
    return fig
