"""Settings, run directories and generation (issue 24, items 2-4): every bad training setting
(CLI option or ``--config`` JSON), every hand-edited run directory and every non-finite model
output ends in one line naming the file or option and the key, exit code 2, nothing written.

Data are SYNTHETIC (toy datasets).
"""

from __future__ import annotations

import json
import math
import os
import shutil

import numpy as np
import pytest
import torch
from drinklib.cli import main
from drinklib.errors import DataError
from drinklib.fileio import read_json
from drinklib.learn.landmark_train import LandmarkConfig
from drinklib.learn.run import TrainConfig
from drinklib.learn.settings import ModelOverride, SettingError
from drinklib.prep.dataset import load_dataset, save_dataset, toy_dataset

# --- JSON files: size and depth limits (every JSON drinklib reads goes through read_json) -----

JSON_CASES = [  # (name, content or None for a symlink to /dev/zero, words the message must hold)
    ("deep", "[" * 100_000 + "]" * 100_000, "nested 100000 levels deep"),
    ("deep-object", '{"a":' * 40 + "1" + "}" * 40, "nested 40 levels"),
    ("endless", None, "larger than 1000 bytes"),
    ("large", "[" + "1," * 600 + "1]", "larger than 1000 bytes"),
    ("not-json", '{"lr": 0.1,}', "row 1"),
    ("unclosed", '"' + '\\"' * 200, "not JSON"),
    ("latin1", b'{"a": "\xe9"}', "not UTF-8"),
]


@pytest.mark.parametrize("name,content,words", JSON_CASES, ids=[c[0] for c in JSON_CASES])
def test_read_json_refuses(tmp_path, name, content, words):
    path = tmp_path / f"{name}.json"
    if content is None:
        os.symlink("/dev/zero", path)
    else:
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(DataError) as err:
        read_json(
            path,
            what="a test object",
            max_bytes=1000 if name in ("endless", "large") else 1_000_000,
        )
    assert str(err.value).startswith(str(path)) and words in str(err.value)
    assert "expected a test object" in str(err.value)


def test_read_json_reads_brackets_in_strings(tmp_path):
    path = tmp_path / "ok.json"
    path.write_text('{"a": [1, {"b": "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[["}]}')
    assert read_json(path, what="x", max_depth=3) == {"a": [1, {"b": "[" * 38}]}
    with pytest.raises(DataError, match="nested 3 levels deep"):
        read_json(path, what="x", max_depth=2)


# --- training settings: TrainConfig, LandmarkConfig, the model override ---------------------------

NAN, INF = math.nan, math.inf
TINY = {"channels": [3, 8, 4, 8, 3], "decoder_layers": 2}

TRAIN_CASES = [  # (id, TrainConfig keys, the key the message names, words of what is expected)
    ("lr-nan", {"lr": NAN}, "lr", "finite number > 0"),
    ("lr-negative", {"lr": -0.1}, "lr", "> 0"),
    ("lr-inf", {"lr": INF}, "lr", "finite"),
    ("lr-string", {"lr": "0.1"}, "lr", "a finite number"),
    ("weight-decay-nan", {"weight_decay": NAN}, "weight_decay", "finite"),
    ("weight-decay-negative", {"weight_decay": -1e-5}, "weight_decay", ">= 0"),
    ("batch-size-0", {"batch_size": 0}, "batch_size", ">= 1"),
    ("batch-size-negative", {"batch_size": -4}, "batch_size", ">= 1"),
    ("batch-size-float", {"batch_size": 8.5}, "batch_size", "an integer"),
    ("threads-0", {"threads": 0}, "threads", ">= 1"),
    ("epochs-0", {"epochs": 0}, "epochs", ">= 1"),
    ("epochs-negative", {"epochs": -3}, "epochs", ">= 1"),
    ("epochs-1e12", {"epochs": 10**12}, "epochs", "<= 100000"),
    ("epochs-bool", {"epochs": True}, "epochs", "an integer"),
    ("patience-negative", {"patience": -1}, "patience", ">= 0"),
    ("val-fraction-nan", {"val_fraction": NAN}, "val_fraction", "> 0 and < 1"),
    ("val-fraction-negative", {"val_fraction": -0.2}, "val_fraction", "> 0 and < 1"),
    ("val-fraction-1", {"val_fraction": 1.0}, "val_fraction", "< 1"),
    ("milestones-nan", {"milestones": [0.5, NAN]}, "milestones", "finite number"),
    ("milestones-not-list", {"milestones": 0.5}, "milestones", "a list"),
    ("gamma-nan", {"gamma": NAN}, "gamma", "> 0 and <= 1"),
    ("gamma-0", {"gamma": 0.0}, "gamma", "> 0"),
    ("gamma-2", {"gamma": 2.0}, "gamma", "<= 1"),
    ("smooth-velocity-nan", {"smooth_velocity": NAN}, "smooth_velocity", "finite"),
    ("smooth-acceleration-inf", {"smooth_acceleration": INF}, "smooth_acceleration", "finite"),
    ("smooth-acceleration-negative", {"smooth_acceleration": -1}, "smooth_acceleration", ">= 0"),
    ("augment-scale-5", {"augment_scale": 5}, "augment_scale", "<= 0.5"),
    ("augment-yaw-nan", {"augment_yaw_deg": NAN}, "augment_yaw_deg", "finite"),
    ("teacher-forcing-2", {"teacher_forcing": 2}, "teacher_forcing", "<= 1"),
    ("device-unknown", {"device": "gpu0"}, "device", "a torch device"),
    ("model-unknown", {"model": "gpt"}, "model", "one of ar-stsgcn"),
    ("holdout-not-strings", {"holdout_participants": [1, 2]}, "holdout_participants", "a string"),
    (
        "model-config-unknown-key",
        {"model_config": {"chanels": [3, 3]}},
        "model_config.chanels",
        "model_config keys",
    ),
    (
        "model-config-zero-channels",
        {"model_config": {"channels": [3, 0, 3]}},
        "model_config.channels",
        ">= 1",
    ),
    (
        "model-config-channels-not-3",
        {"model_config": {"channels": [4, 8, 3]}},
        "model_config.channels",
        "first and last 3",
    ),
    (
        "model-config-dropout-2",
        {"model_config": {"encoder_dropout": 2}},
        "model_config.encoder_dropout",
        "< 1",
    ),
    (
        "model-config-dropout-nan",
        {"model_config": {"decoder_dropout": NAN}},
        "model_config.decoder_dropout",
        "finite",
    ),
    (
        "model-config-output-frames-10",
        {"model_config": {"output_frames": 10}},
        "model_config.output_frames",
        "= 120",
    ),
    (
        "model-config-input-frames",
        {"model_config": {"input_frames": 20}},
        "model_config.input_frames",
        "30 (the data contract)",
    ),
    (
        "model-config-texture-2",
        {"model_config": {"texture": 2.0}},
        "model_config.texture",
        ">= 0 and <= 1",
    ),
    ("model-config-not-object", {"model_config": [1]}, "model_config", "JSON object"),
    (
        "model-config-even-kernel",
        {"model_config": {"decoder_kernel": 4}},
        "model_config.decoder_kernel",
        "odd",
    ),
]


@pytest.mark.parametrize(
    "values,key,expected", [c[1:] for c in TRAIN_CASES], ids=[c[0] for c in TRAIN_CASES]
)
def test_train_config_refuses(values, key, expected):
    with pytest.raises(SettingError) as err:
        TrainConfig.from_dict(values)
    assert err.value.key == key and f"'{key}'" in str(err.value)
    assert expected in err.value.expected, err.value


LANDMARK_CASES = [
    ("variant", {"variant": "mlp"}, "variant", "one of"),
    ("epochs-0", {"epochs": 0}, "epochs", ">= 1"),
    ("lr-nan", {"lr": NAN}, "lr", "finite"),
    ("dct-k-0", {"dct_k": 0}, "dct_k", ">= 1"),
    ("embed-0", {"embed": 0}, "embed", ">= 1"),
    ("texture-nan", {"texture": NAN}, "texture", "finite"),
    ("duration-alpha-negative", {"duration_alpha": -1}, "duration_alpha", ">= 0"),
    ("ridge-alpha-inf", {"ridge_alpha": INF}, "ridge_alpha", "finite"),
    ("val-fraction-0", {"val_fraction": 0}, "val_fraction", "> 0"),
    ("unknown-key", {"epoch": 3}, "epoch", "LandmarkConfig keys"),
]


@pytest.mark.parametrize(
    "values,key,expected", [c[1:] for c in LANDMARK_CASES], ids=[c[0] for c in LANDMARK_CASES]
)
def test_landmark_config_refuses(values, key, expected):
    with pytest.raises(SettingError) as err:
        LandmarkConfig.from_dict(values)
    assert err.value.key == key and expected in str(err.value)


def test_model_override_is_typed_and_reads_old_dicts():
    cfg = TrainConfig.from_dict({"model_config": {"channels": [3, 8, 3], "norm": "batch"}})
    assert isinstance(cfg.model_config, ModelOverride)
    assert dict(cfg.model_config) == {"channels": (3, 8, 3), "norm": "batch"}
    assert cfg.to_dict()["model_config"] == {"channels": [3, 8, 3], "norm": "batch"}
    assert (cfg.model_config | {"decoder_layers": 2})["decoder_layers"] == 2
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg  # round trip
    from dataclasses import fields

    from drinklib.learn.model import ModelConfig
    from drinklib.learn.settings import OVERRIDE_EXCLUDED

    assert [f.name for f in fields(ModelOverride)] == [
        f.name for f in fields(ModelConfig) if f.name not in OVERRIDE_EXCLUDED
    ]


def test_device_not_available_is_refused_naming_what_is():
    from drinklib.learn.settings import check_device

    with pytest.raises(SettingError) as err:
        check_device("cuda:99")
    assert "cuda:99 requested" in str(err.value) and "cpu" in err.value.expected
    if not torch.cuda.is_available():
        with pytest.raises(SettingError, match=r"torch\.cuda\.is_available\(\) is False"):
            check_device("cuda")


# --- the same through the CLI: --config JSON and options; exit 2, one line, nothing written -----


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    """SYNTHETIC toy datasets: 4 participants x 3 trials, and its first 1 and 2 trials."""
    tmp = tmp_path_factory.mktemp("toy")
    ds = toy_dataset(np.random.default_rng(3), 4, 3)
    paths = {"toy": save_dataset(tmp / "toy.npz", **ds.arrays())}
    for n, name in ((1, "one"), (2, "two")):
        paths[name] = save_dataset(tmp / f"{name}.npz", **ds.subset(np.arange(n)).arrays())
    mm = ds.arrays() | {"joints": ds.joints * 1000.0}  # millimetres stored as metres
    paths["mm"] = save_dataset(tmp / "mm.npz", **mm)
    return paths


def _cli(args, capsys):
    code = main([str(a) for a in args])
    err = capsys.readouterr().err.strip()
    return code, err


CONFIG_FILE_CASES = [  # (id, --config text, words the one line must hold)
    ("lr-nan", '{"lr": NaN}', "key 'lr' is NaN; expected a finite number > 0"),
    ("lr-negative-infinity", '{"lr": -Infinity}', "key 'lr' is -Infinity"),
    ("weight-decay-nan", '{"weight_decay": NaN}', "key 'weight_decay' is NaN"),
    ("batch-size-0", '{"batch_size": 0}', "key 'batch_size' is 0; expected an integer >= 1"),
    ("threads-0", '{"threads": 0}', "key 'threads' is 0"),
    ("epochs-1e12", '{"epochs": 1e12}', "key 'epochs' is 1000000000000.0"),
    ("epochs-0", '{"epochs": 0}', "key 'epochs' is 0"),
    ("gamma-nan", '{"gamma": NaN}', "key 'gamma' is NaN"),
    ("patience-negative", '{"patience": -1}', "key 'patience' is -1"),
    ("val-fraction-nan", '{"val_fraction": NaN}', "key 'val_fraction' is NaN"),
    ("milestones-nan", '{"milestones": [NaN]}', "key 'milestones' is [NaN]"),
    ("smooth-nan", '{"smooth_velocity": NaN}', "key 'smooth_velocity' is NaN"),
    ("augment-scale-5", '{"augment_scale": 5}', "key 'augment_scale' is 5"),
    ("device-unknown", '{"device": "tpu"}', "key 'device' is \"tpu\""),
    ("device-unavailable", '{"device": "cuda:99"}', "cuda:99 requested but"),
    ("unknown-key", '{"learning_rate": 0.1}', "unknown key 'learning_rate'"),
    (
        "model-config-unknown",
        '{"model_config": {"layers": 2}}',
        "unknown key 'model_config.layers'",
    ),
    (
        "model-config-channels-0",
        '{"model_config": {"channels": [3, 0, 3]}}',
        "key 'model_config.channels' is [3, 0, 3]",
    ),
    (
        "model-config-dropout-2",
        '{"model_config": {"encoder_dropout": 2}}',
        "key 'model_config.encoder_dropout' is 2",
    ),
    (
        "model-config-output-frames-10",
        '{"model_config": {"output_frames": 10}}',
        "key 'model_config.output_frames' is 10",
    ),
    ("deep", '{"a":' * 50 + "1" + "}" * 50, "nested 50 levels deep"),
    ("not-object", "[1, 2]", "holds [1, 2] (list)"),
]


@pytest.mark.parametrize(
    "text,words", [c[1:] for c in CONFIG_FILE_CASES], ids=[c[0] for c in CONFIG_FILE_CASES]
)
def test_train_config_file_refused(toy, tmp_path, capsys, text, words):
    (tmp_path / "c.json").write_text(text)
    out = tmp_path / "run"
    code, err = _cli(
        ["train", "--data", toy["toy"], "--out", out, "--config", tmp_path / "c.json", "--quiet"],
        capsys,
    )
    assert code == 2 and len(err.splitlines()) == 1, err
    assert f"{tmp_path / 'c.json'}: " in err and words in err, err
    assert not out.exists()


OPTION_CASES = [  # (id, options, words)
    (
        "epochs-1e12",
        ["--epochs", "1000000000000"],
        "option --epochs 1000000000000; expected an integer >= 1 and <= 100000",
    ),
    ("device-unavailable", ["--device", "cuda:99"], "command line: cuda:99 requested but"),
    ("one-trial", ["--data-name", "one"], "1 trial(s) outside the held-out ones: too few"),
    ("two-trials", ["--data-name", "two"], "2 trial(s) outside the held-out ones: too few"),
    (
        "two-trials-landmarks",
        ["--data-name", "two", "--condition", "landmarks"],
        "2 trial(s) outside the held-out ones",
    ),
    (
        "landmarks-epochs-1e12",
        ["--condition", "landmarks", "--epochs", "1000000000000"],
        "command line: key 'epochs' is 1000000000000",
    ),
]


@pytest.mark.parametrize(
    "options,words", [c[1:] for c in OPTION_CASES], ids=[c[0] for c in OPTION_CASES]
)
def test_train_options_refused(toy, tmp_path, capsys, options, words):
    data = toy["toy"]
    if options[0] == "--data-name":
        data, options = toy[options[1]], options[2:]
    out = tmp_path / "run"
    code, err = _cli(["train", "--data", data, "--out", out, "--quiet", *options], capsys)
    assert code == 2 and len(err.splitlines()) == 1, err
    assert words in err, err
    assert not out.exists()


def test_diverging_training_exits_2_and_writes_no_run(toy, tmp_path, capsys):
    (tmp_path / "c.json").write_text(
        json.dumps({"model_config": TINY, "epochs": 3, "lr": 10, "batch_size": 4})
    )
    out = tmp_path / "run"
    code, err = _cli(
        ["train", "--data", toy["toy"], "--out", out, "--config", tmp_path / "c.json", "--quiet"],
        capsys,
    )
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "training diverged at epoch" in err and "no run written" in err, err
    assert not out.exists()


# --- run directories edited by hand, and generation -----------------------------------------


@pytest.fixture(scope="module")
def runs(toy, tmp_path_factory):
    """One tiny reach run (one-shot STS-GCN with the k-NN template) and one landmarks run, on the
    SYNTHETIC toy data."""
    from drinklib.learn.landmark_train import train_landmarks
    from drinklib.learn.train import train

    tmp = tmp_path_factory.mktemp("runs")
    from drinklib.learn.run import DEFAULT_MODEL_CONFIG

    reach = train(
        TrainConfig(
            epochs=1, batch_size=8, model_config=TINY | DEFAULT_MODEL_CONFIG["stsgcn-oneshot"]
        ),
        toy["toy"],
        tmp / "reach",
        progress=False,
    )
    landmarks = train_landmarks(LandmarkConfig(epochs=3, patience=3), toy["toy"], tmp / "landmarks")
    return {"reach": reach, "landmarks": landmarks}


def _edit_config(run_dir, edit):
    meta = json.loads((run_dir / "config.json").read_text())
    edit(meta)
    (run_dir / "config.json").write_text(json.dumps(meta))


def _edit_weights(run_dir, key, value):
    state = torch.load(run_dir / "model.pt", weights_only=True)
    state[key] = value(state[key]) if callable(value) else value
    torch.save(state, run_dir / "model.pt")


def _set(path, value):
    """An edit setting config.json's ``path`` (keys separated by '/') to ``value``."""
    *parents, last = path.split("/")

    def edit(meta):
        obj = meta
        for k in parents:
            obj = obj[k]
        obj[last] = value

    return edit


RUN_CASES = [  # (id, run, edit of config.json / model.pt, words the one line holds)
    (
        "template-k-0",
        "reach",
        _set("model_config/template_k", 0),
        "key 'model_config.template_k' is 0",
    ),
    (
        "channels-string",
        "reach",
        _set("model_config/channels", "3,8,3"),
        "key 'model_config.channels'",
    ),
    (
        "channels-0",
        "reach",
        _set("model_config/channels", [3, 0, 4, 8, 3]),
        "model_config.channels",
    ),
    ("lr-string", "reach", _set("train_config/lr", "fast"), "key 'train_config.lr' is \"fast\""),
    ("epochs-0", "reach", _set("train_config/epochs", 0), "key 'train_config.epochs' is 0"),
    (
        "unknown-train-key",
        "reach",
        _set("train_config/learning_rate", 1),
        "unknown key 'train_config.learning_rate'",
    ),
    ("unknown-top-key", "reach", _set("extra", 1), "unknown key 'extra'"),
    ("scale-0", "reach", _set("normalisation/scale_m", 0), "key 'normalisation.scale_m' is 0"),
    ("scale-negative", "reach", _set("normalisation/scale_m", -0.3), "normalisation.scale_m"),
    (
        "scale-nan",
        "reach",
        _set("normalisation/scale_m", NAN),
        "key 'normalisation.scale_m' is NaN",
    ),
    ("scale-1e300", "reach", _set("normalisation/scale_m", 1e300), "normalisation.scale_m"),
    ("scale-string", "reach", _set("normalisation/scale_m", "0.3"), "normalisation.scale_m"),
    ("velocity-nan", "reach", _set("objective/velocity", NAN), "key 'objective.velocity' is NaN"),
    ("n-trials-string", "reach", _set("data/n_trials", "12"), "key 'data.n_trials'"),
    (
        "index-out-of-range",
        "reach",
        _set("training_trials/index", [0, 99]),
        "training_trials.index",
    ),
    ("best-val-nan", "reach", _set("best_val_mm", NAN), "key 'best_val_mm' is NaN"),
    ("finished-string", "reach", _set("finished", "yes"), "key 'finished'"),
    (
        "output-frames-10",
        "reach",
        _set("model_config/output_frames", 10),
        "model_config.output_frames",
    ),
    ("model-name-mismatch", "reach", _set("model_config/name", "simlpe"), "model_config.name"),
    (
        "duration-intercept-nan",
        "landmarks",
        _set("durations/intercept", [NAN, 0.5]),
        "key 'durations.intercept' is [NaN, 0.5]",
    ),
    (
        "duration-intercept-zero-time",
        "landmarks",
        _set("durations/intercept", [-1e300, 0.5]),
        "durations.intercept",
    ),
    ("duration-sd-0", "landmarks", _set("durations/sd", [0.0] * 12), "durations.sd"),
    (
        "landmark-epochs-string",
        "landmarks",
        _set("landmark_config/epochs", "400"),
        "key 'landmark_config.epochs'",
    ),
    (
        "landmark-texture-nan",
        "landmarks",
        _set("landmark_config/texture", NAN),
        "key 'landmark_config.texture' is NaN",
    ),
    (
        "profile-nan",
        "landmarks",
        _set("profiles/population/mouth", [NAN, 0, 0]),
        "key 'profiles.population.mouth'",
    ),
    ("weights-nan", "reach", ("model.pt", "scale", lambda t: t * NAN), "model.pt: key 'scale'"),
    (
        "weights-inf",
        "reach",
        ("model.pt", "bank_drink", lambda t: t + INF),
        "key 'bank_drink' holds non-finite",
    ),
    ("scale-buffer-0", "reach", ("model.pt", "scale", lambda t: t * 0), "key 'scale' is 0"),
    (
        "scale-buffer-1e300",
        "reach",
        ("model.pt", "scale", lambda t: t * 0 + 3e38),
        "key 'scale' is 3e+38",
    ),
    (
        "landmark-mean-nan",
        "landmarks",
        ("model.pt", "mean", lambda t: t * NAN),
        "key 'mean' holds non-finite",
    ),
    (
        "landmark-weights-wrong-shape",
        "landmarks",
        ("model.pt", "feat_mu", lambda t: t[:3]),
        "weights do not fit",
    ),
]


@pytest.mark.parametrize(
    "which,edit,words", [c[1:] for c in RUN_CASES], ids=[c[0] for c in RUN_CASES]
)
def test_edited_run_directory_refused(toy, runs, tmp_path, capsys, which, edit, words):
    run_dir = tmp_path / "run"
    shutil.copytree(runs[which], run_dir)
    if isinstance(edit, tuple):
        _edit_weights(run_dir, *edit[1:])
        where = run_dir / "model.pt"
    else:
        _edit_config(run_dir, edit)
        where = run_dir / "config.json"
    out = tmp_path / "GEN.npz"
    code, err = _cli(["generate", "--run", run_dir, "--data", toy["toy"], "--out", out], capsys)
    assert code == 2 and len(err.splitlines()) == 1, err
    assert f"{where}: " in err and words in err, err
    assert not out.exists()


def test_deeply_nested_run_config_refused(toy, runs, tmp_path, capsys):
    run_dir = tmp_path / "run"
    shutil.copytree(runs["reach"], run_dir)
    (run_dir / "config.json").write_text('{"a": ' * 100_000 + "1" + "}" * 100_000)
    code, err = _cli(
        ["generate", "--run", run_dir, "--data", toy["toy"], "--out", tmp_path / "GEN.npz"], capsys
    )
    assert code == 2 and "config.json: JSON nested 100000 levels deep" in err, err


def test_untouched_runs_generate(toy, runs, tmp_path, capsys):
    for which in ("reach", "landmarks"):
        out = tmp_path / f"{which}.npz"
        code, err = _cli(
            ["generate", "--run", runs[which], "--data", toy["toy"], "--out", out], capsys
        )
        assert code == 0, err
        assert np.isfinite(np.load(out)["joints"]).all()


def test_non_finite_output_refused_with_the_trial_id(toy, runs, tmp_path, monkeypatch):
    """Weights that pass every check but still give NaN (here: a NaN injected into the output)
    are refused before GEN.npz is written, naming the trial."""
    from drinklib.learn import generate as gen
    from drinklib.learn.run import TrainedRun

    real = TrainedRun.generate

    def poisoned(self, reach, texture=None):
        out = real(self, reach, texture)
        out[2, 5, 1, 0] = np.nan
        return out

    monkeypatch.setattr(TrainedRun, "generate", poisoned)
    out = tmp_path / "GEN.npz"
    with pytest.raises(DataError) as err:
        gen.write_generated(runs["reach"], toy["toy"], out)
    ds = load_dataset(toy["toy"])
    assert f"trial {ds.trial_ids[2]} hold non-finite" in str(err.value)
    assert str(err.value).startswith(str(runs["reach"] / "model.pt")) and not out.exists()


def test_millimetre_dataset_refused(toy, runs, tmp_path, capsys):
    out = tmp_path / "GEN.npz"
    code, err = _cli(
        ["generate", "--run", runs["reach"], "--data", toy["mm"], "--out", out], capsys
    )
    assert code == 2 and f"{toy['mm']}: column 'joints': trial " in err, err
    assert "upperarm length" in err and "joints in metres" in err and not out.exists()


def _profile(run_dir):
    return json.loads((run_dir / "config.json").read_text())["profiles"]["population"]


ONE_MOTION_CASES = [  # (id, options (None: the population's own), words)
    ("bottle-out-of-reach", ["--bottle", "2", "2", "2"], "--bottle [2.0, 2.0, 2.0] m is"),
    ("mouth-out-of-reach", ["--mouth", "0", "1.5", "1.5"], "--mouth [0.0, 1.5, 1.5] m is"),
    ("lengths-too-short", ["--lengths", "0.1", "0.1", "0.02"], "out of the arm's reach"),
]


@pytest.mark.parametrize(
    "options,words", [c[1:] for c in ONE_MOTION_CASES], ids=[c[0] for c in ONE_MOTION_CASES]
)
def test_one_motion_refused(runs, tmp_path, capsys, options, words):
    p = _profile(runs["landmarks"])
    given = {"--bottle": p["grasp"], "--mouth": p["mouth"]}
    args = []
    for flag in ("--bottle", "--mouth"):
        args += [flag, *map(str, given[flag])] if flag not in options else []
    out = tmp_path / "one.csv"
    code, err = _cli(
        ["generate", "--run", runs["landmarks"], *args, *options, "--out", out], capsys
    )
    assert code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith("drinklib generate: command line") and words in err, err
    assert not out.exists()


def test_one_motion_skeleton_has_the_given_lengths(runs, tmp_path, capsys):
    p = _profile(runs["landmarks"])
    out = tmp_path / "one.csv"
    lengths = [0.31, 0.27, 0.09]
    code, err = _cli(
        [
            "generate",
            "--run",
            runs["landmarks"],
            "--bottle",
            *map(str, p["grasp"]),
            "--mouth",
            *map(str, p["mouth"]),
            "--lengths",
            *map(str, lengths),
            "--out",
            out,
        ],
        capsys,
    )
    assert code == 0, err
    rows = np.loadtxt(out, delimiter=",", skiprows=2, usecols=range(2, 14)).reshape(150, 4, 3)
    segments = np.linalg.norm(np.diff(rows, axis=1), axis=-1)
    np.testing.assert_allclose(segments, np.broadcast_to(lengths, segments.shape), atol=2e-6)


def test_crossval_more_folds_than_participants_refused(toy, tmp_path, capsys):
    ds = load_dataset(toy["toy"])
    two = save_dataset(
        tmp_path / "two_people.npz",
        **ds.subset(
            np.flatnonzero(np.isin(ds.participant, sorted(set(ds.participant))[:2]))
        ).arrays(),
    )
    out = tmp_path / "cv"
    code, err = _cli(["crossval", "--data", two, "--out", out, "--folds", "5"], capsys)
    assert code == 2 and "option --folds 5 with 2 participants" in err, err
    assert "at most 2 participant folds, or loo" in err and not out.exists()


STUDY_ARGUMENT_CASES = [  # (id, command line after the data and out options, words)
    ("crossval-seeds-1e9", ["crossval", "--seeds", "1000000000"], "--seeds: 1000000000 is outside"),
    ("headroom-draws-1e9", ["headroom", "--draws", "1000000000"], "--draws: 1000000000 is outside"),
    (
        "headroom-model-epochs-1e12",
        ["headroom", "--model-epochs", "1000000000000"],
        "--model-epochs: 1000000000000 is outside 1..100000",
    ),
    (
        "headroom-landmark-epochs-0",
        ["headroom", "--landmark-epochs", "0"],
        "--landmark-epochs: 0 is outside",
    ),
]


@pytest.mark.parametrize(
    "args,words", [c[1:] for c in STUDY_ARGUMENT_CASES], ids=[c[0] for c in STUDY_ARGUMENT_CASES]
)
def test_study_arguments_refused(toy, tmp_path, capsys, args, words):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as stop:
        main([args[0], "--data", str(toy["toy"]), "--out", str(out), *args[1:]])
    assert stop.value.code == 2 and words in capsys.readouterr().err
    assert not out.exists()


def test_paths_and_numpy_values_are_accepted_as_their_plain_types():
    from pathlib import Path

    cfg = TrainConfig(
        pretrain_data=Path("comb.npz"),
        seed=np.int64(3),
        holdout_participants=np.array(["P1", "P2"]),
    )
    assert cfg.pretrain_data == "comb.npz" and type(cfg.seed) is int
    assert cfg.holdout_participants == ("P1", "P2")
    assert all(type(p) is str for p in cfg.holdout_participants)
