"""``drinklib crossval`` on a SYNTHETIC toy dataset: JSON content, statistics, determinism."""

from __future__ import annotations

import functools
import json
import shutil

import numpy as np
import pytest
import torch
from drinklib.analysis.comparison import discriminate_methods
from drinklib.cli import main
from drinklib.errors import DataError
from drinklib.learn.run import TrainConfig, load_run
from drinklib.prep.dataset import load_dataset, save_dataset, toy_dataset
from drinklib.studies import crossval as crossval_module
from drinklib.studies import naturalness as naturalness_module
from drinklib.studies.crossval import (
    ENSEMBLE,
    MODEL,
    CrossvalJob,
    crossval,
    learned_methods,
    nested_texture_selection,
    run_job,
)
from drinklib.studies.jobs import run_jobs
from drinklib.studies.naturalness import TEXTURE_GRID, choose_texture, human_like
from drinklib.studies.results import read_crossval
from drinklib.studies.statistics import cluster_bootstrap_ci, paired_at_equal_texture
from drinklib.viz.evaluation_plots import tradeoff_figure
from scipy import stats

torch.set_num_threads(1)
TINY = {"channels": (3, 8, 4, 8, 3), "decoder_layers": 2}
BASE = TrainConfig(
    model="stsgcn-oneshot",
    epochs=1,
    batch_size=8,
    model_config=TINY | {"template": "knn", "dct_coefficients": 12},
)
METHODS = {
    MODEL: BASE,
    "ar-stsgcn (paper config)": TrainConfig(
        model="ar-stsgcn", epochs=1, batch_size=8, model_config=TINY | {"norm": "batch"}
    ),
    "simlpe (peer)": TrainConfig(
        model="simlpe", epochs=1, batch_size=8, model_config={"mlp_blocks": 1}
    ),
}


@pytest.fixture(scope="module", autouse=True)
def _one_discriminator_repeat():
    """The naturalness discriminator's folds once instead of five times (``n_repeats=1``) in
    every study here: these tests check how the scores are computed, reported and reused, not
    their spread, and the repeats were most of the scoring time."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(
            naturalness_module,
            "discriminate_methods",
            functools.partial(discriminate_methods, n_repeats=1),
        )
        yield


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    ds = toy_dataset(np.random.default_rng(2), n_participants=4, trials_per_participant=3)
    return save_dataset(tmp_path_factory.mktemp("cv") / "toy.npz", **ds.arrays())


RUN_ROOTS = []
JOBS: list[tuple[CrossvalJob, object]] = []
"""The module study's (split, seed) jobs and their results, as its worker processes returned
them."""


@pytest.fixture(scope="module")
def result(data, tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    RUN_ROOTS.append(out / "runs" / "m0")  # the default model's run directories

    def recorded(jobs, function, arguments):
        results = run_jobs(jobs, function, arguments)
        JOBS.extend((a[0], r) for a, r in zip(arguments, results))
        return results

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(crossval_module, "run_jobs", recorded)
        return crossval(data, out, folds=2, seeds=2, jobs=2, methods=METHODS), data


def test_crossval_json_and_table(result, tmp_path):
    res, data = result[0].to_json(), result[1]
    ds = load_dataset(data)
    assert res["protocol"]["folds"] == 2 and res["protocol"]["seeds"] == 2
    assert res["data"]["synthetic"] is True and res["data"]["n_trials"] == 12
    names = {
        "mean-template",
        "knn-template",
        "body-scaled-template",
        "nearest-neighbour",
        "promp",
        "dmp",
        "hold-last-pose",
        "ar-stsgcn (paper config)",
        "simlpe (peer)",
        ENSEMBLE,
    }
    assert set(res["baselines"]) == names
    per = res["per_trial_mm"]
    assert sorted(per["trial_ids"]) == sorted(ds.trial_ids.tolist())
    assert np.asarray(per[MODEL]).shape == (2, 12)
    # per-participant means and the paired test are recomputable from the per-trial errors
    parts = np.array([t.split("/")[0] for t in per["trial_ids"]])
    people = sorted(set(parts))
    model = np.array([np.asarray(per[MODEL])[:, parts == p].mean() for p in people])
    mean_t = np.array([np.asarray(per["mean-template"])[:, parts == p].mean() for p in people])
    entry = res["baselines"]["mean-template"]
    assert entry["per_participant_mm"] == pytest.approx(dict(zip(people, mean_t)))
    assert entry["wilcoxon_p"] == pytest.approx(stats.wilcoxon(mean_t, model).pvalue)
    assert entry["diff_to_model_mm"] == pytest.approx((mean_t - model).mean())
    lo, hi = entry["diff_ci95_mm"]
    assert lo <= entry["diff_to_model_mm"] <= hi
    assert res["ratio_to_best_non_learned"] == pytest.approx(
        res["model"]["mpjpe_mm"] / res["baselines"][res["best_non_learned"]]["mpjpe_mm"]
    )
    assert res["baselines"]["hold-last-pose"]["sparc_median"] is None  # does not move
    for e in [res["model"], *res["baselines"].values()]:
        if e["name"] == "hold-last-pose":
            continue
        assert 0.0 <= e["discriminator_balanced_accuracy"] <= 1.0
        lo, hi = e["discriminator_ci95"]
        assert 0.0 <= lo <= e["discriminator_balanced_accuracy"] <= hi <= 1.0
        assert e["n_speed_peaks_median"] >= 1
    lo, hi = res["human"]["sparc_iqr"]
    assert lo <= res["human"]["sparc_median"] <= hi
    md = (RUN_ROOTS[0].parents[1] / "crossval.md").read_text()
    assert md.startswith("SYNTHETIC data; 12 trials of 4 participants")
    assert "| human (median [IQR]) |" in md and "| model |" in md and "| mean-template |" in md
    on_disk = json.loads((RUN_ROOTS[0].parents[1] / "crossval.json").read_text())
    assert on_disk["model"] == json.loads(json.dumps(res["model"]))


def test_crossval_model_errors_are_those_of_its_runs(result):
    res, data = result[0].to_json(), result[1]
    ds = load_dataset(data)
    per = res["per_trial_mm"]
    for split in res["protocol"]["splits"]:
        held = split["holdout_participants"]
        test = np.flatnonzero(np.isin(ds.participant, held))
        for seed in (0, 1):
            run_dir = next(p for p in RUN_ROOTS if (p / f"{split['name']}_s{seed}").is_dir())
            run = load_run(run_dir / f"{split['name']}_s{seed}")
            assert set(run.record.train_config.holdout_participants) == set(held)
            assert not set(run.training_trials) & set(ds.trial_ids[test])
            gen = run.generate(ds.joints[test, :30])
            err = 1000 * np.linalg.norm(gen - ds.joints[test, 30:], axis=-1).mean(axis=(1, 2))
            where = [per["trial_ids"].index(t) for t in ds.trial_ids[test]]
            np.testing.assert_allclose(np.asarray(per[MODEL])[seed, where], err, rtol=1e-6)


def test_crossval_is_deterministic_and_independent_of_jobs(result, tmp_path):
    """Every (split, seed) job trained again from scratch, in this process (jobs=1), gives the
    bits the module study's worker processes (jobs=2) gave; the scores computed from them are
    the same too (the reuse test below: the whole JSON again)."""
    assert len(JOBS) == 4 and {(j.split.name, j.seed) for j, _ in JOBS} == {
        (s["name"], k) for s in result[0].to_json()["protocol"]["splits"] for k in (0, 1)
    }
    fresh = [
        CrossvalJob(j.data_path, tmp_path / "again", j.split, j.seed, j.methods) for j, _ in JOBS
    ]
    again = run_jobs(1, run_job, [(job,) for job in fresh])
    assert all(j.run_dir(MODEL).is_dir() for j in fresh)  # trained anew, not reused
    for (_, first), second in zip(JOBS, again):
        assert (second.split, second.seed) == (first.split, first.seed)
        np.testing.assert_array_equal(second.test, first.test)
        assert list(second.preds) == list(first.preds)
        for name in first.preds:
            np.testing.assert_array_equal(second.preds[name], first.preds[name], err_msg=name)
        for mine, theirs in (
            (second.texture, first.texture),
            (second.template_texture, first.template_texture),
        ):
            for a, b in zip(mine, theirs, strict=True):
                np.testing.assert_array_equal(a, b)


def test_crossval_reuses_its_finished_runs_and_refuses_another_config(result, tmp_path):
    res, data = result[0].to_json(), result[1]
    out = RUN_ROOTS[0].parents[1]
    logs = {p: p.stat().st_mtime_ns for p in (out / "runs").rglob("log.csv")}
    again = crossval(data, out, folds=2, seeds=2, jobs=1, methods=METHODS).to_json()
    assert {p: p.stat().st_mtime_ns for p in logs} == logs  # nothing was retrained
    assert again["per_trial_mm"] == res["per_trial_mm"]
    # in this process (jobs=1) the same scores as from the worker processes: the whole JSON
    assert json.loads(json.dumps(again)) == json.loads(json.dumps(res))
    other = METHODS | {
        MODEL: TrainConfig(
            model="stsgcn-oneshot", epochs=1, batch_size=4, model_config=BASE.model_config
        )
    }
    with pytest.raises(DataError, match="train config differs"):
        crossval(data, out, folds=2, seeds=2, jobs=1, methods=other)
    with pytest.raises(DataError, match="train config differs"):  # from a worker process
        crossval(data, out, folds=2, seeds=2, jobs=2, methods=other)


def test_crossval_with_a_missing_pretraining_file_is_one_line(data, tmp_path, capsys):
    code = main(
        [
            "crossval",
            "--data",
            str(data),
            "--out",
            str(tmp_path / "o"),
            "--folds",
            "2",
            "--seeds",
            "1",
            "--jobs",
            "2",
            "--pretrain-data",
            str(tmp_path / "none.npz"),
        ]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "none.npz: no such file" in err
    assert not (tmp_path / "o" / "runs").exists()  # stopped before any job


def test_cluster_bootstrap_ci():
    rng = np.random.default_rng(0)
    lo, hi = cluster_bootstrap_ci(np.full(6, 2.5), rng)
    assert lo == hi == 2.5
    lo, hi = cluster_bootstrap_ci(np.array([-1.0, 0.0, 1.0, 2.0, 3.0, 4.0]), rng)
    assert lo < 1.5 < hi and lo > -1.0 and hi < 4.0


def test_learned_methods_and_cli(data, tmp_path, capsys):
    methods = learned_methods(TrainConfig())
    assert list(methods) == [MODEL, "ar-stsgcn (paper config)", "simlpe (peer)"]
    paper = methods["ar-stsgcn (paper config)"]
    assert paper.model == "ar-stsgcn" and paper.velocity_weight() == 0.0
    assert paper.model_cfg().norm == "batch" and not paper.model_cfg().residual_output
    pretrained = learned_methods(TrainConfig(pretrain_data="comb.npz"))
    assert pretrained[MODEL].pretrain_data == "comb.npz"  # only the default model pretrains
    assert pretrained["ar-stsgcn (paper config)"].pretrain_data is None
    assert pretrained["simlpe (peer)"].pretrain_data is None
    assert (
        main(["crossval", "--data", str(tmp_path / "none.npz"), "--out", str(tmp_path / "o")]) == 2
    )
    assert "none.npz" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["crossval", "--data", str(data), "--out", str(tmp_path / "o"), "--folds", "1"])


def test_crossval_traces_the_texture_tradeoff_with_the_same_weights(result):
    res = result[0].to_json()
    trade = res["texture_tradeoff"]
    assert [r["texture"] for r in trade["rows"]] == list(TEXTURE_GRID)
    at_model = next(r for r in trade["rows"] if r["texture"] == res["model_texture"])
    # the grid row of the model's own weight is the model's row of the main table
    assert at_model["mpjpe_mm"] == pytest.approx(res["model"]["mpjpe_mm"])
    assert at_model["discriminator_balanced_accuracy"] == pytest.approx(
        res["model"]["discriminator_balanced_accuracy"]
    )
    # texture 1 adds the nearest demonstration's deviation from the k-NN mean: nothing when the
    # runs' template is a single neighbour, a change otherwise
    ks = {load_run(d).record.model_config.template_k for d in RUN_ROOTS[0].iterdir()}
    changed = trade["rows"][-1]["mpjpe_mm"] != pytest.approx(trade["rows"][0]["mpjpe_mm"])
    assert changed == (ks != {1})
    md = (RUN_ROOTS[0].parents[1] / "crossval.md").read_text()
    assert "Accuracy against naturalness" in md
    assert md.count("| 0.5 |") == 3  # the model's, the template's and the paired table


def test_template_tradeoff_starts_at_the_knn_baseline_and_uses_its_neighbours(result, data):
    res = result[0].to_json()
    rows = res["template_texture_tradeoff"]["rows"]
    assert [r["texture"] for r in rows] == list(TEXTURE_GRID)
    knn = res["baselines"]["knn-template"]
    assert rows[0]["mpjpe_mm"] == pytest.approx(knn["mpjpe_mm"])
    assert rows[0]["discriminator_balanced_accuracy"] == pytest.approx(
        knn["discriminator_balanced_accuracy"]
    )
    md = (RUN_ROOTS[0].parents[1] / "crossval.md").read_text()
    assert "The same texture on the knn-template" in md and "learned residual at equal" in md
    versus = res["template_texture_tradeoff"]["versus_model"]
    model_rows = res["texture_tradeoff"]["rows"]
    for v, m, t in zip(versus, model_rows, rows):
        assert v["texture"] == m["texture"] == t["texture"]
        assert v["model_mpjpe_mm"] == m["mpjpe_mm"] and v["other_mpjpe_mm"] == t["mpjpe_mm"]
        assert v["diff_to_model_mm"] == pytest.approx(t["mpjpe_mm"] - m["mpjpe_mm"])
        better = sum(
            t["per_participant_mm"][q] > m["per_participant_mm"][q] for q in m["per_participant_mm"]
        )
        assert v["participants_model_better"] == better


def test_paired_at_equal_texture_on_hand_made_rows():
    def trade(per):
        return {
            "rows": [
                {
                    "texture": 0.0,
                    "mpjpe_mm": float(np.mean(list(per.values()))),
                    "per_participant_mm": per,
                }
            ]
        }

    model = trade({"A": 40.0, "B": 50.0, "C": 45.0, "D": 41.0, "E": 52.0, "F": 47.0})
    worse = trade(
        {q: v + 3.0 + i for i, (q, v) in enumerate(model["rows"][0]["per_participant_mm"].items())}
    )
    (row,) = paired_at_equal_texture(model, worse, np.random.default_rng(0))
    assert row["participants_model_better"] == 6 and row["diff_to_model_mm"] == pytest.approx(5.5)
    assert row["wilcoxon_p"] == pytest.approx(0.03125) and row["diff_ci95_mm"][0] > 3.0
    (same,) = paired_at_equal_texture(model, model, np.random.default_rng(0))
    assert same["wilcoxon_p"] == 1.0 and same["participants_model_better"] == 0


def _row(t, mm, disc, peaks=2.0, sparc=-3.0):
    return {
        "texture": t,
        "mpjpe_mm": mm,
        "discriminator_balanced_accuracy": disc,
        "n_speed_peaks_median": peaks,
        "sparc_median": sparc,
    }


def test_choose_texture_rule():
    human = {"n_speed_peaks_iqr": [2.0, 3.0], "sparc_iqr": [-3.4, -2.7]}
    rows = [
        _row(0.0, 40.0, 0.95),
        _row(0.5, 43.0, 0.74),
        _row(0.8, 47.0, 0.60),
        _row(1.0, 52.0, 0.50),
    ]
    assert choose_texture({"rows": rows, "human": human}) == 0.5  # most accurate passing
    assert not human_like(_row(0.5, 43.0, 0.70, peaks=5.0), human)  # too many speed peaks
    assert not human_like(_row(0.5, 43.0, 0.70, sparc=-2.0), human)  # outside the SPARC IQR
    rows[1] = _row(0.5, 43.0, 0.76)  # just over the bar
    assert choose_texture({"rows": rows, "human": human}) == 0.8
    none_pass = [_row(0.0, 40.0, 0.95), _row(1.0, 52.0, 0.85)]
    assert choose_texture({"rows": none_pass, "human": human}) == 1.0  # least discriminable


@pytest.fixture(scope="module")
def selection(data, tmp_path_factory):
    """The nested texture selection of the module study's folds and default model: ``(result,
    its folder)``."""
    out = tmp_path_factory.mktemp("selection") / "sel"
    return nested_texture_selection(data, out, folds=2, jobs=2, config=BASE), out


def test_nested_texture_selection_never_generates_the_outer_test_participants(data, selection):
    ds = load_dataset(data)
    res, sel = selection
    assert len(res["folds"]) == 2 and len(res["chosen"]) == 2
    for fold in res["folds"]:
        held = set(fold["holdout_participants"])
        assert not held & set(fold["inner_participants"])
        assert set(fold["inner_participants"]) | held == set(ds.participant.tolist())
        assert fold["chosen"] in TEXTURE_GRID
        assert fold["chosen"] == choose_texture(fold)
    for run_dir in (sel / "runs").iterdir():
        run = load_run(run_dir)
        fold = next(f for f in res["folds"] if run_dir.name.startswith(f["name"] + "-"))
        assert set(fold["holdout_participants"]) <= set(
            run.record.train_config.holdout_participants
        )
    on_disk = json.loads((sel / "texture_selection.json").read_text())
    assert on_disk["chosen"] == res["chosen"]
    md = (sel / "texture_selection.md").read_text()
    assert md.startswith("SYNTHETIC data.") and "### fold" in md


@pytest.mark.slow
def test_crossval_with_selection_scores_each_split_at_its_own_weight(
    data, tmp_path, result, selection
):
    ds = load_dataset(data)
    out = tmp_path / "cv"
    # The runs it needs are the module's: the selection's inner runs and the study's seed-0 runs
    # (same data and configs), copied in and reused; what is checked here is the scoring.
    shutil.copytree(selection[1] / "runs", out / "runs")
    for run_dir in RUN_ROOTS[0].parent.glob("m*/*_s0"):
        shutil.copytree(run_dir, out / "runs" / run_dir.relative_to(RUN_ROOTS[0].parent))
    logs = {p: p.stat().st_mtime_ns for p in (out / "runs").rglob("log.csv")}
    res = crossval(data, out, folds=2, seeds=1, jobs=1, methods=METHODS, select=True).to_json()
    assert {p: p.stat().st_mtime_ns for p in logs} == logs and len(logs) == 4 + 3 * 2
    chosen = res["model_texture"]
    selection = json.loads((out / "texture_selection.json").read_text())
    assert chosen == {f["name"]: f["chosen"] for f in selection["folds"]}
    per = res["per_trial_mm"]
    for split in res["protocol"]["splits"]:
        test = np.flatnonzero(np.isin(ds.participant, split["holdout_participants"]))
        run = load_run(out / "runs" / "m0" / f"{split['name']}_s0")
        gen = run.generate(ds.joints[test, :30], texture=chosen[split["name"]])
        err = 1000 * np.linalg.norm(gen - ds.joints[test, 30:], axis=-1).mean(axis=(1, 2))
        where = [per["trial_ids"].index(t) for t in ds.trial_ids[test]]
        np.testing.assert_allclose(np.asarray(per[MODEL])[0, where], err, rtol=1e-6)
    assert "chosen on each fold's training participants" in (out / "crossval.md").read_text()


def test_tradeoff_figure_draws_the_curve_the_methods_and_the_model(result):
    res = result[0].to_json()
    fig = tradeoff_figure(res)
    curve, template, *others, model = fig.data
    assert list(curve.x) == [r["mpjpe_mm"] for r in res["texture_tradeoff"]["rows"]]
    assert list(template.x) == [r["mpjpe_mm"] for r in res["template_texture_tradeoff"]["rows"]]
    # coinciding weights share one label ("0, 0.2"): every weight is named once, in order
    assert ", ".join(t for t in curve.text if t).split(", ") == [f"{t:g}" for t in TEXTURE_GRID]
    names = [o.name for o in others]  # one legend entry per other method
    assert "hold-last-pose" not in names and "knn-template" in names
    assert model.x[0] == res["model"]["mpjpe_mm"]
    assert fig.layout.title.text.startswith("SYNTHETIC data")


def test_the_typed_result_is_the_json_on_disk_and_reads_back(result):
    typed, _ = result
    out = RUN_ROOTS[0].parents[1]
    assert typed.model.name == MODEL and typed.model.diff_to_model_mm is None
    knn = typed.baselines["knn-template"]
    assert (
        knn.wilcoxon_p is not None
        and knn.mpjpe_mm == typed.to_json()["baselines"]["knn-template"]["mpjpe_mm"]
    )
    again = read_crossval(out / "crossval.json")
    assert again.to_json() == json.loads(json.dumps(typed.to_json()))
    assert again.model == typed.model and again.best_non_learned == typed.best_non_learned


@pytest.mark.parametrize(
    "edit, key",
    [
        (lambda d: d.pop("human"), "human"),
        (lambda d: d["data"].pop("synthetic"), "synthetic"),
        (lambda d: d["model"].pop("mpjpe_mm"), "mpjpe_mm"),
        (lambda d: d["model"].update(mpjpe_mm="41"), "mpjpe_mm"),
        (lambda d: d["baselines"]["dmp"].pop("name"), "name"),
        (lambda d: d["texture_tradeoff"]["rows"][0].pop("texture"), "texture"),
        (
            lambda d: d["template_texture_tradeoff"].update(rows=[]),
            "template_texture_tradeoff.rows",
        ),
        (lambda d: d.update(ratio_to_best_non_learned=float("nan")), "ratio_to_best_non_learned"),
        (lambda d: d.update(extra=1), "extra"),
    ],
)
def test_an_edited_crossval_json_is_refused_naming_the_key(result, tmp_path, edit, key):
    d = json.loads(json.dumps(result[0].to_json()))
    edit(d)
    path = tmp_path / "crossval.json"
    path.write_text(json.dumps(d))
    with pytest.raises(DataError) as caught:
        read_crossval(path)
    message = str(caught.value)
    assert "crossval.json" in message and key in message and len(message.splitlines()) == 1
