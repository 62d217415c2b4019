"""Generation in a person's style: demonstrations matched to trials, and sampled styles.

``drinklib generate --demos DEMOS.npz`` (and ``retarget``, the bottle app) generate each trial
of a dataset in the style of the DEMOS trials of the same arm (participant + hand), else of the
same participant (left-hand trials are mirrored into the right-arm frame, so the other hand's
drinks still carry the person's pace and size), else person-blind; ``--style-seed N`` gives the
trials without demonstrations one sampled human style (:mod:`drinklib.learn.personalise`).
A demonstration with the same trial id as the generated trial is never used for it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drinklib.conventions import N_NODES, N_SAMPLES
from drinklib.errors import DataError
from drinklib.learn.landmark_train import CONDITION as LANDMARKS
from drinklib.learn.landmark_train import load_landmark_run
from drinklib.learn.landmarks import Landmarks
from drinklib.learn.personalise import (
    LandmarkPerson,
    PersonalPrior,
    fit_landmark_prior,
    fit_reach_prior,
    landmark_person,
    personalise_landmarks,
    personalise_reach,
    style_person,
    styled_reach,
    write_prior,
)
from drinklib.learn.population import (
    choose_landmark_population,
    choose_reach_population,
    write_population,
)
from drinklib.learn.run import load_run
from drinklib.learn.rundir import run_condition
from drinklib.prep.dataset import Dataset, load_dataset

ARM, PARTICIPANT, NONE = "arm", "participant", "none"
STYLE = "sampled style"
"""Key of the sampled style's LandmarkPerson in :func:`personal_landmark_motions`' ``people``."""


@dataclass(frozen=True)
class DemoMatch:
    """Which demonstrations each generated trial uses.

    Attributes
    ----------
    demos : list of ndarray of int, one per trial: indices into the demonstrations dataset.
    level : ndarray (N,) str: ``"arm"``, ``"participant"`` or ``"none"``.
    """

    demos: list
    level: np.ndarray

    @property
    def counts(self) -> np.ndarray:
        """(N,) int: demonstrations used per trial (``personalised_from``)."""
        return np.array([len(d) for d in self.demos], dtype=int)


def match_demos(ds: Dataset, demos: Dataset | None) -> DemoMatch:
    """Same arm, else same participant, else none, for every trial of ``ds``."""
    n = len(ds)
    if demos is None or len(demos) == 0:
        return DemoMatch([np.zeros(0, int)] * n, np.full(n, NONE))
    d_part, d_hand = demos.participant.astype(str), demos.hand.astype(str)
    d_ids = demos.trial_ids
    chosen, level = [], []
    for p, h, trial_id in zip(ds.participant.astype(str), ds.hand.astype(str), ds.trial_ids):
        other = d_ids != trial_id
        same_arm = np.flatnonzero(other & (d_part == p) & (d_hand == h))
        same_person = np.flatnonzero(other & (d_part == p))
        pick = (
            (same_arm, ARM)
            if len(same_arm)
            else (same_person, PARTICIPANT)
            if len(same_person)
            else (np.zeros(0, int), NONE)
        )
        chosen.append(pick[0])
        level.append(pick[1])
    return DemoMatch(chosen, np.array(level))


def _groups(match: DemoMatch) -> dict[tuple, np.ndarray]:
    """Trials that share one set of demonstrations: {demo indices: trial indices}."""
    out: dict[tuple, list] = {}
    for i, d in enumerate(match.demos):
        out.setdefault(tuple(d.tolist()), []).append(i)
    return {k: np.array(v) for k, v in out.items()}


def _styled(match: DemoMatch, style_seed) -> np.ndarray:
    """(N,) bool: trials with demos or a sampled style (the others keep the run's texture)."""
    return (match.counts > 0) | (style_seed is not None)


def personal_reach_drinks(
    run,
    prior: PersonalPrior,
    reach: np.ndarray,
    demos: Dataset | None,
    match: DemoMatch,
    style_seed: int | None = None,
) -> np.ndarray:
    """(N, 120, 4, 3) m, body frame: each trial's drink from its reach, in its demos' style.

    ``run`` is a reach :class:`~drinklib.learn.run.TrainedRun`; trials without demos get the
    run's drink (its own texture), or with ``style_seed`` one sampled style; the styled ones
    start from the run's drink without texture (the style replaces it).
    """
    reach = np.asarray(reach, dtype=float)
    styled = _styled(match, style_seed)
    if styled.all():  # (one motion: no masks to copy through)
        out = run.generate(reach, texture=0.0)
    elif not styled.any():
        return run.generate(reach)
    else:
        plain, base = run.generate(reach[~styled]), run.generate(reach[styled], texture=0.0)
        out = np.empty((len(reach),) + base.shape[1:])
        out[~styled], out[styled] = plain, base
    groups = _groups(match)
    whole = len(groups) == 1  # every trial: the arrays themselves, not copies
    for key, idx in groups.items():
        drinks, reaches = (out, reach) if whole else (out[idx], reach[idx])
        if key:
            drinks = personalise_reach(
                prior, drinks, reaches, np.asarray(demos.joints[list(key)], float)
            )
        elif style_seed is not None:
            drinks = styled_reach(prior, drinks, reaches, style_seed)
        if whole:
            return drinks
        out[idx] = drinks
    return out


def demo_person(run, demos: Dataset, index) -> LandmarkPerson:
    """:func:`~drinklib.learn.personalise.landmark_person` of demos ``index`` for ``run``."""
    d_lm = Landmarks.from_dataset(demos.subset(index))
    return landmark_person(
        np.asarray(demos.joints[index], float),
        np.asarray(demos.phase_durations_s[index, :2], float),
        run.durations.predict(d_lm.features()),
    )


def personal_landmark_motions(
    run,
    prior: PersonalPrior,
    lm: Landmarks,
    demos: Dataset | None,
    match: DemoMatch,
    style_seed: int | None = None,
    people: dict | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Whole motions (N, 150, 4, 3) m and durations (N, 2) s of a landmark run, in each trial's
    demos' style and pace (``run``: a :class:`~drinklib.learn.landmark_train.LandmarkRun`);
    the styled ones start from the run's motion without texture. ``people``: demo index tuple
    -> :class:`~drinklib.learn.personalise.LandmarkPerson`, computed once by a caller that
    generates often (:class:`Style`); key :data:`STYLE`: the sampled style's."""
    people = people or {}
    styled = _styled(match, style_seed)
    joints, durations = (
        (np.asarray(a, float) for a in run.generate(lm, texture=None))
        if not np.any(styled)
        else _generate_mixed(run, lm, styled)
    )
    groups = _groups(match)
    for key, idx in groups.items():
        if key:
            person = people.get(key) or demo_person(run, demos, list(key))
        elif style_seed is not None:
            person = people.get(STYLE) or style_person(prior, style_seed, run.durations)
        else:
            continue
        if len(groups) == 1:  # every trial: the arrays themselves, not copies
            return personalise_landmarks(prior, joints, durations, lm, person)
        joints[idx], durations[idx] = personalise_landmarks(
            prior, joints[idx], durations[idx], lm.subset(idx), person
        )
    return joints, durations


def _generate_mixed(run, lm: Landmarks, styled: np.ndarray):
    """The run's motions: where ``styled``, its population motion without texture and the
    durations of its duration model (demos and sampled styles set the pace relative to it);
    elsewhere its population motion and pace."""
    if styled.all():  # (one motion: no subsets to copy through)
        joints, _ = run.generate(lm, texture=0.0)
        return np.asarray(joints, float), run.durations.predict(lm.features())
    joints = np.empty((len(lm), N_SAMPLES, N_NODES, 3))
    durations = np.empty((len(lm), 2))
    for mask, texture in ((styled, 0.0), (~styled, None)):
        if np.any(mask):
            sub = lm.subset(np.flatnonzero(mask))
            joints[mask], d = run.generate(sub, texture=texture)
            durations[mask] = run.durations.predict(sub.features()) if mask is styled else d
    return joints, durations


def person_demos(path) -> Dataset:
    """One person's demonstrations (a dataset NPZ) for a single motion: DataError when the file
    holds several participants (say which), since one motion has one style."""
    demos = load_dataset(path)
    people = sorted(set(demos.participant.astype(str).tolist()))
    if len(people) != 1:
        raise DataError(
            path,
            f"{len(people)} participants ({', '.join(people[:5])})",
            key="participant",
            expected="one person's demonstrations",
        )
    return demos


def personal_motion(
    run,
    prior: PersonalPrior,
    lm: Landmarks,
    demos: Dataset | None,
    style_seed: int | None = None,
    people: dict | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Motions (B, 150, 4, 3) m and durations (B, 2) s of a landmarks run for landmarks ``lm``,
    all in the style of every trial of ``demos`` (one person), or of one sampled style."""
    n = len(lm)
    every = np.arange(len(demos)) if demos is not None else np.zeros(0, int)
    match = DemoMatch([every] * n, np.full(n, ARM if len(every) else NONE))
    return personal_landmark_motions(run, prior, lm, demos, match, style_seed, people)


@dataclass(frozen=True)
class Style:
    """How a landmarks run's single motions are styled: one person's demonstrations, or one
    sampled human style (``seed``), or neither (the run's person-blind motion).

    Attributes
    ----------
    prior : PersonalPrior of the run; demos : Dataset of one person, or None; seed : int or None.
    """

    prior: PersonalPrior
    demos: Dataset | None = None
    seed: int | None = None

    @classmethod
    def load(cls, run_dir, demos_path=None, seed: int | None = None) -> Style:
        """The run's prior with one person's demos (:func:`person_demos`) and / or a seed."""
        from drinklib.learn.personalise import load_prior

        demos = person_demos(demos_path) if demos_path is not None else None
        return cls(load_prior(run_dir), demos, seed)

    def profile(self) -> Landmarks | None:
        """The demos' median landmarks (the person's rest position, cup, mouth and segment
        lengths) as one motion's Landmarks, or None without demos."""
        if self.demos is None:
            return None
        own = Landmarks.from_dataset(self.demos)
        return Landmarks(
            *(np.median(getattr(own, k), axis=0) for k in ("start", "grasp", "mouth", "lengths"))
        )

    def generate(self, run, lm: Landmarks) -> tuple[np.ndarray, np.ndarray]:
        """(B, 150, 4, 3) m and (B, 2) s for landmarks ``lm`` (:func:`personal_motion`); what
        the demos say of the person is computed on the first call only."""
        cache = self.__dict__.setdefault("_people", {})
        if id(run) not in cache:
            people = cache[id(run)] = {}
            if self.demos is not None:
                key = tuple(range(len(self.demos)))
                people[key] = demo_person(run, self.demos, list(key))
            if self.seed is not None:
                people[STYLE] = style_person(self.prior, self.seed, run.durations)
        return personal_motion(run, self.prior, lm, self.demos, self.seed, cache[id(run)])


def load_any_run(run_dir):
    """A reach :class:`~drinklib.learn.run.TrainedRun` or a landmarks run, by its condition."""
    return load_landmark_run(run_dir) if run_condition(run_dir) == LANDMARKS else load_run(run_dir)


def fit_run_prior(run_dir, data_path) -> Path:
    """Fit a run's personalisation prior on its training and validation trials and write
    ``RUN/personal_prior.npz`` (``drinklib personalise``; ``drinklib train`` calls it), and
    choose its population predictor on its validation participants (``RUN/population.json``,
    :mod:`drinklib.learn.population`).

    Raises
    ------
    DataError
        ``data_path`` is not the run's training dataset (its hash differs), or the training
        trials hold fewer than two participants.
    """
    run = load_any_run(run_dir)
    ds = load_dataset(data_path)
    rec = run.record
    if ds.data_hash != rec.data_hash:
        raise DataError(
            data_path,
            f"data hash {ds.data_hash[:12]}",
            expected=f"the run's training dataset {rec.data_path} (hash {rec.data_hash[:12]})",
        )
    idx = np.sort(np.array(rec.training.index + rec.validation.index, dtype=int))
    joints = np.asarray(ds.joints[idx], float)
    part, hand = ds.participant[idx], ds.hand[idx]
    if run_condition(run_dir) == LANDMARKS:
        alpha = rec.landmark_config.duration_alpha
        pop = choose_landmark_population(
            run.model, ds, rec.training.array(), rec.validation.array(), alpha
        )
        prior = fit_landmark_prior(
            joints,
            Landmarks.from_dataset(ds.subset(idx)),
            ds.phase_durations_s[idx, :2],
            part,
            hand,
            alpha,
        )
    else:
        pop = choose_reach_population(run, np.asarray(ds.joints, float), rec.validation.array())
        prior = fit_reach_prior(joints, part, hand)
    write_population(run_dir, pop)
    return write_prior(run_dir, prior)


__all__ = [
    "Style",
    "fit_run_prior",
    "load_any_run",
    "person_demos",
    "personal_motion",
    "ARM",
    "DemoMatch",
    "NONE",
    "PARTICIPANT",
    "match_demos",
    "personal_landmark_motions",
    "personal_reach_drinks",
]
