"""K-shot personalisation on held-out participants (``drinklib crossval --shots K ...``).

For each participant fold and training seed, the reach model and the landmark generator are
trained on the other participants, and their personalisation priors
(:mod:`drinklib.learn.personalise`) are fitted on the same training participants. For each
held-out **arm** (participant + hand), each K and each draw, K of the arm's trials are the
demonstrations and the arm's other trials are generated. Methods on the same trials:

* person-blind: the run (``model`` / ``generator``) and its template (k-NN template / warped
  mean); for the landmark durations, the run's duration model and the training median;
* ``naive``: the demos' mean aligned at the grasp (reach) / warped onto the landmarks;
  durations: the demos' mean;
* ``shrunk naive``: the naive mean shrunk toward the template with the prior's ``s_K``;
* ``personalised``: :func:`~drinklib.learn.personalise.personalise_reach` /
  :func:`~drinklib.learn.personalise.personalise_landmarks`;
* ``oracle``: the arm's all other trials (mean aligned at the grasp / warped), whatever K;
* at K = 0, ``style s`` for three sampled human styles.

Errors are averaged per participant (over arms, trials, draws and seeds) and compared paired
by participant (Wilcoxon, cluster bootstrap).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from drinklib.conventions import N_REACH
from drinklib.fileio import write_file_set
from drinklib.learn.baselines import KNNTemplate, grasp_displacements
from drinklib.learn.landmark_train import LandmarkConfig, fit_generator
from drinklib.learn.landmarks import DurationModel, Landmarks, WarpedMean
from drinklib.learn.mpjpe import mpjpe_mm
from drinklib.learn.personalise import (
    arm_keys,
    fit_landmark_prior,
    fit_reach_prior,
    landmark_person,
    personalise_landmarks,
    personalise_reach,
    styled_landmarks,
    styled_reach,
)
from drinklib.learn.population import (
    choose_landmark_population,
    choose_reach_population,
    population_motion,
)
from drinklib.learn.run import TrainConfig, load_run
from drinklib.learn.train import train_or_continue
from drinklib.prep.dataset import Split, load_dataset, participant_splits, split_trials
from drinklib.studies.jobs import run_jobs
from drinklib.studies.naturalness import naturalness
from drinklib.studies.shots_report import shots_markdown
from drinklib.studies.statistics import paired_to_model

PERSON_BLIND = (
    "model",
    "model (run texture)",
    "model (texture 0)",
    "knn template",
    "generator",
    "generator (run texture)",
    "generator (texture 0)",
    "warped mean",
    "generator pace",
    "ridge pace",
    "training median",
)
"""The person-blind methods of the study: the runs' population predictors (``model``,
``generator``, ``generator pace``: :mod:`drinklib.learn.population`, as shipped), the runs with
their own texture / ridge durations, their templates, the training median (reach, landmarks,
durations in this order)."""
STYLED_BASE = "generator (population, texture 0)"
SHOTS = (0, 1, 2, 3)
STYLE_SEEDS = (0, 1, 2)
REACH, LANDMARKS = "reach", "landmarks"


@dataclass(frozen=True)
class ShotsJob:
    """One (split, seed) job of the K-shot study.

    Attributes
    ----------
    data_path : dataset NPZ; out_dir : the study folder (runs under ``out_dir/runs``).
    split : held-out participants; seed : training seed (and the demo draws' seed).
    shots : K values; draws : demo draws per arm and K.
    train : TrainConfig of the reach model; landmark : LandmarkConfig of the generator.
    """

    data_path: str | Path
    out_dir: Path
    split: Split
    seed: int
    shots: tuple
    draws: int
    train: TrainConfig
    landmark: LandmarkConfig

    def run_dir(self) -> Path:
        return Path(self.out_dir) / "runs" / f"{self.split.name}_s{self.seed}"


def _rel(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    return np.abs(pred / true - 1.0)


class _Context:
    """What one job fits on its training participants (the generators, priors, templates)."""

    def __init__(self, job: ShotsJob):
        ds = self.ds = load_dataset(job.data_path)
        self.joints = np.asarray(ds.joints, dtype=float)
        self.lm = Landmarks.from_dataset(ds)
        self.dur = np.asarray(ds.phase_durations_s[:, :2], dtype=float)
        self.arms = arm_keys(ds.participant, ds.hand)
        over = {
            "holdout_participants": job.split.holdout_participants,
            "holdout_bottles": job.split.holdout_bottles,
        }
        self.run = load_run(
            train_or_continue(
                replace(job.train, seed=job.seed, **over), job.data_path, job.run_dir()
            )
        )
        cfg = replace(job.landmark, seed=job.seed, **over)
        tr, va, _ = split_trials(ds, cfg)
        fit = self.fit = np.sort(np.concatenate([tr, va]))
        self.generator = fit_generator(cfg, ds, tr, va)[0]
        self.texture = cfg.texture
        self.reach_pop = choose_reach_population(
            self.run, self.joints, self.run.record.validation.array()
        )
        self.land_pop = choose_landmark_population(self.generator, ds, tr, va, cfg.duration_alpha)
        feats = self.lm.features()
        self.ridge_pace = DurationModel(cfg.duration_alpha).fit(feats[fit], self.dur[fit])
        self.pace = self.land_pop.pace(self.ridge_pace)
        self.median_pace = DurationModel(None).fit(feats[fit], self.dur[fit])
        part, hand = ds.participant[fit], ds.hand[fit]
        self.reach_prior = fit_reach_prior(self.joints[fit], part, hand)
        self.landmark_prior = fit_landmark_prior(
            self.joints[fit],
            self.lm.subset(fit),
            self.dur[fit],
            part,
            hand,
            cfg.duration_alpha,
        )
        self.knn = KNNTemplate().fit(self.joints[fit], groups=part)
        self.warped = WarpedMean().fit(self.joints[fit])


def _person_blind(c: _Context, idx: np.ndarray) -> dict:
    """Person-blind predictions of trials ``idx``: drinks (B, 120, 4, 3), motions (B, 150, 4, 3),
    durations (B, 2)."""
    reach, lm = c.joints[idx, :N_REACH], c.lm.subset(idx)
    feats = lm.features()
    return {
        "model": c.run.generate(reach, texture=c.reach_pop.texture),
        "model (run texture)": c.run.generate(reach, texture=c.run.model.config.texture),
        "knn template": c.knn.predict(reach),
        "model (texture 0)": c.run.generate(reach, texture=0.0),
        "generator": population_motion(c.generator, lm, c.land_pop),
        "generator (run texture)": c.generator.generate(lm, c.texture),
        "warped mean": c.warped.predict(lm),
        "generator (texture 0)": c.generator.generate(lm, 0.0),
        "generator pace": c.pace.predict(feats),
        "ridge pace": c.ridge_pace.predict(feats),
        "training median": c.median_pace.predict(feats),
        # the bases of demos and sampled styles (no texture), as personal_generate's
        STYLED_BASE: population_motion(c.generator, lm, c.land_pop, texture=0.0),
    }


def _oracle(c: _Context, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each trial of one arm from the arm's all other trials: drink, motion, durations."""
    drinks, motions, durs = [], [], []
    for i in idx:
        others = idx[idx != i]
        drinks.append(c.joints[i, N_REACH - 1] + grasp_displacements(c.joints[others]).mean(0))
        motions.append(WarpedMean().fit(c.joints[others]).predict(c.lm.subset([i]))[0])
        durs.append(c.dur[others].mean(axis=0))
    return np.array(drinks), np.array(motions), np.array(durs)


def _k_shot(c: _Context, demos: np.ndarray, rest: np.ndarray, blind: dict) -> dict:
    """K-shot predictions of ``rest`` from ``demos`` (indices of one arm's trials)."""
    reach, lm = c.joints[rest, :N_REACH], c.lm.subset(rest)
    naive = c.joints[rest, N_REACH - 1 : N_REACH] + grasp_displacements(c.joints[demos]).mean(0)
    s = c.reach_prior.shots_weight(len(demos))
    shrunk = blind["knn template"] + s * (naive - blind["knn template"])
    mine = personalise_reach(c.reach_prior, blind["model (texture 0)"], reach, c.joints[demos])
    warped = WarpedMean().fit(c.joints[demos]).predict(lm)
    demo_base = c.ridge_pace.predict(c.lm.subset(demos).features())
    person = landmark_person(c.joints[demos], c.dur[demos], demo_base)
    motion, pace = personalise_landmarks(
        c.landmark_prior, blind[STYLED_BASE], blind["ridge pace"], lm, person
    )
    return {
        "reach": {"naive": naive, "shrunk naive": shrunk, "personalised": mine},
        "landmarks": {"naive": warped, "personalised": motion},
        "durations": {
            "naive": np.broadcast_to(c.dur[demos].mean(0), pace.shape),
            "personalised": pace,
        },
    }


def _rows(store: list, c: _Context, idx, k: int, draw: int, seed: int, preds: dict) -> None:
    """Append one row per (trial, task, method) with its error to ``store``."""
    truth = {"reach": c.joints[idx, N_REACH:], "landmarks": c.joints[idx]}
    for task in ("reach", "landmarks"):
        for method, p in preds.get(task, {}).items():
            for i, e in zip(idx, mpjpe_mm(p, truth[task])):
                store.append((task, method, k, draw, seed, int(i), float(e)))
    for method, p in preds.get("durations", {}).items():
        for i, e in zip(idx, _rel(p[:, 1], c.dur[idx, 1])):
            store.append(("drink duration", method, k, draw, seed, int(i), float(e)))


def _blind_preds(blind: dict, sel) -> dict:
    return {
        "reach": {m: blind[m][sel] for m in PERSON_BLIND[:4]},
        "landmarks": {m: blind[m][sel] for m in PERSON_BLIND[4:8]},
        "durations": {m: blind[m][sel] for m in PERSON_BLIND[8:]},
    }


def _styles(c: _Context, idx: np.ndarray, blind: dict, arm: int) -> dict:
    """K = 0 sampled styles of one arm's trials ``idx``: one per :data:`STYLE_SEEDS`, each arm
    its own draw (seed ``1000 * s + arm``), as each user picks a style of their own; ``style s``
    over all arms is then a population of sampled styles, compared with the human one."""
    base, gen0 = blind["model (texture 0)"], blind[STYLED_BASE]
    out = {"reach": {}, "landmarks": {}, "durations": {}}
    for s in STYLE_SEEDS:
        seed = 1000 * s + arm
        out["reach"][f"style {s}"] = styled_reach(
            c.reach_prior, base, c.joints[idx, :N_REACH], seed
        )
        motion, pace = styled_landmarks(
            c.landmark_prior, gen0, blind["ridge pace"], c.lm.subset(idx), seed, c.ridge_pace
        )
        out["landmarks"][f"style {s}"], out["durations"][f"style {s}"] = motion, pace
    return out


def run_shots_job(job: ShotsJob) -> dict:
    """Train, fit and score one (split, seed) job.

    Returns
    -------
    dict: ``rows`` list of (task, method, K, draw, seed, trial, error) — error in mm for
    ``reach`` / ``landmarks``, relative for ``drink duration`` — and ``drinks``: method ->
    {trial: (120, 4, 3) m} of the first draw (naturalness).
    """
    c = _Context(job)
    test = np.asarray(job.split.test_index)
    rows, drinks = [], {}
    rng = np.random.default_rng([job.seed, 20])
    every_arm = np.unique(c.arms).tolist()
    for a in np.unique(c.arms[test]):
        idx = test[c.arms[test] == a]
        blind = _person_blind(c, idx)
        if 0 in job.shots:
            _rows(rows, c, idx, 0, 0, job.seed, _blind_preds(blind, slice(None)))
            styles = _styles(c, idx, blind, every_arm.index(a) + 100 * job.seed)
            _rows(rows, c, idx, 0, 0, job.seed, styles)
            _keep(
                drinks,
                idx,
                {"model": blind["model"], "model (texture 0)": blind["model (texture 0)"]}
                | styles["reach"],
            )
        o_drink, o_motion, o_dur = _oracle(c, idx)
        _rows(
            rows,
            c,
            idx,
            -1,
            0,
            job.seed,
            {
                "reach": {"oracle": o_drink},
                "landmarks": {"oracle": o_motion},
                "durations": {"oracle": o_dur},
            },
        )
        for k in (k for k in job.shots if 0 < k < len(idx)):
            for draw in range(job.draws):
                demos = np.sort(rng.choice(idx, size=k, replace=False))
                rest = np.setdiff1d(idx, demos)
                sel = np.searchsorted(idx, rest)
                preds = _k_shot(c, demos, rest, {m: v[sel] for m, v in blind.items()})
                _rows(rows, c, rest, k, draw, job.seed, preds)
                _rows(rows, c, rest, k, draw, job.seed, _blind_preds(blind, sel))
                if draw == 0:
                    _keep(
                        drinks,
                        rest,
                        {
                            f"personalised K={k}": preds["reach"]["personalised"],
                            f"naive K={k}": preds["reach"]["naive"],
                        },
                    )
    return {"rows": rows, "drinks": drinks, "population": _settings(c)}


def _settings(c: _Context) -> dict:
    """The population settings one job chose on its validation participants."""
    land = c.land_pop
    return {
        "reach_texture": c.reach_pop.texture,
        "landmark_texture": land.texture,
        "landmark_blend": land.blend,
        "pace_shrink": list(land.pace_shrink),
    }


def _keep(store: dict, idx, preds: dict) -> None:
    for method, p in preds.items():
        store.setdefault(method, {}).update({int(i): p[j] for j, i in enumerate(idx)})


__all__ = ["SHOTS", "ShotsJob", "run_shots_job"]


ERROR_TASKS = ("reach", "landmarks", "drink duration")
"""Row tasks: drink MPJPE (reach runs), whole-motion MPJPE (landmark runs), drink-duration
relative error (landmark runs)."""


def per_participant(
    rows, task: str, method: str, k: int, participants: np.ndarray
) -> dict[str, float]:
    """{participant: mean error} of one (task, method, K) over trials, draws and seeds."""
    vals: dict[str, list] = {}
    for t, m, kk, _, _, trial, e in rows:
        if t == task and m == method and kk == k:
            vals.setdefault(str(participants[trial]), []).append(e)
    return {p: float(np.mean(v)) for p, v in sorted(vals.items())}


def _paired(mine: dict, other: dict, rng) -> dict:
    """Ours against another method, paired by participant (both dicts participant -> error)."""
    people = sorted(set(mine) & set(other))
    a = np.array([mine[p] for p in people])
    b = np.array([other[p] for p in people])
    ratio = float(a.mean() / b.mean()) if b.mean() > 0 else None
    return {"participants": len(people), "ratio": ratio} | paired_to_model(b, a, rng)


def summarise(rows, participants: np.ndarray, shots, seed: int = 0) -> dict:
    """Per task, K and method: the participant-mean error and, for ``personalised``, the
    paired comparisons (against naive, the best person-blind method, the oracle)."""
    rng = np.random.default_rng(seed)
    methods = sorted({(t, m) for t, m, *_ in rows})
    out = {}
    for task in ERROR_TASKS:
        oracle = per_participant(rows, task, "oracle", -1, participants)
        table = {}
        for k in shots:
            entry = {
                m: per_participant(rows, task, m, k, participants) for t, m in methods if t == task
            }
            entry = {m: v for m, v in entry.items() if v}
            means = {m: float(np.mean(list(v.values()))) for m, v in entry.items()}
            blind = [m for m in means if m in PERSON_BLIND]
            row = {"mean": means, "per_participant": entry}
            if "personalised" in entry:
                best = min(blind, key=means.get)
                row["best_person_blind"] = best
                row["vs_naive"] = _paired(entry["personalised"], entry["naive"], rng)
                row["vs_best_person_blind"] = _paired(entry["personalised"], entry[best], rng)
                row["vs_oracle"] = _paired(entry["personalised"], oracle, rng)
            table[str(k)] = row
        out[task] = {"oracle_mean": float(np.mean(list(oracle.values()))), "by_k": table}
    return out


def _naturalness(ds, drinks: dict, methods: list, rng, repeats: int) -> dict:
    """:func:`drinklib.studies.naturalness.naturalness` of ``methods`` on their common trials."""
    common = sorted(set.intersection(*(set(drinks[m]) for m in methods)))
    index = np.array(common, dtype=int)
    preds = {m: np.stack([drinks[m][i] for i in common]) for m in methods}
    return {"trials": len(common)} | naturalness(ds, index, preds, rng, repeats)


def style_spread(ds, drinks: dict) -> dict:
    """How far sampled styles of the same trial are apart, beside how far people are apart.

    Both are mean pairwise MPJPE (mm) of grasp-aligned drinks: between the sampled styles of
    each trial, and between the mean drinks of different arms of the dataset.
    """
    grasp = np.asarray(ds.joints[:, N_REACH - 1 : N_REACH], float)
    styles = [drinks[f"style {s}"] for s in STYLE_SEEDS if f"style {s}" in drinks]
    trials = sorted(set.intersection(*(set(d) for d in styles)))
    sample = [
        mpjpe_mm(styles[a][i][None] - grasp[i], styles[b][i][None] - grasp[i])[0]
        for i in trials
        for a in range(len(styles))
        for b in range(a + 1, len(styles))
    ]
    arms = arm_keys(ds.participant, ds.hand)
    disp = grasp_displacements(np.asarray(ds.joints, float))
    means = np.stack([disp[arms == a].mean(axis=0) for a in np.unique(arms)])
    people = [
        mpjpe_mm(means[a][None], means[b][None])[0]
        for a in range(len(means))
        for b in range(a + 1, len(means))
    ]
    return {
        "samples_mm": float(np.mean(sample)),
        "people_mm": float(np.mean(people)),
        "ratio": float(np.mean(sample) / np.mean(people)),
    }


def shots_study(
    data_path,
    out_dir,
    *,
    folds: int | None = 4,
    seeds: int = 2,
    shots=SHOTS,
    draws: int = 3,
    jobs: int = 1,
    train: TrainConfig | None = None,
    landmark: LandmarkConfig | None = None,
    progress: bool = False,
    discriminator_repeats: int = 5,
) -> dict:
    """Run the K-shot study; write ``shots.json`` and ``shots.md`` as one set; return the
    summary (module docstring). Runs already in ``out_dir/runs`` are reused.
    ``discriminator_repeats``: repeats of the naturalness discriminator's folds (1 in smoke
    runs)."""
    ds = load_dataset(data_path)
    shots = tuple(sorted(set(int(k) for k in shots)))
    job_list = [
        ShotsJob(
            data_path,
            Path(out_dir),
            sp,
            seed,
            shots,
            draws,
            train or TrainConfig(),
            landmark or LandmarkConfig(),
        )
        for seed in range(seeds)
        for sp in participant_splits(ds, folds)
    ]
    results = run_jobs(jobs, run_shots_job, [(j,) for j in job_list])
    rows = [r for res in results for r in res["rows"]]
    drinks: dict = {}
    for job, res in zip(job_list, results):
        if job.seed == 0:
            for m, d in res["drinks"].items():
                drinks.setdefault(m, {}).update(d)
    rng = np.random.default_rng(0)
    summary = {
        "dataset": str(data_path),
        "synthetic": bool(np.any(ds.synthetic)),
        "folds": len(job_list) // seeds,
        "seeds": seeds,
        "shots": list(shots),
        "draws": draws,
        "participants": int(len(np.unique(ds.participant))),
        "errors": summarise(rows, ds.participant, shots),
        "population": [res["population"] for res in results],
    }
    groups = [
        [
            m
            for m in ("model", "model (texture 0)") + tuple(f"style {s}" for s in STYLE_SEEDS)
            if m in drinks
        ]
    ]
    groups += [
        [f"personalised K={k}", f"naive K={k}"]
        for k in shots
        if k > 0 and f"personalised K={k}" in drinks
    ]
    summary["naturalness"] = {
        " / ".join(g): _naturalness(ds, drinks, g, rng, discriminator_repeats) for g in groups
    }
    if "style 0" in drinks:
        summary["style_spread"] = style_spread(ds, drinks)

    write_file_set(
        Path(out_dir),
        {
            "shots.json": json.dumps(summary, indent=2, default=float),
            "shots.md": shots_markdown(summary),
        },
    )
    return summary
