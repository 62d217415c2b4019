"""Training, run directories and generation for the landmark-conditioned generator.

A landmarks run directory (``drinklib train --condition landmarks``) holds

* ``model.pt`` -- the :class:`~drinklib.learn.landmarks.LandmarkGCN` ``state_dict`` (weights and
  the buffers: mean motion, warp key frames, feature standardisation, scale; ``torch.load(...,
  weights_only=True)`` reads it);
* ``config.json`` -- ``"condition": "landmarks"``, the :class:`LandmarkConfig`, the duration
  model, the data hash, the training / validation / test trial ids, the best epoch, and the
  ``profiles``: per training participant the median landmarks (what the sliders app and
  ``drinklib retarget --bottle`` start from);
* ``log.csv`` -- ``epoch, train_mpjpe_mm, val_mpjpe_mm`` per epoch.

Loss: MPJPE (m, mean Euclidean error, not squared) over all 150 frames and 4 nodes. Full-batch
Adam; the epoch with the lowest validation MPJPE is kept (validation = ``val_fraction`` of the
training participants, seeded choice). Same seed, data and config -> the same weights on CPU
(one thread, deterministic algorithms).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import torch

from drinklib import __version__
from drinklib.conventions import N_DRINK, N_REACH, N_SAMPLES, NODE_NAMES
from drinklib.errors import DataError
from drinklib.fileio import atomic_write_text, write_file_set
from drinklib.learn.landmarks import (VARIANTS, DurationModel, LandmarkGCN, Landmarks,
                                      WarpedMean)
from drinklib.learn.model import check_texture
from drinklib.learn.run import (TrialSet, load_torch_file, load_weights, read_config_json,
                               run_fields_from_json)
from drinklib.prep.dataset import Dataset, load_dataset, split_trials

CONDITION = "landmarks"
POPULATION = "population"
"""Profile key of the median landmarks over all training trials (no particular participant)."""


@dataclass
class LandmarkConfig:
    """Hyper-parameters of a landmark generator run.

    Attributes
    ----------
    variant : str
        One of :data:`drinklib.learn.landmarks.VARIANTS`. Default ``gcn-dct-noembed``: the one
        validation picked in 6 of 8 UE-ADL participant folds x seeds (mean validation MPJPE 28.5
        mm vs 29.1 with the embedding, 31.5 ridge, 43.0 unwarped; README). It reads the segment
        lengths only through the duration model: its motion depends on start, grasp and mouth.
    dct_k : int
        DCT coefficients of the residual (its highest frequency: ``dct_k / 2`` cycles per 150
        frames).
    embed : int
        Landmark-embedding channels.
    epochs, lr, weight_decay : Adam, full batch.
    patience : int
        Stop after this many epochs without a better validation MPJPE (the best epoch is kept).
    ridge_alpha : float
        Ridge penalty of ``ridge-dct`` (standardised features).
    duration_alpha : float or None
        Ridge penalty of the duration model; None = the training median (the baseline).
    seed : int
        Seeds the validation choice and the network initialisation.
    val_fraction : float
        Share of the training participants held out for early stopping
        (:func:`drinklib.prep.dataset.validation_split`; trials instead with under 3).
    holdout_participants : tuple of str
        Never used for training or validation (the test set).
    holdout_bottles : tuple of int
        Bottle grid indices never used (synthetic grid hold-out).
    texture : float
        In [0, 1]: share of what the fitted generator misses of the nearest-landmark training
        motion added at generation (:meth:`LandmarkGCN.generate`); 0 = the error-optimal
        average. Default 0.45: the median of the weights the landmark study chose in the 4
        UE-ADL participant folds (0.8, 0.5, 0.4, 0.2), each on the fold's non-test participants
        only (:func:`drinklib.analysis.landmark_study.select_texture`; README).
    """

    variant: str = "gcn-dct-noembed"
    dct_k: int = 12
    embed: int = 16
    epochs: int = 400
    patience: int = 100
    lr: float = 3e-3
    weight_decay: float = 1e-4
    ridge_alpha: float = 10.0
    duration_alpha: float | None = 10.0
    seed: int = 0
    val_fraction: float = 0.2
    holdout_participants: tuple = ()
    holdout_bottles: tuple = ()
    texture: float = 0.45

    def __post_init__(self):
        self.holdout_participants = tuple(str(p) for p in self.holdout_participants)
        self.holdout_bottles = tuple(int(b) for b in self.holdout_bottles)
        if self.variant not in VARIANTS:
            raise ValueError(f"variant {self.variant!r}; expected one of {VARIANTS}")
        check_texture(self.texture)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["holdout_participants"] = list(self.holdout_participants)
        d["holdout_bottles"] = list(self.holdout_bottles)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "LandmarkConfig":
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in known})


def participant_profiles(ds: Dataset, index: np.ndarray) -> dict:
    """Median landmarks per participant over the trials ``index``.

    Returns
    -------
    dict participant -> {"start", "grasp", "mouth", "lengths": [3 floats], "n_trials"}: body
    frame, metres (JSON-ready); plus :data:`POPULATION` over all the trials.
    """
    lm = Landmarks.from_dataset(ds.subset(index))
    parts = ds.participant[index]
    out = {}
    for p in [POPULATION] + sorted(set(parts.tolist())):
        m = np.ones(len(parts), bool) if p == POPULATION else parts == p
        out[p] = {k: np.median(getattr(lm, k)[m], axis=0).tolist()
                  for k in ("start", "grasp", "mouth", "lengths")}
        out[p]["n_trials"] = int(m.sum())
    return out


def fit_generator(config: LandmarkConfig, ds: Dataset, train_idx, val_idx
                  ) -> tuple[LandmarkGCN, list[dict], int, float]:
    """Fit one :class:`LandmarkGCN` on ``ds[train_idx]``, early-stopped on ``ds[val_idx]``.

    Returns
    -------
    model (eval mode, best epoch's weights), log rows, best epoch (0 for ``ridge-dct``), best
    validation MPJPE (mm).
    """
    torch.manual_seed(config.seed)
    lm = Landmarks.from_dataset(ds)
    joints = np.asarray(ds.joints, dtype=float)
    warp = WarpedMean().fit(joints[train_idx])
    model = LandmarkGCN(config.variant, dct_k=config.dct_k, embed=config.embed,
                        bank_size=len(train_idx))
    centred = joints[train_idx] - warp.mean
    model.set_statistics(warp, lm.features()[train_idx], float(np.sqrt(np.mean(
        np.sum(centred ** 2, axis=-1)))))
    watch = val_idx if len(val_idx) else train_idx

    def tensors(index):
        sub = lm.subset(index)
        with torch.no_grad():
            return (model.base(sub), model.standardised(sub),
                    torch.as_tensor(joints[index], dtype=torch.float32))

    base_tr, feat_tr, true_tr = tensors(train_idx)
    base_va, feat_va, true_va = tensors(watch)

    def val_mm() -> float:
        model.eval()
        with torch.no_grad():
            return 1000.0 * float(torch.linalg.vector_norm(
                model(base_va, feat_va) - true_va, dim=-1).mean())

    if config.variant == "ridge-dct":
        model.fit_ridge(base_tr, feat_tr, true_tr, config.ridge_alpha)
        model.eval()
        model.set_texture_bank(joints[train_idx], lm.subset(train_idx))
        return model, [], 0, val_mm()
    optimiser = torch.optim.Adam(model.parameters(), lr=config.lr,
                                 weight_decay=config.weight_decay)
    best, best_epoch, best_state, rows = float("inf"), 0, None, []
    for epoch in range(1, config.epochs + 1):
        model.train()
        loss = torch.linalg.vector_norm(model(base_tr, feat_tr) - true_tr, dim=-1).mean()
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        v = val_mm()
        rows.append({"epoch": epoch, "train_mpjpe_mm": f"{1000 * float(loss.detach()):.4f}",
                     "val_mpjpe_mm": f"{v:.4f}"})
        if v < best:
            best, best_epoch = v, epoch
            best_state = {k: t.detach().clone() for k, t in model.state_dict().items()}
        elif epoch - best_epoch >= config.patience:
            break
    model.load_state_dict(best_state)
    model.eval()
    model.set_texture_bank(joints[train_idx], lm.subset(train_idx))   # of the final weights
    return model, rows, best_epoch, best


def fit_durations(config: LandmarkConfig, ds: Dataset, train_idx) -> DurationModel:
    """The duration model of ``config`` on the training trials (reach, drink)."""
    lm = Landmarks.from_dataset(ds.subset(train_idx))
    return DurationModel(config.duration_alpha).fit(
        lm.features(), np.asarray(ds.phase_durations_s[train_idx, :2], dtype=float))


def train_landmarks(config: LandmarkConfig, data_path, out_dir) -> Path:
    """Train a landmark generator and write its run directory (module docstring); return it.

    Raises
    ------
    DataError
        Bad dataset or held-out participant absent (the message names the file).
    """
    deterministic, threads = torch.are_deterministic_algorithms_enabled(), torch.get_num_threads()
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(1)
    try:
        ds = load_dataset(data_path)
        train_idx, val_idx, test_idx = split_trials(ds, config)
        model, rows, best_epoch, best_val = fit_generator(config, ds, train_idx, val_idx)
        # Durations and profiles use every non-test trial: they need no early stopping.
        fit_idx = np.sort(np.concatenate([train_idx, val_idx]))
        durations = fit_durations(config, ds, fit_idx)
    finally:
        torch.use_deterministic_algorithms(deterministic)
        torch.set_num_threads(threads)
    out = Path(out_dir)
    ids = ds.trial_ids
    meta = {
        "library": "drinklib", "version": __version__, "condition": CONDITION,
        "landmark_config": config.to_dict(),
        "durations": {"alpha": durations.alpha, "mu": durations.mu.tolist(),
                      "sd": durations.sd.tolist(), "intercept": durations.intercept.tolist(),
                      "coef": durations.coef.tolist()},
        "data": {"path": str(Path(data_path).resolve()), "hash": ds.data_hash,
                 "n_trials": len(ds), "source": ds.source,
                 "synthetic": bool(ds.synthetic.any())},
        "training_trials": {"index": train_idx.tolist(), "ids": ids[train_idx].tolist()},
        "validation_trials": {"index": val_idx.tolist(), "ids": ids[val_idx].tolist()},
        "test_trials": {"index": test_idx.tolist(), "ids": ids[test_idx].tolist()},
        "profiles": participant_profiles(ds, fit_idx),
        "best_epoch": best_epoch, "best_val_mm": best_val, "finished": True,
    }
    buf = io.BytesIO()
    torch.save(model.state_dict(), buf)
    text = io.StringIO()
    w = csv.DictWriter(text, fieldnames=("epoch", "train_mpjpe_mm", "val_mpjpe_mm"),
                       lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    # One set: a full disk or a kill never leaves weights without the config that reads them.
    write_file_set(out, {"model.pt": buf.getvalue(), "log.csv": text.getvalue(),
                         "config.json": json.dumps(meta, indent=2)})
    return out


@dataclass(frozen=True)
class LandmarkRunRecord:
    """The typed ``config.json`` of a landmarks run (the landmark twin of ``RunRecord``).

    Attributes
    ----------
    landmark_config : LandmarkConfig
    durations : dict
        The fitted :class:`DurationModel`'s parameters (``alpha``, ``mu``, ``sd``,
        ``intercept``, ``coef``; log-seconds space).
    data_path, data_hash, data_source : str
    n_trials : int
    synthetic : bool
        The training data were (partly) synthetic.
    training, validation, test : TrialSet
    profiles : dict
        Participant -> median landmarks over the training trials (body frame, m).
    best_epoch : int or None
    best_val_mm : float or None
    finished : bool
    version : str
    """

    landmark_config: LandmarkConfig
    durations: dict
    data_path: str
    data_hash: str
    n_trials: int
    data_source: str
    synthetic: bool
    training: TrialSet
    validation: TrialSet
    test: TrialSet
    profiles: dict
    best_epoch: int | None
    best_val_mm: float | None
    finished: bool
    version: str

    def duration_model(self) -> DurationModel:
        """The duration model these parameters describe."""
        d = self.durations
        model = DurationModel(d["alpha"])
        model.mu, model.sd = np.asarray(d["mu"]), np.asarray(d["sd"])
        model.intercept, model.coef = np.asarray(d["intercept"]), np.asarray(d["coef"])
        return model

    @classmethod
    def from_json(cls, meta: dict, path) -> "LandmarkRunRecord":
        """Parse a landmarks ``config.json`` object; DataError naming ``path`` and the problem."""
        if meta.get("condition") != CONDITION:
            raise DataError(path, f"condition {meta.get('condition', 'reach')!r}",
                            column="condition", expected="a run trained with --condition landmarks")
        try:
            return cls(
                landmark_config=LandmarkConfig.from_dict(meta["landmark_config"]),
                durations={k: meta["durations"][k] for k in ("alpha", "mu", "sd", "intercept",
                                                             "coef")},
                profiles=dict(meta["profiles"]), **run_fields_from_json(meta))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise DataError(path, f"not a valid landmarks run config ({type(exc).__name__}: "
                                  f"{exc})",
                            expected="config.json written by drinklib train") from exc


@dataclass
class LandmarkRun:
    """A trained landmark generator loaded from its run directory (:func:`load_landmark_run`).

    Attributes
    ----------
    run_dir : Path
    model : LandmarkGCN (eval mode)
    durations : DurationModel
    record : LandmarkRunRecord, the typed ``config.json``
    """

    run_dir: Path
    model: LandmarkGCN
    durations: DurationModel
    record: LandmarkRunRecord

    @property
    def name(self) -> str:
        return f"landmarks ({self.record.landmark_config.variant})"

    @property
    def profiles(self) -> dict:
        """Participant -> median landmarks over the run's training trials (body frame, m)."""
        return self.record.profiles

    def profile_landmarks(self, participant: str) -> Landmarks:
        """The median landmarks of one training participant, as a single-motion Landmarks."""
        if participant not in self.profiles:
            raise KeyError(f"participant {participant!r} is not among the run's "
                           f"{sorted(self.profiles)}")
        p = self.profiles[participant]
        return Landmarks(p["start"], p["grasp"], p["mouth"], p["lengths"])

    def generate(self, landmarks: Landmarks, texture: float | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """The whole motion and its phase durations from landmarks alone.

        ``texture`` overrides the run's ``LandmarkConfig.texture``.

        Returns
        -------
        joints : ndarray (N, 150, 4, 3) float64, metres, body frame (reach 0..29, drink 30..149).
        phase_durations_s : ndarray (N, 2): reach, drink, seconds.
        """
        weight = self.record.landmark_config.texture if texture is None else texture
        return (self.model.generate(landmarks, weight),
                self.durations.predict(landmarks.features()))


def load_landmark_run(run_dir) -> LandmarkRun:
    """Load a landmarks run directory.

    Raises
    ------
    DataError
        Missing / unparsable ``config.json`` or not a landmarks run, missing / truncated
        ``model.pt`` or weights that do not fit the configured variant; names the file.
    """
    run_dir = Path(run_dir)
    record = LandmarkRunRecord.from_json(*read_config_json(run_dir))
    cfg = record.landmark_config
    model = LandmarkGCN(cfg.variant, dct_k=cfg.dct_k, embed=cfg.embed,
                        bank_size=len(record.training.index))
    weights = run_dir / "model.pt"
    load_weights(model, load_torch_file(weights), weights)
    model.eval()
    return LandmarkRun(run_dir=run_dir, model=model, durations=record.duration_model(),
                       record=record)


def run_condition(run_dir) -> str:
    """The ``condition`` recorded in ``run_dir/config.json`` (``"reach"`` when absent).

    Raises
    ------
    DataError
        Missing or unparsable ``config.json``.
    """
    meta, _ = read_config_json(run_dir)
    return str(meta.get("condition", "reach"))


def run_id(run: LandmarkRun) -> str:
    """``<directory name>-<first 12 hex digits of the SHA-256 of model.pt>``: names the weights."""
    digest = hashlib.sha256((run.run_dir / "model.pt").read_bytes()).hexdigest()[:12]
    return f"{run.run_dir.resolve().name}-{digest}"


def generate_landmark_dataset(run: LandmarkRun, ds: Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Every trial of ``ds`` generated from its landmarks alone (start = frame 0's hand, grasp =
    ``bottle``, mouth = ``mouth``, segment lengths = median node distances); no other frame of
    the trial's motion is read.

    Returns
    -------
    joints : ndarray float32 (N, 150, 4, 3), metres, the dataset's body frame.
    phase_durations_s : ndarray float32 (N, 2): reach, drink, seconds.
    """
    joints, durations = run.generate(Landmarks.from_dataset(ds))
    return joints.astype(np.float32), durations.astype(np.float32)


def single_landmarks(run: LandmarkRun, grasp, mouth, start=None, lengths=None,
                     participant: str = POPULATION) -> Landmarks:
    """Landmarks of one motion; ``start`` and ``lengths`` default to ``participant``'s profile.

    Parameters
    ----------
    grasp, mouth : array_like (3,), hand at the grasp / at the mouth, body frame, m.
    start : array_like (3,), optional, hand at rest, body frame, m.
    lengths : array_like (3,), optional, upper arm, forearm, hand, m.
    """
    profile = run.profile_landmarks(participant)
    return Landmarks(start=profile.start if start is None else start, grasp=grasp, mouth=mouth,
                     lengths=profile.lengths if lengths is None else lengths)


def write_motion_csv(path, joints: np.ndarray, durations_s: np.ndarray, *, source: str) -> Path:
    """One generated motion as CSV (atomic): a ``# source`` comment line, then a header and 150
    rows ``t_s, phase, shoulder_x, ..., hand_z`` (seconds from onset, ``reach`` | ``drink``,
    metres, body frame).

    Parameters
    ----------
    joints : ndarray (150, 4, 3), metres, body frame; durations_s : (2,) reach, drink, s.
    """
    reach_s, drink_s = (float(d) for d in durations_s)
    t = np.concatenate([np.linspace(0.0, reach_s, N_REACH),
                        reach_s + np.linspace(0.0, drink_s, N_DRINK + 1)[1:]])
    header = ["t_s", "phase"] + [f"{n}_{a}" for n in NODE_NAMES for a in "xyz"]
    buf = io.StringIO()
    buf.write(f"# {source}\n")
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for k in range(N_SAMPLES):
        writer.writerow([f"{t[k]:.4f}", "reach" if k < N_REACH else "drink",
                         *(f"{v:.6f}" for v in np.asarray(joints[k], float).reshape(-1))])
    atomic_write_text(path, buf.getvalue())
    return Path(path)
