"""The population (K = 0, person-blind) predictor of a run, its settings chosen nested.

A run alone (its shipped texture, its ridge duration model) is not always the most accurate
person-blind predictor. :func:`choose_reach_population` and :func:`choose_landmark_population`
choose, on the run's own **validation participants** (never its test trials), accuracy-first:

* reach runs: the texture weight of the drink (:data:`TEXTURES`);
* landmark runs: the texture weight and a convex blend of the generator with the warped mean
  of its training trials (``blend`` = the generator's weight, :data:`BLEND`), and per phase a
  shrinkage of the ridge log durations toward the training median (``pace_shrink``; 0 = the
  median), chosen leave-one-participant-out on the training and validation participants.

The settings are stored beside the run (``RUN/population.json``, :func:`write_population`,
written with the personalisation prior) and used by the run's ``generate`` whenever the
texture is not given (``drinklib generate``, the app, personalisation's base motion). Sampled
styles and demonstrations supply their own texture and start from the population motion
without texture.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from drinklib.conventions import N_REACH
from drinklib.errors import DataError
from drinklib.fileio import atomic_write_text
from drinklib.learn.landmarks import DurationModel, Landmarks
from drinklib.learn.mpjpe import pooled_mpjpe_mm

POPULATION_FILE = "population.json"
"""The population settings inside a run directory (:func:`write_population`)."""
TEXTURES = (0.0, 0.15, 0.3, 0.45, 0.6)
"""Texture weights tried for the population predictor."""
BLEND = tuple(np.round(np.linspace(0.0, 1.0, 11), 2).tolist())
"""Generator weights tried in its blend with the warped mean (1 = the generator alone)."""


@dataclass(frozen=True)
class Population:
    """A run's population-predictor settings (module docstring).

    Attributes
    ----------
    texture : texture weight; blend : generator weight against the warped mean (landmarks).
    pace_shrink : (2,) reach, drink: weight of the ridge log durations against the median.
    median_s : (2,) training median reach, drink durations, s (landmarks; empty for reach).
    selection : the validation errors behind the choice (JSON-ready).
    """

    texture: float
    blend: float = 1.0
    pace_shrink: tuple = (1.0, 1.0)
    median_s: tuple = ()
    selection: dict = field(default_factory=dict)

    def pace(self, ridge: DurationModel) -> PopulationPace:
        return PopulationPace(ridge, np.asarray(self.median_s, float), self.pace_shrink)


class PopulationPace:
    """Reach and drink durations: ``exp(log m + s * (log r(x) - log m))`` per phase, with ``r``
    the ridge :class:`DurationModel`, ``m`` the training median and ``s`` ``pace_shrink``."""

    def __init__(self, ridge: DurationModel, median_s, shrink):
        self.ridge = ridge
        self.log_median = np.log(np.asarray(median_s, float))
        self.shrink = np.asarray(shrink, float)

    def predict(self, features: np.ndarray) -> np.ndarray:
        """(N, 2) reach, drink durations, s."""
        log_r = np.log(self.ridge.predict(features))
        return np.exp(self.log_median + self.shrink * (log_r - self.log_median))


def choose_reach_population(run, joints: np.ndarray, val_idx) -> Population:
    """The texture of a reach ``run`` with the lowest drink MPJPE on its validation trials
    ``val_idx`` (indices into ``joints`` (N, 150, 4, 3) m); the run's own texture when there
    are none or the model has no template (no texture)."""
    val_idx = np.asarray(val_idx, dtype=int)
    own = float(run.model.config.texture)
    if len(val_idx) == 0:
        return Population(own, selection={"validation_trials": 0})
    reach, truth = joints[val_idx, :N_REACH], joints[val_idx, N_REACH:]
    textures = TEXTURES if run.model.config.template != "none" else (own,)  # no texture bank
    scores = {t: pooled_mpjpe_mm(run.generate(reach, texture=t), truth) for t in textures}
    best = min(scores, key=scores.get)
    return Population(
        float(best),
        selection={"validation_trials": len(val_idx), "texture_mm": _keyed(scores)},
    )


def _keyed(scores: dict) -> dict:
    return {f"{k:g}": round(float(v), 4) for k, v in scores.items()}


def population_motion(model, lm: Landmarks, pop: Population | None, texture=None) -> np.ndarray:
    """(B, 150, 4, 3) m: a :class:`~drinklib.learn.landmarks.LandmarkGCN`'s population motion
    (``texture`` overrides ``pop.texture``; without ``pop``, the generator alone)."""
    if pop is None:
        return model.generate(lm, 0.0 if texture is None else texture)
    out = model.generate(lm, pop.texture if texture is None else texture)
    if pop.blend < 1.0:
        warped = model.warp().predict(lm)
        out = warped + pop.blend * (out - warped)
    return out


def choose_landmark_population(
    model, ds, train_idx, val_idx, duration_alpha: float | None
) -> Population:
    """Texture and blend of a landmark generator ``model`` (fitted on ``train_idx``) on its
    validation trials ``val_idx``; the pace shrinkage by leave-one-participant-out over
    ``train_idx + val_idx`` (module docstring)."""
    lm = Landmarks.from_dataset(ds)
    joints = np.asarray(ds.joints, dtype=float)
    fit = np.sort(np.concatenate([train_idx, val_idx])).astype(int)
    durations = np.asarray(ds.phase_durations_s[:, :2], dtype=float)
    shrink, pace_scores = choose_pace_shrink(
        lm.features()[fit], durations[fit], np.asarray(ds.participant)[fit], duration_alpha
    )
    median = np.exp(np.median(np.log(durations[fit]), axis=0))
    common = {"pace_shrink": tuple(shrink), "median_s": tuple(median.tolist())}
    val_idx = np.asarray(val_idx, dtype=int)
    if len(val_idx) == 0:
        return Population(0.0, 1.0, **common, selection={"pace_mean_rel": pace_scores})
    sub, truth = lm.subset(val_idx), joints[val_idx]
    warped = model.warp().predict(sub)
    scores = {}
    for t in TEXTURES:
        gen = model.generate(sub, t)
        for w in BLEND:
            scores[(t, w)] = pooled_mpjpe_mm(warped + w * (gen - warped), truth)
    (t, w) = min(scores, key=scores.get)
    selection = {
        "validation_trials": len(val_idx),
        "texture_blend_mm": {f"{a:g}/{b:g}": round(v, 4) for (a, b), v in scores.items()},
        "pace_mean_rel": pace_scores,
    }
    return Population(float(t), float(w), **common, selection=selection)


def choose_pace_shrink(features, durations_s, participant, alpha) -> tuple[np.ndarray, dict]:
    """(2,) per-phase shrinkage of the ridge log durations toward the median, from ``BLEND``,
    with the lowest leave-one-participant-out mean relative error; and those errors."""
    groups = np.asarray(participant).astype(str)
    if alpha is None or len(np.unique(groups)) < 2:
        return np.zeros(2) if alpha is None else np.ones(2), {}
    grid = np.asarray(BLEND)
    err = np.zeros((len(grid), 2))
    logd = np.log(durations_s)
    for q in np.unique(groups):
        tr, te = groups != q, groups == q
        log_m = np.median(logd[tr], axis=0)
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            log_r = np.log(
                DurationModel(alpha).fit(features[tr], durations_s[tr]).predict(features[te])
            )
        if not np.all(np.isfinite(log_r)):
            log_r = np.broadcast_to(log_m, log_r.shape)
        for g, s in enumerate(grid):
            pred = log_m + s * (log_r - log_m)
            err[g] += np.abs(np.expm1(pred - logd[te])).sum(axis=0)
    err /= len(groups)
    best = grid[np.argmin(err, axis=0)]
    return best, {f"{s:g}": [round(float(e), 5) for e in row] for s, row in zip(grid, err)}


def write_population(run_dir, pop: Population) -> Path:
    """Write ``RUN/population.json`` atomically; return its path."""
    path = Path(run_dir) / POPULATION_FILE
    d = asdict(pop)
    d["pace_shrink"], d["median_s"] = list(pop.pace_shrink), list(pop.median_s)
    atomic_write_text(path, json.dumps(d, indent=2) + "\n")
    return path


def read_population(run_dir) -> Population | None:
    """``RUN/population.json``, or None when the run has none (an older run: its own texture and
    duration model); DataError naming the file when it is bad."""
    path = Path(run_dir) / POPULATION_FILE
    if not path.is_file():
        return None
    try:
        d = json.loads(path.read_text())
        pop = Population(
            float(d["texture"]),
            float(d["blend"]),
            tuple(float(x) for x in d["pace_shrink"]),
            tuple(float(x) for x in d["median_s"]),
            dict(d.get("selection", {})),
        )
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise DataError(
            path, f"unreadable ({exc})", expected="a drinklib population.json"
        ) from None
    values = [pop.texture, pop.blend, *pop.pace_shrink, *pop.median_s]
    if not (np.all(np.isfinite(values)) and 0 <= pop.blend <= 1 and len(pop.pace_shrink) == 2):
        raise DataError(path, f"bad values {values}", expected="finite settings, blend in [0, 1]")
    return pop


__all__ = [
    "POPULATION_FILE",
    "Population",
    "PopulationPace",
    "choose_landmark_population",
    "choose_pace_shrink",
    "choose_reach_population",
    "population_motion",
    "read_population",
    "write_population",
]
