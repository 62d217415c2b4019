"""What the STS-GCN encoder has learned: embeddings, projections, linear probes, adjacencies.

The encoder of a trained run (:meth:`drinklib.learn.train.TrainedRun.embed`) turns a 30-frame window
of arm joints (metres, body frame, ``NODE_NAMES`` order) into a latent graph of shape
(3, 30, 4), flattened here to a vector of ``D = 360`` numbers (C, T, V order).

* :func:`trial_embeddings` embeds the reach (frames 0..29) of every trial -- exactly what the
  decoder reads when it generates the drink.
* :func:`window_embeddings` embeds sliding 30-frame windows along reach + drink (+ return) so
  that a projection can be coloured by movement phase (:func:`phase_of_frames`).
* :func:`project` gives 2-D PCA or t-SNE coordinates (scikit-learn, seeded);
  :func:`drinklib.viz.analysis_plots.latent_figure` draws them with one colouring per dropdown
  entry (plotly).
* :func:`ridge_probe` / :func:`classification_probe` are cross-validated linear probes (Alain &
  Bengio 2016, "Understanding intermediate layers using linear classifier probes"): ridge
  regression R^2 of a continuous target (bottle position) and logistic-regression accuracy of a
  class label (participant identity), each with a shuffled-label control computed through the
  very same cross-validation, which must come out at chance (R^2 <= ~0, accuracy ~ 1/n).
* :func:`adjacency_summary` reads the learned spatial (T, V, V) and temporal (V, T, T)
  adjacencies of every encoder layer (Sofianos et al. 2021, STS-GCN) into numbers: strongest
  joint pairs, frames with the largest spatial weight, lag profile of the temporal mixing;
  :func:`describe_adjacencies` writes these as sentences (optionally against an untrained model
  of the same architecture, :func:`untrained_adjacencies`) and
  :func:`drinklib.viz.analysis_plots.adjacency_figure` draws the heatmaps.

Anything computed on synthetic data is labelled so by the caller (titles passed in).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from sklearn.decomposition import PCA
from sklearn.linear_model import LogisticRegression, RidgeCV
from sklearn.manifold import TSNE
from sklearn.model_selection import GroupKFold, StratifiedKFold
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from drinklib.conventions import MODEL_INPUT_FRAMES, N_REACH, N_SAMPLES, NODE_NAMES
from drinklib.learn.model import build_model
from drinklib.prep.segmentation import HAND, mouth_frame

PHASES = ("reach", "to mouth", "back to table", "return")
"""Phase names of :func:`phase_of_frames`: reach (onset -> grasp), drink split at the mouth
event into the transport to the mouth (incl. the drinking pause up to the mouth event) and the
transport back to the table, and the return of the hand to its start."""


# --- embeddings -----------------------------------------------------------------------------


def trial_embeddings(run, joints: np.ndarray) -> np.ndarray:
    """Encoder latent of the reach of every trial.

    Parameters
    ----------
    run : drinklib.learn.train.TrainedRun
    joints : ndarray (N, >=30, 4, 3)
        Trials, metres, body frame; frames 0..29 are the reach (the model input).

    Returns
    -------
    ndarray float64 (N, D), D = 3 * 30 * 4 (C, T, V order).
    """
    joints = np.asarray(joints, dtype=float)
    if joints.ndim != 4 or joints.shape[1] < MODEL_INPUT_FRAMES:
        raise ValueError(f"joints shape {joints.shape}; expected (N, >={MODEL_INPUT_FRAMES}, V, 3)")
    return run.embed(joints[:, :MODEL_INPUT_FRAMES])


def phase_of_frames(frames: np.ndarray, mouth_frame: float) -> np.ndarray:
    """Phase name (:data:`PHASES`) of frame indices of a 150 (+ 30 return) frame trial.

    Frames < 30 are the reach, frames up to ``mouth_frame`` 'to mouth', up to 149 'back to
    table', from 150 on the return.

    Parameters
    ----------
    frames : array_like (M,), float frame indices (e.g. window centres).
    mouth_frame : float, the mouth event's frame (:func:`drinklib.prep.segmentation.mouth_frame`).

    Returns
    -------
    ndarray of str (M,).
    """
    f = np.asarray(frames, dtype=float)
    index = np.select([f < N_REACH, f <= mouth_frame, f < N_SAMPLES], [0, 1, 2], 3)
    return np.asarray(PHASES)[index]


@dataclass(frozen=True)
class WindowEmbeddings:
    """Latents of sliding windows (see :func:`window_embeddings`).

    Attributes
    ----------
    latent : ndarray (M, D)
    trial : ndarray int (M,), index of the trial each window comes from.
    start : ndarray int (M,), first frame of the window.
    centre : ndarray float (M,), centre frame of the window.
    phase : ndarray str (M,), phase of the centre frame (:data:`PHASES`).
    """

    latent: np.ndarray
    trial: np.ndarray
    start: np.ndarray
    centre: np.ndarray
    phase: np.ndarray


def window_embeddings(
    run, joints: np.ndarray, *, stride: int = 10, return_joints: np.ndarray | None = None
) -> WindowEmbeddings:
    """Encoder latents of sliding 30-frame windows along each trial.

    The model only ever sees reaches, so windows later in the trial probe how the encoder maps
    movement it was not trained to encode; colouring by phase shows whether phases separate.
    The mouth event that splits the drink is :func:`drinklib.prep.segmentation.mouth_frame` of
    each trial's hand path.

    Parameters
    ----------
    run : drinklib.learn.train.TrainedRun
    joints : ndarray (N, 150, 4, 3), metres, body frame.
    stride : int, frames between window starts.
    return_joints : ndarray (N, 30, 4, 3), optional
        The return phase; appended so windows also cover it.

    Returns
    -------
    WindowEmbeddings
    """
    x = np.asarray(joints, dtype=float)
    if return_joints is not None:
        x = np.concatenate([x, np.asarray(return_joints, dtype=float)], axis=1)
    n, total = x.shape[:2]
    if x.ndim != 4 or x.shape[1] < N_SAMPLES or x.shape[2] <= HAND:
        raise ValueError(f"joints shape {np.shape(joints)}; expected (N, {N_SAMPLES}, 4, 3)")
    mouth = mouth_frame(x[:, :N_SAMPLES, HAND])
    starts = np.arange(0, total - MODEL_INPUT_FRAMES + 1, int(stride))
    windows = np.stack([x[:, s : s + MODEL_INPUT_FRAMES] for s in starts], axis=1)
    latent = run.embed(windows.reshape(n * len(starts), MODEL_INPUT_FRAMES, *x.shape[2:]))
    trial = np.repeat(np.arange(n), len(starts))
    start = np.tile(starts, n)
    centre = start + (MODEL_INPUT_FRAMES - 1) / 2
    phase = np.concatenate([phase_of_frames(centre[trial == i], mouth[i]) for i in range(n)])
    return WindowEmbeddings(latent=latent, trial=trial, start=start, centre=centre, phase=phase)


# --- projections ------------------------------------------------------------------------------


def project(latent: np.ndarray, method: str, rng: np.random.Generator) -> tuple[np.ndarray, dict]:
    """2-D projection of latents (standardised first, so no latent channel dominates by scale).

    Parameters
    ----------
    latent : ndarray (N, D)
    method : ``"pca"`` or ``"tsne"``
        PCA (scikit-learn, full SVD) or t-SNE (van der Maaten & Hinton 2008; scikit-learn,
        PCA initialisation, perplexity ``min(30, (N - 1) / 3)``).
    rng : numpy Generator; seeds the t-SNE optimisation.

    Returns
    -------
    coords : ndarray (N, 2), arbitrary units.
    info : dict; for PCA ``explained_variance_ratio`` (2,), for t-SNE ``perplexity`` and
        ``kl_divergence``.
    """
    z = StandardScaler().fit_transform(np.asarray(latent, dtype=float))
    if method == "pca":
        pca = PCA(n_components=2, svd_solver="full").fit(z)
        return pca.transform(z), {"explained_variance_ratio": pca.explained_variance_ratio_}
    if method == "tsne":
        perplexity = float(min(30.0, (len(z) - 1) / 3))
        tsne = TSNE(
            n_components=2,
            perplexity=perplexity,
            init="pca",
            random_state=int(rng.integers(2**31 - 1)),
        )
        coords = tsne.fit_transform(z)
        return coords, {"perplexity": perplexity, "kl_divergence": float(tsne.kl_divergence_)}
    raise ValueError(f"method {method!r}; expected 'pca' or 'tsne'")


# --- linear probes ----------------------------------------------------------------------------


@dataclass(frozen=True)
class ProbeResult:
    """Cross-validated probe score with its shuffled-label control.

    Attributes
    ----------
    target : str
    metric : ``"r2"`` or ``"accuracy"``
    score : float, out-of-fold score over all samples pooled.
    fold_scores : ndarray (K,), score per test fold.
    shuffled_score : float, the same with the labels randomly permuted before the CV.
    shuffled_fold_scores : ndarray (K,)
    chance : float, what no information gives (0 for R^2, ``1 / n_classes`` for accuracy,
        the most frequent class's share when classes are unbalanced).
    chance_proportional : float, accuracy of guessing each class with its frequency,
        ``sum_k p_k**2`` (equal to ``chance`` for balanced classes; what a shuffled-label
        classifier tends to reach when classes are unbalanced). NaN for R^2.
    cv : str, the cross-validation used.
    n_samples : int
    """

    target: str
    metric: str
    score: float
    fold_scores: np.ndarray
    shuffled_score: float
    shuffled_fold_scores: np.ndarray
    chance: float
    cv: str
    n_samples: int
    chance_proportional: float = float("nan")

    def as_row(self) -> dict:
        """Flat dict for a table."""
        return {
            "target": self.target,
            "metric": self.metric,
            "score": self.score,
            "fold_mean": float(np.mean(self.fold_scores)),
            "fold_sd": float(np.std(self.fold_scores, ddof=1))
            if len(self.fold_scores) > 1
            else float("nan"),
            "shuffled": self.shuffled_score,
            "chance": self.chance,
            "chance_proportional": self.chance_proportional,
            "cv": self.cv,
            "n": self.n_samples,
        }


def _r2(y: np.ndarray, pred: np.ndarray) -> float:
    """R^2 of a (N, k) target, summed residual over summed variance about the pooled mean."""
    y = y.reshape(len(y), -1)
    pred = pred.reshape(len(pred), -1)
    return float(1.0 - np.sum((y - pred) ** 2) / np.sum((y - y.mean(axis=0)) ** 2))


def _folds(n: int, n_splits: int, groups, stratify, rng: np.random.Generator):
    if groups is not None:
        groups = np.asarray(groups)
        k = min(n_splits, len(np.unique(groups)))
        return list(GroupKFold(n_splits=k).split(np.zeros(n), groups=groups)), f"GroupKFold({k})"
    if stratify is not None:
        _, counts = np.unique(stratify, return_counts=True)
        k = min(n_splits, int(counts.min()))
        cv = StratifiedKFold(n_splits=k, shuffle=True, random_state=int(rng.integers(2**31 - 1)))
        return list(cv.split(np.zeros(n), stratify)), f"StratifiedKFold({k})"
    raise ValueError("give groups or stratify")


def _check_xy(x, y, what: str):
    x = np.asarray(x, dtype=float)
    y = np.asarray(y)
    if x.ndim != 2 or len(x) != len(y):
        raise ValueError(f"{what}: features {x.shape} and target {y.shape} must share axis 0")
    return x, y


RIDGE_ALPHAS = np.logspace(-2, 5, 15)
"""Ridge penalties the probe chooses from (on standardised features)."""


def ridge_probe(
    latent,
    target,
    *,
    groups,
    rng: np.random.Generator,
    n_splits: int = 5,
    alphas=RIDGE_ALPHAS,
    name: str = "target",
) -> ProbeResult:
    """Cross-validated ridge-regression probe: how much of ``target`` is linear in the latent.

    Standardise -> ridge, fitted on the training folds only, its L2 penalty chosen from
    ``alphas`` inside each training fold by efficient leave-one-out CV (``RidgeCV``): with
    D = 360 latent numbers and ~100 trials a fixed weak penalty fits noise, and a shuffled
    target would then give a hugely negative R^2 instead of ~0. Folds are grouped
    (``GroupKFold``, e.g. by participant) so a participant's trials are never on both sides.
    The control permutes ``target`` across samples with ``rng`` and repeats the same CV.

    Parameters
    ----------
    latent : ndarray (N, D)
    target : ndarray (N,) or (N, k), e.g. bottle position (N, 3) in metres, body frame.
    groups : ndarray (N,), group labels for the folds.
    rng : numpy Generator (label permutation).
    n_splits : int (capped at the number of groups).
    alphas : sequence of float, candidate ridge penalties on standardised features.
    name : str

    Returns
    -------
    ProbeResult with metric ``"r2"`` (out-of-fold, pooled over folds; for a (N, k) target the
    summed squared error over the summed variance), chance 0.
    """
    x, y = _check_xy(latent, target, "ridge_probe")
    y = y.astype(float)
    folds, cv_name = _folds(len(x), n_splits, groups, None, rng)

    def run(labels):
        pred = np.empty_like(labels)
        scores = []
        for train, test in folds:
            model = make_pipeline(StandardScaler(), RidgeCV(alphas=alphas))
            model.fit(x[train], labels[train])
            pred[test] = model.predict(x[test]).reshape(pred[test].shape)
            scores.append(_r2(labels[test], pred[test]))
        return _r2(labels, pred), np.asarray(scores)

    score, fold_scores = run(y)
    shuffled, shuffled_folds = run(y[rng.permutation(len(y))])
    return ProbeResult(
        target=name,
        metric="r2",
        score=score,
        fold_scores=fold_scores,
        shuffled_score=shuffled,
        shuffled_fold_scores=shuffled_folds,
        chance=0.0,
        cv=cv_name,
        n_samples=len(x),
    )


def classification_probe(
    latent,
    labels,
    *,
    rng: np.random.Generator,
    groups=None,
    n_splits: int = 5,
    c: float = 1.0,
    name: str = "label",
) -> ProbeResult:
    """Cross-validated logistic-regression probe: can the class be read linearly off the latent?

    Standardise -> multinomial logistic regression (L2, inverse strength ``c``). Without
    ``groups`` the folds are stratified by the label (shuffled with ``rng``) -- the only option
    for participant identity, where every participant must appear in training; with ``groups``
    they are grouped. The control permutes the labels with ``rng`` and repeats the same CV.

    Parameters
    ----------
    latent : ndarray (N, D)
    labels : ndarray (N,), class labels (any hashable).
    rng : numpy Generator (fold shuffling, label permutation).
    groups : ndarray (N,), optional, group labels for grouped folds.
    n_splits : int (capped at the smallest class count / the number of groups).
    c : float
    name : str

    Returns
    -------
    ProbeResult with metric ``"accuracy"`` (out-of-fold, pooled), chance = the share of the
    most frequent class (``1 / n_classes`` for balanced classes) and the proportional chance.
    """
    x, y = _check_xy(latent, labels, "classification_probe")
    y = y.astype(str)
    classes, counts = np.unique(y, return_counts=True)
    if len(classes) < 2:
        raise ValueError(f"{name}: need at least 2 classes, got {classes.tolist()}")
    folds, cv_name = _folds(len(x), n_splits, groups, None if groups is not None else y, rng)

    def run(lab):
        pred = np.empty_like(lab)
        scores = []
        for train, test in folds:
            model = make_pipeline(StandardScaler(), LogisticRegression(C=c, max_iter=2000))
            model.fit(x[train], lab[train])
            pred[test] = model.predict(x[test])
            scores.append(float(np.mean(pred[test] == lab[test])))
        return float(np.mean(pred == lab)), np.asarray(scores)

    score, fold_scores = run(y)
    shuffled, shuffled_folds = run(y[rng.permutation(len(y))])
    return ProbeResult(
        target=name,
        metric="accuracy",
        score=score,
        fold_scores=fold_scores,
        shuffled_score=shuffled,
        shuffled_fold_scores=shuffled_folds,
        chance=float(counts.max() / counts.sum()),
        cv=cv_name,
        n_samples=len(x),
        chance_proportional=float(np.sum((counts / counts.sum()) ** 2)),
    )


# --- adjacencies ------------------------------------------------------------------------------


def adjacency_summary(
    adjacencies: list[dict[str, np.ndarray]], *, node_names=NODE_NAMES, top_k: int = 3
) -> list[dict]:
    """Numbers that describe the learned adjacencies of every encoder layer.

    STS-GCN (Sofianos et al. 2021) mixes time first, ``x'[q, v] = sum_t B[v, t, q] x[t, v]``,
    then space, ``x''[t, w] = sum_v A[t, v, w] x'[t, v]``. Weights are signed and unnormalised,
    so magnitudes ``|A|``, ``|B|`` are read.

    Parameters
    ----------
    adjacencies : list of {"spatial": (T, V, V), "temporal": (V, T, T)}
        As :meth:`drinklib.learn.train.TrainedRun.adjacencies` returns.
    node_names : sequence of str (V,)
    top_k : int, how many joint pairs / frames to list.

    Returns
    -------
    list (one per layer) of dict with
        ``spatial_mean_abs`` (V, V): mean over frames of |A|;
        ``top_pairs``: list of (source node, target node, mean |A|), the largest off-diagonal;
        ``self_weight_share``: share of the total |A| on the diagonal (a node keeping itself);
        ``spatial_frame_norm`` (T,): Frobenius norm of A per frame; ``top_frames`` its largest;
        ``temporal_mean_abs`` (T, T): mean over joints of |B| (row = input frame t, column =
        output frame q); ``lag_profile`` (2T-1,): mean |B[., t, q]| over all (t, q) with
        ``q - t = lag`` for lag = -(T-1)..T-1; ``dominant_lag``: the lag of the largest among
        |lag| <= T // 2 (longer lags are averages of few entries and mostly noise);
        ``local_share``: share of the total |B| within |q - t| <= 2 frames (a uniform matrix
        gives about 5 / T); ``input_frame_weight`` (T,): total |B| leaving each input frame,
        ``top_input_frames`` its largest; ``temporal_joint_norm`` (V,): Frobenius norm of B per
        joint; ``spatial_mean`` / ``temporal_mean``: mean |A| / |B| overall.
    """
    names = list(node_names)
    out = []
    for layer, adj in enumerate(adjacencies):
        a = np.abs(np.asarray(adj["spatial"], dtype=float))
        b = np.abs(np.asarray(adj["temporal"], dtype=float))
        t_len, v_len, _ = a.shape
        if b.shape != (v_len, t_len, t_len) or len(names) != v_len:
            raise ValueError(
                f"layer {layer}: spatial {a.shape}, temporal {b.shape} and "
                f"{len(names)} node names do not fit (T,V,V), (V,T,T)"
            )
        mean_a = a.mean(axis=0)
        off = [
            (names[i], names[j], float(mean_a[i, j]))
            for i in range(v_len)
            for j in range(v_len)
            if i != j
        ]
        off.sort(key=lambda r: -r[2])
        frame_norm = np.linalg.norm(a, axis=(1, 2))
        mean_b = b.mean(axis=0)
        lags = np.arange(-(t_len - 1), t_len)
        lag_of = np.arange(t_len)[None, :] - np.arange(t_len)[:, None]  # [t, q] = q - t
        lag_profile = np.array([mean_b[lag_of == lag].mean() for lag in lags])
        input_weight = mean_b.sum(axis=1)
        short = np.abs(lags) <= t_len // 2
        out.append(
            {
                "layer": layer,
                "spatial_mean_abs": mean_a,
                "top_pairs": off[:top_k],
                "self_weight_share": float(np.trace(mean_a) / mean_a.sum()),
                "spatial_frame_norm": frame_norm,
                "top_frames": [int(i) for i in np.argsort(-frame_norm)[:top_k]],
                "temporal_mean_abs": mean_b,
                "lag_profile": lag_profile,
                "lags": lags,
                "dominant_lag": int(lags[short][np.argmax(lag_profile[short])]),
                "local_share": float(mean_b[np.abs(lag_of) <= 2].sum() / mean_b.sum()),
                "input_frame_weight": input_weight,
                "top_input_frames": [int(i) for i in np.argsort(-input_weight)[:top_k]],
                "temporal_joint_norm": np.linalg.norm(b, axis=(1, 2)),
                "spatial_mean": float(a.mean()),
                "temporal_mean": float(b.mean()),
            }
        )
    return out


def describe_adjacencies(
    summary: list[dict], *, node_names=NODE_NAMES, reference: list[dict] | None = None
) -> list[str]:
    """One sentence per layer reading :func:`adjacency_summary` (no hand-written conclusions).

    Parameters
    ----------
    summary : output of :func:`adjacency_summary` for the trained run.
    node_names : sequence of str (V,)
    reference : the same for an untrained model of the same architecture
        (:func:`untrained_adjacencies`), optional; each sentence then compares with it, which
        tells learned structure from what random initialisation gives.
    """
    names = list(node_names)
    lines = []
    for k, s in enumerate(summary):
        pairs = ", ".join(f"{a}->{b} ({w:.3f})" for a, b, w in s["top_pairs"])
        joint = names[int(np.argmax(s["temporal_joint_norm"]))]
        t_len = len(s["spatial_frame_norm"])
        text = (
            f"layer {s['layer']}: strongest spatial links {pairs}; "
            f"{100 * s['self_weight_share']:.0f}% of |A| on self-links "
            f"(uniform: {100 / len(names):.0f}%); largest spatial weight at frames "
            f"{s['top_frames']}; temporal mixing peaks at lag {s['dominant_lag']:+d} frames, "
            f"{100 * s['local_share']:.0f}% of |B| within +-2 frames "
            f"(uniform: {100 * _uniform_local_share(t_len):.0f}%); input frames weighted most "
            f"{s['top_input_frames']}; joint with the largest temporal weights: {joint}."
        )
        if reference is not None:
            r = reference[k]
            text += (
                f" Untrained: {100 * r['self_weight_share']:.0f}% self-links, "
                f"{100 * r['local_share']:.0f}% local; trained/untrained mean |A| "
                f"{s['spatial_mean'] / r['spatial_mean']:.2f}, mean |B| "
                f"{s['temporal_mean'] / r['temporal_mean']:.2f}."
            )
        lines.append(text)
    return lines


def untrained_adjacencies(run, seed: int | None = None) -> list[dict[str, np.ndarray]]:
    """Adjacencies of a freshly initialised model of the run's architecture.

    :func:`drinklib.learn.train.train` seeds torch with the run's seed right before it builds the
    model, so with ``seed=None`` (the run's own seed) these are exactly the run's weights before
    training -- what :func:`adjacency_change` compares the learned ones with.

    Parameters
    ----------
    run : drinklib.learn.train.TrainedRun
    seed : int, optional; seeds torch for the initialisation inside ``torch.random.fork_rng``
        (the global torch RNG state is restored afterwards). Default: the run's train seed.

    Returns
    -------
    list of {"spatial": (T, V, V), "temporal": (V, T, T)}, as
    :meth:`drinklib.learn.train.TrainedRun.adjacencies`.
    """
    if seed is None:
        seed = run.record.train_config.seed
    with torch.random.fork_rng():
        torch.manual_seed(int(seed))
        model = build_model(run.model.config)
    return [{k: v.detach().numpy() for k, v in a.items()} for a in model.adjacencies()]


def adjacency_change(
    trained: list[dict[str, np.ndarray]], initial: list[dict[str, np.ndarray]]
) -> list[dict]:
    """How far training moved each layer's adjacencies from their initial values.

    Parameters
    ----------
    trained, initial : lists of {"spatial": (T, V, V), "temporal": (V, T, T)} (e.g.
        ``run.adjacencies()`` and :func:`untrained_adjacencies` with the run's seed).

    Returns
    -------
    list (one per layer) of dict: ``spatial_corr`` / ``temporal_corr`` (Pearson correlation of
    the trained with the initial entries; 1 = pattern unchanged), ``spatial_rel_change`` /
    ``temporal_rel_change`` (||W - W0|| / ||W0||, Frobenius) and ``spatial_scale`` /
    ``temporal_scale`` (least-squares factor c in W ~ c W0: below 1 = shrunk, e.g. by weight
    decay).
    """
    out = []
    for layer, (a, b) in enumerate(zip(trained, initial)):
        row = {"layer": layer}
        for key in ("spatial", "temporal"):
            w = np.asarray(a[key], dtype=float).ravel()
            w0 = np.asarray(b[key], dtype=float).ravel()
            if w.shape != w0.shape:
                raise ValueError(
                    f"layer {layer} {key}: shapes {np.shape(a[key])} and {np.shape(b[key])} differ"
                )
            row[f"{key}_corr"] = float(np.corrcoef(w, w0)[0, 1])
            row[f"{key}_rel_change"] = float(np.linalg.norm(w - w0) / np.linalg.norm(w0))
            row[f"{key}_scale"] = float(np.dot(w, w0) / np.dot(w0, w0))
        out.append(row)
    return out


def _uniform_local_share(t_len: int, width: int = 2) -> float:
    lag = np.abs(np.subtract.outer(np.arange(t_len), np.arange(t_len)))
    return float(np.mean(lag <= width))
