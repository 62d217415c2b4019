"""A new person's style and pace from one to three of their drinks, and sampled human styles.

Style is per **arm** (participant + hand): drinks repeat closely within an arm and differ
between arms. A hierarchical (random-effects) view of a drink ``y`` of arm ``a`` for the
condition ``x`` (the observed reach, or the landmarks) is

    y = G(x) + b_a + e,    b_a ~ N(0, S_b) (the arm's style),   e ~ N(0, S_w) (trial noise),

with ``G`` the person-blind generator (a trained run). Given K demonstrations ``(x_k, y_k)`` of
the arm, the prediction for a new condition ``x`` is

    y_hat = G(x) + s_K * (P(x) - G(x)),     P(x) = mean_k T(y_k, x_k -> x),

where ``T`` transfers a demonstration to the new condition and ``s_K`` in [0, 1] shrinks the
person estimate toward the population (the posterior mean of ``b_a``; ``s_0 = 0``: the
person-blind generator). Both are learned on the training participants:

* **reach runs**: ``T(y_k, x_k -> x) = D_k + f(F(x) - F(x_k))``: the demo's drink displacement
  from its grasp, corrected by a ridge map ``f`` (on principal components of the feature
  difference) fitted to pairs of drinks of the *same arm* — how one person's drink changes when
  their reach changes, which a person-blind model cannot learn from between-person variation;
* **landmark runs**: ``T`` warps the demos' mean motion onto the new landmarks (the naive warped
  demo), and the phase durations are personalised in log-seconds with their own shrinkage.

The transfer map's feature set, component count and ridge weight, and the shrinkage ``s_K`` per
K, are chosen by leave-one-participant-out on the training participants only
(:func:`fit_reach_prior`, :func:`fit_landmark_prior`), with a person-blind template standing in
for ``G`` (it is out-of-person for every inner fold, as the run is for new people).

Sampled styles (K = 0, :func:`styled_reach`, :func:`styled_landmarks`): a seed picks one of the
training drinks, which is then used as a one-shot demonstration for the new condition. A
sample is thus a real person's style and pace moved to the new reach or warped through the new
landmarks (it reaches them exactly), samples differ as the training people do, and each keeps
the variation of a real drink. (A Gaussian draw in the between-arm style subspace, tried first,
gave drinks smoother and more regular than any human one.)
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from drinklib.conventions import N_DRINK, N_REACH, N_SAMPLES
from drinklib.errors import DataError
from drinklib.fileio import atomic_write_npz
from drinklib.learn.baselines import KNNTemplate, grasp_displacements
from drinklib.learn.landmarks import DurationModel, Landmarks, WarpedMean
from drinklib.learn.mpjpe import pooled_mpjpe_mm

PRIOR_FILE = "personal_prior.npz"
"""The personalisation prior inside a run directory (:func:`write_prior`)."""

FEATURE_KINDS = ("endpoints", "reach")
"""Transfer-map inputs: ``endpoints`` = the hand-to-grasp offset and the grasp pose of every
node (24 numbers); ``reach`` = the whole reach relative to its grasp pose (30 x 4 x 3)."""
COMPONENTS = (0, 5, 10, 20)
"""Transfer-map ranks tried; 0 = no map (each demo is used as it is, the naive transfer)."""
RIDGE = (0.01, 0.1, 1.0)
SHRINK_GRID = np.round(np.linspace(0.0, 1.0, 11), 2)
MAX_SHOTS = 3
"""Shrinkage is fitted for K = 1..MAX_SHOTS demos; more demos use the MAX_SHOTS value."""


def arm_keys(participant, hand) -> np.ndarray:
    """(N,) str ``participant/hand``: the unit a style belongs to."""
    return np.char.add(
        np.char.add(np.asarray(participant).astype(str), "/"), np.asarray(hand).astype(str)
    )


def reach_features(reach: np.ndarray, kind: str) -> np.ndarray:
    """(B, F) transfer-map features of reaches (B, 30, 4, 3) m (:data:`FEATURE_KINDS`)."""
    r = np.asarray(reach, dtype=float)
    grasp = r[:, -1]
    if kind == "endpoints":
        return np.concatenate([r[:, 0] - grasp, grasp], axis=-1).reshape(len(r), -1)
    if kind == "reach":
        return (r - grasp[:, None]).reshape(len(r), -1)
    raise ValueError(f"feature kind {kind!r}; expected one of {FEATURE_KINDS}")


def within_arm_pairs(arms: np.ndarray) -> np.ndarray:
    """(P, 2) index pairs (i, j), i != j, of trials of the same arm."""
    pairs = [
        p for a in np.unique(arms) for p in itertools.permutations(np.flatnonzero(arms == a), 2)
    ]
    return np.array(pairs, dtype=int).reshape(-1, 2)


def fit_transfer(
    dx: np.ndarray, dy: np.ndarray, components: int, ridge: float
) -> tuple[np.ndarray, np.ndarray]:
    """Ridge map from feature differences (P, F) to target differences (P, D).

    Returns ``basis`` (F, c) (principal directions of ``dx``) and ``weights`` (c, D); the map
    is ``dx @ basis @ weights``. Pairs come in both orders, so the data are centred already.
    """
    return _transfer_maps(dx, dy, [(components, ridge)])[0]


def _transfer_maps(dx: np.ndarray, dy: np.ndarray, settings) -> list:
    """:func:`fit_transfer` for several (components, ridge) settings on one decomposition."""
    _, sv, vt = np.linalg.svd(dx, full_matrices=False)
    rank = int(np.sum(sv > 1e-9 * sv[0])) if len(sv) else 0
    out = []
    for components, ridge in settings:
        c = min(components, rank)
        basis = vt[:c].T
        z = dx @ basis
        weights = (
            np.linalg.solve(z.T @ z + ridge * len(z) * np.eye(c), z.T @ dy)
            if c
            else np.zeros((0, dy.shape[1]))
        )
        out.append((basis, weights))
    return out


def _demo_draws(n: int, k: int, limit: int = 10) -> list[tuple]:
    """Up to ``limit`` K-subsets of ``n`` trials (the first ones in a fixed order)."""
    return list(itertools.islice(itertools.combinations(range(n), k), limit))


@dataclass
class PersonalPrior:
    """What a run needs to personalise (module docstring); stored in ``RUN/personal_prior.npz``.

    Attributes
    ----------
    kind : "reach" or "landmarks".
    feature_kind : str, :data:`FEATURE_KINDS` (reach runs; "" for landmarks).
    basis : ndarray (F, c); weights : ndarray (c, 120 * 4 * 3): the within-arm transfer map
        (reach runs; empty for landmarks), metres per feature unit.
    shrink : ndarray (MAX_SHOTS,): ``s_K`` for K = 1..MAX_SHOTS (motion).
    duration_shrink : ndarray (MAX_SHOTS,): ``s_K`` of the log phase durations (landmarks).
    selection_mm : ndarray (n,): the inner-validation error of every transfer candidate, mm.
    bank_targets : ndarray (R, D) float32: the training drinks, flattened target layout (reach:
        the 120-frame drink displacement from the grasp; landmarks: the 150-frame motion), m.
    bank_features : ndarray (R, F) float32: their transfer features (reach runs) or landmark
        features (landmark runs, :meth:`Landmarks.features`).
    bank_durations : ndarray (R, 2) float32: their reach and drink durations, s.
    """

    kind: str
    feature_kind: str
    basis: np.ndarray
    weights: np.ndarray
    shrink: np.ndarray
    duration_shrink: np.ndarray
    selection_mm: np.ndarray
    bank_targets: np.ndarray
    bank_features: np.ndarray
    bank_durations: np.ndarray

    def shots_weight(self, k: int, durations: bool = False) -> float:
        """``s_K`` for ``k`` demos (0 for none)."""
        if k <= 0:
            return 0.0
        table = self.duration_shrink if durations else self.shrink
        return float(table[min(k, MAX_SHOTS) - 1])

    def transfer(self, demo_reach: np.ndarray, query_reach: np.ndarray) -> np.ndarray:
        """(B, K, 120, 4, 3) m: the map's correction of each demo's drink displacement to each
        query reach (reach runs)."""
        fq = reach_features(query_reach, self.feature_kind)
        fd = reach_features(demo_reach, self.feature_kind)
        dx = fq[:, None] - fd[None]
        out = dx.reshape(-1, dx.shape[-1]) @ self.basis @ self.weights
        return out.reshape(len(fq), len(fd), N_DRINK, -1, 3)

    def style_trial(self, seed: int) -> int:
        """The bank drink a sampled style comes from: a seed fixes it (module docstring)."""
        return int(np.random.default_rng(seed).integers(0, len(self.bank_targets)))

    def to_arrays(self) -> dict:
        return {f.name: np.asarray(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_arrays(cls, arrays, path) -> PersonalPrior:
        missing = [f.name for f in fields(cls) if f.name not in arrays]
        if missing:
            raise DataError(path, f"missing {missing}", expected="a drinklib personal prior")
        values = {f.name: np.asarray(arrays[f.name]) for f in fields(cls)}
        for name in ("kind", "feature_kind"):
            values[name] = str(values[name])
        for name, v in values.items():
            if not isinstance(v, str) and not np.all(np.isfinite(v)):
                raise DataError(path, f"key {name!r} is not finite", expected="finite numbers")
        if values["kind"] not in ("reach", "landmarks"):
            raise DataError(path, f"kind {values['kind']!r}", expected="'reach' or 'landmarks'")
        return cls(**values)


def _select_transfer(joints, arms, groups) -> tuple[tuple, np.ndarray]:
    """Choose (feature kind, components, ridge) by leave-one-participant-out one-shot error.

    Returns the chosen triple and the inner error (mm) of every candidate, in the order
    ``FEATURE_KINDS x COMPONENTS x RIDGE``.
    """
    disp = grasp_displacements(joints).reshape(len(joints), -1)
    settings = list(itertools.product(COMPONENTS, RIDGE))
    err = np.zeros((len(FEATURE_KINDS), len(settings)))
    count = 0
    for q in np.unique(groups):
        train, test = np.flatnonzero(groups != q), np.flatnonzero(groups == q)
        pairs, tp = train[within_arm_pairs(arms[train])], test[within_arm_pairs(arms[test])]
        truth = disp[tp[:, 0]].reshape(len(tp), N_DRINK, -1, 3)
        count += len(tp)
        for f, kind in enumerate(FEATURE_KINDS):
            feats = reach_features(joints[:, :N_REACH], kind)
            maps = _transfer_maps(
                feats[pairs[:, 0]] - feats[pairs[:, 1]],
                disp[pairs[:, 0]] - disp[pairs[:, 1]],
                settings,
            )
            dx = feats[tp[:, 0]] - feats[tp[:, 1]]
            for s, (basis, w) in enumerate(maps):
                pred = (disp[tp[:, 1]] + dx @ basis @ w).reshape(truth.shape)
                err[f, s] += pooled_mpjpe_mm(pred, truth) * len(tp)
    scores = (err / max(count, 1)).ravel()
    best = int(np.argmin(scores))
    kind = FEATURE_KINDS[best // len(settings)]
    return (kind,) + settings[best % len(settings)], scores


def _best_shrink(errors: dict) -> np.ndarray:
    """(MAX_SHOTS,) the grid value with the lowest summed error per K (errors[K]: (grid,))."""
    return np.array(
        [
            SHRINK_GRID[int(np.argmin(errors[k]))] if np.any(errors[k]) else 1.0
            for k in range(1, MAX_SHOTS + 1)
        ]
    )


def _shrink_errors(base, personal, truth) -> np.ndarray:
    """(grid,) mm of ``base + s (personal - base)`` for every s of :data:`SHRINK_GRID`."""
    return np.array([pooled_mpjpe_mm(base + s * (personal - base), truth) for s in SHRINK_GRID])


def fit_reach_prior(joints: np.ndarray, participant, hand) -> PersonalPrior:
    """Fit the reach-run prior on training trials (module docstring).

    Parameters
    ----------
    joints : ndarray (N, 150, 4, 3), metres, body frame: the run's training trials.
    participant, hand : (N,) str.

    Returns
    -------
    PersonalPrior with ``kind = "reach"``.
    """
    joints = np.asarray(joints, dtype=float)
    groups, arms = np.asarray(participant).astype(str), arm_keys(participant, hand)
    if len(np.unique(groups)) < 2:
        raise DataError(
            "training trials",
            f"{len(np.unique(groups))} participant(s)",
            expected="at least 2 participants to fit the personalisation prior",
        )
    (kind, comps, ridge), scores = _select_transfer(joints, arms, groups)
    disp = grasp_displacements(joints)
    feats = reach_features(joints[:, :N_REACH], kind)
    errors = {k: np.zeros(len(SHRINK_GRID)) for k in range(1, MAX_SHOTS + 1)}
    for q in np.unique(groups):
        train, test = np.flatnonzero(groups != q), np.flatnonzero(groups == q)
        template = KNNTemplate(k=3).fit(joints[train])
        base = grasp_displacements(
            np.concatenate(
                [joints[test, :N_REACH], template.predict(joints[test, :N_REACH])], axis=1
            )
        )
        pairs = train[within_arm_pairs(arms[train])]
        basis, w = fit_transfer(
            feats[pairs[:, 0]] - feats[pairs[:, 1]],
            (disp[pairs[:, 0]] - disp[pairs[:, 1]]).reshape(len(pairs), -1),
            comps,
            ridge,
        )
        for a in np.unique(arms[test]):
            local = np.flatnonzero(arms[test] == a)
            _accumulate_reach(errors, local, test, disp, feats, base, basis @ w)
    basis, w = fit_transfer(*_all_pairs(feats, disp.reshape(len(disp), -1), arms), comps, ridge)
    f32 = np.float32
    return PersonalPrior(
        "reach",
        kind,
        basis,
        w,
        _best_shrink(errors),
        np.ones(MAX_SHOTS),
        scores,
        disp.reshape(len(disp), -1).astype(f32),
        feats.astype(f32),
        np.zeros((len(disp), 2), f32),
    )


def _all_pairs(feats, targets, arms):
    pairs = within_arm_pairs(arms)
    return feats[pairs[:, 0]] - feats[pairs[:, 1]], targets[pairs[:, 0]] - targets[pairs[:, 1]]


def _inner_draws(local: np.ndarray, test: np.ndarray):
    """Yield ``(K, demos, rest, demos_at, rest_at)`` for every K-shot draw of one inner arm: demo
    and generated trial indices into the training set, and their positions in ``local``."""
    for k in range(1, MAX_SHOTS + 1):
        for demos in _demo_draws(len(local), k):
            rest = [i for i in range(len(local)) if i not in demos]
            if rest:
                at = local[list(demos)]
                yield k, test[at], test[local[rest]], at, local[rest]


def _accumulate_reach(errors, local, test, disp, feats, base, transfer) -> None:
    """Add one inner arm's K-shot errors (every shrink value) to ``errors``."""
    for k, d, r, _, rest_at in _inner_draws(local, test):
        dx = feats[r][:, None] - feats[d][None]
        moved = disp[d][None] + (dx.reshape(-1, dx.shape[-1]) @ transfer).reshape(
            len(r), len(d), *disp.shape[1:]
        )
        errors[k] += _shrink_errors(base[rest_at], moved.mean(axis=1), disp[r])


def fit_landmark_prior(
    joints: np.ndarray,
    landmarks: Landmarks,
    durations_s: np.ndarray,
    participant,
    hand,
    duration_alpha: float | None = 10.0,
) -> PersonalPrior:
    """Fit the landmark-run prior on training trials (module docstring).

    Parameters
    ----------
    joints : ndarray (N, 150, 4, 3), metres, body frame.
    landmarks : Landmarks of the N trials.
    durations_s : ndarray (N, 2): reach, drink, seconds.
    participant, hand : (N,) str.
    duration_alpha : the run's duration-model ridge weight (the inner stand-in for its model).
    """
    joints, durations_s = np.asarray(joints, float), np.asarray(durations_s, float)
    groups, arms = np.asarray(participant).astype(str), arm_keys(participant, hand)
    if len(np.unique(groups)) < 2:
        raise DataError(
            "training trials",
            f"{len(np.unique(groups))} participant(s)",
            expected="at least 2 participants to fit the personalisation prior",
        )
    errors = {k: np.zeros(len(SHRINK_GRID)) for k in range(1, MAX_SHOTS + 1)}
    derrors = {k: np.zeros(len(SHRINK_GRID)) for k in range(1, MAX_SHOTS + 1)}
    for q in np.unique(groups):
        train, test = np.flatnonzero(groups != q), np.flatnonzero(groups == q)
        base = WarpedMean().fit(joints[train]).predict(landmarks.subset(test))
        base_dur = _inner_log_durations(
            landmarks.features(), durations_s, train, test, duration_alpha
        )
        for a in np.unique(arms[test]):
            local = np.flatnonzero(arms[test] == a)
            _accumulate_landmarks(
                errors, derrors, local, test, joints, landmarks, np.log(durations_s), base, base_dur
            )
    f32 = np.float32
    return PersonalPrior(
        "landmarks",
        "",
        np.zeros((0, 0)),
        np.zeros((0, 0)),
        _best_shrink(errors),
        _best_shrink(derrors),
        np.zeros(0),
        joints.reshape(len(joints), -1).astype(f32),
        landmarks.features().astype(f32),
        durations_s.astype(f32),
    )


def _inner_log_durations(features, durations_s, train, test, alpha) -> np.ndarray:
    """(len(test), 2) log durations of the inner stand-in for the run's duration model; the
    training median where the ridge model extrapolates outside 0.05-60 s (a feature that is
    constant over the inner training trials, as on a small synthetic protocol)."""
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        out = np.log(
            DurationModel(alpha).fit(features[train], durations_s[train]).predict(features[test])
        )
    if not np.all(np.isfinite(out) & (out > np.log(0.05)) & (out < np.log(60.0))):
        out = np.log(
            DurationModel(None).fit(features[train], durations_s[train]).predict(features[test])
        )
    return out


def _accumulate_landmarks(
    errors, derrors, local, test, joints, landmarks, log_dur, base, base_dur
) -> None:
    for k, d, r, demos_at, rest_at in _inner_draws(local, test):
        warped = WarpedMean().fit(joints[d]).predict(landmarks.subset(r))
        errors[k] += _shrink_errors(base[rest_at], warped, joints[r])
        resid = (log_dur[d] - base_dur[demos_at]).mean(axis=0)
        derrors[k] += np.array(
            [
                np.abs(np.expm1(base_dur[rest_at] + s * resid - log_dur[r])).mean() * 1000.0
                for s in SHRINK_GRID
            ]
        )


def personalise_reach(
    prior: PersonalPrior, base_drink: np.ndarray, reach: np.ndarray, demos: np.ndarray
) -> np.ndarray:
    """Drinks in the style of K demonstrations of one arm (reach runs).

    Parameters
    ----------
    base_drink : ndarray (B, 120, 4, 3), metres, body frame: the person-blind run's drinks.
    reach : ndarray (B, 30, 4, 3): the queries' observed reaches.
    demos : ndarray (K, 150, 4, 3): the arm's demonstrations (K = 0: ``base_drink``).

    Returns
    -------
    ndarray (B, 120, 4, 3), metres, body frame.
    """
    s = prior.shots_weight(len(demos))
    if s == 0.0:
        return np.asarray(base_drink, dtype=float)
    grasp = np.asarray(reach, float)[:, -1:]
    moved = grasp_displacements(demos)[None] + prior.transfer(demos[:, :N_REACH], reach)
    personal = grasp + moved.mean(axis=1)
    return base_drink + s * (personal - base_drink)


@dataclass(frozen=True)
class LandmarkPerson:
    """What K demonstrations say of one person for a landmarks run (:func:`landmark_person`).

    Attributes
    ----------
    warp : WarpedMean of the demos (their mean motion, warped onto any landmarks).
    log_pace : ndarray (2,): mean log ratio of the demos' reach / drink durations to the run's
        duration model at their landmarks.
    shots : int, K.
    """

    warp: WarpedMean
    log_pace: np.ndarray
    shots: int


def landmark_person(
    demos: np.ndarray, demo_durations: np.ndarray, demo_base_durations: np.ndarray
) -> LandmarkPerson:
    """demos (K, 150, 4, 3) m; demo_durations, demo_base_durations (K, 2) s (the latter: the
    run's duration model at the demos' landmarks)."""
    resid = (np.log(demo_durations) - np.log(demo_base_durations)).mean(axis=0)
    return LandmarkPerson(WarpedMean().fit(demos), resid, len(demos))


def personalise_landmarks(
    prior: PersonalPrior,
    base_joints: np.ndarray,
    base_durations: np.ndarray,
    landmarks: Landmarks,
    person: LandmarkPerson,
) -> tuple[np.ndarray, np.ndarray]:
    """Whole motions and phase durations in the style and pace of one person's demos.

    Parameters
    ----------
    base_joints : ndarray (B, 150, 4, 3) m; base_durations : (B, 2) s: the run's output.
    landmarks : Landmarks of the B queries.
    person : :func:`landmark_person` of the demonstrations.

    Returns
    -------
    joints : ndarray (B, 150, 4, 3), metres, body frame; durations : ndarray (B, 2), s.
    """
    warped = person.warp.predict(landmarks)
    joints = base_joints + prior.shots_weight(person.shots) * (warped - base_joints)
    pace = np.exp(prior.shots_weight(person.shots, durations=True) * person.log_pace)
    return joints, base_durations * pace


def styled_reach(
    prior: PersonalPrior, base_drink: np.ndarray, reach: np.ndarray, seed: int
) -> np.ndarray:
    """(B, 120, 4, 3) m, body frame: the run's drinks in one sampled human style — one training
    drink (:meth:`PersonalPrior.style_trial`) used as a one-shot demonstration and moved to each
    query's reach by the transfer map (:func:`personalise_reach` with K = 1)."""
    i = prior.style_trial(seed)
    fq = reach_features(reach, prior.feature_kind)
    moved = (
        prior.bank_targets[i].astype(float)
        + (fq - prior.bank_features[i]) @ prior.basis @ prior.weights
    )
    personal = np.asarray(reach, float)[:, -1:] + moved.reshape(len(fq), N_DRINK, -1, 3)
    return base_drink + prior.shots_weight(1) * (personal - base_drink)


def styled_landmarks(
    prior: PersonalPrior,
    base_joints: np.ndarray,
    base_durations: np.ndarray,
    landmarks: Landmarks,
    seed: int,
    pace_model,
) -> tuple[np.ndarray, np.ndarray]:
    """The run's motions in one sampled human style: one training motion
    (:meth:`PersonalPrior.style_trial`) as a one-shot demonstration, warped through the
    landmarks, with its pace relative to ``pace_model`` (the run's DurationModel).

    Returns joints (B, 150, 4, 3) m, body frame, and durations (B, 2) s.
    """
    person = style_person(prior, seed, pace_model)
    return personalise_landmarks(prior, base_joints, base_durations, landmarks, person)


def style_person(prior: PersonalPrior, seed: int, pace_model) -> LandmarkPerson:
    """The :class:`LandmarkPerson` of the sampled style ``seed`` (:func:`styled_landmarks`):
    one training motion as a one-shot demonstration, its pace relative to ``pace_model``."""
    i = prior.style_trial(seed)
    demo = prior.bank_targets[i].astype(float).reshape(1, N_SAMPLES, -1, 3)
    durations = prior.bank_durations[i : i + 1].astype(float)
    return landmark_person(
        demo, durations, pace_model.predict(prior.bank_features[i : i + 1].astype(float))
    )


def write_prior(run_dir, prior: PersonalPrior) -> Path:
    """Write ``RUN/personal_prior.npz`` atomically; return its path."""
    path = Path(run_dir) / PRIOR_FILE
    atomic_write_npz(path, prior.to_arrays())
    return path


def load_prior(run_dir) -> PersonalPrior:
    """Read ``RUN/personal_prior.npz`` (DataError naming the file when missing or bad)."""
    path = Path(run_dir) / PRIOR_FILE
    if not path.is_file():
        raise DataError(
            path,
            "missing",
            expected="the personalisation prior that drinklib "
            "train writes (for an older run: drinklib personalise --run RUN "
            "--data TRAIN.npz)",
        )
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise DataError(path, f"unreadable ({exc})", expected="an .npz file") from None
    return PersonalPrior.from_arrays(arrays, path)


__all__ = [
    "PRIOR_FILE",
    "LandmarkPerson",
    "PersonalPrior",
    "landmark_person",
    "arm_keys",
    "fit_landmark_prior",
    "fit_reach_prior",
    "load_prior",
    "personalise_landmarks",
    "personalise_reach",
    "styled_landmarks",
    "style_person",
    "styled_reach",
    "write_prior",
]
