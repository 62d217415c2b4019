"""Training loop for the STS-GCN drinking models, run directories, resuming, loading.

The loss is MPJPE (Lee & Spiers eq. 1: mean Euclidean error, not squared) over the whole
120-frame drink, back-propagated through the autoregressive rollout, plus optional smoothness
terms ``smooth_velocity * velocity error + smooth_acceleration * acceleration error``
(:func:`drinklib.learn.model.difference_error`, the join to the last input frame included). MPJPE alone
let the AR model's hand path jitter (mean second difference 18.7 mm/frame**2 against 0.81 for the
human UE-ADL drinks, and a jump of ~8 mm at the first generated frame); validation MPJPE, not the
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
* ``checkpoint.pt`` — the last epoch's model, optimiser, scheduler, epoch, early-stopping state
  and every RNG state, for ``resume``.

Same seed, same data, same config -> bitwise identical weights on CPU (deterministic algorithms,
one thread by default).
"""

from __future__ import annotations

import csv
import io
import json
import pickle
import time
import zipfile
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from drinklib import __version__
from drinklib.conventions import MODEL_INPUT_FRAMES, N_REACH
from drinklib.prep.dataset import Dataset, load_dataset
from drinklib.errors import DataError
from drinklib.fileio import atomic_write, atomic_write_text
from drinklib.learn.model import (MODEL_NAMES, DrinkingModel, ModelConfig, build_model,
                            difference_error, mpjpe)

# Per-model smoothness weight used when TrainConfig.smooth_velocity is None (see TrainConfig).
DEFAULT_SMOOTH_VELOCITY = {"ar-stsgcn": 3.0, "stsgcn-oneshot": 0.0}
LOG_COLUMNS = ("epoch", "train_loss_mm", "val_loss_mm", "lr", "seconds")


@dataclass
class TrainConfig:
    """Training hyper-parameters (defaults close to the STS-GCN reference, scaled to ~200 trials).

    Attributes
    ----------
    model : str
        ``"ar-stsgcn"`` or ``"stsgcn-oneshot"``.
    seed : int
        Seeds model init, dropout, shuffling, the validation split and scheduled sampling.
    epochs : int
        Maximum epochs.
    lr, weight_decay : float
        Adam learning rate and L2 weight decay (reference: 1e-2, 1e-5).
    milestones : tuple of float
        MultiStepLR milestones as fractions of ``epochs``; ``gamma`` the decay factor.
    batch_size : int
    patience : int
        Early stopping: stop after this many epochs without a better validation MPJPE, not
        before the first learning-rate milestone, and counting afresh after each milestone
        (stopping in the high-lr phase ended AR runs at epoch ~20 of 80 in the first UE-ADL runs,
        before the schedule had decayed once).
    holdout_participants : tuple of str
        Participants never used for training or validation (the test set).
    holdout_bottles : tuple of int
        Bottle grid indices never used for training or validation (synthetic grid protocol).
    val_fraction : float
        Fraction of the remaining participants (at least one) held out for validation; with
        fewer than 3 remaining participants, that fraction of trials instead.
    teacher_forcing : float
        Initial scheduled-sampling probability (0 = pure rollout); decays linearly to 0 at
        ``teacher_forcing_epochs``.
    teacher_forcing_epochs : int
    augment_yaw_deg, augment_scale : float
        Training-time augmentation per trial: rotation about the vertical axis through the
        first-frame shoulder, uniform in +-``augment_yaw_deg``, and isotropic scaling uniform in
        1 +- ``augment_scale`` (other bodies, other seat orientations). 0 disables each.
    smooth_velocity : float or None
        Weight (dimensionless) of the velocity-matching term added to the MPJPE loss (metres per
        frame, see :func:`drinklib.learn.model.difference_error`); 0 = MPJPE only. None (default) = the
        per-model value in ``DEFAULT_SMOOTH_VELOCITY`` (:meth:`velocity_weight`): 3 for the AR
        model, 0 for the one-shot ablation. Both were chosen on validation participants only (the
        one train() holds out inside each training fold of the 3-fold UE-ADL participant
        cross-validation) with a rule fixed beforehand: the smoothest setting (hand-path mean
        second difference) within 1 mm of the MPJPE-only pooled validation MPJPE. AR, among
        velocity 0, 1, 3, 10 and velocity 1 + acceleration 1: 3 took the second difference from
        20.6 to 2.6 mm/frame**2 (human 0.9) at validation MPJPE 37.2 vs 37.5 mm; acceleration 1
        and velocity 10 cost 26-58 mm. One-shot, among 0, 0.3, 1: 0.3 cost 1.2 mm and 1 cost
        31 mm (it slows the one-shot's convergence). Record: ``outputs/model/cv_ue_adl_v3/tuning/``.
    smooth_acceleration : float
        Weight of the acceleration-matching term (metres per frame**2), 0 by default.
    device : str
        ``"cpu"`` or ``"cuda"``.
    threads : int
        torch intra-op threads on CPU (1 keeps runs bitwise reproducible).
    model_config : dict
        Overrides of :class:`ModelConfig` fields (other than ``name``).
    """

    model: str = "ar-stsgcn"
    seed: int = 0
    epochs: int = 80
    lr: float = 1e-2
    weight_decay: float = 1e-5
    milestones: tuple = (0.5, 0.8)
    gamma: float = 0.1
    batch_size: int = 8
    patience: int = 20
    holdout_participants: tuple = ()
    holdout_bottles: tuple = ()
    val_fraction: float = 0.15
    teacher_forcing: float = 0.0
    teacher_forcing_epochs: int = 30
    augment_yaw_deg: float = 0.0
    augment_scale: float = 0.0
    smooth_velocity: float | None = None
    smooth_acceleration: float = 0.0
    device: str = "cpu"
    threads: int = 1
    model_config: dict = field(default_factory=dict)

    def __post_init__(self):
        self.milestones = tuple(float(m) for m in self.milestones)
        self.holdout_participants = tuple(str(p) for p in self.holdout_participants)
        self.holdout_bottles = tuple(int(b) for b in self.holdout_bottles)
        if self.model not in MODEL_NAMES:
            raise ValueError(f"model {self.model!r}; expected one of {MODEL_NAMES}")
        if not 0.0 <= self.teacher_forcing <= 1.0:
            raise ValueError(f"teacher_forcing {self.teacher_forcing}; expected in [0, 1]")
        if self.velocity_weight() < 0 or self.smooth_acceleration < 0:
            raise ValueError(f"smooth_velocity {self.smooth_velocity}, smooth_acceleration "
                             f"{self.smooth_acceleration}; expected >= 0")

    def velocity_weight(self) -> float:
        """``smooth_velocity``, or the validated default for ``model`` when it is None."""
        if self.smooth_velocity is None:
            return DEFAULT_SMOOTH_VELOCITY[self.model]
        return float(self.smooth_velocity)

    def model_cfg(self) -> ModelConfig:
        return ModelConfig(name=self.model, **self.model_config)

    def to_dict(self) -> dict:
        d = asdict(self)
        for k in ("milestones", "holdout_participants", "holdout_bottles"):
            d[k] = list(d[k])
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in known})


def split_trials(ds: Dataset, config: TrainConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Train / validation / test trial indices for ``config``.

    Test = held-out participants or bottles; validation = ``val_fraction`` of the remaining
    participants (seeded choice), or of the remaining trials when fewer than 3 participants
    remain. Returns sorted int arrays into ``ds``.

    Raises
    ------
    DataError
        A held-out participant is not in the data, or no training trials are left.
    """
    where = ds.path or "<in-memory dataset>"
    present = set(ds.participant.tolist())
    absent = [p for p in config.holdout_participants if p not in present]
    if absent:
        raise DataError(where, f"held-out participant(s) {absent} not in the data",
                        column="participant", expected=f"some of {sorted(present)}")
    test = np.isin(ds.participant, config.holdout_participants)
    if config.holdout_bottles:
        test |= np.isin(ds.bottle_index, config.holdout_bottles)
    pool = np.flatnonzero(~test)
    rng = np.random.default_rng(config.seed)
    parts = sorted(set(ds.participant[pool].tolist()))
    if len(parts) >= 3:
        n_val = max(1, int(round(config.val_fraction * len(parts))))
        val_parts = rng.choice(parts, size=n_val, replace=False)
        is_val = np.isin(ds.participant[pool], val_parts)
    else:
        n_val = max(1, int(round(config.val_fraction * len(pool))))
        is_val = np.zeros(len(pool), bool)
        is_val[rng.choice(len(pool), size=n_val, replace=False)] = True
    train_idx, val_idx = pool[~is_val], pool[is_val]
    if len(train_idx) == 0:
        raise DataError(where, "no training trials left after hold-out and validation split",
                        expected="at least one training trial")
    return np.sort(train_idx), np.sort(val_idx), np.flatnonzero(test)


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
    return t[:, N_REACH - MODEL_INPUT_FRAMES:N_REACH], t[:, N_REACH:]


def augment(x: torch.Tensor, y: torch.Tensor, yaw_deg: float, scale: float,
            generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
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
    rot = torch.stack([torch.stack([c, -si, z], 1), torch.stack([si, c, z], 1),
                       torch.stack([z, z, o], 1)], 1) * s[:, None, None]
    rot = rot.to(x.device, x.dtype)
    return torch.einsum("bij,bjtv->bitv", rot, x), torch.einsum("bij,bjtv->bitv", rot, y)


def _save_torch(path: Path, obj) -> None:
    buf = io.BytesIO()
    torch.save(obj, buf)
    with atomic_write(path, "wb") as f:
        f.write(buf.getvalue())


def _load_torch(path: Path):
    """torch.load(weights_only=True) with a DataError naming ``path`` on a bad file."""
    if not path.is_file():
        raise DataError(path, "no such file", expected="a torch checkpoint")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except (RuntimeError, EOFError, OSError, ValueError, pickle.UnpicklingError,
            zipfile.BadZipFile) as exc:
        raise DataError(path, f"unreadable or truncated checkpoint ({type(exc).__name__}: "
                              f"{str(exc).splitlines()[0] if str(exc) else ''})",
                        expected="a file written by drinklib train") from exc


def _load_state(model: torch.nn.Module, state: dict, path: Path) -> None:
    try:
        model.load_state_dict(state, strict=True)
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise DataError(path, f"weights do not fit the model in config.json "
                              f"({str(exc).splitlines()[0]} ...)",
                        expected="weights of the configured architecture") from exc


def _epoch_loss(model: DrinkingModel, reach, drink, batch: int, scale: float) -> float:
    """Validation MPJPE in mm over (reach, drink) in eval mode."""
    model.eval()
    total, n = 0.0, 0
    with torch.no_grad():
        for i in range(0, len(reach), batch):
            x, _, y = model.to_model_space(reach[i:i + batch], drink[i:i + batch])
            err = mpjpe(model(x), y, dim=1) * scale
            total += float(err) * len(x)
            n += len(x)
    return 1000.0 * total / max(n, 1)


def _write_log(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=LOG_COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def train(config: TrainConfig, data_path, out_dir, *, resume: bool = False,
          progress: bool = True) -> Path:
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
    deterministic, threads = torch.are_deterministic_algorithms_enabled(), torch.get_num_threads()
    # cuBLAS refuses deterministic mode without CUBLAS_WORKSPACE_CONFIG: only warn there.
    torch.use_deterministic_algorithms(True, warn_only=config.device != "cpu")
    if config.device == "cpu":
        torch.set_num_threads(config.threads)
    try:
        return _train(config, data_path, Path(out_dir), resume, progress)
    finally:
        torch.use_deterministic_algorithms(deterministic)
        torch.set_num_threads(threads)


def _train(config: TrainConfig, data_path, out_dir: Path, resume: bool, progress: bool) -> Path:
    ds = load_dataset(data_path)
    digest = ds.data_hash
    train_idx, val_idx, test_idx = split_trials(ds, config)
    device = torch.device(config.device)
    torch.manual_seed(config.seed)
    mcfg = config.model_cfg()
    model = build_model(mcfg).to(device)
    scale = normalisation_scale(ds.joints[train_idx])
    model.set_normalisation(scale)
    optimiser = torch.optim.Adam(model.parameters(), lr=config.lr,
                                 weight_decay=config.weight_decay)
    scheduler = torch.optim.lr_scheduler.MultiStepLR(optimiser, _milestones(config), config.gamma)
    shuffle_gen = torch.Generator().manual_seed(config.seed)
    sampling_gen = torch.Generator().manual_seed(config.seed + 1)
    augment_gen = torch.Generator().manual_seed(config.seed + 2)

    lambda_vel = config.velocity_weight()
    ids = ds.trial_ids
    meta = {
        "library": "drinklib", "version": __version__,
        "model_config": mcfg.to_dict(), "train_config": config.to_dict(),
        "objective": {"mpjpe": 1.0, "velocity": lambda_vel,
                      "acceleration": config.smooth_acceleration},
        "normalisation": {"origin": "shoulder of the first input frame", "scale_m": scale},
        "data": {"path": str(Path(data_path).resolve()), "hash": digest, "n_trials": len(ds),
                 "source": ds.source, "synthetic": bool(ds.synthetic.any())},
        "training_trials": {"index": train_idx.tolist(), "ids": ids[train_idx].tolist()},
        "validation_trials": {"index": val_idx.tolist(), "ids": ids[val_idx].tolist()},
        "test_trials": {"index": test_idx.tolist(), "ids": ids[test_idx].tolist()},
        "best_epoch": None, "best_val_mm": None, "finished": False,
    }
    start_epoch, best_val, bad_epochs, rows = 0, float("inf"), 0, []
    best_state = None
    ckpt_path = out_dir / "checkpoint.pt"
    if resume:
        start_epoch, best_val, bad_epochs, rows, best_state, meta = _resume(
            out_dir, config, digest, model, optimiser, scheduler,
            (shuffle_gen, sampling_gen, augment_gen), meta)
    else:
        out_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out_dir / "config.json", json.dumps(meta, indent=2))

    reach_tr, drink_tr = _tensors(ds.joints[train_idx], device)
    # Without validation trials (a one-trial pool) early stopping watches the training trials.
    reach_va, drink_va = _tensors(ds.joints[val_idx] if len(val_idx) else ds.joints[train_idx],
                                  device)
    bar = tqdm(range(start_epoch, config.epochs), desc=f"train {config.model}",
               disable=not progress, initial=start_epoch, total=config.epochs)
    for epoch in bar:
        if meta["finished"]:
            break
        t0 = time.perf_counter()
        tf = config.teacher_forcing * max(0.0, 1.0 - epoch / max(config.teacher_forcing_epochs, 1))
        model.train()
        order = torch.randperm(len(reach_tr), generator=shuffle_gen).to(device)
        total = 0.0
        for i in range(0, len(order), config.batch_size):
            b = order[i:i + config.batch_size]
            if len(b) < 2 and len(order) > 1:   # BatchNorm cannot train on a single trial
                continue
            x, _, y = model.to_model_space(reach_tr[b], drink_tr[b])
            if config.augment_yaw_deg > 0 or config.augment_scale > 0:
                x, y = augment(x, y, config.augment_yaw_deg, config.augment_scale, augment_gen)
            pred = model(x, target=y, teacher_forcing=tf, generator=sampling_gen)
            err = mpjpe(pred, y, dim=1) * scale
            loss = err
            if lambda_vel > 0:
                loss = loss + lambda_vel * difference_error(pred, y, x, 1) * scale
            if config.smooth_acceleration > 0:
                loss = loss + config.smooth_acceleration * difference_error(pred, y, x, 2) * scale
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            total += float(err.detach()) * len(b)
        lr = optimiser.param_groups[0]["lr"]
        scheduler.step()
        train_mm = 1000.0 * total / len(order)
        val_mm = _epoch_loss(model, reach_va, drink_va, 256, scale)
        rows.append({"epoch": epoch + 1, "train_loss_mm": f"{train_mm:.4f}",
                     "val_loss_mm": f"{val_mm:.4f}", "lr": f"{lr:.6g}",
                     "seconds": f"{time.perf_counter() - t0:.3f}"})
        if val_mm < best_val:
            best_val, bad_epochs = val_mm, 0
            best_state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
            _save_torch(out_dir / "model.pt", best_state)
            meta["best_epoch"], meta["best_val_mm"] = epoch + 1, best_val
        else:
            bad_epochs += 1
        if optimiser.param_groups[0]["lr"] != lr:   # a new lr phase gets its own patience
            bad_epochs = 0
        meta["finished"] = _should_stop(config, epoch + 1, bad_epochs)
        bar.set_postfix(train_mm=f"{train_mm:.1f}", val_mm=f"{val_mm:.1f}", best=f"{best_val:.1f}")
        _write_log(out_dir / "log.csv", rows)
        atomic_write_text(out_dir / "config.json", json.dumps(meta, indent=2))
        _save_torch(ckpt_path, {
            "epoch": epoch + 1, "model": model.state_dict(), "optimiser": optimiser.state_dict(),
            "scheduler": scheduler.state_dict(), "best_val": best_val, "bad_epochs": bad_epochs,
            "best_state": best_state, "log": rows, "data_hash": digest,
            "train_config": json.dumps(_resume_key(config)),
            "rng_torch": torch.get_rng_state(), "rng_shuffle": shuffle_gen.get_state(),
            "rng_sampling": sampling_gen.get_state(), "rng_augment": augment_gen.get_state()})
    bar.close()
    return out_dir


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


def _resume(out_dir, config, digest, model, optimiser, scheduler, generators, meta):
    ckpt_path = out_dir / "checkpoint.pt"
    ck = _load_torch(ckpt_path)
    try:
        stored_cfg = json.loads(ck["train_config"])
        if ck["data_hash"] != digest:
            raise DataError(ckpt_path, f"data hash {ck['data_hash'][:12]}... differs from the "
                                       f"dataset's {digest[:12]}...",
                            expected="the dataset the run was started on")
        wanted = json.loads(json.dumps(_resume_key(config)))
        if stored_cfg != wanted:
            diff = sorted(k for k in stored_cfg.keys() | wanted.keys()
                          if stored_cfg.get(k) != wanted.get(k))
            raise DataError(ckpt_path, f"train config differs from the stored one in {diff}",
                            expected="the config the run was started with")
        _load_state(model, ck["model"], ckpt_path)
        optimiser.load_state_dict(ck["optimiser"])
        scheduler.load_state_dict(ck["scheduler"])
        torch.set_rng_state(ck["rng_torch"])
        for gen, key in zip(generators, ("rng_shuffle", "rng_sampling", "rng_augment")):
            gen.set_state(ck[key])
        stored_meta = json.loads((out_dir / "config.json").read_text(encoding="utf-8"))
        meta.update(best_epoch=stored_meta["best_epoch"], best_val_mm=stored_meta["best_val_mm"])
        # A run stopped early stays stopped unless more epochs were asked for.
        meta["finished"] = _should_stop(config, int(ck["epoch"]), int(ck["bad_epochs"]))
        return (int(ck["epoch"]), float(ck["best_val"]), int(ck["bad_epochs"]), list(ck["log"]),
                ck["best_state"], meta)
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, DataError):
            raise
        raise DataError(ckpt_path, f"checkpoint lacks or mangles {exc}",
                        expected="a checkpoint written by drinklib train") from exc


@dataclass
class TrainedRun:
    """A trained run loaded from its directory (see :func:`load_run`).

    Attributes
    ----------
    run_dir : Path
    model : DrinkingModel
        In eval mode, on CPU.
    config : dict
        The parsed ``config.json``.
    training_trials : list of str
        Ids (``Dataset.trial_ids``) of the trials the model was trained on.
    training_index : ndarray of int
        Their indices in the training dataset.
    """

    run_dir: Path
    model: DrinkingModel
    config: dict
    training_trials: list
    training_index: np.ndarray

    @property
    def name(self) -> str:
        return self.config["model_config"]["name"]

    def generate(self, reach: np.ndarray) -> np.ndarray:
        """Generate drinking trajectories from observed reaches.

        Parameters
        ----------
        reach : ndarray (B, 30, 4, 3) or (30, 4, 3)
            Reach-to-grasp (onset -> grasp), metres, body frame.

        Returns
        -------
        ndarray float64 (B, 120, 4, 3) (or (120, 4, 3) for a single reach): the drink, metres,
        body frame.
        """
        reach = np.asarray(reach, dtype=np.float32)
        single = reach.ndim == 3
        if single:
            reach = reach[None]
        cfg = self.model.config
        if reach.ndim != 4 or reach.shape[1:] != (cfg.input_frames, cfg.n_nodes, 3):
            raise ValueError(f"reach shape {reach.shape}; expected (B, {cfg.input_frames}, "
                             f"{cfg.n_nodes}, 3)")
        with torch.inference_mode():
            out = self.model.generate(torch.from_numpy(reach)).numpy().astype(np.float64)
        return out[0] if single else out

    def embed(self, reach: np.ndarray) -> np.ndarray:
        """Encoder latent of observed reaches.

        Parameters
        ----------
        reach : ndarray (B, 30, 4, 3), metres, body frame.

        Returns
        -------
        ndarray (B, 3 * 30 * 4): the encoder output (B, 3, 30, 4) flattened (C, T, V order).
        """
        with torch.inference_mode():
            x, _ = self.model.to_model_space(torch.as_tensor(np.asarray(reach, np.float32)))
            return self.model.embed(x).reshape(len(x), -1).numpy().astype(np.float64)

    def adjacencies(self) -> list[dict[str, np.ndarray]]:
        """Learned adjacencies per encoder layer: {"spatial": (T,V,V), "temporal": (V,T,T)}."""
        return [{k: v.numpy() for k, v in a.items()} for a in self.model.adjacencies()]


def load_run(run_dir) -> TrainedRun:
    """Load ``run_dir/config.json`` and ``run_dir/model.pt`` (weights only) into a TrainedRun.

    Raises
    ------
    DataError
        Missing / unparsable config, missing / truncated weights, or weights whose shapes do not
        fit the configured architecture; the message names the file.
    """
    run_dir = Path(run_dir)
    cfg_path = run_dir / "config.json"
    if not cfg_path.is_file():
        raise DataError(cfg_path, "no such file", expected="a run directory from drinklib train")
    try:
        meta = json.loads(cfg_path.read_text(encoding="utf-8"))
        mcfg = ModelConfig(**meta["model_config"])
        index = np.asarray(meta["training_trials"]["index"], dtype=np.int64)
        ids = list(meta["training_trials"]["ids"])
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise DataError(cfg_path, f"not a valid run config ({type(exc).__name__}: {exc})",
                        expected="config.json written by drinklib train") from exc
    model = build_model(mcfg)
    weights = run_dir / "model.pt"
    _load_state(model, _load_torch(weights), weights)
    model.eval()
    return TrainedRun(run_dir=run_dir, model=model, config=meta, training_trials=ids,
                      training_index=index)
