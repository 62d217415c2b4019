"""Notebook and figure set-up in one place: which dataset to read, the tiny smoke model, cached
runs.

Every notebook starts the same way: with ``SMOKE`` a seconds-long SYNTHETIC toy dataset, otherwise
the preprocessed UE-ADL dataset (built on first use from the database found by
:func:`drinklib.io.ue_adl.find_ue_adl_root`), and when no UE-ADL database is found a clearly
labelled SYNTHETIC fallback so the notebook still runs on a fresh clone. Runs the notebooks need
are trained on first use (with a progress bar) and cached under ``outputs/``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drinklib.errors import DataError
from drinklib.fileio import atomic_write
from drinklib.io.ue_adl import GET_DATA_HINT, find_ue_adl_root
from drinklib.learn.landmark_train import LandmarkConfig, train_landmarks
from drinklib.learn.run import TrainConfig, read_config_json, read_record
from drinklib.learn.train import train
from drinklib.prep.dataset import Dataset, load_dataset, save_dataset, toy_dataset
from drinklib.prep.pipeline import preprocess_directory
from drinklib.synth.protocol import generate_protocol

TINY_MODEL = {"channels": (3, 8, 4, 8, 3), "decoder_layers": 2}
"""The smoke-test architecture: a few hundred parameters, trains in seconds on one core."""
SMOKE_PROTOCOL = {"participants": 2, "demos": 1, "epochs": 2}
FULL_PROTOCOL = {"participants": 5, "demos": 10, "epochs": 60}
"""The default SYNTHETIC run: the paper's 5 participants x 6 bottles x 10 demonstrations."""
HELD_OUT_BOTTLE = 4
"""The default run holds out this bottle grid index, like ``drinklib demo``."""
SMOKE_LANDMARK_EPOCHS = 30


@dataclass(frozen=True)
class NotebookData:
    """The dataset a notebook works on.

    Attributes
    ----------
    path : Path
        The dataset NPZ (:mod:`drinklib.prep.dataset`).
    dataset : Dataset
        Its contents: ``joints`` (N, 150, 4, 3) metres, body frame.
    label : str
        ``"SYNTHETIC "`` when the data is synthetic, else ``""``: prefix every title with it.
    description : str
        One line saying what the data is and where it came from.
    """

    path: Path
    dataset: Dataset
    label: str
    description: str

    @property
    def synthetic(self) -> bool:
        return bool(self.label)


def tiny_train_config(**overrides) -> TrainConfig:
    """The smoke-test :class:`TrainConfig`: 2 epochs, batch 8, :data:`TINY_MODEL`; ``overrides``
    replace any field (e.g. ``holdout_participants``, ``seed``, ``model``)."""
    fields = {"epochs": 2, "batch_size": 8, "model_config": dict(TINY_MODEL)} | overrides
    return TrainConfig(**fields)


def notebook_dataset(
    smoke: bool,
    data,
    out_dir,
    *,
    seed: int = 0,
    toy_participants: int = 3,
    toy_trials: int = 5,
    progress: bool = True,
) -> NotebookData:
    """The notebook's dataset: toy with ``smoke``, else UE-ADL, else a labelled SYNTHETIC fallback.

    Parameters
    ----------
    smoke : bool
        Use :func:`drinklib.prep.dataset.toy_dataset` (``toy_participants`` x ``toy_trials``
        SYNTHETIC trials, seeded by ``seed``), written to ``out_dir/toy_synthetic.npz``.
    data : str or Path
        The preprocessed UE-ADL NPZ; built from the UE-ADL database on first use (about half a
        minute, with a progress bar) when the file is missing.
    out_dir : str or Path
        The notebook's output folder (created).
    progress : bool
        Progress bar while the UE-ADL dataset is built.

    Returns
    -------
    NotebookData
        When no UE-ADL database is found (:func:`drinklib.io.ue_adl.find_ue_adl_root`), the toy
        dataset with 4x the trials, labelled SYNTHETIC, and a printed line saying how to get the
        real data.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path, root = Path(data), None
    if not smoke and not path.is_file():
        root = find_ue_adl_root()
        if root is not None:
            preprocess_directory("ue-adl", root, path, progress=progress)
    if smoke or not path.is_file():
        n_trials = toy_trials if smoke else 4 * toy_trials
        path = save_dataset(
            out / "toy_synthetic.npz",
            **toy_dataset(np.random.default_rng(seed), toy_participants, n_trials).arrays(),
        )
        why = "SMOKE run" if smoke else f"no UE-ADL database found; {GET_DATA_HINT}"
        print(f"Using a SYNTHETIC toy dataset ({why}).")
    ds = load_dataset(path)
    label = "SYNTHETIC " if ds.synthetic.any() else ""
    source = "toy curves" if label and str(ds.source) == "toy" else str(ds.source)
    built = f", built from {root}" if root is not None else ""
    description = (
        f"{label}dataset {path} ({source}{built}): {len(ds)} trials, "
        f"{len(set(ds.participant))} participants"
    )
    return NotebookData(path, ds, label, description)


def cached_run(config: TrainConfig, data, run_dir, *, progress: bool = True) -> Path:
    """``run_dir`` when it already holds a finished run of ``config``, else train it there.

    Lets a notebook reuse a run across sessions (training the default model on UE-ADL takes
    minutes): delete ``run_dir`` to retrain. Returns the run directory.

    Raises
    ------
    DataError
        ``run_dir`` holds a run of another config (it is not silently reused or overwritten).
    """
    run_dir = Path(run_dir)
    if (run_dir / "model.pt").is_file() and (run_dir / "config.json").is_file():
        record = read_record(run_dir)
        # The architecture too: a config that leaves model_config to the defaults names another
        # model when the defaults change (the trainer's own template_k / template_trials aside).
        trainer_set = ("template_k", "template_trials")
        model = {k: v for k, v in record.model_config.to_dict().items() if k not in trainer_set}
        wanted = {k: v for k, v in config.model_cfg().to_dict().items() if k not in trainer_set}
        _refuse_other_config(
            run_dir,
            record.train_config.to_dict() | {"architecture": model},
            config.to_dict() | {"architecture": wanted},
        )
        return run_dir
    return train(config, data, run_dir, progress=progress)


def _refuse_other_config(run_dir: Path, stored: dict, wanted: dict) -> None:
    """DataError unless a cached run's stored config is the wanted one."""
    # Compared as JSON (what config.json holds): tuples and lists are the same setting.
    stored, wanted = json.loads(json.dumps(stored)), json.loads(json.dumps(wanted))
    if stored != wanted:
        changed = sorted(k for k, v in wanted.items() if stored.get(k) != v)
        raise DataError(
            run_dir / "config.json",
            f"a run of another config (differs in {', '.join(changed)})",
            expected="the requested config; delete the directory or choose another to retrain",
        )


def default_run(
    work_dir, *, smoke: bool = False, seed: int = 0, progress: bool = False
) -> tuple[Path, Path]:
    """Train the default run on the SYNTHETIC protocol (skipped when it is already there).

    The same steps and settings as ``drinklib demo`` (synth -> preprocess -> train, bottle
    :data:`HELD_OUT_BOTTLE` held out), as library calls.

    Parameters
    ----------
    work_dir : Path
        Receives ``synthetic/``, ``synth.npz`` and ``run/``.
    smoke : bool
        Tiny protocol and 2 epochs (seconds, for tests): :data:`SMOKE_PROTOCOL`, else
        :data:`FULL_PROTOCOL`.
    seed : int
        Seeds the synthetic participants and the training.

    Returns
    -------
    (run directory, dataset NPZ)
    """
    work = Path(work_dir)
    p = SMOKE_PROTOCOL if smoke else FULL_PROTOCOL
    data = _default_dataset(work, p, seed, progress)
    config = TrainConfig(seed=seed, epochs=p["epochs"], holdout_bottles=(HELD_OUT_BOTTLE,))
    return cached_run(config, data, work / "run", progress=progress), data


def _default_dataset(work: Path, protocol: dict, seed: int, progress: bool) -> Path:
    """``work/synth.npz``: the SYNTHETIC protocol preprocessed (built when missing)."""
    data = work / "synth.npz"
    if not data.is_file():
        generate_protocol(
            work / "synthetic",
            seed=seed,
            n_participants=protocol["participants"],
            n_demos=protocol["demos"],
        )
        preprocess_directory("metamotion", work / "synthetic", data, progress=progress)
    return data


def cached_landmark_run(data, run_dir, *, smoke: bool = False, seed: int = 0) -> Path:
    """``run_dir`` when it holds a landmarks run of these settings, else train one on ``data``.

    Settings of ``drinklib train --condition landmarks`` (bottle :data:`HELD_OUT_BOTTLE` held
    out on a bottle grid); ``smoke``: :data:`SMOKE_LANDMARK_EPOCHS` epochs (about a second).

    Raises
    ------
    DataError
        ``run_dir`` holds a landmarks run of other settings (as :func:`cached_run`).
    """
    run_dir = Path(run_dir)
    grid = bool((load_dataset(data).bottle_index >= 0).any())
    config = LandmarkConfig(
        seed=seed,
        holdout_bottles=(HELD_OUT_BOTTLE,) if grid else (),
        **({"epochs": SMOKE_LANDMARK_EPOCHS} if smoke else {}),
    )
    if (run_dir / "model.pt").is_file() and (run_dir / "config.json").is_file():
        # As stored, not as parsed: a run from before a setting existed lacks it.
        stored = read_config_json(run_dir)[0].get("landmark_config", {})
        _refuse_other_config(run_dir, stored, config.to_dict())
        return run_dir
    return train_landmarks(config, data, run_dir)


def default_landmark_run(
    work_dir, *, smoke: bool = False, seed: int = 0, progress: bool = False
) -> tuple[Path, Path]:
    """The default landmarks run on the same SYNTHETIC data as :func:`default_run`.

    Returns
    -------
    (run directory ``work_dir/landmarks_run``, dataset NPZ)
    """
    work = Path(work_dir)
    data = _default_dataset(work, SMOKE_PROTOCOL if smoke else FULL_PROTOCOL, seed, progress)
    return cached_landmark_run(data, work / "landmarks_run", smoke=smoke, seed=seed), data


FAULTS = ("bad_value", "truncated")
"""The recording faults :func:`broken_session_copy` can plant (notebook 01's batch demo)."""


def broken_session_copy(src, dst, sensor: str, fault: str, *, row: int = 120) -> Path:
    """Copy a MetaMotion session directory with one sensor's CSV deliberately broken.

    Shows what batch preprocessing does with bad recordings (it rejects them with the file and
    the place, and keeps the good ones).

    Parameters
    ----------
    src, dst : Path
        Session directory to copy, and where the copy goes (created).
    sensor : str
        File-name prefix of the CSV to break (e.g. ``"upperarm"``).
    fault : str
        ``"bad_value"``: the roll column of line ``row`` becomes ``n/a``; ``"truncated"``: the
        file is cut off 12 characters before its end (a half-written last row).

    Returns
    -------
    Path of the broken CSV.
    """
    if fault not in FAULTS:
        raise ValueError(f"fault {fault!r}; expected one of {FAULTS}")
    src, dst = Path(src), Path(dst)
    broken = None
    for f in sorted(src.iterdir()):
        data = f.read_bytes()
        if f.suffix == ".csv" and f.name.startswith(sensor):
            text, broken = data.decode("utf-8"), dst / f.name
            if fault == "bad_value":
                lines = text.split("\n")
                cells = lines[row - 1].split(",")
                cells[4] = "n/a"  # the roll column of a MetaMotion Euler CSV
                lines[row - 1] = ",".join(cells)
                text = "\n".join(lines)
            else:
                text = text.rstrip("\n")[:-12]
            data = text.encode("utf-8")
        with atomic_write(dst / f.name, "wb") as out:
            out.write(data)
    if broken is None:
        raise DataError(src, f"no CSV starting with {sensor!r}", expected="a MetaMotion session")
    return broken


def demos_dataset(demos, out_dir, *, source: str = "ue-adl") -> Path:
    """The user's demonstrations as a dataset NPZ: ``demos`` itself when it is an ``.npz``, else
    a folder of recordings preprocessed into ``out_dir/demos.npz`` (``source``: metamotion,
    ue-adl or c3d, as ``drinklib preprocess --source``); bad files are reported, the good kept."""
    path = Path(demos)
    if path.suffix == ".npz":
        return path
    out = Path(out_dir) / "demos.npz"
    preprocess_directory(source, path, out, progress=False)
    return out


def first_arms(ds: Dataset, arms: int) -> Dataset:
    """The trials of the first ``arms`` arms (participant + hand, in dataset order) of ``ds``."""
    keys = np.char.add(ds.participant.astype(str), ds.hand.astype(str))
    keep = list(dict.fromkeys(keys.tolist()))[:arms]
    return ds.subset(np.flatnonzero(np.isin(keys, keep)))
