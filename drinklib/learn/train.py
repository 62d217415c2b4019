"""Training loop for the drinking models, run directories, resuming.

The configuration (:class:`~drinklib.learn.run.TrainConfig`), the typed ``config.json``
(:class:`~drinklib.learn.run.RunRecord`) and loading a trained run
(:func:`~drinklib.learn.run.load_run`) live in :mod:`drinklib.learn.run`. Models with a template
(``ModelConfig.template``) get their k-NN bank from the training trials
(:func:`template_config`), and a training trial is never its own neighbour.

The loss is MPJPE (Lee & Spiers eq. 1: mean Euclidean error, not squared) over the whole
120-frame drink, back-propagated through the autoregressive rollout, plus optional smoothness
terms ``smooth_velocity * velocity error + smooth_acceleration * acceleration error``
(:func:`drinklib.learn.model.difference_error`, the join to the last input frame included).
MPJPE alone let the AR model's hand path jitter (a mean second difference many times the human
drinks', and a jump at the first generated frame; docs/results.md); validation MPJPE, not the
objective, picks the best epoch either way. Optional scheduled sampling
(``teacher_forcing``) feeds the true previous window instead of the generated one with a
probability that decays linearly to 0.

A run directory holds

* ``model.pt`` — best (lowest validation MPJPE) ``state_dict`` only; ``torch.load(...,
  weights_only=True)`` reads it.
* ``config.json`` — model and train config, normalisation, data hash, the exact training and
  validation trial indices and ids, library version, best epoch.
* ``log.csv`` — ``epoch, train_loss_mm, val_loss_mm, lr, seconds`` per epoch (both losses are
  MPJPE in mm; the training one leaves out the smoothness terms of the objective).
* ``train_config.json`` — the resolved :class:`~drinklib.learn.run.TrainConfig`.
* ``checkpoint.pt`` — the last epoch's model, optimiser, scheduler, epoch, early-stopping state
  and every RNG state, for ``resume``.

* ``pretrain/`` — with ``TrainConfig.pretrain_data``: the pretraining run on the other task's
  trials of the training participants (:func:`pretrain`), a run directory of the same layout
  whose weights initialise this one (:func:`initialise_from`).

All five files are written after every epoch as one set (:func:`drinklib.learn.rundir.write_run`):
they always belong to the same epoch, and a kill or a full disk never leaves a partial set.

Same seed, same data, same config -> bitwise identical weights on CPU (deterministic algorithms,
one thread by default).
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch
from tqdm.std import tqdm

from drinklib.conventions import MODEL_INPUT_FRAMES, N_REACH
from drinklib.errors import DataError
from drinklib.fileio import remove_files, remove_stale_temporaries
from drinklib.learn.baselines import KNNTemplate
from drinklib.learn.checkpoint import (
    RUN_FILES,
    TRAIN_CONFIG_FILE,  # noqa: F401 (imported from here: drinklib.commands.train)
    TrainingState,
    _milestones,
    _resume,
    _should_stop,
    _write_epoch,
)
from drinklib.learn.model import DrinkingModel, ModelConfig, build_model, difference_error, mpjpe
from drinklib.learn.run import RunRecord, TrainConfig
from drinklib.learn.rundir import (
    TrialSet,
    check_split,
    deterministic_torch,
    load_torch_file,
)
from drinklib.learn.settings import check_device, settings_from
from drinklib.prep.dataset import Dataset, load_dataset, split_trials


def normalisation_scale(joints: np.ndarray) -> float:
    """RMS distance (m) of all joints from each trial's first-frame shoulder.

    Parameters
    ----------
    joints : ndarray (N, 150, V, 3), metres, body frame.
    """
    centred = joints - joints[:, :1, :1, :]
    return float(np.sqrt(np.mean(np.sum(centred.astype(np.float64) ** 2, axis=-1))))


def _tensors(joints: np.ndarray, device) -> tuple[torch.Tensor, torch.Tensor]:
    """(N, 150, V, 3) metres -> reach (N, 30, V, 3), drink (N, 120, V, 3) float32 tensors."""
    t = torch.as_tensor(np.ascontiguousarray(joints), dtype=torch.float32, device=device)
    return t[:, N_REACH - MODEL_INPUT_FRAMES : N_REACH], t[:, N_REACH:]


def augment(
    x: torch.Tensor, y: torch.Tensor, yaw_deg: float, scale: float, generator: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """Rotate about z and scale a batch of normalised trials, the same way for input and target.

    Parameters
    ----------
    x : Tensor (B, 3, 30, V), y : Tensor (B, 3, 120, V)
        Normalised positions (origin at the first-frame shoulder, so z through it is the axis).
    yaw_deg, scale : float
        Half-ranges of the uniform yaw (degrees) and scale factor offsets.
    generator : torch.Generator

    Returns
    -------
    (x, y) transformed.
    """
    b = x.shape[0]
    yaw = (torch.rand(b, generator=generator) * 2 - 1) * np.deg2rad(yaw_deg)
    s = 1 + (torch.rand(b, generator=generator) * 2 - 1) * scale
    c, si, z, o = torch.cos(yaw), torch.sin(yaw), torch.zeros(b), torch.ones(b)
    rot = (
        torch.stack(
            [torch.stack([c, -si, z], 1), torch.stack([si, c, z], 1), torch.stack([z, z, o], 1)], 1
        )
        * s[:, None, None]
    )
    rot = rot.to(x.device, x.dtype)
    return torch.einsum("bij,bjtv->bitv", rot, x), torch.einsum("bij,bjtv->bitv", rot, y)


def _epoch_loss(model: DrinkingModel, reach, drink, batch: int, scale: float) -> float:
    """Validation MPJPE in mm over (reach, drink) in eval mode."""
    model.eval()
    total, n = 0.0, 0
    with torch.no_grad():
        for i in range(0, len(reach), batch):
            x, _, y = model.to_model_space(reach[i : i + batch], drink[i : i + batch])
            err = mpjpe(model(x), y, dim=1) * scale
            total += float(err) * len(x)
            n += len(x)
    return 1000.0 * total / max(n, 1)


def train(
    config: TrainConfig, data_path, out_dir, *, resume: bool = False, progress: bool = True
) -> Path:
    """Train one model; write the run directory; return its path.

    Parameters
    ----------
    config : TrainConfig
    data_path : str or Path
        Dataset NPZ (:mod:`drinklib.prep.dataset`).
    out_dir : str or Path
        Run directory (created).
    resume : bool
        Continue from ``out_dir/checkpoint.pt``; the config (except ``epochs``, ``device`` and
        ``threads``) and the data hash must match the stored ones. The learning-rate milestones
        stay those of the original run (they are part of the restored scheduler state).
    progress : bool
        Show a tqdm bar over epochs.

    Returns
    -------
    Path of the run directory.

    Raises
    ------
    DataError
        Bad dataset, held-out participant absent, or (on resume) a missing / corrupt checkpoint,
        config mismatch or data-hash mismatch; the message names the file.
    """
    with settings_from("TrainConfig"):
        check_device(config.device)
    with deterministic_torch(config.threads, config.device):
        return _train(config, data_path, Path(out_dir), resume, progress)


def train_or_continue(config: TrainConfig, data_path, run_dir, *, progress: bool = False) -> Path:
    """:func:`train` into ``run_dir``, or continue there where a run of the same config and data
    stopped (a finished one is reused as it is), so an interrupted study picks up its runs.
    Training is deterministic, so either way the weights are the same; a run directory of
    another config or dataset is refused (a ``DataError`` naming it)."""
    run_dir = Path(run_dir)
    return train(
        config, data_path, run_dir, progress=progress, resume=(run_dir / "checkpoint.pt").is_file()
    )


def template_config(mcfg: ModelConfig, ds: Dataset, train_idx: np.ndarray) -> ModelConfig:
    """``mcfg`` with its template bank size and neighbour count set from the training trials.

    ``"mean"``: k = all training trials; ``"knn"`` / ``"knn-scaled"``: k chosen by
    leave-one-participant-out among the training participants
    (:class:`drinklib.learn.baselines.KNNTemplate`, the same selection as the baseline).
    """
    if mcfg.template == "none":
        return mcfg
    n = len(train_idx)
    if mcfg.template == "mean":
        return replace(mcfg, template_trials=n, template_k=n)
    knn = KNNTemplate(scaled=mcfg.template == "knn-scaled").fit(
        ds.joints[train_idx], groups=ds.participant[train_idx]
    )
    return replace(mcfg, template_trials=n, template_k=int(knn.k_))


PRETRAIN_DIR = "pretrain"
"""Sub-directory of a run that holds its pretraining run (``TrainConfig.pretrain_data``)."""
NOT_PRETRAINED = ("scale", "bank_reach", "bank_drink")
"""State-dict entries a pretrained model does not pass on: each task has its own normalisation
and its own template bank (the drink model's neighbours must be drinks)."""


def pretrain(
    config: TrainConfig,
    ds: Dataset,
    train_idx: np.ndarray,
    out_dir: Path,
    resume: bool,
    progress: bool,
) -> Path:
    """Train ``config``'s architecture on ``config.pretrain_data``'s trials of the training
    participants of ``ds[train_idx]`` (all others held out, validation drawn among those
    participants as usual); return the pretraining run directory ``out_dir/pretrain``.

    Only training participants are used, so a run's validation and test participants stay
    unseen in every task.

    Raises
    ------
    DataError
        The other dataset cannot be read, or shares no participant with the training trials.
    """
    other = load_dataset(config.pretrain_data)
    training = set(ds.participant[train_idx].tolist())
    if not training & set(other.participant.tolist()):
        raise DataError(
            config.pretrain_data,
            f"has no trials of the run's training participants {sorted(training)}",
            column="participant",
            expected="trials of some of the same participants",
        )
    # Every other participant is the pretraining run's "test" set, so split_trials never lets
    # it train or validate on them; held-out bottles stay held out too.
    holdout = tuple(sorted(set(other.participant.tolist()) - training))
    sub = replace(config, pretrain_data=None, holdout_participants=holdout)
    run_dir = out_dir / PRETRAIN_DIR
    train(
        sub,
        config.pretrain_data,
        run_dir,
        progress=progress,
        resume=resume and (run_dir / "checkpoint.pt").exists(),
    )
    return run_dir


def initialise_from(model: DrinkingModel, run_dir: Path) -> None:
    """Copy ``run_dir/model.pt``'s weights into ``model``, all but :data:`NOT_PRETRAINED`.

    Raises
    ------
    DataError
        The weights are of another architecture (other keys or shapes).
    """
    path = Path(run_dir) / "model.pt"
    state = {k: v for k, v in load_torch_file(path).items() if k not in NOT_PRETRAINED}
    own = model.state_dict()
    wrong = sorted(k for k in state if k not in own or own[k].shape != state[k].shape)
    missing = sorted(set(own) - set(state) - set(NOT_PRETRAINED))
    if wrong or missing:
        differs = (wrong + missing)[:4]
        raise DataError(
            path,
            f"weights of another architecture (differs in {differs})",
            expected="a model of the same TrainConfig architecture",
        )
    model.load_state_dict(state, strict=False)


@dataclass
class Trainer:
    """What the epochs of one run use: the data as tensors (training, and validation -- the
    training trials when there are none), the model, its optimiser, scheduler and generators."""

    config: TrainConfig
    data_path: str
    digest: str
    model: DrinkingModel
    optimiser: torch.optim.Optimizer
    scheduler: torch.optim.lr_scheduler.MultiStepLR
    generators: tuple  # shuffle, scheduled sampling, augmentation
    scale: float
    train_tensors: tuple  # reach (N, 30, V, 3), drink (N, 120, V, 3), metres
    val_tensors: tuple

    @property
    def lr(self) -> float:
        return self.optimiser.param_groups[0]["lr"]


def _setup(
    config: TrainConfig, data_path, out_dir: Path, resume: bool, progress: bool
) -> tuple[Trainer, TrainingState]:
    """Read and split the data, build the model (template, pretraining), optimiser and record;
    restore a checkpoint when resuming."""
    ds = load_dataset(data_path)
    check_split(ds, config)
    train_idx, val_idx, test_idx = split_trials(ds, config)
    device = torch.device(config.device)
    torch.manual_seed(config.seed)
    mcfg = template_config(config.model_cfg(), ds, train_idx)
    model = build_model(mcfg).to(device)
    scale = normalisation_scale(ds.joints[train_idx])
    model.set_normalisation(scale)
    train_tensors = _tensors(ds.joints[train_idx], device)
    if mcfg.template != "none":
        model.set_template(*train_tensors)
    if config.pretrain_data is not None:
        initialise_from(model, pretrain(config, ds, train_idx, out_dir, resume, progress))
    optimiser = torch.optim.Adam(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    trainer = Trainer(
        config=config,
        data_path=str(data_path),
        digest=ds.data_hash,
        model=model,
        optimiser=optimiser,
        scale=scale,
        train_tensors=train_tensors,
        scheduler=torch.optim.lr_scheduler.MultiStepLR(
            optimiser, _milestones(config), config.gamma
        ),
        generators=tuple(torch.Generator().manual_seed(config.seed + i) for i in range(3)),
        val_tensors=_tensors(ds.joints[val_idx] if len(val_idx) else ds.joints[train_idx], device),
    )
    ids = ds.trial_ids
    record = RunRecord(
        model_config=mcfg,
        train_config=config,
        condition="reach",
        velocity_weight=config.velocity_weight(),
        acceleration_weight=config.smooth_acceleration,
        scale_m=scale,
        data_path=str(Path(data_path).resolve()),
        data_hash=ds.data_hash,
        n_trials=len(ds),
        data_source=ds.source,
        synthetic=bool(ds.synthetic.any()),
        training=TrialSet.of(train_idx, ids),
        validation=TrialSet.of(val_idx, ids),
        test=TrialSet.of(test_idx, ids),
    )
    if not resume:
        return trainer, TrainingState(
            epoch=0, best_val=float("inf"), bad_epochs=0, rows=[], best_state=None, record=record
        )
    # A kill between an atomic write and its rename leaves a hidden temporary behind.
    remove_stale_temporaries(out_dir)
    return trainer, _resume(
        out_dir,
        config,
        ds.data_hash,
        model,
        optimiser,
        trainer.scheduler,
        trainer.generators,
        record,
    )


def _train_epoch(t: Trainer, epoch: int) -> float:
    """One pass over the training trials in seeded batches; returns their MPJPE (mm)."""
    config, model = t.config, t.model
    shuffle_gen, sampling_gen, augment_gen = t.generators
    reach_tr, drink_tr = t.train_tensors
    tf = config.teacher_forcing * max(0.0, 1.0 - epoch / max(config.teacher_forcing_epochs, 1))
    templated = model.config.template != "none"
    model.train()
    order = torch.randperm(len(reach_tr), generator=shuffle_gen).to(reach_tr.device)
    total = 0.0
    for i in range(0, len(order), config.batch_size):
        b = order[i : i + config.batch_size]
        if len(b) < 2 and len(order) > 1:  # BatchNorm cannot train on a single trial
            continue
        x, _, y = model.to_model_space(reach_tr[b], drink_tr[b])
        if config.augment_yaw_deg > 0 or config.augment_scale > 0:
            x, y = augment(x, y, config.augment_yaw_deg, config.augment_scale, augment_gen)
        pred = model(
            x,
            target=y,
            teacher_forcing=tf,
            generator=sampling_gen,
            exclude=b if templated else None,
        )
        err = mpjpe(pred, y, dim=1) * t.scale
        loss = err
        if config.velocity_weight() > 0:
            loss = loss + config.velocity_weight() * difference_error(pred, y, x, 1) * t.scale
        if config.smooth_acceleration > 0:
            loss = loss + config.smooth_acceleration * difference_error(pred, y, x, 2) * t.scale
        t.optimiser.zero_grad(set_to_none=True)
        loss.backward()
        t.optimiser.step()
        total += float(err.detach()) * len(b)
    return 1000.0 * total / len(order)


def _check_finite(t: Trainer, epoch: int, train_mm: float, val_mm: float) -> None:
    """DataError (exit 2) when the epoch diverged: a non-finite loss or weight."""
    bad = [
        k
        for k, v in t.model.state_dict().items()
        if v.is_floating_point() and not bool(torch.isfinite(v).all())
    ]
    if bad or not (np.isfinite(train_mm) and np.isfinite(val_mm)):
        what = (
            f"non-finite weights in {bad[0]}"
            if bad
            else f"training loss {train_mm:g} mm, validation loss {val_mm:g} mm"
        )
        raise DataError(
            t.data_path,
            f"training diverged at epoch {epoch} ({what}); no run written",
            expected=f"settings that train (e.g. a learning rate below lr = {t.config.lr:g})",
        )


def _advance(
    t: Trainer, state: TrainingState, train_mm: float, val_mm: float, lr: float, seconds: float
) -> TrainingState:
    """The state after one more epoch: log row, best weights, early-stopping count."""
    epoch = state.epoch + 1
    rows = state.rows + [
        {
            "epoch": epoch,
            "train_loss_mm": f"{train_mm:.4f}",
            "val_loss_mm": f"{val_mm:.4f}",
            "lr": f"{lr:.6g}",
            "seconds": f"{seconds:.3f}",
        }
    ]
    best_val, bad_epochs, best_state, record = (
        state.best_val,
        state.bad_epochs + 1,
        state.best_state,
        state.record,
    )
    if val_mm < best_val:
        best_val, bad_epochs = val_mm, 0
        best_state = {k: v.detach().cpu().clone() for k, v in t.model.state_dict().items()}
        record = record.with_progress(best_epoch=epoch, best_val_mm=best_val)
    if t.lr != lr:  # a new lr phase gets its own patience
        bad_epochs = 0
    record = record.with_progress(finished=_should_stop(t.config, epoch, bad_epochs))
    return TrainingState(
        epoch=epoch,
        best_val=best_val,
        bad_epochs=bad_epochs,
        rows=rows,
        best_state=best_state,
        record=record,
    )


def _train(config: TrainConfig, data_path, out_dir: Path, resume: bool, progress: bool) -> Path:
    t, state = _setup(config, data_path, out_dir, resume, progress)
    bar = tqdm(
        range(state.epoch, config.epochs),
        desc=f"train {config.model}",
        disable=not progress,
        initial=state.epoch,
        total=config.epochs,
    )
    written = False  # this call replaced the run directory's set at least once
    try:
        for epoch in bar:
            if state.record.finished:
                break
            t0, lr = time.perf_counter(), t.lr
            train_mm = _train_epoch(t, epoch)
            t.scheduler.step()
            val_mm = _epoch_loss(t.model, *t.val_tensors, 256, t.scale)
            _check_finite(t, epoch + 1, train_mm, val_mm)
            state = _advance(t, state, train_mm, val_mm, lr, time.perf_counter() - t0)
            if state.record.finished and epoch + 1 < config.epochs:
                # Early stopping is a normal end: size the bar to the epochs run, or it closes
                # short and turns red in a notebook, which reads as a failure.
                bar.set_description(f"train {config.model} (early stop)")
                bar.reset(total=epoch + 1)
            bar.set_postfix(
                train_mm=f"{train_mm:.1f}", val_mm=f"{val_mm:.1f}", best=f"{state.best_val:.1f}"
            )
            _write_epoch(t, state, out_dir)
            written = True
    except DataError:
        if written and not resume:  # a diverged fresh run leaves no run directory behind
            remove_files(out_dir, RUN_FILES)
            with contextlib.suppress(OSError):
                out_dir.rmdir()
        raise
    finally:
        bar.close()
    return out_dir
