"""A training run: its configuration (:class:`TrainConfig`), its record (:class:`RunRecord`,
the typed ``config.json``) and the trained model loaded back (:func:`load_run`).

``config.json`` (written by :func:`drinklib.learn.train.train`) holds the model and train config,
the training objective, the normalisation, the dataset's path and hash, the exact training,
validation and test trials (indices and ids), the library version, the condition the model is
conditioned on (``"reach"``: the observed 30-frame reach) and the best epoch.
:meth:`RunRecord.from_json` checks it, so code reads typed fields, not dict look-ups.
"""

from __future__ import annotations

import hashlib
import json
import pickle
import zipfile
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np
import torch

from drinklib import __version__
from drinklib.errors import DataError
from drinklib.learn.model import MODEL_NAMES, DrinkingModel, ModelConfig, build_model

CONDITIONS = ("reach",)
"""What a run's model is conditioned on; ``"reach"``: the observed reach (frames 0..29)."""

# Per-model smoothness weight used when TrainConfig.smooth_velocity is None (see TrainConfig).
DEFAULT_SMOOTH_VELOCITY = {"ar-stsgcn": 3.0, "stsgcn-oneshot": 0.0, "simlpe": 0.0}
DEFAULT_MODEL_CONFIG = {
    "ar-stsgcn": {}, "simlpe": {},
    "stsgcn-oneshot": {"template": "knn-scaled", "dct_coefficients": 16, "texture": 0.45},
}
"""Per-model :class:`ModelConfig` overrides used when ``TrainConfig.model_config`` is None.

The default model (one-shot STS-GCN predicting, in a 16-coefficient DCT basis, the residual over
the arm-length-scaled k-NN template) was chosen on validation participants only: in each of the
4 training folds of the 12 UE-ADL participants (GroupKFold, seed 0, 40 epochs), the validation
participant that :func:`drinklib.learn.train.train` holds out; pooled validation MPJPE / median
hand speed peaks / median SPARC: one-shot + k-NN + DCT16 34.1 mm / 3 / -2.85; one-shot + scaled
k-NN + DCT16 34.1 / 2 / -2.79 (kept: equal error, fewer peaks); siMLPe + k-NN + DCT16 34.7 / 3 /
-2.72; one-shot + k-NN, frame output 35.4 / 19 / -3.33 (the DCT basis removes the jitter);
one-shot, no template, frame output, velocity weight 3: 34.4 / 2.5 / -2.73; AR, velocity weight
0: 37.8 / 8.5 / -5.12 (AR with weight 3 had not converged in 40 epochs: 71.7 mm).

Texture 0.45 (``ModelConfig.texture``): the median of the weights that
:func:`drinklib.learn.crossval.select_texture` chose in the 4 UE-ADL participant folds (0.6, 0,
0.4, 0.5), each on its 9 training participants only (nested leave-one-participant-out, seed 0):
the most accurate weight whose drinks a participant-grouped discriminator tells from human ones
with at most 0.75 balanced accuracy. Without texture the same models' inner drinks were told
apart at 0.70-0.93."""
LOG_COLUMNS = ("epoch", "train_loss_mm", "val_loss_mm", "lr", "seconds")


@dataclass
class TrainConfig:
    """Training hyper-parameters (defaults close to the STS-GCN reference, scaled to ~200 trials).

    Attributes
    ----------
    model : str
        One of ``MODEL_NAMES``: ``"ar-stsgcn"`` (the paper's), ``"stsgcn-oneshot"``,
        ``"simlpe"``.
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
        1 +- ``augment_scale`` (other bodies, other seat orientations). 0 disables each. Off by
        default: on the training participants of the 4 UE-ADL folds (nested
        leave-one-participant-out, seed 0, :func:`drinklib.learn.crossval.select_texture`'s
        inner runs) scale +-10 % changed the mean inner MPJPE by -0.4 mm without texture (worse
        in 1 of 4 folds) and +0.1 mm at the chosen texture, yaw +-15 deg by -0.1 mm (worse in 2
        of 4) and -0.4 mm: less than the folds' own differences (up to +-2.5 mm).
    smooth_velocity : float or None
        Weight (dimensionless) of the velocity-matching term added to the MPJPE loss (metres per
        frame, see :func:`drinklib.learn.model.difference_error`); 0 = MPJPE only. None (default) = the
        per-model value in ``DEFAULT_SMOOTH_VELOCITY`` (:meth:`velocity_weight`): 3 for the AR
        model, 0 for the one-pass models. Chosen on validation participants only (those
        train() holds out inside each training fold of a 3-fold UE-ADL participant
        cross-validation) with a rule fixed beforehand: the smoothest setting (hand-path mean
        second difference) within 1 mm of the MPJPE-only pooled validation MPJPE. AR, among
        velocity 0, 1, 3, 10 and velocity 1 + acceleration 1: 3 took the second difference from
        20.6 to 2.6 mm/frame**2 (human 0.9) at validation MPJPE 37.2 vs 37.5 mm; acceleration 1
        and velocity 10 cost 26-58 mm. One-shot, among 0, 0.3, 1: 0.3 cost 1.2 mm and 1 cost
        31 mm. The one-pass models with a DCT output basis cannot express jitter, so need none.
    smooth_acceleration : float
        Weight of the acceleration-matching term (metres per frame**2), 0 by default.
    device : str
        ``"cpu"`` or ``"cuda"``.
    threads : int
        torch intra-op threads on CPU (1 keeps runs bitwise reproducible).
    model_config : dict or None
        Overrides of :class:`ModelConfig` fields (other than ``name``); None (default) = the
        validated architecture for ``model`` in ``DEFAULT_MODEL_CONFIG``
        (:meth:`model_overrides`).
    pretrain_data : str or None
        A dataset NPZ of another arm task (e.g. the combing-hair trials, ``drinklib preprocess
        --task comb``) to pretrain on before the drinks: the same architecture is first trained
        on its trials of this run's *training* participants only (``RUN/pretrain/``, a run
        directory of its own) and its weights, all but the normalisation and the template bank,
        initialise the drink model (:func:`drinklib.learn.train.train`). None (default): no
        pretraining. With the 120 UE-ADL combing trials, on the training participants of the 4
        folds (nested leave-one-participant-out, seed 0, 36 inner runs) the mean inner MPJPE
        without texture went from 55.8 to 55.3 mm (lower in 4 of 4 folds); on the outer test
        participants it was 54.0 against 53.6 mm with a discriminator of 0.882 against 0.781.
        Off by default: it needs a second task of the same people, and did not carry over.
    """

    model: str = "stsgcn-oneshot"
    seed: int = 0
    epochs: int = 40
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
    model_config: dict | None = None
    pretrain_data: str | None = None

    def __post_init__(self):
        if self.pretrain_data is not None:
            self.pretrain_data = str(self.pretrain_data)
        self.milestones = tuple(float(m) for m in self.milestones)
        self.holdout_participants = tuple(str(p) for p in self.holdout_participants)
        self.holdout_bottles = tuple(int(b) for b in self.holdout_bottles)
        if self.model_config is not None:
            self.model_config = dict(self.model_config)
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

    def model_overrides(self) -> dict:
        """``model_config``, or the validated default for ``model`` when it is None."""
        if self.model_config is None:
            return dict(DEFAULT_MODEL_CONFIG[self.model])
        return dict(self.model_config)

    def model_cfg(self) -> ModelConfig:
        return ModelConfig(name=self.model, **self.model_overrides())

    def to_dict(self) -> dict:
        d = asdict(self)
        for k in ("milestones", "holdout_participants", "holdout_bottles"):
            d[k] = list(d[k])
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in known})




def paper_config(base: TrainConfig | None = None) -> TrainConfig:
    """Lee & Spiers' configuration: the autoregressive STS-GCN exactly as the reference network
    (BatchNorm, absolute-position output) trained on MPJPE alone (velocity weight 0) for 80
    epochs, with ``base``'s other settings, seed and hold-outs (``drinklib train
    --paper-config``); no pretraining.
    """
    base = base or TrainConfig()
    return replace(base, model="ar-stsgcn", epochs=80, smooth_velocity=0.0,
                   smooth_acceleration=0.0, pretrain_data=None,
                   model_config={"norm": "batch", "residual_output": False})


def simlpe_config(base: TrainConfig | None = None) -> TrainConfig:
    """The siMLPe peer (Guo et al. 2023) as published: frames out, no template, same data,
    loss (MPJPE + ``base``'s velocity term) and trainer as ``base``, no pretraining."""
    base = base or TrainConfig()
    return replace(base, model="simlpe", model_config={}, pretrain_data=None)


@dataclass(frozen=True)
class TrialSet:
    """Trials of one role in a run (training, validation or test).

    Attributes
    ----------
    index : tuple of int
        Indices into the run's training dataset.
    ids : tuple of str
        Their ``Dataset.trial_ids``.
    """

    index: tuple
    ids: tuple

    @classmethod
    def of(cls, index: np.ndarray, ids: np.ndarray) -> "TrialSet":
        return cls(tuple(int(i) for i in index), tuple(str(i) for i in ids[index]))

    @classmethod
    def from_json(cls, obj: dict) -> "TrialSet":
        """From the ``{"index": [...], "ids": [...]}`` object a run's ``config.json`` holds."""
        return cls(tuple(int(i) for i in obj["index"]), tuple(str(i) for i in obj["ids"]))

    def array(self) -> np.ndarray:
        """(N,) int64 indices."""
        return np.asarray(self.index, dtype=np.int64)


def run_fields_from_json(meta: dict) -> dict:
    """The fields every run record shares (training data, trial sets, progress, version), parsed
    from a ``config.json`` object; KeyError / TypeError / ValueError on a bad one (the record's
    ``from_json`` names the file)."""
    data = meta["data"]
    return dict(
        data_path=str(data["path"]), data_hash=str(data["hash"]), n_trials=int(data["n_trials"]),
        data_source=str(data["source"]), synthetic=bool(data["synthetic"]),
        training=TrialSet.from_json(meta["training_trials"]),
        validation=TrialSet.from_json(meta["validation_trials"]),
        test=TrialSet.from_json(meta["test_trials"]), best_epoch=meta["best_epoch"],
        best_val_mm=meta["best_val_mm"], finished=bool(meta["finished"]),
        version=str(meta["version"]))


@dataclass(frozen=True)
class RunRecord:
    """The typed ``config.json`` of a run directory.

    Attributes
    ----------
    model_config : ModelConfig
    train_config : TrainConfig
    condition : str
        ``"reach"`` (see ``CONDITIONS``).
    velocity_weight, acceleration_weight : float
        The objective's smoothness terms (MPJPE has weight 1).
    scale_m : float
        Metres per normalised unit.
    data_path : str
        The training dataset as given (resolved).
    data_hash : str
        Its :func:`drinklib.prep.dataset.data_hash`.
    n_trials : int
    data_source : str
    synthetic : bool
        The training data were (partly) synthetic.
    training, validation, test : TrialSet
    best_epoch : int or None
    best_val_mm : float or None
        Validation MPJPE (mm) at the best epoch.
    finished : bool
    version : str
        drinklib version that trained it.
    """

    model_config: ModelConfig
    train_config: TrainConfig
    condition: str
    velocity_weight: float
    acceleration_weight: float
    scale_m: float
    data_path: str
    data_hash: str
    n_trials: int
    data_source: str
    synthetic: bool
    training: TrialSet
    validation: TrialSet
    test: TrialSet
    best_epoch: int | None = None
    best_val_mm: float | None = None
    finished: bool = False
    version: str = __version__

    def to_json(self) -> dict:
        """The ``config.json`` object."""
        return {
            "library": "drinklib", "version": self.version, "condition": self.condition,
            "model_config": self.model_config.to_dict(),
            "train_config": self.train_config.to_dict(),
            "objective": {"mpjpe": 1.0, "velocity": self.velocity_weight,
                          "acceleration": self.acceleration_weight},
            "normalisation": {"origin": "shoulder of the first input frame",
                              "scale_m": self.scale_m},
            "data": {"path": self.data_path, "hash": self.data_hash, "n_trials": self.n_trials,
                     "source": self.data_source, "synthetic": self.synthetic},
            **{f"{k}_trials": {"index": list(getattr(self, k).index),
                               "ids": list(getattr(self, k).ids)}
               for k in ("training", "validation", "test")},
            "best_epoch": self.best_epoch, "best_val_mm": self.best_val_mm,
            "finished": self.finished,
        }

    @classmethod
    def from_json(cls, meta: dict, path) -> "RunRecord":
        """Parse a ``config.json`` object; DataError naming ``path`` and the bad field."""
        try:
            return cls(
                model_config=ModelConfig(**meta["model_config"]),
                train_config=TrainConfig.from_dict(meta["train_config"]),
                condition=str(meta.get("condition", "reach")),
                velocity_weight=float(meta["objective"]["velocity"]),
                acceleration_weight=float(meta["objective"]["acceleration"]),
                scale_m=float(meta["normalisation"]["scale_m"]),
                **run_fields_from_json(meta))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise DataError(path, f"not a valid run config ({type(exc).__name__}: {exc})",
                            expected="config.json written by drinklib train") from exc

    def with_progress(self, **changes) -> "RunRecord":
        """A copy with ``best_epoch`` / ``best_val_mm`` / ``finished`` updated."""
        return replace(self, **changes)


def read_config_json(run_dir) -> tuple[dict, Path]:
    """The parsed ``run_dir/config.json`` object of any run (either condition) and its path.

    Raises
    ------
    DataError
        Missing file, not UTF-8 JSON, or not a JSON object.
    """
    path = Path(run_dir) / "config.json"
    if not path.is_file():
        raise DataError(path, "no such file", expected="a run directory from drinklib train")
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DataError(path, f"not a valid run config ({type(exc).__name__}: {exc})",
                        expected="config.json written by drinklib train") from exc
    if not isinstance(meta, dict):
        raise DataError(path, "not a valid run config (not a JSON object)",
                        expected="config.json written by drinklib train")
    return meta, path


def read_record(run_dir) -> RunRecord:
    """:class:`RunRecord` of ``run_dir/config.json``.

    Raises
    ------
    DataError
        Missing, unparsable or incomplete config.
    """
    return RunRecord.from_json(*read_config_json(run_dir))


def load_torch_file(path: Path):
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


def load_weights(model: torch.nn.Module, state: dict, path: Path) -> None:
    try:
        model.load_state_dict(state, strict=True)
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise DataError(path, f"weights do not fit the model in config.json "
                              f"({str(exc).splitlines()[0]} ...)",
                        expected="weights of the configured architecture") from exc



@dataclass
class TrainedRun:
    """A trained run loaded from its directory (see :func:`load_run`).

    Attributes
    ----------
    run_dir : Path
    model : DrinkingModel
        In eval mode, on CPU.
    record : RunRecord
        The typed ``config.json``.
    run_id : str
        ``<directory name>-<first 12 hex digits of the SHA-256 of model.pt>``: names the weights.
    """

    run_dir: Path
    model: DrinkingModel
    record: RunRecord
    run_id: str

    @property
    def name(self) -> str:
        return self.record.model_config.name

    @property
    def training_trials(self) -> list:
        """Ids (``Dataset.trial_ids``) of the trials the model was trained on."""
        return list(self.record.training.ids)

    @property
    def training_index(self) -> np.ndarray:
        """(N,) int64 indices of the training trials in the training dataset."""
        return self.record.training.array()

    def generate(self, reach: np.ndarray, texture: float | None = None) -> np.ndarray:
        """Generate drinking trajectories from observed reaches.

        Parameters
        ----------
        reach : ndarray (B, 30, 4, 3) or (30, 4, 3)
            Reach-to-grasp (onset -> grasp), metres, body frame.
        texture : float, optional
            Overrides the run's ``ModelConfig.texture`` (see :meth:`DrinkingModel.generate`).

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
            out = self.model.generate(torch.from_numpy(reach), texture).numpy().astype(np.float64)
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
    record = read_record(run_dir)
    model = build_model(record.model_config)
    weights = run_dir / "model.pt"
    load_weights(model, load_torch_file(weights), weights)
    model.eval()
    run_id = f"{run_dir.resolve().name}-{hashlib.sha256(weights.read_bytes()).hexdigest()[:12]}"
    return TrainedRun(run_dir=run_dir, model=model, record=record, run_id=run_id)
