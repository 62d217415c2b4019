"""Typed result records of the studies, each with ``to_json`` / ``from_json``.

* :class:`JobResult` -- one (split, seed) job of the cross-validation: the test trials and every
  method's drinks on them;
* :class:`MethodScore` -- one method's row of ``crossval.json`` (accuracy, paired statistics
  against the model, naturalness);
* :class:`CrossvalResult` -- ``crossval.json``;
* :class:`CurveFit`, :class:`LearningCurve`, :class:`HeadroomResult` -- ``headroom.json``;
* :class:`LandmarkStudyResult` -- the landmark study's ``study.json``.

``to_json`` gives the JSON object written to disk (the file format does not change with the
record); ``from_json`` checks every key a reader needs and raises ``DataError`` naming the file
and the key, so a file edited by hand is refused on one line before anything is made from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from drinklib.errors import DataError
from drinklib.fileio import read_json

_NATURALNESS_KEYS = (
    "n_speed_peaks_median",
    "sparc_median",
    "ldlj_median",
    "hysteresis_closed_m2_median",
)
_PAIRED_KEYS = ("diff_to_model_mm", "diff_ci95_mm", "participants_model_better", "wilcoxon_p")
_TRADEOFF_ROW_KEYS = ("texture", "mpjpe_mm", "discriminator_balanced_accuracy")
_MAX_RESULT_BYTES = 200_000_000
"""Size limit of a result JSON read back (per-trial errors of every method and seed)."""


class _Reader:
    """Typed look-ups in one JSON object, each failure a ``DataError`` naming file and key."""

    def __init__(self, path, expected: str):
        self.path, self.expected = path, expected

    def fail(self, key: str, problem: str):
        raise DataError(self.path, problem, column=key, expected=self.expected)

    def obj(self, d, key: str) -> dict:
        value = d.get(key) if isinstance(d, dict) else None
        if not isinstance(value, dict):
            self.fail(
                key,
                "missing"
                if not isinstance(d, dict) or key not in d
                else f"{type(value).__name__}, not an object",
            )
        return value

    def number(self, d: dict, key: str, *, optional: bool = False, where: str = ""):
        value = d.get(key)
        if value is None and optional:
            return None
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            self.fail(
                where + key, "missing" if key not in d else f"{value!r} is not a finite number"
            )
        return value

    def text(self, d: dict, key: str, *, where: str = "") -> str:
        value = d.get(key)
        if not isinstance(value, str):
            self.fail(where + key, "missing" if key not in d else f"{value!r} is not a string")
        return value

    def flag(self, d: dict, key: str, *, where: str = "") -> bool:
        value = d.get(key)
        if not isinstance(value, bool):
            self.fail(where + key, "missing" if key not in d else f"{value!r} is not true / false")
        return value

    def rows(self, d: dict, key: str) -> list:
        value = self.obj(d, key).get("rows")
        if not isinstance(value, list) or not value:
            self.fail(f"{key}.rows", "missing or empty")
        for i, row in enumerate(value):
            if not isinstance(row, dict):
                self.fail(f"{key}.rows[{i}]", "not an object")
            for k in _TRADEOFF_ROW_KEYS:
                self.number(
                    row,
                    k,
                    optional=k == "discriminator_balanced_accuracy",
                    where=f"{key}.rows[{i}].",
                )
        return value


def _pair_to_json(pair: tuple | None) -> list | None:
    """A ``(base, offset)`` pair of arrays as nested lists (None stays None)."""
    return None if pair is None else [np.asarray(a).tolist() for a in pair]


def _pair_from_json(pair: list | None) -> tuple | None:
    """The inverse of :func:`_pair_to_json`: float64 arrays."""
    return None if pair is None else tuple(np.asarray(a, float) for a in pair)


@dataclass
class JobResult:
    """One (split, seed) job of the cross-validation.

    Attributes
    ----------
    split : str, the split's name; seed : int, the training seed.
    test : ndarray (N,) int, the split's test trials (indices into the dataset).
    preds : dict method -> ndarray (N, 120, 4, 3) metres, body frame: each method's drinks.
    texture : ``(base, offset)`` each (N, 120, 4, 3) m of the default model
        (:func:`drinklib.studies.naturalness.texture_parts`), None without a template.
    template_texture : ``(base, offset)`` of the k-NN template with the same texture.
    """

    split: str
    seed: int
    test: np.ndarray
    preds: dict
    texture: tuple | None
    template_texture: tuple

    def to_json(self) -> dict:
        return {
            "split": self.split,
            "seed": self.seed,
            "test": np.asarray(self.test).tolist(),
            "preds": {k: np.asarray(v).tolist() for k, v in self.preds.items()},
            "texture": _pair_to_json(self.texture),
            "template_texture": _pair_to_json(self.template_texture),
        }

    @classmethod
    def from_json(cls, d: dict) -> JobResult:
        return cls(
            split=d["split"],
            seed=int(d["seed"]),
            test=np.asarray(d["test"], np.int64),
            preds={k: np.asarray(v, float) for k, v in d["preds"].items()},
            texture=_pair_from_json(d["texture"]),
            template_texture=_pair_from_json(d["template_texture"]),
        )


@dataclass
class MethodScore:
    """One method's row of ``crossval.json``; mm throughout.

    Attributes
    ----------
    name : str
    mpjpe_mm : float, mean over participants of their mean over trials and seeds.
    mpjpe_mm_per_seed : list of float, the mean over trials per seed.
    per_participant_mm : dict participant -> float.
    diff_to_model_mm, diff_ci95_mm, participants_model_better, wilcoxon_p : the paired
        statistics against the model (:func:`drinklib.studies.statistics.paired_to_model`);
        None for the model itself.
    naturalness : dict ``"<measure>_median"`` -> float or None (seed 0's raw drinks).
    discriminator_balanced_accuracy : float or None; discriminator_ci95 : [low, high] or None.
    """

    name: str
    mpjpe_mm: float
    mpjpe_mm_per_seed: list
    per_participant_mm: dict
    naturalness: dict = field(default_factory=dict)
    discriminator_balanced_accuracy: float | None = None
    discriminator_ci95: list | None = None
    diff_to_model_mm: float | None = None
    diff_ci95_mm: list | None = None
    participants_model_better: int | None = None
    wilcoxon_p: float | None = None

    @classmethod
    def build(cls, name: str, accuracy: dict, natural: dict) -> MethodScore:
        """From the accuracy row and the naturalness entry of the protocol."""
        return cls(
            name=name,
            naturalness={k: natural[k] for k in _NATURALNESS_KEYS},
            discriminator_balanced_accuracy=natural["discriminator_balanced_accuracy"],
            discriminator_ci95=natural.get("discriminator_ci95"),
            **accuracy,
        )

    def to_json(self) -> dict:
        out = {
            "mpjpe_mm": self.mpjpe_mm,
            "mpjpe_mm_per_seed": self.mpjpe_mm_per_seed,
            "per_participant_mm": self.per_participant_mm,
        }
        if self.diff_to_model_mm is not None:
            out |= {k: getattr(self, k) for k in _PAIRED_KEYS}
        out |= self.naturalness
        out["discriminator_balanced_accuracy"] = self.discriminator_balanced_accuracy
        if self.discriminator_ci95 is not None:
            out["discriminator_ci95"] = self.discriminator_ci95
        return out | {"name": self.name}

    @classmethod
    def from_json(cls, d: dict, read: _Reader, where: str) -> MethodScore:
        if not isinstance(d, dict):
            read.fail(where, "not an object")
        at = where + "."
        for k in _PAIRED_KEYS[::3]:
            read.number(d, k, optional=True, where=at)
        return cls(
            name=read.text(d, "name", where=at),
            mpjpe_mm=read.number(d, "mpjpe_mm", where=at),
            mpjpe_mm_per_seed=list(d.get("mpjpe_mm_per_seed", [])),
            per_participant_mm=dict(d.get("per_participant_mm", {})),
            naturalness={k: d.get(k) for k in _NATURALNESS_KEYS},
            discriminator_balanced_accuracy=read.number(
                d, "discriminator_balanced_accuracy", optional=True, where=at
            ),
            discriminator_ci95=d.get("discriminator_ci95"),
            **{k: d.get(k) for k in _PAIRED_KEYS},
        )


@dataclass
class CrossvalResult:
    """``crossval.json``: every method on the same participant splits.

    Attributes
    ----------
    data : dict ``path``, ``hash``, ``synthetic``, ``n_trials``, ``participants``.
    protocol : dict ``folds`` ("loo" or K), ``seeds``, ``splits``.
    methods : dict learned method -> its ``TrainConfig`` as JSON.
    model : MethodScore of the default model; baselines : dict name -> MethodScore (every
        other method, the seed ensemble and the other learned methods included).
    human : dict, the human naturalness medians and IQRs.
    best_non_learned : str; ratio_to_best_non_learned : float, model MPJPE over its MPJPE.
    model_texture : float, or dict split -> weight when chosen per split.
    texture_tradeoff : dict ``rows`` / ``human`` of the model's texture curve, or None.
    template_texture_tradeoff : dict, the same for the k-NN template (``versus_model``: the
        paired comparison at equal texture when the model has a curve).
    per_trial_mm : dict ``trial_ids`` and method -> (seeds, trials) MPJPE lists.
    """

    data: dict
    protocol: dict
    methods: dict
    model: MethodScore
    baselines: dict
    human: dict
    best_non_learned: str
    ratio_to_best_non_learned: float
    model_texture: float | dict
    texture_tradeoff: dict | None
    template_texture_tradeoff: dict | None
    per_trial_mm: dict

    def to_json(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["model"] = self.model.to_json()
        out["baselines"] = {k: v.to_json() for k, v in self.baselines.items()}
        return out

    @classmethod
    def from_json(cls, d, path="crossval.json") -> CrossvalResult:
        """Every key the tables and figures read, checked; DataError naming ``path`` and key."""
        read = _Reader(path, "a crossval.json written by drinklib crossval")
        if not isinstance(d, dict):
            read.fail("(top level)", "not a JSON object")
        names = [f.name for f in fields(cls)]
        missing = [k for k in names if k not in d]
        if missing:
            read.fail(missing[0], f"lacks {missing}")
        unknown = sorted(set(d) - set(names))
        if unknown:
            read.fail(unknown[0], f"unknown key(s) {unknown}")
        read.flag(read.obj(d, "data"), "synthetic", where="data.")
        baselines = read.obj(d, "baselines")
        for key in ("texture_tradeoff", "template_texture_tradeoff"):
            if d.get(key) is not None:
                read.rows(d, key)
        return cls(
            **{
                **d,
                "model": MethodScore.from_json(read.obj(d, "model"), read, "model"),
                "baselines": {
                    k: MethodScore.from_json(v, read, f"baselines.{k}")
                    for k, v in baselines.items()
                },
                "ratio_to_best_non_learned": read.number(d, "ratio_to_best_non_learned"),
            }
        )


def read_crossval(path) -> CrossvalResult:
    """A ``crossval.json`` written by ``drinklib crossval``, checked (:meth:`CrossvalResult.
    from_json`); DataError for a missing, unreadable or incomplete file."""
    raw = read_json(
        path, what="a crossval.json written by drinklib crossval", max_bytes=_MAX_RESULT_BYTES
    )
    return CrossvalResult.from_json(raw, Path(path))


@dataclass
class CurveFit:
    """One fit of the learning curve: ``test`` participant, ``n`` people trained on (draw
    ``draw``, the people ``train``), and ``errors`` method -> per test trial MPJPE (mm)."""

    test: str
    n: int
    draw: int
    train: tuple
    errors: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {
            "test": self.test,
            "n": self.n,
            "draw": self.draw,
            "train": list(self.train),
            "errors": self.errors,
        }

    @classmethod
    def from_json(cls, d: dict) -> CurveFit:
        return cls(
            test=d["test"],
            n=int(d["n"]),
            draw=int(d["draw"]),
            train=tuple(d["train"]),
            errors=dict(d.get("errors", {})),
        )


@dataclass
class LearningCurve:
    """The participant learning curve (:func:`drinklib.studies.headroom.learning_curve`).

    Attributes
    ----------
    sizes : list of int, training people per fit; draws, seed : int.
    model_epochs, landmark_epochs : int or None, the learned methods' training length.
    mpjpe_mm : dict method -> per size the mean over held-out participants (mm).
    ratio : dict learned method -> per size its MPJPE over its best non-learned baseline's.
    ratio_trend : dict learned method -> ``{"intercept", "slope_per_log_n", "crossing_n"}``.
    fits : list of CurveFit.
    """

    sizes: list
    draws: int
    seed: int
    model_epochs: int | None
    landmark_epochs: int | None
    mpjpe_mm: dict
    ratio: dict
    ratio_trend: dict
    fits: list

    def to_json(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        return out | {"fits": [f.to_json() for f in self.fits]}

    @classmethod
    def from_json(cls, d: dict) -> LearningCurve:
        return cls(**{**d, "fits": [CurveFit.from_json(f) for f in d["fits"]]})


@dataclass
class HeadroomResult:
    """``headroom.json``: ``data`` (the dataset path), ``oracles``
    (:func:`drinklib.studies.headroom.motion_headroom`) and the learning ``curve`` or None."""

    data: str
    oracles: dict
    curve: LearningCurve | None = None

    def to_json(self) -> dict:
        out = {"data": self.data, "oracles": self.oracles}
        return out | ({"curve": self.curve.to_json()} if self.curve is not None else {})

    @classmethod
    def from_json(cls, d: dict) -> HeadroomResult:
        curve = d.get("curve")
        return cls(
            data=d["data"],
            oracles=d["oracles"],
            curve=LearningCurve.from_json(curve) if curve is not None else None,
        )


def read_headroom(path) -> HeadroomResult:
    """A ``headroom.json`` written by ``drinklib headroom``."""
    raw = read_json(
        path, what="a headroom.json written by drinklib headroom", max_bytes=_MAX_RESULT_BYTES
    )
    try:
        return HeadroomResult.from_json(raw)
    except (KeyError, TypeError, ValueError) as exc:
        raise DataError(
            path,
            f"lacks or mistypes {exc}",
            expected="a headroom.json written by drinklib headroom",
        ) from None


_STUDY_ROW_KEYS = ("mpjpe_mm", "mpjpe_sd_over_seeds_mm", "reach_mm", "drink_mm")
_STUDY_WHAT = "a study.json written by drinklib evaluate --landmark-study"


@dataclass
class LandmarkStudyResult:
    """``study.json``: the landmark generator against its baselines
    (:func:`drinklib.studies.landmark_study.summarise_study`); mm throughout.

    Attributes
    ----------
    mpjpe : dict method -> ``mpjpe_mm``, ``mpjpe_sd_over_seeds_mm``, ``reach_mm``, ``drink_mm``,
        ``per_seed_mm``.
    durations : dict method -> ``reach_median_rel_error``, ``drink_median_rel_error``.
    naturalness : dict method (``"human"`` included) -> measure -> ``median``, ``human_iqr``,
        ``inside``, and ``discriminator_accuracy``.
    selected : list of dict ``split``, ``seed``, ``variant``, ``val_mm``, ``duration_alpha``,
        ``texture``: the choice per split and seed.
    texture_selection : dict split -> the texture trade-off it was chosen on (empty without).
    validation_mm_mean : dict variant -> mean validation MPJPE.
    extrapolation : dict, the error against the distance to the nearest training grasp.
    duration_ceiling : dict phase -> the share of the duration that is who moves, or None.
    splits : list of dict ``name``, ``holdout_participants``, ``holdout_bottles``.
    seeds : list of int; n_trials : int; synthetic : bool.
    """

    mpjpe: dict
    splits: list
    seeds: list
    n_trials: int
    synthetic: bool = False
    durations: dict = field(default_factory=dict)
    naturalness: dict = field(default_factory=dict)
    selected: list = field(default_factory=list)
    texture_selection: dict = field(default_factory=dict)
    validation_mm_mean: dict = field(default_factory=dict)
    extrapolation: dict = field(default_factory=dict)
    duration_ceiling: dict | None = None

    _ORDER = (
        "mpjpe",
        "durations",
        "naturalness",
        "selected",
        "texture_selection",
        "validation_mm_mean",
        "extrapolation",
        "duration_ceiling",
        "splits",
        "seeds",
        "n_trials",
        "synthetic",
    )
    """The key order of the file (as written before the record)."""

    def to_json(self) -> dict:
        return {k: getattr(self, k) for k in self._ORDER}

    @classmethod
    def from_json(cls, d, path="study.json") -> LandmarkStudyResult:
        """Every key the tables read, checked; DataError naming ``path`` and the key. The keys
        with a default (all but ``mpjpe``, ``splits``, ``seeds``, ``n_trials``) may be absent."""
        read = _Reader(path, _STUDY_WHAT)
        if not isinstance(d, dict):
            read.fail("(top level)", "not a JSON object")
        names = [f.name for f in fields(cls)]
        missing = [k for k in ("mpjpe", "splits", "seeds", "n_trials") if k not in d]
        if missing:
            read.fail(missing[0], f"lacks {missing}")
        unknown = sorted(set(d) - set(names))
        if unknown:
            read.fail(unknown[0], f"unknown key(s) {unknown}")
        for key in ("splits", "seeds", "selected"):
            if key in d and not isinstance(d[key], list):
                read.fail(key, f"{type(d[key]).__name__}, not a list")
        for method in read.obj(d, "mpjpe"):
            row = read.obj(d["mpjpe"], method)
            for k in _STUDY_ROW_KEYS:
                read.number(row, k, where=f"mpjpe.{method}.")
        read.number(d, "n_trials")
        if "synthetic" in d:
            read.flag(d, "synthetic")
        return cls(**d)


def read_landmark_study(path) -> LandmarkStudyResult:
    """A ``study.json`` written by ``drinklib evaluate --landmark-study``, checked
    (:meth:`LandmarkStudyResult.from_json`); DataError for a missing, unreadable or incomplete
    file."""
    raw = read_json(path, what=_STUDY_WHAT, max_bytes=_MAX_RESULT_BYTES)
    return LandmarkStudyResult.from_json(raw, Path(path))


__all__ = [
    "JobResult",
    "MethodScore",
    "CrossvalResult",
    "read_crossval",
    "CurveFit",
    "LearningCurve",
    "HeadroomResult",
    "read_headroom",
    "LandmarkStudyResult",
    "read_landmark_study",
]
