"""Naturalness of generated drinks beside the human ones, and the texture trade-off.

A method's drinks are scored as the studies report them: hand-node paths (the grasp frame and
the generated drink, raw model output, timed over the trial's own human drink duration), their
speed-peak count, SPARC, LDLJ and hysteresis medians (:func:`drinklib.analysis.comparison.
metrics_long`) beside the human interquartile range, and the participant-grouped logistic
human-vs-method discriminator (:func:`drinklib.analysis.comparison.discriminate_methods`,
balanced accuracy, 0.5 = indistinguishable from human).

The texture weight (``ModelConfig.texture``, ``LandmarkConfig.texture``) trades accuracy for
naturalness with the same weights: :func:`texture_tradeoff` traces it, :func:`choose_texture`
is the selection rule, :func:`select_texture` applies the rule to predictions of participants
a study held out inside its training set.
"""

from __future__ import annotations

import numpy as np

from drinklib.analysis.comparison import discriminate_methods, metrics_long
from drinklib.analysis.drink_paths import DrinkPath, drink_time
from drinklib.conventions import DISCRIMINATOR_BAR, N_DRINK, N_REACH, N_SAMPLES, NODE_NAMES
from drinklib.learn.mpjpe import mpjpe_mm
from drinklib.prep.segmentation import mouth_frame

HAND = NODE_NAMES.index("hand")
NATURALNESS = ("n_speed_peaks", "sparc", "ldlj", "hysteresis_closed_m2")
"""Per-drink naturalness measures reported beside the human interquartile range."""
TEXTURE_GRID = (0.0, 0.2, 0.4, 0.5, 0.6, 0.8, 1.0)
"""Texture weights traced by :func:`texture_tradeoff` (``ModelConfig.texture``)."""


def texture_parts(run, reach: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """A run's drinks without texture and its texture offset (None for a model without template).

    reach: (B, 30, 4, 3) metres, body frame. Returns ``(base, offset)``, each (B, 120, 4, 3)
    metres: the drink at texture ``t`` is ``base + t * offset`` (the same weights for every t).
    """
    if run.record.model_config.template == "none":
        return None
    base = run.generate(reach, texture=0.0)
    return base, run.generate(reach, texture=1.0) - base


def drink_hand_paths(ds, index: np.ndarray, preds: dict) -> list[DrinkPath]:
    """Hand paths (grasp frame + drink) of the human trials and every method's drinks.

    Parameters
    ----------
    ds : Dataset; index : ndarray (N,) of its trials.
    preds : dict method -> (N, 120, 4, 3) metres, body frame, in the order of ``index``.

    Returns
    -------
    list of DrinkPath (121 frames, body frame), ``"human"`` and each method per trial.
    """
    out = []
    for k, i in enumerate(index):
        t = drink_time(ds.phase_durations_s[i, 1])
        grasp = ds.joints[i, N_REACH - 1 : N_REACH].astype(float)
        drinks = {"human": ds.joints[i, N_REACH:].astype(float)}
        drinks |= {name: p[k] for name, p in preds.items()}
        for name, drink in drinks.items():
            full = np.concatenate([ds.joints[i, :N_REACH], drink])[:, HAND]
            split = int(np.clip(mouth_frame(full) - (N_REACH - 1), 1, len(t) - 2))
            out.append(
                DrinkPath(
                    method=name,
                    trial=int(i),
                    participant=str(ds.participant[i]),
                    t=t,
                    positions=np.concatenate([grasp, drink])[:, HAND],
                    split=split,
                    synthetic=bool(ds.synthetic[i]),
                )
            )
    return out


def naturalness(
    ds, index: np.ndarray, preds: dict, rng: np.random.Generator, discriminator_repeats: int = 5
) -> dict:
    """Per method: medians of :data:`NATURALNESS` and the grouped discriminator; human: IQR.

    Parameters
    ----------
    ds, index, preds : as :func:`drink_hand_paths`.
    rng : seeds the discriminator's folds.
    discriminator_repeats : repeats of the discriminator's grouped folds (its ``n_repeats``); a
        smoke run may take 1 (the score is then noisier, not different in kind).

    Returns
    -------
    dict method -> ``{"<measure>_median", "discriminator_balanced_accuracy",
    "discriminator_ci95"}`` (None for a method whose hand does not move); ``"human"`` ->
    ``{"<measure>_median", "<measure>_iqr"}``.
    """
    # A path that does not move (hold-last-pose) has no speed profile: no naturalness for it.
    paths = [p for p in drink_hand_paths(ds, index, preds) if np.ptp(p.positions, axis=0).max() > 0]
    long = metrics_long(paths)
    disc = {
        d.method: d
        for d in discriminate_methods(long, "human", rng=rng, n_repeats=discriminator_repeats)
    }
    out = {
        m: {f"{k}_median": None for k in NATURALNESS} | {"discriminator_balanced_accuracy": None}
        for m in preds
    }
    for method, rows in long.groupby("method", sort=False):
        entry = {f"{m}_median": float(rows[m].median()) for m in NATURALNESS}
        if method == "human":
            entry |= {
                f"{m}_iqr": [float(rows[m].quantile(0.25)), float(rows[m].quantile(0.75))]
                for m in NATURALNESS
            }
        else:
            entry["discriminator_balanced_accuracy"] = disc[method].accuracy
            entry["discriminator_ci95"] = [disc[method].ci_low, disc[method].ci_high]
        out[method] = entry
    return out


def texture_tradeoff(
    ds,
    index: np.ndarray,
    base: np.ndarray,
    offset: np.ndarray,
    rng: np.random.Generator,
    grid=TEXTURE_GRID,
) -> dict:
    """Accuracy and naturalness of one set of model weights at each texture weight.

    Parameters
    ----------
    ds : Dataset, index : ndarray (N,) of its trials.
    base, offset : ndarray (S, N, F, 4, 3), metres, F = 120 (the drink) or 150 (the whole
        motion): per seed, the motions without texture and the texture offset
        (:func:`texture_parts`).
    grid : texture weights.

    Returns
    -------
    dict: ``rows``, one per weight: ``texture``, ``mpjpe_mm`` over the F frames (mean over
    participants of their mean over trials and seeds) and the naturalness medians and
    discriminator of seed 0's drinks (the last 120 frames, as the cross-validation reports
    them); ``human``: the human medians and IQRs.
    """
    parts = ds.participant[index]
    true = ds.joints[index, N_SAMPLES - base.shape[2] :].astype(float)
    preds = {f"texture {t:g}": base + t * offset for t in grid}
    nat = naturalness(ds, index, {n: p[0, :, -N_DRINK:] for n, p in preds.items()}, rng)
    rows = []
    people = sorted(set(parts.tolist()))
    for t, (name, p) in zip(grid, preds.items()):
        err = mpjpe_mm(p, true[None])  # (S, N)
        per = {q: float(err[:, parts == q].mean()) for q in people}
        rows.append(
            {
                "texture": float(t),
                "mpjpe_mm": float(np.mean(list(per.values()))),
                "per_participant_mm": per,
            }
            | nat[name]
        )
    return {"rows": rows, "human": nat["human"]}


def human_like(row: dict, human: dict, bar: float = DISCRIMINATOR_BAR) -> bool:
    """Whether a method passes the naturalness bars: median speed peaks and SPARC inside the
    human interquartile range and a discriminator balanced accuracy of at most ``bar``."""
    inside = all(
        human[f"{m}_iqr"][0] <= row[f"{m}_median"] <= human[f"{m}_iqr"][1]
        for m in ("n_speed_peaks", "sparc")
    )
    return inside and row["discriminator_balanced_accuracy"] <= bar


def choose_texture(tradeoff: dict, bar: float = DISCRIMINATOR_BAR) -> float:
    """The most accurate texture weight whose drinks the discriminator tells from human ones
    with a balanced accuracy of at most ``bar``; if none, the one hardest to discriminate.

    The texture moves the discriminator; the speed-peak count and SPARC are set by the base
    model and barely move with it (they are reported beside, in the trade-off table)."""
    rows = tradeoff["rows"]
    passing = [r for r in rows if r["discriminator_balanced_accuracy"] <= bar]
    if passing:
        return min(passing, key=lambda r: r["mpjpe_mm"])["texture"]
    return min(rows, key=lambda r: r["discriminator_balanced_accuracy"])["texture"]


def select_texture(
    ds,
    inner: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
    rng: np.random.Generator,
    grid=TEXTURE_GRID,
    bar: float = DISCRIMINATOR_BAR,
) -> dict:
    """The texture weight chosen on predictions of participants held out inside a training set.

    Parameters
    ----------
    ds : Dataset.
    inner : list of ``(index, base, offset)``: the trials (N_k,) of one inner held-out
        participant and a model's ``base`` and ``offset`` (N_k, F, 4, 3) metres on them, from a
        model trained without that participant (and without the outer test participants).
    rng, grid, bar : as :func:`texture_tradeoff` and :func:`choose_texture`.

    Returns
    -------
    dict: ``rows`` and ``human`` of :func:`texture_tradeoff` over the pooled inner predictions
    (one seed) and ``chosen``, the weight :func:`choose_texture` picks.
    """
    index = np.concatenate([i for i, _, _ in inner])
    base = np.concatenate([b for _, b, _ in inner])[None]
    offset = np.concatenate([o for _, _, o in inner])[None]
    trade = texture_tradeoff(ds, index, base, offset, rng, grid)
    return {**trade, "chosen": choose_texture(trade, bar)}


__all__ = [
    "HAND",
    "NATURALNESS",
    "TEXTURE_GRID",
    "texture_parts",
    "drink_hand_paths",
    "naturalness",
    "texture_tradeoff",
    "human_like",
    "choose_texture",
    "select_texture",
]
