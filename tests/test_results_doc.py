"""docs/results.md generator (drinklib.app.results_doc) on small constructed result JSONs, and the
README's numbers against the committed docs/results.md."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
from drinklib.app import results_doc
from drinklib.app.results_doc import MODEL_KEY, main, render
from drinklib.studies.results import LandmarkStudyResult, read_landmark_study
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]

PER_PARTICIPANT = {
    "data": "outputs/x.npz",
    "runs": ["runs/fold1_s0", "runs/fold2_s0"],
    "unit": "mm",
    "mpjpe_mm": {
        MODEL_KEY: {"P1": 10.0, "P2": 20.0, "P3": 30.0, "P4": 40.0},
        "mean training drink": {"P1": 12.0, "P2": 19.0, "P3": 35.0, "P4": 44.0},
    },
}

HUMAN = {
    "n_speed_peaks_median": 2.0,
    "n_speed_peaks_iqr": [2.0, 3.0],
    "sparc_median": -3.0,
    "sparc_iqr": [-3.4, -2.7],
    "ldlj_median": -10.6,
    "ldlj_iqr": [-10.9, -10.2],
    "hysteresis_closed_m2_median": 0.0085,
    "hysteresis_closed_m2_iqr": [0.006, 0.0137],
}


def _method(name, mm, **extra):
    return {
        "name": name,
        "mpjpe_mm": mm,
        "n_speed_peaks_median": 3.0,
        "sparc_median": -2.9,
        "ldlj_median": -10.3,
        "hysteresis_closed_m2_median": 0.0051,
        "discriminator_balanced_accuracy": 0.781,
        **extra,
    }


CROSSVAL = {
    "data": {"participants": ["P1", "P2", "P3"], "n_trials": 9, "synthetic": True},
    "human": HUMAN,
    "model": _method("model", 53.6),
    "baselines": {
        "knn-template": _method(
            "knn-template",
            54.9,
            diff_to_model_mm=1.3,
            diff_ci95_mm=[-1.7, 4.3],
            wilcoxon_p=0.519,
            participants_model_better=2,
        )
    },
    "protocol": {"folds": 3, "seeds": 2, "splits": []},
    "methods": {},
    "best_non_learned": "knn-template",
    "ratio_to_best_non_learned": 0.977,
    "model_texture": 0.45,
    "texture_tradeoff": None,
    "template_texture_tradeoff": None,
    "per_trial_mm": {},
}

HEADROOM = {
    "data": "x.npz",
    "oracles": {
        "drink_from_reach": {
            "mean template of other people": {"mpjpe_mm": 61.7},
            "own other trials' mean (oracle: knows the person)": {"mpjpe_mm": 23.5},
        },
        "motion_from_landmarks": {"warped mean of other people": {"mpjpe_mm": 37.6}},
        "durations": {
            "drink": {
                "between_share": 0.93,
                "own_median_rel_error": 0.054,
                "others_median_rel_error": 0.14,
            }
        },
    },
}


def _nat(med):
    return {"median": med, "human_iqr": [med - 1, med + 1], "inside": True}


STUDY = {
    "n_trials": 9,
    "splits": [{"name": "fold1"}, {"name": "fold2"}],
    "seeds": [0],
    "synthetic": False,
    "mpjpe": {
        "landmark generator (selected)": {
            "mpjpe_mm": 37.7,
            "mpjpe_sd_over_seeds_mm": 0.0,
            "reach_mm": 20.5,
            "drink_mm": 42.0,
        },
        "warped mean": {
            "mpjpe_mm": 37.5,
            "mpjpe_sd_over_seeds_mm": 0.0,
            "reach_mm": 16.8,
            "drink_mm": 42.7,
        },
    },
    "durations": {
        "training median": {"reach_median_rel_error": 0.117, "drink_median_rel_error": 0.146}
    },
    "naturalness": {
        m: {
            "n_speed_peaks": _nat(2.0),
            "sparc": _nat(-2.85),
            "hysteresis_closed_m2": _nat(0.0078),
            "discriminator_accuracy": 0.703,
        }
        for m in ("human", "landmark generator (selected)")
    },
    "selected": [{"split": "fold1", "seed": 0, "variant": "gcn-dct", "texture": 0.8}],
    "duration_ceiling": HEADROOM["oracles"]["durations"],
}


def _write(tmp_path, name, content):
    path = tmp_path / name
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    return path


def test_per_participant_section_computes_mean_ci_wins_and_wilcoxon():
    text = results_doc.per_participant_section(PER_PARTICIPANT)
    base = np.array([12.0, 19.0, 35.0, 44.0])
    half = stats.t.ppf(0.975, 3) * base.std(ddof=1) / 2
    row = next(line for line in text.splitlines() if line.startswith("| mean training drink"))
    assert f"| {base.mean():.1f} | {base.mean() - half:.1f}–{base.mean() + half:.1f} | 3/4 |" in row
    p = stats.wilcoxon(base, [10.0, 20.0, 30.0, 40.0]).pvalue
    assert f"| {p:.2g} | P4 |" in row
    # the model first (lowest mean), each participant a row
    assert text.index(f"| {MODEL_KEY} | 25.0") < text.index("| mean training drink")
    assert "| P3 | 30.0 | 35.0 |" in text


def test_page_has_every_source_table_and_names_its_command(tmp_path):
    paths = {
        "per-participant": _write(tmp_path, "pp.json", PER_PARTICIPANT),
        "crossval": _write(tmp_path, "crossval.json", CROSSVAL),
        "headroom": _write(tmp_path, "headroom.json", HEADROOM),
        "study": _write(tmp_path, "study.json", STUDY),
    }
    page = render(paths)
    # any further source (not constructed here) says it was not found
    assert page.count("Not generated here") == len(results_doc.SOURCES) - len(paths)
    for src in results_doc.SOURCES:
        if src.flag in paths:
            assert src.command in page and str(paths[src.flag]) in page
    assert "| knn-template | 54.9 | +1.3 [-1.7, +4.3] | 0.519 | 2/3 |" in page  # crossval
    assert "| own other trials' mean (oracle: knows the person) | 23.5 | 0.38 |" in page
    assert (
        "| landmark generator (selected) | 37.7 | 0.0 | 20.5 | 42.0 | 2.0 | -2.85 | 78.0 | "
        "0.703 |" in page
    )
    assert "| training median | 11.7 % | 14.6 % |" in page
    assert "fold1 seed 0: gcn-dct, texture 0.8" in page
    assert page.index("| warped mean | 37.5") < page.index("| landmark generator (selected) | 37.7")


def test_missing_source_says_which_command_writes_it(tmp_path):
    page = render(
        {
            "per-participant": _write(tmp_path, "pp.json", PER_PARTICIPANT),
            "crossval": tmp_path / "absent.json",
        }
    )
    crossval = next(s for s in results_doc.SOURCES if s.flag == "crossval")
    assert f"`{tmp_path / 'absent.json'}` was not found" in page
    assert crossval.command in page
    assert page.count("Not generated here") == len(results_doc.SOURCES) - 1


@pytest.mark.parametrize(
    "content, expected",
    [
        ("{not json", "not JSON"),
        ("[1, 2]", "is not a JSON object"),
        ("", "not JSON"),
        (json.dumps({"mpjpe_mm": {"k-NN template": {"P1": 1.0}}}), "lacks the field"),
    ],
)
def test_bad_source_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, content, expected):
    bad = _write(tmp_path, "pp.json", content)
    out = tmp_path / "results.md"
    assert (
        main(
            [
                "--out",
                str(out),
                "--per-participant",
                str(bad),
                "--crossval",
                str(tmp_path / "none.json"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(bad) in err and expected in err
    assert not out.exists()


FULL_STUDY = {
    "mpjpe": {m: r | {"per_seed_mm": [r["mpjpe_mm"]]} for m, r in STUDY["mpjpe"].items()},
    "durations": STUDY["durations"],
    "naturalness": STUDY["naturalness"],
    "selected": [s | {"val_mm": 30.1, "duration_alpha": None} for s in STUDY["selected"]],
    "texture_selection": {},
    "validation_mm_mean": {"gcn-dct": 30.1},
    "extrapolation": {"bin_edges_m": [0.0, 0.1], "n": [9], "warped mean": [37.5]},
    "duration_ceiling": STUDY["duration_ceiling"],
    "splits": STUDY["splits"],
    "seeds": [0],
    "n_trials": 9,
    "synthetic": False,
}


def test_study_json_is_read_and_written_through_its_record(tmp_path):
    record = read_landmark_study(_write(tmp_path, "study.json", FULL_STUDY))
    assert isinstance(record, LandmarkStudyResult)
    assert list(record.to_json()) == list(FULL_STUDY)  # the file's keys, in the file's order
    assert record.to_json() == FULL_STUDY
    # an older file without the optional keys still reads, with empty defaults
    short = read_landmark_study(_write(tmp_path, "short.json", STUDY))
    assert short.extrapolation == {} and short.texture_selection == {}


@pytest.mark.parametrize(
    "change, expected",
    [
        ({"n_trials": None}, "n_trials"),
        ({"extra": 1}, "unknown key(s) ['extra']"),
        ({"seeds": 0}, "seeds"),
        ({"synthetic": "no"}, "synthetic"),
        (
            {"mpjpe": {"warped mean": STUDY["mpjpe"]["warped mean"] | {"reach_mm": "x"}}},
            "mpjpe.warped mean.reach_mm",
        ),
    ],
)
def test_bad_study_json_is_refused_naming_the_key(tmp_path, capsys, change, expected):
    content = {k: v for k, v in (FULL_STUDY | change).items() if v is not None}
    bad = _write(tmp_path, "study.json", content)
    out = tmp_path / "results.md"
    assert main(["--out", str(out), "--study", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(bad) in err and expected in err, err
    assert not out.exists()


def test_command_writes_the_page(tmp_path, capsys):
    out = tmp_path / "results.md"
    assert (
        main(
            [
                "--out",
                str(out),
                "--per-participant",
                str(_write(tmp_path, "pp.json", PER_PARTICIPANT)),
            ]
        )
        == 0
    )
    assert out.read_text().startswith("# Results (generated)")
    assert "per-participant" in capsys.readouterr().out


def _numbers(text: str) -> set[str]:
    """Decimal numbers (e.g. 53.7, 0.034) outside code blocks and links."""
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    text = re.sub(r"\]\([^)]*\)|`[^`]*`", "", text)
    text = re.sub(r"Python \d+\.\d+", "", text)
    return set(re.findall(r"(?<![\w.])\d+\.\d+(?![\w.])", text))


def test_every_readme_number_is_in_docs_results():
    readme = (ROOT / "README.md").read_text()
    results = (ROOT / "docs" / "results.md").read_text()
    missing = sorted(n for n in _numbers(readme) if n not in _numbers(results))
    assert not missing, f"README numbers not in docs/results.md: {missing}"


def test_readme_is_short_and_links_every_page_of_docs():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 200
    unlinked = [p.name for p in (ROOT / "docs").glob("*.md") if f"(docs/{p.name})" not in readme]
    assert not unlinked, f"docs pages the README does not link: {unlinked}"
