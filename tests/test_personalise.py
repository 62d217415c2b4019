"""Personalisation from K demonstrations and sampled human styles (drinklib.learn.personalise)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from drinklib.cli import main
from drinklib.conventions import GRASP_FRAME, N_REACH, N_SAMPLES
from drinklib.errors import DataError
from drinklib.learn.baselines import grasp_displacements
from drinklib.learn.landmarks import HAND, DurationModel, Landmarks
from drinklib.learn.personal_generate import (
    ARM,
    NONE,
    PARTICIPANT,
    Style,
    fit_run_prior,
    match_demos,
)
from drinklib.learn.personalise import (
    PRIOR_FILE,
    fit_landmark_prior,
    fit_reach_prior,
    landmark_person,
    load_prior,
    personalise_landmarks,
    personalise_reach,
    styled_landmarks,
    styled_reach,
    write_prior,
)
from drinklib.prep.dataset import load_dataset, save_dataset, toy_dataset


def styled_people(rng, people=5, trials=5):
    """SYNTHETIC: a shared drink shape, a per-arm style offset (growing over the drink) and
    small trial noise; each arm's reach end point moves the drink with it, as a person's does."""
    ds = toy_dataset(rng, people, trials)
    joints = np.array(ds.joints, dtype=float)
    ramp = np.linspace(0.0, 1.0, N_SAMPLES - N_REACH)[:, None, None]
    for p in np.unique(ds.participant):
        sel = ds.participant == p
        style = rng.normal(0.0, 0.03, 3)
        joints[sel, N_REACH:] += ramp * style
    joints += rng.normal(0.0, 0.002, joints.shape)
    return ds, joints


@pytest.fixture(scope="module")
def people():
    return styled_people(np.random.default_rng(3))


def _mm(a, b):
    return 1000.0 * np.linalg.norm(a - b, axis=-1).mean()


def test_one_demo_beats_the_person_blind_template_and_k0_is_the_base(people):
    ds, joints = people
    test = ds.participant == "TOY001"
    prior = fit_reach_prior(joints[~test], ds.participant[~test], ds.hand[~test])
    assert prior.kind == "reach" and prior.shrink.shape == (3,)
    assert np.all((prior.shrink >= 0) & (prior.shrink <= 1))
    idx = np.flatnonzero(test)
    demo, rest = idx[:1], idx[1:]
    reach = joints[rest, :N_REACH]
    base = reach[:, -1:] + grasp_displacements(joints[~test]).mean(axis=0)[None]
    mine = personalise_reach(prior, base, reach, joints[demo])
    truth = joints[rest, N_REACH:]
    assert _mm(mine, truth) < 0.6 * _mm(base, truth)
    np.testing.assert_array_equal(personalise_reach(prior, base, reach, joints[demo][:0]), base)


def test_prior_round_trip_and_bad_files(people, tmp_path):
    ds, joints = people
    prior = fit_reach_prior(joints, ds.participant, ds.hand)
    write_prior(tmp_path, prior)
    back = load_prior(tmp_path)
    for name, value in prior.to_arrays().items():
        np.testing.assert_array_equal(np.asarray(getattr(back, name)), value)
    bad = prior.to_arrays() | {"shrink": np.array([np.nan, 1.0, 1.0])}
    np.savez(tmp_path / PRIOR_FILE, **bad)
    with pytest.raises(DataError, match="shrink"):
        load_prior(tmp_path)
    (tmp_path / PRIOR_FILE).unlink()
    with pytest.raises(DataError, match="personal_prior.npz"):
        load_prior(tmp_path)
    with pytest.raises(DataError, match="at least 2 participants"):
        fit_reach_prior(joints[:5], ds.participant[:5], ds.hand[:5])


def test_sampled_styles_are_seeded_spread_and_pass_through_the_landmarks(people):
    ds, joints = people
    lm = Landmarks.from_dataset(ds)
    prior = fit_landmark_prior(joints, lm, ds.phase_durations_s[:, :2], ds.participant, ds.hand)
    base, dur = joints[:3], np.asarray(ds.phase_durations_s[:3, :2], float)
    pace = DurationModel(None).fit(lm.features(), dur_all := ds.phase_durations_s[:, :2])
    assert dur_all.shape == (len(ds), 2)
    a, da = styled_landmarks(prior, base, dur, lm.subset([0, 1, 2]), 1, pace)
    b, _ = styled_landmarks(prior, base, dur, lm.subset([0, 1, 2]), 1, pace)
    seeds = [
        s
        for s in range(2, 40)
        if prior.style_trial(s) != prior.style_trial(1)
        and ds.participant[prior.style_trial(s)] != ds.participant[prior.style_trial(1)]
    ]
    c, _ = styled_landmarks(prior, base, dur, lm.subset([0, 1, 2]), seeds[0], pace)
    np.testing.assert_array_equal(a, b)
    assert _mm(a, c) > 1.0  # another person's drink, another style
    np.testing.assert_allclose(a[:, 0, HAND], lm.start[:3], atol=1e-6)
    np.testing.assert_allclose(a[:, GRASP_FRAME, HAND], lm.grasp[:3], atol=1e-6)
    assert np.all(np.isfinite(da)) and np.all(da > 0)
    reach_prior = fit_reach_prior(joints, ds.participant, ds.hand)
    drinks = styled_reach(reach_prior, joints[:3, N_REACH:], joints[:3, :N_REACH], 4)
    assert drinks.shape == (3, N_SAMPLES - N_REACH, 4, 3)
    assert 1.0 < _mm(drinks, joints[:3, N_REACH:]) < 200.0


def test_landmark_pace_follows_the_demos(people):
    ds, joints = people
    lm = Landmarks.from_dataset(ds)
    dur = np.asarray(ds.phase_durations_s[:, :2], float).copy()
    dur[ds.participant == "TOY002"] *= 1.5  # one slow person
    prior = fit_landmark_prior(joints, lm, dur, ds.participant, ds.hand, None)
    idx = np.flatnonzero(ds.participant == "TOY002")
    population = np.full((len(idx) - 1, 2), np.median(dur, axis=0))
    person = landmark_person(joints[idx[:1]], dur[idx[:1]], np.median(dur, axis=0)[None])
    _, pace = personalise_landmarks(prior, joints[idx[1:]], population, lm.subset(idx[1:]), person)
    assert np.all(np.abs(pace / dur[idx[1:]] - 1) < np.abs(population / dur[idx[1:]] - 1))


def test_demos_match_the_arm_then_the_person_and_never_the_trial_itself():
    ds = toy_dataset(np.random.default_rng(0), 3, 3)
    arrays = ds.arrays()
    arrays["hand"] = np.array(["R", "R", "L"] * 3)
    ds = load_dataset(save_dataset_tmp(arrays))
    demos = ds.subset(np.array([0, 2, 3]))  # TOY001 R1 and L3, TOY002 R1
    match = match_demos(ds, demos)
    # Trial 0 is itself a demo: its own arm has no other, so the person's left-hand one is used.
    assert list(match.level) == [
        PARTICIPANT,
        ARM,
        PARTICIPANT,
        NONE,
        ARM,
        PARTICIPANT,
        NONE,
        NONE,
        NONE,
    ]
    assert list(match.counts) == [1, 1, 1, 0, 1, 1, 0, 0, 0]
    assert list(match.demos[0]) == [1] and list(match.demos[1]) == [0]
    assert list(match.demos[4]) == [2] and list(match.demos[2]) == [0]
    assert match_demos(ds, None).level.tolist() == [NONE] * 9


def save_dataset_tmp(arrays):
    import tempfile
    from pathlib import Path

    return save_dataset(Path(tempfile.mkdtemp()) / "ds.npz", **arrays)


@pytest.fixture
def prior_runs(tiny_reach_run, tiny_landmarks_run, toy_datasets, tmp_path):
    """Copies of the shared tiny runs with their personalisation priors."""
    out = {}
    for name, run in (("reach", tiny_reach_run), ("landmarks", tiny_landmarks_run)):
        shutil.copytree(run, tmp_path / name)
        fit_run_prior(tmp_path / name, toy_datasets[0])
        out[name] = tmp_path / name
    return out


@pytest.mark.parametrize("kind", ["reach", "landmarks"])
def test_generate_demos_and_style_seed_contract(prior_runs, toy_datasets, tmp_path, kind):
    own = load_dataset(toy_datasets[0])
    demos = tmp_path / "demos.npz"
    save_dataset(demos, **own.subset(np.array([0, 5])).arrays())  # TOY001 and TOY002, 1 each
    out = tmp_path / "gen.npz"
    run = str(prior_runs[kind])
    assert (
        main(
            [
                "generate",
                "--run",
                run,
                "--data",
                str(toy_datasets[0]),
                "--demos",
                str(demos),
                "--style-seed",
                "2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    z = np.load(out)
    assert z["joints"].shape == (len(own), N_SAMPLES, 4, 3) and np.all(np.isfinite(z["joints"]))
    counts = z["personalised_from"]
    assert counts[0] == 0 and counts[1] == 1 and counts[5] == 0 and counts[6] == 1
    assert counts[-1] == 0 and int(z["style_seed"]) == 2
    if kind == "reach":
        np.testing.assert_array_equal(z["joints"][:, :N_REACH], own.joints[:, :N_REACH])
    else:
        assert z["phase_durations_s"].shape == (len(own), 2)
    plain = tmp_path / "plain.npz"
    assert (
        main(["generate", "--run", run, "--data", str(toy_datasets[0]), "--out", str(plain)]) == 0
    )
    p = np.load(plain)["joints"]
    assert not np.allclose(z["joints"][1], p[1])  # styled by its demo
    again = tmp_path / "again.npz"
    assert (
        main(
            [
                "generate",
                "--run",
                run,
                "--data",
                str(toy_datasets[0]),
                "--demos",
                str(demos),
                "--style-seed",
                "2",
                "--out",
                str(again),
            ]
        )
        == 0
    )
    np.testing.assert_array_equal(np.load(again)["joints"], z["joints"])


def test_generate_demos_without_a_prior_is_one_line(tiny_reach_run, toy_datasets, tmp_path, capsys):
    shutil.copytree(tiny_reach_run, tmp_path / "run")
    assert (
        main(
            [
                "generate",
                "--run",
                str(tmp_path / "run"),
                "--data",
                str(toy_datasets[0]),
                "--demos",
                str(toy_datasets[0]),
                "--out",
                str(tmp_path / "g.npz"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and PRIOR_FILE in err[0] and "drinklib personalise" in err[0]
    assert not (tmp_path / "g.npz").exists()


def test_personalise_checks_the_training_data(tiny_reach_run, toy_datasets, tmp_path, capsys):
    shutil.copytree(tiny_reach_run, tmp_path / "run")
    assert (
        main(["personalise", "--run", str(tmp_path / "run"), "--data", str(toy_datasets[1])]) == 2
    )
    assert "training dataset" in capsys.readouterr().err
    assert (
        main(["personalise", "--run", str(tmp_path / "run"), "--data", str(toy_datasets[0])]) == 0
    )
    assert (tmp_path / "run" / PRIOR_FILE).is_file()


def test_one_motion_takes_one_persons_demos(prior_runs, toy_datasets, tmp_path, capsys):
    own = load_dataset(toy_datasets[0])
    demos = tmp_path / "demos.npz"
    save_dataset(demos, **own.subset(np.array([5, 6])).arrays())  # TOY002 only
    out = tmp_path / "one.csv"
    args = [
        "generate",
        "--run",
        str(prior_runs["landmarks"]),
        "--bottle",
        "0.45",
        "-0.15",
        "-0.3",
        "--mouth",
        "0.15",
        "-0.18",
        "0.25",
        "--out",
        str(out),
    ]
    assert main(args + ["--demos", str(demos)]) == 0
    rows = np.loadtxt(out, delimiter=",", skiprows=2, usecols=range(2, 14))
    own_start = np.median(Landmarks.from_dataset(own.subset(np.array([5, 6]))).start, axis=0)
    np.testing.assert_allclose(rows[0, 9:12], own_start, atol=2e-3)  # the person's rest hand
    both = tmp_path / "both.npz"
    save_dataset(both, **own.subset(np.array([0, 5])).arrays())
    assert main(args + ["--demos", str(both)]) == 2
    assert "one person's demonstrations" in capsys.readouterr().err


def test_style_for_the_app_uses_the_demos_profile(prior_runs, toy_datasets):
    from drinklib.app.bottle_app import generate_for_scene
    from drinklib.learn.landmark_train import load_landmark_run
    from drinklib.robot.scene import Scene

    own = load_dataset(toy_datasets[0])
    run = load_landmark_run(prior_runs["landmarks"])
    style = Style(load_prior(prior_runs["landmarks"]), own.subset(np.array([5, 6])))
    motion, time_s, lm = generate_for_scene(run, Scene(), "population", (0.0, 0.0), None, style)
    assert motion.shape == (N_SAMPLES, 4, 3) and np.all(np.isfinite(motion))
    np.testing.assert_allclose(lm.lengths[0], style.profile().lengths[0])
    sampled = Style(load_prior(prior_runs["landmarks"]), None, seed=3)
    m1, _, _ = generate_for_scene(run, Scene(), "population", (0.0, 0.0), None, sampled)
    m0, _, _ = generate_for_scene(run, Scene(), "population", (0.0, 0.0), None, None)
    assert _mm(m1, m0) > 0.5 and time_s[-1] > 0


def test_population_is_chosen_on_validation_and_is_what_generate_ships(prior_runs, toy_datasets):
    from drinklib.learn.landmark_train import load_landmark_run
    from drinklib.learn.population import (
        POPULATION_FILE,
        TEXTURES,
        population_motion,
        read_population,
    )
    from drinklib.learn.run import load_run

    ds = load_dataset(toy_datasets[0])
    lm = Landmarks.from_dataset(ds)
    for kind in ("reach", "landmarks"):
        assert (prior_runs[kind] / POPULATION_FILE).is_file()  # written with the prior
    run = load_landmark_run(prior_runs["landmarks"])
    pop = run.population
    assert pop == read_population(prior_runs["landmarks"]) and pop.texture in TEXTURES
    assert 0.0 <= pop.blend <= 1.0 and len(pop.selection["texture_blend_mm"]) > 1
    joints, durations = run.generate(lm)
    np.testing.assert_array_equal(joints, population_motion(run.model, lm, pop))
    log_m, log_r = np.log(pop.median_s), np.log(run.durations.predict(lm.features()))
    np.testing.assert_allclose(
        np.log(durations), log_m + np.asarray(pop.pace_shrink) * (log_r - log_m), atol=1e-12
    )
    warped = run.model.warp().predict(lm)  # the blend: between the warped mean and the model
    gen = run.model.generate(lm, 0.0)
    np.testing.assert_allclose(
        run.generate(lm, texture=0.0)[0], warped + pop.blend * (gen - warped), atol=1e-12
    )
    reach_run = load_run(prior_runs["reach"])
    reach = np.asarray(ds.joints[:, :N_REACH], float)
    t = reach_run.population.texture
    np.testing.assert_array_equal(reach_run.generate(reach), reach_run.generate(reach, texture=t))
    scores = reach_run.population.selection["texture_mm"]
    assert min(scores, key=scores.get) == f"{t:g}"  # accuracy-first on the validation trials


def test_pace_shrinkage_follows_what_the_landmarks_say(rng=np.random.default_rng(9)):
    from drinklib.learn.population import choose_pace_shrink

    features = rng.normal(0.0, 1.0, (60, 12))
    people = np.repeat([f"P{i}" for i in range(6)], 10)
    lawful = np.exp(np.stack([0.3 * features[:, 0], 0.2 * features[:, 1]], axis=1))
    shrink, scores = choose_pace_shrink(features, lawful, people, 1.0)
    assert np.all(shrink >= 0.9) and len(scores) > 1  # durations the features predict: ridge
    noise = np.exp(rng.normal(0.0, 0.3, (60, 2)))
    shrink, scores = choose_pace_shrink(features, noise, people, 0.01)
    errors = np.array(list(scores.values()))  # (grid, phase), leave-one-participant-out
    for k in range(2):  # the lowest error per phase, and here the ridge's is not
        assert scores[f"{shrink[k]:g}"][k] == errors[:, k].min() < errors[-1, k]
    np.testing.assert_array_equal(choose_pace_shrink(features, noise, people, None)[0], [0, 0])


def test_population_file_errors_name_the_file(tmp_path):
    from drinklib.learn.population import (
        POPULATION_FILE,
        Population,
        read_population,
        write_population,
    )

    assert read_population(tmp_path) is None  # an older run: its own texture and durations
    pop = Population(0.15, 0.8, (0.0, 0.5), (1.0, 3.5), {"validation_trials": 4})
    write_population(tmp_path, pop)
    assert read_population(tmp_path) == pop
    (tmp_path / POPULATION_FILE).write_text('{"texture": 0.1, "blend": 2.0, "pace_shrink": [1, 1]}')
    with pytest.raises(DataError, match=POPULATION_FILE):
        read_population(tmp_path)


def test_style_cache_gives_the_uncached_motion(prior_runs, toy_datasets):
    from drinklib.learn.landmark_train import load_landmark_run
    from drinklib.learn.personal_generate import DemoMatch, personal_landmark_motions

    ds = load_dataset(toy_datasets[0])
    run = load_landmark_run(prior_runs["landmarks"])
    prior = load_prior(prior_runs["landmarks"])
    lm = Landmarks.from_dataset(ds.subset([3]))
    person = ds.subset(np.flatnonzero(ds.participant == ds.participant[0])[:2])
    for style in (Style(prior, None, seed=4), Style(prior, person)):
        first, again = style.generate(run, lm), style.generate(run, lm)  # cached the 2nd time
        n = len(style.demos) if style.demos is not None else 0
        match = DemoMatch([np.arange(n)], np.array([ARM if n else NONE]))
        plain = personal_landmark_motions(run, prior, lm, style.demos, match, style.seed)
        for a, b, c in zip(first, again, plain):
            np.testing.assert_array_equal(a, b)
            np.testing.assert_array_equal(a, c)
