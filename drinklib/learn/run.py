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
import os
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np
import torch

from drinklib.learn.model import DrinkingModel, ModelConfig, build_model
from drinklib.learn.population import Population, read_population
from drinklib.learn.rundir import (
    SCALE,
    RunFields,
    TrialSet,
    get_checked,
    load_state,
    load_torch_file,
    load_weights,
    parse_record,
    read_config_json,
)

__all__ = [
    "CONDITIONS",
    "DEFAULT_MODEL_CONFIG",
    "DEFAULT_SMOOTH_VELOCITY",
    "RunRecord",
    "TrainConfig",
    "TrainedRun",
    "TrialSet",
    "load_run",
    "load_torch_file",
    "load_weights",
    "paper_config",
    "read_config_json",
    "read_record",
    "recorded_model_config",
    "simlpe_config",
]
from drinklib.learn.settings import (
    SMOOTHING,
    Choice,
    ModelOverride,
    SettingError,
    check_train,
    check_trained_model,
    model_rules,
    normalise,
    strict_kwargs,
    train_rules,
)

CONDITIONS = ("reach",)
"""What a run's model is conditioned on; ``"reach"``: the observed reach (frames 0..29)."""

# Per-model smoothness weight used when TrainConfig.smooth_velocity is None (see TrainConfig).
DEFAULT_SMOOTH_VELOCITY = {"ar-stsgcn": 3.0, "stsgcn-oneshot": 0.0, "simlpe": 0.0}
DEFAULT_MODEL_CONFIG = {
    "ar-stsgcn": {},
    "simlpe": {},
    "stsgcn-oneshot": {"template": "knn-scaled", "dct_coefficients": 16, "texture": 0.45},
}
"""Per-model :class:`ModelConfig` overrides used when ``TrainConfig.model_config`` is None.

The default model (one-shot STS-GCN predicting, in a 16-coefficient DCT basis, the residual over
the arm-length-scaled k-NN template) was chosen on validation participants only: in each
training fold of the UE-ADL participants, the validation participant that
:func:`drinklib.learn.train.train` holds out, comparing pooled validation MPJPE, median hand
speed peaks and median SPARC of the candidates (one-shot / siMLPe / AR, with and without the
k-NN template, DCT basis or frame output, velocity weights); the scaled k-NN template was kept
for an equal error with fewer speed peaks, and the DCT basis removes the jitter of frame output.

Texture 0.45 (``ModelConfig.texture``): the median of the weights that
:func:`drinklib.studies.crossval.nested_texture_selection` chose in the UE-ADL participant
folds, each on its training participants only (nested leave-one-participant-out, seed 0): the
most accurate weight whose drinks a participant-grouped discriminator tells from human ones
with at most :data:`drinklib.conventions.DISCRIMINATOR_BAR` balanced accuracy. The candidates'
numbers and the chosen weights are in docs/results.md."""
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
        (stopping in the high-lr phase ended runs before the schedule had decayed once).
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
        default: on the training participants' inner folds (nested leave-one-participant-out,
        :func:`drinklib.studies.crossval.nested_texture_selection`'s runs) neither changed the
        error by more than the folds differ among themselves (docs/results.md).
    smooth_velocity : float or None
        Weight (dimensionless) of the velocity-matching term added to the MPJPE loss (metres per
        frame, see :func:`drinklib.learn.model.difference_error`); 0 = MPJPE only. None
        (default) = the
        per-model value in ``DEFAULT_SMOOTH_VELOCITY`` (:meth:`velocity_weight`): 3 for the AR
        model, 0 for the one-pass models. Chosen on validation participants only (those
        train() holds out inside each training fold of a participant cross-validation) with a
        rule fixed beforehand: the smoothest setting (hand-path mean second difference) within
        1 mm of the MPJPE-only pooled validation MPJPE (the candidates and their numbers:
        docs/results.md). The one-pass models with a DCT output basis cannot express jitter, so
        need none.
    smooth_acceleration : float
        Weight of the acceleration-matching term (metres per frame**2), 0 by default.
    device : str
        ``"cpu"`` or ``"cuda"``.
    threads : int
        torch intra-op threads on CPU (1 keeps runs bitwise reproducible).
    model_config : ModelOverride or None
        Overrides of :class:`ModelConfig` fields (a mapping of the fields set; a dict is
        converted, unknown keys refused); None (default) = the
        validated architecture for ``model`` in ``DEFAULT_MODEL_CONFIG``
        (:meth:`model_overrides`).
    pretrain_data : str or None
        A dataset NPZ of another arm task (e.g. the combing-hair trials, ``drinklib preprocess
        --task comb``) to pretrain on before the drinks: the same architecture is first trained
        on its trials of this run's *training* participants only (``RUN/pretrain/``, a run
        directory of its own) and its weights, all but the normalisation and the template bank,
        initialise the drink model (:func:`drinklib.learn.train.train`). None (default): no
        pretraining. Off by default: it needs a second task of the same people, and its gain on
        the inner folds did not carry over to the outer test participants (docs/results.md).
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
    model_config: ModelOverride | None = None
    pretrain_data: str | None = None

    def __post_init__(self):
        # Checked as built (Python, CLI, --config, a run's config.json): settings.check_train.
        if isinstance(self.pretrain_data, os.PathLike):
            self.pretrain_data = os.fspath(self.pretrain_data)
        if self.model_config is not None:
            try:
                self.model_config = ModelOverride.of(self.model_config)
            except SettingError as exc:
                raise exc.nested("model_config") from None
        check_train(self)
        normalise(self, train_rules())

    def velocity_weight(self) -> float:
        """``smooth_velocity``, or the validated default for ``model`` when it is None."""
        if self.smooth_velocity is None:
            return DEFAULT_SMOOTH_VELOCITY[self.model]
        return float(self.smooth_velocity)

    def model_overrides(self) -> dict:
        """``model_config`` (as a dict), or the validated default for ``model`` when it is None."""
        if self.model_config is None:
            return dict(DEFAULT_MODEL_CONFIG[self.model])
        return dict(self.model_config)

    def model_cfg(self) -> ModelConfig:
        return ModelConfig(name=self.model, **self.model_overrides())

    def to_dict(self) -> dict:
        """The JSON object (``train_config.json``, ``config.json``'s ``train_config``)."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        for k in ("milestones", "holdout_participants", "holdout_bottles"):
            d[k] = list(d[k])
        if self.model_config is not None:
            d["model_config"] = self.model_config.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> TrainConfig:
        """From a JSON object of TrainConfig keys; SettingError naming an unknown key or a bad
        value (fields left out take their defaults)."""
        return cls(**strict_kwargs(cls, d, "TrainConfig"))


def paper_config(base: TrainConfig | None = None) -> TrainConfig:
    """Lee & Spiers' configuration: the autoregressive STS-GCN exactly as the reference network
    (BatchNorm, absolute-position output) trained on MPJPE alone (velocity weight 0) for 80
    epochs, with ``base``'s other settings, seed and hold-outs (``drinklib train
    --paper-config``); no pretraining.
    """
    base = base or TrainConfig()
    return replace(
        base,
        model="ar-stsgcn",
        epochs=80,
        smooth_velocity=0.0,
        smooth_acceleration=0.0,
        pretrain_data=None,
        model_config={"norm": "batch", "residual_output": False},
    )


def simlpe_config(base: TrainConfig | None = None) -> TrainConfig:
    """The siMLPe peer (Guo et al. 2023) as published: frames out, no template, same data,
    loss (MPJPE + ``base``'s velocity term) and trainer as ``base``, no pretraining."""
    base = base or TrainConfig()
    return replace(base, model="simlpe", model_config={}, pretrain_data=None)


@dataclass(frozen=True, kw_only=True)
class RunRecord(RunFields):
    """The typed ``config.json`` of a reach-conditioned run (the shared fields: RunFields).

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
    """

    model_config: ModelConfig
    train_config: TrainConfig
    condition: str
    velocity_weight: float
    acceleration_weight: float
    scale_m: float

    OWN_KEYS = ("model_config", "train_config", "objective", "normalisation")

    def to_json(self) -> dict:
        """The ``config.json`` object."""
        return {
            **self.shared_json(self.condition),
            "model_config": self.model_config.to_dict(),
            "train_config": self.train_config.to_dict(),
            "objective": {
                "mpjpe": 1.0,
                "velocity": self.velocity_weight,
                "acceleration": self.acceleration_weight,
            },
            "normalisation": {
                "origin": "shoulder of the first input frame",
                "scale_m": self.scale_m,
            },
        }

    @classmethod
    def from_json(cls, meta: dict, path) -> RunRecord:
        """Parse a ``config.json`` object, every value checked; DataError naming ``path`` and
        the key."""
        return parse_record(path, meta, cls.OWN_KEYS, cls._parse)

    @classmethod
    def _parse(cls, meta: dict) -> RunRecord:
        Choice(*CONDITIONS).check("condition", meta.get("condition", "reach"))
        for key in ("objective", "normalisation"):
            if not isinstance(meta.get(key), dict):
                raise SettingError(
                    key, meta.get(key), "an object (config.json written by drinklib train)"
                )
        objective, norm = meta["objective"], meta["normalisation"]
        try:
            train_config = TrainConfig.from_dict(meta.get("train_config"))
        except SettingError as exc:
            raise exc.nested("train_config") from None
        model_config = recorded_model_config(meta.get("model_config"))
        if model_config.name != train_config.model:
            raise SettingError(
                "model_config.name",
                model_config.name,
                f"train_config.model = {train_config.model!r}",
            )
        return cls(
            model_config=model_config,
            train_config=train_config,
            condition=meta.get("condition", "reach"),
            velocity_weight=float(get_checked(objective, "velocity", SMOOTHING, "objective.")),
            acceleration_weight=float(
                get_checked(objective, "acceleration", SMOOTHING, "objective.")
            ),
            scale_m=float(get_checked(norm, "scale_m", SCALE, "normalisation.")),
            **RunFields.fields_from_json(meta),
        )

    def with_progress(self, **changes) -> RunRecord:
        """A copy with ``best_epoch`` / ``best_val_mm`` / ``finished`` updated."""
        return replace(self, **changes)


def recorded_model_config(obj) -> ModelConfig:
    """The ``model_config`` object of a run's ``config.json``: every ModelConfig field checked
    (SettingError naming ``model_config.<key>``), the data contract and the template sizes of a
    trained model."""
    try:
        values = strict_kwargs(ModelConfig, obj, "ModelConfig")
        rules = model_rules()
        for key, value in values.items():
            rules[key].check(key, value)
        cfg = ModelConfig(**values)
        check_trained_model(cfg)
    except SettingError as exc:
        raise exc.nested("model_config") from None
    return cfg


def read_record(run_dir) -> RunRecord:
    """:class:`RunRecord` of ``run_dir/config.json``.

    Raises
    ------
    DataError
        Missing, unparsable or incomplete config, or a value out of range (names the key).
    """
    return RunRecord.from_json(*read_config_json(run_dir))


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
    population : Population or None
        ``RUN/population.json`` (the K = 0 predictor's texture), if written.
    """

    run_dir: Path
    model: DrinkingModel
    record: RunRecord
    run_id: str
    population: Population | None = None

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
            Overrides the run's population texture (``RUN/population.json``,
            :mod:`drinklib.learn.population`), else its ``ModelConfig.texture``
            (see :meth:`DrinkingModel.generate`).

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
            raise ValueError(
                f"reach shape {reach.shape}; expected (B, {cfg.input_frames}, {cfg.n_nodes}, 3)"
            )
        if texture is None and self.population is not None:
            texture = self.population.texture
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
    weights = load_state(model, run_dir)
    run_id = f"{run_dir.resolve().name}-{hashlib.sha256(weights.read_bytes()).hexdigest()[:12]}"
    return TrainedRun(
        run_dir=run_dir,
        model=model,
        record=record,
        run_id=run_id,
        population=read_population(run_dir),
    )
