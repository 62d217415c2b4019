"""Evaluation of trained runs against the baselines on unseen participants / bottle positions.

Errors are MPJPE in millimetres: the Euclidean distance between generated and true joint
positions (body frame), averaged over the 120 drink frames and 4 joints (``mpjpe_mm``), per
30-frame chunk (each chunk's own frames, *not* the running average up to that horizon — the
STS-GCN paper's "ms" numbers averaged up to the horizon), and per joint.

:func:`evaluate_run` evaluates one run on its held-out trials (or named participants); the
baselines are fitted on exactly the run's training trials. Cross-validation over participants or
bottle positions, several seeds and the statistics across participants are in
:mod:`drinklib.studies.crossval`.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drinklib.conventions import MODEL_OUTPUT_FRAMES, N_REACH, NODE_NAMES, ROLLOUT_STEPS
from drinklib.errors import DataError
from drinklib.fileio import atomic_write_text
from drinklib.learn.baselines import TrainedRunBaseline, fit_baselines
from drinklib.learn.mpjpe import errors_mm
from drinklib.learn.mpjpe import mpjpe_mm as mpjpe_mm  # re-export: its one home is learn.mpjpe
from drinklib.learn.run import load_run
from drinklib.prep.dataset import Dataset, load_dataset
from drinklib.viz.evaluation_plots import plot_trajectories
from drinklib.viz.tables import markdown_grid


def summarise(name: str, err: np.ndarray) -> dict:
    """JSON summary of an error array (B, 120, V) mm: overall, per 30-frame chunk, per joint."""
    chunks = err.reshape(len(err), ROLLOUT_STEPS, MODEL_OUTPUT_FRAMES, -1).mean(axis=(0, 2, 3))
    return {
        "name": name,
        "mpjpe_mm": float(err.mean()),
        "per_chunk_mm": [float(c) for c in chunks],
        "per_joint_mm": {n: float(e) for n, e in zip(NODE_NAMES, err.mean(axis=(0, 1)))},
    }


def _test_index(run, ds: Dataset, participants) -> np.ndarray:
    """Indices in ``ds`` of the named participants' trials, else of the run's held-out trials
    (``run``: any trained run, reach or landmarks, with ``record`` and ``run_dir``)."""
    if participants:
        present = set(ds.participant.tolist())
        absent = [p for p in participants if p not in present]
        if absent:
            raise DataError(
                ds.path,
                f"participant(s) {absent} not in the data",
                column="participant",
                expected=f"some of {sorted(present)}",
            )
        return np.flatnonzero(np.isin(ds.participant, list(participants)))
    index = run.record.test.array()
    if len(index) == 0:
        raise DataError(
            run.run_dir / "config.json",
            "the run held out no trials",
            key="test_trials",
            expected="a run trained with held-out participants or bottles, or --participants",
        )
    return index


def _training_dataset(run) -> Dataset:
    """The dataset ``run`` (reach or landmarks) was trained on, as its ``config.json`` records it
    (path + hash)."""
    path = Path(run.record.data_path)
    if not path.is_file():
        raise DataError(
            run.run_dir / "config.json",
            f"training dataset {path} not found",
            key="data.path",
            expected="the NPZ the run was trained on (the baselines are fitted on "
            "exactly its training trials)",
        )
    train_ds = load_dataset(path)
    if train_ds.data_hash != run.record.data_hash:
        raise DataError(
            path,
            f"data hash {train_ds.data_hash[:12]}... differs from the one run "
            f"{run.run_dir} was trained on ({run.record.data_hash[:12]}...)",
            expected="the unchanged training dataset",
        )
    return train_ds


@dataclass(frozen=True)
class EvaluationSplit:
    """Which trials a run is scored on and which the baselines are fitted on.

    Attributes
    ----------
    train_ds : Dataset
        The run's training dataset (``ds`` itself when that is the one).
    fit : ndarray (F,) int64
        Indices in ``train_ds`` of the trials the baselines are fitted on.
    test : ndarray (T,) int64
        Indices in the evaluated dataset of the trials scored.
    seen : int
        Scored trials the run trained on (0 for an honest evaluation).
    test_set : str
        The scored trials, in words.
    warning : str or None
        One line when the run was trained on SYNTHETIC data and is scored on real data.
    """

    train_ds: Dataset
    fit: np.ndarray
    test: np.ndarray
    seen: int
    test_set: str
    warning: str | None


def evaluation_split(
    run, ds: Dataset, participants=None, fit_roles: tuple[str, ...] = ("training",)
) -> EvaluationSplit:
    """The trials on which ``run`` (any trained run, reach or landmarks) is evaluated on ``ds``.

    On the run's own training dataset (same hash): its held-out trials (or ``participants``);
    on any other dataset of the contract: all of it (or ``participants``). The baselines are
    fitted on the run's ``fit_roles`` trials (``"training"``, ``"validation"``) of its training
    dataset, read from the path ``config.json`` records and checked against its hash.
    """
    record = run.record
    own_data = ds.data_hash == record.data_hash
    train_ds = ds if own_data else _training_dataset(run)
    fit = np.concatenate([getattr(record, role).array() for role in fit_roles]).astype(np.int64)
    trained = record.training.array()
    if own_data:
        test = _test_index(run, ds, participants)
        seen = int(np.isin(test, trained).sum())
        bottles = list(getattr(getattr(record, "train_config", None), "holdout_bottles", ()) or ())
        test_set = (
            f"held-out bottle(s) {bottles}"
            if bottles and not participants
            else "held-out participant(s)"
        )
    else:
        test = _test_index(run, ds, participants) if participants else np.arange(len(ds))
        seen = int(np.isin(ds.trial_ids[test], train_ds.trial_ids[trained]).sum())
        test_set = f"dataset {ds.path.name} (not the run's training dataset)"
    warning = None
    if record.synthetic and not ds.synthetic[test].any():
        warning = (
            f"warning: run {run.run_dir} was trained on SYNTHETIC data and is evaluated on "
            f"real data ({ds.path.name}); its errors say little about real motion"
        )
    return EvaluationSplit(train_ds, fit, np.asarray(test, dtype=np.int64), seen, test_set, warning)


def evaluate_run(
    run_dir, data_path, participants=None, *, extra_runs=(), return_predictions: bool = False
) -> dict:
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
    split = evaluation_split(run, ds, participants)
    train_ds, train_idx, test = split.train_ds, split.fit, split.test
    reach, true = ds.joints[test, :N_REACH], ds.joints[test, N_REACH:]
    methods = {run.name: run.generate}
    for name, b in fit_baselines(
        train_ds.joints[train_idx], groups=train_ds.participant[train_idx]
    ).items():
        methods[name] = b.predict
    for extra in extra_runs:
        b = TrainedRunBaseline(load_run(extra))
        methods[b.name] = b.predict
    preds = {name: f(reach) for name, f in methods.items()}
    scores = {name: summarise(name, errors_mm(p, true)) for name, p in preds.items()}
    result = {
        "model": scores.pop(run.name),
        "baselines": scores,
        "n_trials": int(len(test)),
        "participants": sorted(set(ds.participant[test].tolist())),
        "test_ids": ds.trial_ids[test].tolist(),
        "seen_in_training": split.seen,
        "test_set": split.test_set,
        "synthetic": bool(ds.synthetic[test].any()),
    }
    if split.warning:
        result["warning"] = split.warning
    if return_predictions:
        result["_predictions"] = preds
        result["_index"] = test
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
    w.writerows(
        {k: (f"{v:.2f}" if isinstance(v, float) else v) for k, v in r.items()} for r in rows
    )
    csv_path = out_dir / f"{stem}.csv"
    atomic_write_text(csv_path, buf.getvalue())
    md_path = out_dir / f"{stem}.md"
    atomic_write_text(md_path, markdown_table(result))
    return md_path, csv_path


def markdown_table(result: dict) -> str:
    """Markdown table of :func:`results_rows` with a caption line naming the test set."""
    rows = results_rows(result)
    cols = list(rows[0])
    cells = [[f"{r[c]:.1f}" if isinstance(r[c], float) else str(r[c]) for c in cols] for r in rows]
    label = "SYNTHETIC data; " if result.get("synthetic") else ""
    caption = (
        f"MPJPE (mm) over the 120 generated frames, {label}{result['n_trials']} test trials "
        f"({result.get('test_set', 'held-out trials')}) of participant(s) "
        f"{', '.join(result['participants'])}; {result['seen_in_training']} of them seen "
        "in training."
    )
    return caption + "\n\n" + markdown_grid(cols, cells) + "\n"


def evaluation_figures(
    run_dir, data_path, figures_dir, participants=None, *, extra_runs=()
) -> tuple[dict, list[Path]]:
    """:func:`evaluate_run` plus the results table and trajectory plot, written to ``figures_dir``.

    Returns
    -------
    (result without predictions, list of written paths)
    """
    res = evaluate_run(
        run_dir, data_path, participants, extra_runs=extra_runs, return_predictions=True
    )
    preds, index = res.pop("_predictions"), res.pop("_index")
    ds = load_dataset(data_path)
    figures_dir = Path(figures_dir)
    md, csv_path = write_results_table(res, figures_dir)
    label = "SYNTHETIC data: " if res["synthetic"] else ""
    held = res.get("test_set", "held-out trials")  # a bottle position, people or a dataset
    who = f" {', '.join(res['participants'])}" if held.startswith("held-out participant") else ""
    png = plot_trajectories(
        ds.joints[index, N_REACH:],
        preds,
        ds.joints[index, :N_REACH],
        figures_dir / "trajectories.png",
        title=f"{label}generated vs true hand paths, {held}{who}",
    )
    return res, [md, csv_path, png]
