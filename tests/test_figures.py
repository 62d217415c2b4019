"""``drinklib figures`` in its smoke setting: every PNG (2x) and SVG exists, decodes, and is
indexed."""

from __future__ import annotations

import json

import numpy as np
import pytest
from drinklib.app.figures import held_out_mpjpe, png_size
from drinklib.app.workflows import tiny_train_config
from drinklib.cli import main
from drinklib.errors import DataError
from drinklib.learn.train import train
from drinklib.prep.dataset import save_dataset, toy_dataset

EXPECTED = (
    "fig1_human_space",
    "fig1_robot_space",
    "fig1_speed",
    "fig2_architecture",
    "fig3_gnn_vs_joint_space",
    "results_table",
    "accuracy_vs_naturalness",
)


def _row(texture, mm, disc):
    return {"texture": texture, "mpjpe_mm": mm, "discriminator_balanced_accuracy": disc}


def _method(name, mm, disc):
    return {
        "name": name,
        "mpjpe_mm": mm,
        "mpjpe_mm_per_seed": [mm],
        "per_participant_mm": {"TOY001": mm, "TOY002": mm},
        "discriminator_balanced_accuracy": disc,
    }


def toy_crossval(path=None):
    """A hand-made SYNTHETIC crossval.json with every key of the result record (written to
    ``path`` when given; the JSON object returned)."""
    result = {
        "data": {
            "synthetic": True,
            "participants": ["TOY001", "TOY002"],
            "n_trials": 4,
            "path": "toy.npz",
            "hash": "0" * 64,
        },
        "protocol": {"folds": "loo", "seeds": 1, "splits": []},
        "methods": {},
        "model": _method("model", 40.0, 0.8),
        "baselines": {"knn-template": _method("knn-template", 42.0, 0.95)},
        "human": {},
        "best_non_learned": "knn-template",
        "ratio_to_best_non_learned": 40.0 / 42.0,
        "model_texture": 0.5,
        "texture_tradeoff": {"rows": [_row(0.0, 38.0, 0.9), _row(1.0, 45.0, 0.6)]},
        "template_texture_tradeoff": {"rows": [_row(0.0, 42.0, 0.95), _row(1.0, 50.0, 0.55)]},
        "per_trial_mm": {"trial_ids": []},
    }
    if path is not None:
        path.write_text(json.dumps(result))
    return result


def toy_crossval_json(path):
    toy_crossval(path)
    return path


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_figures_command_smoke(tmp_path, capsys, chromium_path):
    out = tmp_path / "figures"
    assert (
        main(
            [
                "figures",
                "--out",
                str(out),
                "--smoke",
                "--work",
                str(tmp_path / "work"),
                "--crossval",
                str(toy_crossval_json(tmp_path / "crossval.json")),
            ]
        )
        == 0
    )
    index = (out / "README.md").read_text()
    for stem in EXPECTED:
        png, html = out / f"{stem}.png", out / f"{stem}.html"
        width, height = png_size(png)
        assert width >= 1600 and height >= 800, (stem, width, height)  # 2x scale
        assert png.stat().st_size > 5_000
        svg = (out / f"{stem}.svg").read_text()
        assert svg.lstrip().startswith("<svg") and len(svg) > 2_000, stem
        assert 'src="plotly.min.js"' in html.read_text()  # the shared offline bundle
        row = next(line for line in index.splitlines() if f"`{stem}.png`" in line)
        assert "SYNTHETIC" in row and "drinklib figures" in row
    assert sorted(p.stem for p in out.glob("*.png")) == sorted(EXPECTED)
    assert (out / "plotly.min.js").stat().st_size > 1_000_000
    meshcat_page = (out / "ur5e_drinking_meshcat.html").read_text()
    assert "<html" in meshcat_page.lower() and len(meshcat_page) > 100_000
    assert "<title>UR5e drinking motion" in meshcat_page and "SYNTHETIC data" in meshcat_page
    assert "`ur5e_drinking_meshcat.html`" in index
    assert "smoke setting" in index
    printed = capsys.readouterr().out
    assert "7 figures" in printed


def _toy_data(tmp_path):
    return save_dataset(
        tmp_path / "toy.npz", **toy_dataset(np.random.default_rng(0), 4, 3).arrays()
    )


def _bad_crossval(tmp_path, edit):
    path = tmp_path / "crossval.json"
    result = toy_crossval()
    edit(result)
    path.write_text(json.dumps(result))
    return ["--smoke", "--crossval", str(path)]


def _run_without_test_set(tmp_path):
    data = _toy_data(tmp_path)
    run = train(tiny_train_config(), data, tmp_path / "run", progress=False)
    return ["--smoke", "--run", str(run), "--data", str(data)]


@pytest.mark.parametrize(
    "make_args, words",
    [
        (
            lambda t: _bad_crossval(t, lambda r: [r.pop(k) for k in list(r) if k != "model"]),
            "lacks",
        ),
        (
            lambda t: _bad_crossval(t, lambda r: r["texture_tradeoff"]["rows"][1].pop("mpjpe_mm")),
            "texture_tradeoff",
        ),
        (lambda t: _bad_crossval(t, lambda r: r["baselines"]["knn-template"].pop("name")), "name"),
        (lambda t: _bad_crossval(t, lambda r: r["data"].update(synthetic="yes")), "synthetic"),
        (_run_without_test_set, "held out no trials"),
    ],
    ids=[
        "crossval-lacks-keys",
        "crossval-row-lacks-mpjpe",
        "crossval-method-lacks-name",
        "crossval-synthetic-not-bool",
        "run-without-test-set",
    ],
)
@pytest.mark.timeout(300)
def test_a_bad_input_stops_the_figures_before_any_file_is_written(
    tmp_path, capsys, make_args, words
):
    args = make_args(tmp_path)
    out = tmp_path / "figures"
    capsys.readouterr()
    assert main(["figures", "--out", str(out), "--work", str(tmp_path / "w"), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    assert not out.exists()


def test_figures_command_needs_run_and_data_together(tmp_path, capsys):
    assert main(["figures", "--out", str(tmp_path), "--run", str(tmp_path)]) == 2
    assert "--run and --data together" in capsys.readouterr().out


def test_png_size_rejects_a_non_png(tmp_path):
    bad = tmp_path / "x.png"
    bad.write_bytes(b"GIF89a" + bytes(30))
    with pytest.raises(DataError, match=r"x\.png: not a PNG"):
        png_size(bad)


def test_results_come_from_every_given_run_per_participant(tmp_path):
    """The results figure's numbers: one value per held-out participant of each run."""
    data = save_dataset(
        tmp_path / "toy.npz", **toy_dataset(np.random.default_rng(0), 4, 4).arrays()
    )
    runs = [
        train(
            tiny_train_config(holdout_participants=held), data, tmp_path / held[0], progress=False
        )
        for held in (("TOY001",), ("TOY002", "TOY003"))
    ]
    result = held_out_mpjpe(runs, data)
    model = [m for m in result if m.endswith("(model)")]
    assert len(model) == 1 and list(result)[0] == model[0]  # the run's model comes first
    assert {"mean training drink", "nearest demonstration"} <= set(result)
    for method, by_participant in result.items():
        assert set(by_participant) == {"TOY001", "TOY002", "TOY003"}, method
        assert all(np.isfinite(v) and v > 0 for v in by_participant.values()), method
