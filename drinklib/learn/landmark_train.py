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
import functools
import hashlib
import io
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from drinklib.errors import DataError
from drinklib.learn.landmarks import (
    FEATURE_NAMES,
    DurationModel,
    LandmarkGCN,
    Landmarks,
    WarpedMean,
)
from drinklib.learn.population import Population, PopulationPace, population_motion, read_population
from drinklib.learn.rundir import (
    RunFields,
    TrialSet,
    check_split,
    deterministic_torch,
    get_checked,
    load_state,
    parse_record,
    read_config_json,
    run_condition,  # noqa: F401 (re-exported: the commands use it)
    write_run,
)
from drinklib.learn.settings import (
    Float,
    Int,
    Rule,
    SettingError,
    check_keys,
    check_rules,
    landmark_rules,
    normalise,
    strict_kwargs,
)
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
        validation picked most often in the landmark study's UE-ADL participant folds and seeds
        (the validation errors: docs/results.md). It reads the segment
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
        average. Default 0.45: the median of the weights the landmark study chose in the UE-ADL
        participant folds, each on the fold's non-test participants only
        (:func:`drinklib.studies.landmark_study.select_texture`; docs/results.md).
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
        # Checked as built (Python, CLI, a run's config.json): drinklib.learn.settings.
        check_rules(self, landmark_rules())
        normalise(self, landmark_rules())

    def to_dict(self) -> dict:
        d = asdict(self)
        d["holdout_participants"] = list(self.holdout_participants)
        d["holdout_bottles"] = list(self.holdout_bottles)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> LandmarkConfig:
        """From a JSON object of LandmarkConfig keys; SettingError naming an unknown key or a
        bad value."""
        return cls(**strict_kwargs(cls, d, "LandmarkConfig"))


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
        out[p] = {
            k: np.median(getattr(lm, k)[m], axis=0).tolist()
            for k in ("start", "grasp", "mouth", "lengths")
        }
        out[p]["n_trials"] = int(m.sum())
    return out


def fit_generator(
    config: LandmarkConfig, ds: Dataset, train_idx, val_idx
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
    model = LandmarkGCN(
        config.variant, dct_k=config.dct_k, embed=config.embed, bank_size=len(train_idx)
    )
    centred = joints[train_idx] - warp.mean
    model.set_statistics(
        warp, lm.features()[train_idx], float(np.sqrt(np.mean(np.sum(centred**2, axis=-1))))
    )
    watch = val_idx if len(val_idx) else train_idx

    def tensors(index):
        sub = lm.subset(index)
        with torch.no_grad():
            return (
                model.base(sub),
                model.standardised(sub),
                torch.as_tensor(joints[index], dtype=torch.float32),
            )

    base_tr, feat_tr, true_tr = tensors(train_idx)
    base_va, feat_va, true_va = tensors(watch)

    def val_mm() -> float:
        model.eval()
        with torch.no_grad():
            return 1000.0 * float(
                torch.linalg.vector_norm(model(base_va, feat_va) - true_va, dim=-1).mean()
            )

    if config.variant == "ridge-dct":
        model.fit_ridge(base_tr, feat_tr, true_tr, config.ridge_alpha)
        model.eval()
        model.set_texture_bank(joints[train_idx], lm.subset(train_idx))
        return model, [], 0, val_mm()
    optimiser = torch.optim.Adam(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    best, best_epoch, best_state, rows = float("inf"), 0, None, []
    for epoch in range(1, config.epochs + 1):
        model.train()
        loss = torch.linalg.vector_norm(model(base_tr, feat_tr) - true_tr, dim=-1).mean()
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        v = val_mm()
        rows.append(
            {
                "epoch": epoch,
                "train_mpjpe_mm": f"{1000 * float(loss.detach()):.4f}",
                "val_mpjpe_mm": f"{v:.4f}",
            }
        )
        if v < best:
            best, best_epoch = v, epoch
            best_state = {k: t.detach().clone() for k, t in model.state_dict().items()}
        elif epoch - best_epoch >= config.patience:
            break
    if best_state is None:  # every validation MPJPE was NaN
        raise DataError(
            ds.path or "<in-memory dataset>",
            f"training diverged (validation MPJPE {v:g} mm at every epoch); no run written",
            expected=f"settings that train (e.g. a learning rate below lr = {config.lr:g})",
        )
    model.load_state_dict(best_state)
    model.eval()
    model.set_texture_bank(joints[train_idx], lm.subset(train_idx))  # of the final weights
    return model, rows, best_epoch, best


def fit_durations(config: LandmarkConfig, ds: Dataset, train_idx) -> DurationModel:
    """The duration model of ``config`` on the training trials (reach, drink)."""
    lm = Landmarks.from_dataset(ds.subset(train_idx))
    return DurationModel(config.duration_alpha).fit(
        lm.features(), np.asarray(ds.phase_durations_s[train_idx, :2], dtype=float)
    )


def train_landmarks(config: LandmarkConfig, data_path, out_dir) -> Path:
    """Train a landmark generator and write its run directory (module docstring); return it.

    Raises
    ------
    DataError
        Bad dataset or held-out participant absent (the message names the file).
    """
    with deterministic_torch(threads=1):
        ds = load_dataset(data_path)
        check_split(ds, config)
        train_idx, val_idx, test_idx = split_trials(ds, config)
        model, rows, best_epoch, best_val = fit_generator(config, ds, train_idx, val_idx)
        # Durations and profiles use every non-test trial: they need no early stopping.
        fit_idx = np.sort(np.concatenate([train_idx, val_idx]))
        durations = fit_durations(config, ds, fit_idx)
    check_finite_fit(model, durations, best_val, ds.path or data_path)
    ids = ds.trial_ids
    record = LandmarkRunRecord(
        landmark_config=config,
        durations=duration_params(durations),
        profiles=participant_profiles(ds, fit_idx),
        data_path=str(Path(data_path).resolve()),
        data_hash=ds.data_hash,
        n_trials=len(ds),
        data_source=ds.source,
        synthetic=bool(ds.synthetic.any()),
        training=TrialSet.of(train_idx, ids),
        validation=TrialSet.of(val_idx, ids),
        test=TrialSet.of(test_idx, ids),
        best_epoch=best_epoch,
        best_val_mm=best_val,
        finished=True,
    )
    buf = io.BytesIO()
    torch.save(model.state_dict(), buf)
    text = io.StringIO()
    w = csv.DictWriter(
        text, fieldnames=("epoch", "train_mpjpe_mm", "val_mpjpe_mm"), lineterminator="\n"
    )
    w.writeheader()
    w.writerows(rows)
    write_run(out_dir, record.to_json(), {"model.pt": buf.getvalue(), "log.csv": text.getvalue()})
    return Path(out_dir)


def check_finite_fit(model: LandmarkGCN, durations: DurationModel, best_val: float, where) -> None:
    """DataError (exit 2) when the fit diverged: a non-finite validation MPJPE, weight or
    duration parameter; nothing is written then."""
    bad = [
        k
        for k, v in model.state_dict().items()
        if v.is_floating_point() and not bool(torch.isfinite(v).all())
    ]
    bad += [
        k
        for k, v in duration_params(durations).items()
        if not np.all(np.isfinite(np.asarray(v if v is not None else 0.0, dtype=float)))
    ]
    if bad or not np.isfinite(best_val):
        what = ", ".join(bad) or "validation MPJPE"
        raise DataError(
            where,
            f"training diverged (non-finite {what}); no run written",
            expected="a lower lr or other settings",
        )


def duration_params(durations: DurationModel) -> dict:
    """The parameters of a fitted duration model as JSON (log-seconds space)."""
    return {
        "alpha": durations.alpha,
        "mu": durations.mu.tolist(),
        "sd": durations.sd.tolist(),
        "intercept": durations.intercept.tolist(),
        "coef": durations.coef.tolist(),
    }


LOG_DURATION_S = Float(math.log(0.05), math.log(60.0))
"""A duration intercept (log seconds) a run may hold: each phase between 0.05 s and 60 s."""
FEATURES = len(FEATURE_NAMES)


def checked_durations(obj) -> dict:
    """The ``durations`` object of a landmarks ``config.json``, checked: finite numbers of the
    feature count, standard deviations > 0, intercepts giving phases of 0.05-60 s."""
    if not isinstance(obj, dict):
        raise SettingError("durations", obj, "an object: alpha, mu, sd, intercept, coef")
    check_keys(obj, ("alpha", "mu", "sd", "intercept", "coef"), "durations")
    rows = Rule("list", item=Float(-1e6, 1e6), max_len=2)
    get_checked(obj, "alpha", Float(0.0, 1e9, optional=True), "durations.")
    for key, rule, n in (
        ("mu", Float(-1e3, 1e3), FEATURES),
        ("sd", Float(0.0, 1e3, open_lo=True), FEATURES),
        ("intercept", LOG_DURATION_S, 2),
        ("coef", rows, FEATURES),
    ):
        values = get_checked(obj, key, Rule("list", item=rule, max_len=n), "durations.")
        if len(values) != n or (key == "coef" and any(len(r) != 2 for r in values)):
            raise SettingError(
                f"durations.{key}",
                values,
                f"{n} values" + (" of 2 (reach, drink)" if key == "coef" else ""),
            )
    return {k: obj[k] for k in ("alpha", "mu", "sd", "intercept", "coef")}


def checked_profiles(obj) -> dict:
    """The ``profiles`` object: per participant finite landmarks (body frame, within 2 m),
    plausible segment lengths and a trial count, the population among them."""
    if not isinstance(obj, dict) or POPULATION not in obj:
        raise SettingError(
            "profiles", obj, f"an object of participant profiles with {POPULATION!r}"
        )
    point = Rule("list", item=Float(-2.0, 2.0), max_len=3)
    length = Rule("list", item=Float(0.01, 1.0), max_len=3)
    for name, profile in obj.items():
        prefix = f"profiles.{name}."
        if not isinstance(profile, dict):
            raise SettingError(prefix[:-1], profile, "an object: start, grasp, mouth, lengths")
        check_keys(profile, ("start", "grasp", "mouth", "lengths", "n_trials"), prefix[:-1])
        for key in ("start", "grasp", "mouth", "lengths"):
            value = get_checked(profile, key, length if key == "lengths" else point, prefix)
            if len(value) != 3:
                raise SettingError(prefix + key, value, "3 numbers (m)")
        get_checked(profile, "n_trials", Int(1, 10**7), prefix)
    return dict(obj)


@dataclass(frozen=True, kw_only=True)
class LandmarkRunRecord(RunFields):
    """The typed ``config.json`` of a landmarks run (the shared fields: RunFields).

    Attributes
    ----------
    landmark_config : LandmarkConfig
    durations : dict
        The fitted :class:`DurationModel`'s parameters (``alpha``, ``mu``, ``sd``,
        ``intercept``, ``coef``; log-seconds space).
    profiles : dict
        Participant -> median landmarks over the training trials (body frame, m).
    """

    landmark_config: LandmarkConfig
    durations: dict
    profiles: dict

    OWN_KEYS = ("landmark_config", "durations", "profiles")

    def to_json(self) -> dict:
        """The ``config.json`` object."""
        return {
            **self.shared_json(CONDITION),
            "landmark_config": self.landmark_config.to_dict(),
            "durations": self.durations,
            "profiles": self.profiles,
        }

    def duration_model(self) -> DurationModel:
        """The duration model these parameters describe."""
        d = self.durations
        model = DurationModel(d["alpha"])
        model.mu, model.sd = np.asarray(d["mu"]), np.asarray(d["sd"])
        model.intercept, model.coef = np.asarray(d["intercept"]), np.asarray(d["coef"])
        return model

    @classmethod
    def from_json(cls, meta: dict, path) -> LandmarkRunRecord:
        """Parse a landmarks ``config.json`` object, every value checked; DataError naming
        ``path`` and the key."""
        if meta.get("condition") != CONDITION:
            raise DataError(
                path,
                f"condition {meta.get('condition', 'reach')!r}",
                key="condition",
                expected="a run trained with --condition landmarks",
            )
        return parse_record(path, meta, cls.OWN_KEYS, cls._parse)

    @classmethod
    def _parse(cls, meta: dict) -> LandmarkRunRecord:
        try:
            config = LandmarkConfig.from_dict(meta.get("landmark_config"))
        except SettingError as exc:
            raise exc.nested("landmark_config") from None
        return cls(
            landmark_config=config,
            durations=checked_durations(meta.get("durations")),
            profiles=checked_profiles(meta.get("profiles")),
            **RunFields.fields_from_json(meta),
        )


@dataclass
class LandmarkRun:
    """A trained landmark generator loaded from its run directory (:func:`load_landmark_run`).

    Attributes
    ----------
    run_dir : Path
    model : LandmarkGCN (eval mode)
    durations : DurationModel (ridge; personalisation's base)
    record : LandmarkRunRecord, the typed ``config.json``
    population : Population or None (:mod:`drinklib.learn.population`)
    """

    run_dir: Path
    model: LandmarkGCN
    durations: DurationModel
    record: LandmarkRunRecord
    population: Population | None = None

    @functools.cached_property
    def pace(self) -> DurationModel | PopulationPace:
        """The population predictor's durations (:mod:`drinklib.learn.population`): the
        duration model shrunk toward the training median, or the model alone."""
        return self.durations if self.population is None else self.population.pace(self.durations)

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
            raise KeyError(
                f"participant {participant!r} is not among the run's {sorted(self.profiles)}"
            )
        p = self.profiles[participant]
        return Landmarks(p["start"], p["grasp"], p["mouth"], p["lengths"])

    def generate(
        self, landmarks: Landmarks, texture: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The whole motion and its phase durations from landmarks alone.

        With ``RUN/population.json`` (:mod:`drinklib.learn.population`), the population
        predictor (its texture, blend and pace); ``texture`` overrides its texture (else the
        run's ``LandmarkConfig.texture``).

        Returns
        -------
        joints : ndarray (N, 150, 4, 3) float64, metres, body frame (reach 0..29, drink 30..149).
        phase_durations_s : ndarray (N, 2): reach, drink, seconds.
        """
        if texture is None and self.population is None:
            texture = self.record.landmark_config.texture
        return (
            population_motion(self.model, landmarks, self.population, texture),
            self.pace.predict(landmarks.features()),
        )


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
    model = LandmarkGCN(
        cfg.variant, dct_k=cfg.dct_k, embed=cfg.embed, bank_size=len(record.training.index)
    )
    load_state(model, run_dir)
    return LandmarkRun(run_dir, model, record.duration_model(), record, read_population(run_dir))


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


def single_landmarks(
    run: LandmarkRun, grasp, mouth, start=None, lengths=None, participant: str = POPULATION
) -> Landmarks:
    """Landmarks of one motion; ``start`` and ``lengths`` default to ``participant``'s profile.

    Parameters
    ----------
    grasp, mouth : array_like (3,), hand at the grasp / at the mouth, body frame, m.
    start : array_like (3,), optional, hand at rest, body frame, m.
    lengths : array_like (3,), optional, upper arm, forearm, hand, m.
    """
    profile = run.profile_landmarks(participant)
    return Landmarks(
        start=profile.start if start is None else start,
        grasp=grasp,
        mouth=mouth,
        lengths=profile.lengths if lengths is None else lengths,
    )
