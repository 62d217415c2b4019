"""Run-directory records of a training run: ``log.csv``, ``checkpoint.pt``, the per-epoch file
set and resuming from it (:func:`drinklib.learn.train.train`; the layout: its module docstring).
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import torch

from drinklib.errors import DataError
from drinklib.learn.run import RunRecord, TrainConfig, read_record
from drinklib.learn.rundir import load_torch_file, load_weights, write_run
from drinklib.learn.settings import settings_from

if TYPE_CHECKING:  # the type only; train imports this module
    from drinklib.learn.train import Trainer

LOG_COLUMNS = ("epoch", "train_loss_mm", "val_loss_mm", "lr", "seconds")
TRAIN_CONFIG_FILE = "train_config.json"
"""The resolved :class:`~drinklib.learn.run.TrainConfig` (pass it back with ``--config``)."""
RUN_FILES = ("config.json", "log.csv", TRAIN_CONFIG_FILE, "checkpoint.pt", "model.pt")
"""The files of a run directory."""


def _torch_bytes(obj) -> bytes:
    buf = io.BytesIO()
    torch.save(obj, buf)
    return buf.getvalue()


def _log_text(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=LOG_COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


@dataclass
class TrainingState:
    """Where a run stands after an epoch (restored by :func:`_resume`).

    Attributes
    ----------
    epoch : int
        Epochs done.
    best_val : float
        Best validation MPJPE so far, mm.
    bad_epochs : int
        Epochs since it improved (early stopping).
    rows : list of dict
        ``log.csv`` rows so far.
    best_state : dict or None
        State dict of the best epoch.
    record : RunRecord
    """

    epoch: int
    best_val: float
    bad_epochs: int
    rows: list
    best_state: dict | None
    record: RunRecord


def _checkpoint(t: Trainer, state: TrainingState) -> bytes:
    """``checkpoint.pt``: the last epoch's model, optimiser, scheduler, early-stopping state
    and every RNG state (:func:`_resume` reads it)."""
    shuffle_gen, sampling_gen, augment_gen = t.generators
    return _torch_bytes(
        {
            "epoch": state.epoch,
            "model": t.model.state_dict(),
            "optimiser": t.optimiser.state_dict(),
            "scheduler": t.scheduler.state_dict(),
            "best_val": state.best_val,
            "bad_epochs": state.bad_epochs,
            "best_state": state.best_state,
            "log": state.rows,
            "data_hash": t.digest,
            "train_config": json.dumps(_resume_key(t.config)),
            "rng_torch": torch.get_rng_state(),
            "rng_shuffle": shuffle_gen.get_state(),
            "rng_sampling": sampling_gen.get_state(),
            "rng_augment": augment_gen.get_state(),
        }
    )


def _write_epoch(t: Trainer, state: TrainingState, out_dir: Path) -> None:
    """The whole run directory as one set (model, record, log, resolved config and checkpoint
    of the same epoch): a kill or a full disk leaves the previous epoch's consistent, resumable
    set, never a model without its log or record."""
    files = {
        "log.csv": _log_text(state.rows),
        "checkpoint.pt": _checkpoint(t, state),
        TRAIN_CONFIG_FILE: json.dumps(t.config.to_dict(), indent=2) + "\n",
    }
    if state.best_state is not None:
        files["model.pt"] = _torch_bytes(state.best_state)
    write_run(out_dir, state.record.to_json(), files)


def _milestones(config: TrainConfig) -> list[int]:
    """MultiStepLR milestones in epochs."""
    return sorted({max(1, int(round(m * config.epochs))) for m in config.milestones})


def _should_stop(config: TrainConfig, epochs_done: int, bad_epochs: int) -> bool:
    """Maximum epochs reached, or patience exhausted after the first lr milestone."""
    first = min(_milestones(config), default=0)
    return epochs_done >= config.epochs or (bad_epochs >= config.patience and epochs_done >= first)


def _resume_key(config: TrainConfig) -> dict:
    """The config fields that must match for a resume (epochs, device and threads may change)."""
    d = config.to_dict()
    for k in ("epochs", "device", "threads"):
        d.pop(k)
    return d


def _resume(
    out_dir, config, digest, model, optimiser, scheduler, generators, record: RunRecord
) -> TrainingState:
    """Restore model, optimiser, scheduler and RNGs from ``out_dir/checkpoint.pt``."""
    ckpt_path = out_dir / "checkpoint.pt"
    ck = load_torch_file(ckpt_path)
    try:
        # Through TrainConfig: a field added since the run was written takes its default.
        with settings_from(ckpt_path):
            stored_cfg = json.loads(
                json.dumps(_resume_key(TrainConfig.from_dict(json.loads(ck["train_config"]))))
            )
        if ck["data_hash"] != digest:
            raise DataError(
                ckpt_path,
                f"data hash {ck['data_hash'][:12]}... differs from the dataset's {digest[:12]}...",
                expected="the dataset the run was started on",
            )
        wanted = json.loads(json.dumps(_resume_key(config)))
        if stored_cfg != wanted:
            diff = sorted(
                k for k in stored_cfg.keys() | wanted.keys() if stored_cfg.get(k) != wanted.get(k)
            )
            raise DataError(
                ckpt_path,
                f"train config differs from the stored one in {diff}",
                expected="the config the run was started with",
            )
        load_weights(model, ck["model"], ckpt_path)
        optimiser.load_state_dict(ck["optimiser"])
        scheduler.load_state_dict(ck["scheduler"])
        torch.set_rng_state(ck["rng_torch"])
        for gen, key in zip(generators, ("rng_shuffle", "rng_sampling", "rng_augment")):
            gen.set_state(ck[key])
        stored = read_record(out_dir)
        # A run stopped early stays stopped unless more epochs were asked for.
        record = record.with_progress(
            best_epoch=stored.best_epoch,
            best_val_mm=stored.best_val_mm,
            finished=_should_stop(config, int(ck["epoch"]), int(ck["bad_epochs"])),
        )
        return TrainingState(
            epoch=int(ck["epoch"]),
            best_val=float(ck["best_val"]),
            bad_epochs=int(ck["bad_epochs"]),
            rows=list(ck["log"]),
            best_state=ck["best_state"],
            record=record,
        )
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, DataError):
            raise
        raise DataError(
            ckpt_path,
            f"checkpoint lacks or mangles {exc}",
            expected="a checkpoint written by drinklib train",
        ) from exc
