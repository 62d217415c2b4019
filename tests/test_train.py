"""Training loop: determinism, resume, run directory contents, bad checkpoints, load_run."""

from __future__ import annotations

import csv
import json
from dataclasses import replace

import numpy as np
import pytest
import torch
from drinklib.errors import DataError
from drinklib.learn.run import TrainConfig, load_run
from drinklib.learn.train import augment, train
from drinklib.prep.dataset import save_dataset, split_trials, toy_dataset

torch.set_num_threads(1)

CFG = TrainConfig(
    model="ar-stsgcn",
    epochs=3,
    batch_size=8,
    patience=10,
    holdout_participants=("TOY004",),
    model_config={"channels": (3, 16, 8, 16, 3), "decoder_layers": 2},
)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    ds = toy_dataset(np.random.default_rng(7), n_participants=4, trials_per_participant=6)
    return save_dataset(tmp_path_factory.mktemp("data") / "toy.npz", **ds.arrays())


@pytest.fixture(scope="module")
def run_dir(data, tmp_path_factory):
    return train(CFG, data, tmp_path_factory.mktemp("runs") / "a", progress=False)


def _weights(run):
    return torch.load(run / "model.pt", weights_only=True)


def test_run_directory_contents(run_dir, data):
    meta = json.loads((run_dir / "config.json").read_text())
    assert meta["model_config"]["name"] == "ar-stsgcn"
    assert meta["train_config"]["holdout_participants"] == ["TOY004"]
    assert meta["version"] == "0.1.0" and len(meta["data"]["hash"]) == 64
    ids = meta["training_trials"]["ids"]
    assert ids and not any(i.startswith("TOY004") for i in ids)
    assert len(meta["test_trials"]["index"]) == 6
    assert not set(ids) & set(meta["validation_trials"]["ids"])
    assert 0.1 < meta["normalisation"]["scale_m"] < 1.0
    rows = list(csv.DictReader((run_dir / "log.csv").read_text().splitlines()))
    assert list(rows[0]) == ["epoch", "train_loss_mm", "val_loss_mm", "lr", "seconds"]
    assert [int(r["epoch"]) for r in rows] == [1, 2, 3]
    assert all(float(r["val_loss_mm"]) > 0 for r in rows)
    best = min(float(r["val_loss_mm"]) for r in rows)
    assert meta["best_val_mm"] == pytest.approx(best, abs=1e-3)
    assert (run_dir / "checkpoint.pt").is_file()


def test_same_seed_bitwise_identical_weights(run_dir, data, tmp_path):
    again = train(CFG, data, tmp_path / "b", progress=False)
    a, b = _weights(run_dir), _weights(again)
    assert a.keys() == b.keys()
    assert all(torch.equal(a[k], b[k]) for k in a)
    other = train(replace(CFG, seed=1), data, tmp_path / "c", progress=False)
    assert not torch.equal(_weights(other)["net.encoder.0.gcn.A"], a["net.encoder.0.gcn.A"])


def test_resume_continues_bitwise(data, tmp_path):
    cfg = replace(CFG, milestones=())  # so a 2-epoch start has the 3-epoch schedule
    straight = train(cfg, data, tmp_path / "straight", progress=False)
    stopped = train(replace(cfg, epochs=2), data, tmp_path / "resumed", progress=False)
    resumed = train(cfg, data, stopped, resume=True, progress=False)
    rows = list(csv.DictReader((resumed / "log.csv").read_text().splitlines()))
    assert [int(r["epoch"]) for r in rows] == [1, 2, 3]
    a = torch.load(straight / "checkpoint.pt", weights_only=True)["model"]
    b = torch.load(resumed / "checkpoint.pt", weights_only=True)["model"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert all(torch.equal(v, _weights(resumed)[k]) for k, v in _weights(straight).items())
    with pytest.raises(DataError, match=r"checkpoint\.pt.*train config differs.*'lr'"):
        train(replace(cfg, lr=1e-3), data, resumed, resume=True, progress=False)


def test_resume_rejects_other_data(run_dir, tmp_path):
    ds = toy_dataset(np.random.default_rng(8), n_participants=4, trials_per_participant=6)
    other = save_dataset(tmp_path / "other.npz", **ds.arrays())
    with pytest.raises(DataError, match=r"checkpoint\.pt.*data hash"):
        train(CFG, other, run_dir, resume=True, progress=False)


def test_resume_without_checkpoint(data, tmp_path):
    with pytest.raises(DataError, match=r"empty.*checkpoint\.pt.*no such file"):
        train(CFG, data, tmp_path / "empty", resume=True, progress=False)


def test_load_run_generates_metres(run_dir, data):
    run = load_run(run_dir)
    ds = toy_dataset(np.random.default_rng(7), n_participants=4, trials_per_participant=6)
    out = run.generate(ds.joints[:3, :30])
    assert out.shape == (3, 120, 4, 3) and out.dtype == np.float64
    assert np.isfinite(out).all()
    # output is in metres near the arm, not in normalised units
    assert 0.05 < np.abs(out).max() < 3.0
    assert run.generate(ds.joints[0, :30]).shape == (120, 4, 3)
    assert run.embed(ds.joints[:3, :30]).shape == (3, 360)
    assert (
        run.training_trials
        == json.loads((run_dir / "config.json").read_text())["training_trials"]["ids"]
    )
    with pytest.raises(ValueError, match=r"expected \(B, 30, 4, 3\)"):
        run.generate(np.zeros((2, 29, 4, 3)))


def test_truncated_weights_named(run_dir, tmp_path):
    import shutil

    bad = tmp_path / "trunc"
    shutil.copytree(run_dir, bad)
    blob = (bad / "model.pt").read_bytes()
    (bad / "model.pt").write_bytes(blob[: len(blob) // 2])
    with pytest.raises(DataError, match=r"trunc/model\.pt.*unreadable or truncated"):
        load_run(bad)


def test_mismatched_weights_named(run_dir, tmp_path):
    import shutil

    bad = tmp_path / "mism"
    shutil.copytree(run_dir, bad)
    meta = json.loads((bad / "config.json").read_text())
    meta["model_config"]["channels"] = [3, 32, 8, 16, 3]
    (bad / "config.json").write_text(json.dumps(meta))
    with pytest.raises(DataError, match=r"mism/model\.pt.*weights do not fit"):
        load_run(bad)
    (bad / "config.json").write_text("{not json")
    with pytest.raises(DataError, match=r"mism/config\.json: row 1.*not JSON"):
        load_run(bad)


def test_split_validation_participants_disjoint(data):
    from drinklib.prep.dataset import load_dataset

    ds = load_dataset(data)
    tr, va, te = split_trials(ds, CFG)
    assert set(ds.participant[te]) == {"TOY004"}
    assert len(set(ds.participant[va])) == 1
    assert not set(ds.participant[va]) & set(ds.participant[tr])
    with pytest.raises(DataError, match="held-out participant.*'NOBODY'"):
        split_trials(ds, replace(CFG, holdout_participants=("NOBODY",)))


def test_training_reduces_error(data, tmp_path):
    # MPJPE-only objective: on this tiny SYNTHETIC toy set the default velocity term (3) slows the
    # MPJPE descent (149 vs 98 mm after 15 epochs), which is not what this test is about.
    run = train(
        replace(CFG, epochs=15, milestones=(), smooth_velocity=0.0),
        data,
        tmp_path / "long",
        progress=False,
    )
    rows = list(csv.DictReader((run / "log.csv").read_text().splitlines()))
    for col in ("train_loss_mm", "val_loss_mm"):
        assert float(rows[-1][col]) < 0.7 * float(rows[0][col]), col


def test_augment_is_a_scaled_yaw_rotation():
    gen = torch.Generator().manual_seed(0)
    x, y = torch.randn(5, 3, 30, 4), torch.randn(5, 3, 120, 4)
    ax, ay = augment(x, y, 30.0, 0.1, gen)
    ratio = torch.linalg.vector_norm(ax, dim=1) / torch.linalg.vector_norm(x, dim=1)
    per_trial = ratio.reshape(5, -1)
    assert torch.allclose(per_trial, per_trial[:, :1].expand_as(per_trial), atol=1e-5)
    assert ((per_trial[:, 0] > 0.9 - 1e-6) & (per_trial[:, 0] < 1.1 + 1e-6)).all()
    torch.testing.assert_close(ax[:, 2] / x[:, 2], per_trial[:, :1, None].expand(5, 30, 4))
    assert not torch.allclose(ax[:, 0], x[:, 0] * per_trial[:, :1, None])  # it did rotate
    yaw_x = torch.atan2(ax[:, 1], ax[:, 0]) - torch.atan2(x[:, 1], x[:, 0])
    yaw_y = torch.atan2(ay[:, 1], ay[:, 0]) - torch.atan2(y[:, 1], y[:, 0])
    wrap = lambda a: torch.remainder(a + torch.pi, 2 * torch.pi) - torch.pi  # noqa: E731
    torch.testing.assert_close(wrap(yaw_x[:, 0, 0]), wrap(yaw_y[:, 0, 0]))
    assert wrap(yaw_x).abs().max() <= torch.deg2rad(torch.tensor(30.0)) + 1e-5


def test_resume_from_truncated_checkpoint_named(run_dir, data, tmp_path):
    import shutil

    bad = tmp_path / "cut"
    shutil.copytree(run_dir, bad)
    blob = (bad / "checkpoint.pt").read_bytes()
    (bad / "checkpoint.pt").write_bytes(blob[:1000])
    with pytest.raises(DataError, match=r"cut/checkpoint\.pt.*unreadable or truncated"):
        train(CFG, data, bad, resume=True, progress=False)


def test_early_stopping_waits_for_first_milestone():
    from drinklib.learn.train import _should_stop

    cfg = replace(CFG, epochs=80, patience=20, milestones=(0.5, 0.8))
    assert not _should_stop(cfg, 30, 25)  # patience spent, but lr not yet decayed
    assert _should_stop(cfg, 40, 20)
    assert not _should_stop(cfg, 50, 19)
    assert _should_stop(cfg, 80, 0)
    assert _should_stop(replace(cfg, milestones=()), 21, 20)


def test_velocity_term_smooths_generated_drinks(data, tmp_path):
    # SYNTHETIC toy data (drinklib.prep.dataset.toy_dataset): hand-path mean second difference of
    # the held-out participant's generated drinks, the join to the last input frame included.
    from drinklib.conventions import NODE_NAMES
    from drinklib.prep.dataset import load_dataset

    ds = load_dataset(data)
    test = ds.participant == "TOY004"
    hand = NODE_NAMES.index("hand")

    def second_difference_mm(cfg, name):
        run = load_run(train(cfg, data, tmp_path / name, progress=False))
        path = np.concatenate([ds.joints[test, 29:30], run.generate(ds.joints[test, :30])], 1)
        return 1000 * np.linalg.norm(np.diff(path[:, :, hand], n=2, axis=1), axis=-1).mean()

    base = replace(CFG, epochs=15, milestones=())
    assert base.velocity_weight() == 3.0  # the AR default
    plain = second_difference_mm(replace(base, smooth_velocity=0.0), "plain")
    smooth = second_difference_mm(base, "smooth")
    assert smooth < 0.3 * plain, (smooth, plain)
    meta = json.loads((tmp_path / "smooth" / "config.json").read_text())
    assert meta["train_config"]["smooth_velocity"] is None
    assert meta["objective"] == {"mpjpe": 1.0, "velocity": 3.0, "acceleration": 0.0}
    assert replace(base, model="stsgcn-oneshot").velocity_weight() == 0.0
    assert replace(base, smooth_velocity=0.5).velocity_weight() == 0.5
    with pytest.raises(ValueError, match="key 'smooth_velocity' is -1"):
        replace(CFG, smooth_velocity=-1.0)


def test_run_record_is_typed_and_round_trips(run_dir):
    from drinklib.learn.run import RunRecord, read_record

    record = read_record(run_dir)
    assert isinstance(record, RunRecord) and record.condition == "reach"
    assert record.train_config.to_dict() == json.loads(json.dumps(CFG.to_dict()))
    assert record.model_config.name == "ar-stsgcn"
    assert record.to_json() == json.loads((run_dir / "config.json").read_text())
    assert record.test.ids and all(i.startswith("TOY004") for i in record.test.ids)
    run = load_run(run_dir)
    assert run.record == record and run.run_id.startswith(f"{run_dir.name}-")


def test_default_model_trains_on_its_knn_template(data, tmp_path):
    # the default (one-shot, scaled k-NN template, DCT basis) with a tiny network
    cfg = TrainConfig(
        epochs=2,
        holdout_participants=("TOY004",),
        model_config={
            "channels": (3, 8, 4, 8, 3),
            "decoder_layers": 2,
            "template": "knn-scaled",
            "dct_coefficients": 16,
        },
    )
    run = load_run(train(cfg, data, tmp_path / "tmpl", progress=False))
    mc = run.record.model_config
    assert mc.template_trials == len(run.record.training.ids) and mc.template_k >= 1
    assert TrainConfig().model_cfg().template == "knn-scaled"  # it is the default
    from drinklib.prep.dataset import load_dataset

    ds = load_dataset(data)
    again = load_run(train(cfg, data, tmp_path / "tmpl2", progress=False))
    reach = ds.joints[ds.participant == "TOY004", :30]
    np.testing.assert_array_equal(run.generate(reach), again.generate(reach))  # same seed


TINY_DEFAULT = TrainConfig(
    epochs=2,
    holdout_participants=("TOY004",),
    model_config={
        "channels": (3, 8, 4, 8, 3),
        "decoder_layers": 2,
        "template": "knn-scaled",
        "dct_coefficients": 16,
    },
)


@pytest.fixture(scope="module")
def other_task(tmp_path_factory):
    """A second SYNTHETIC toy task of the same participants and one more (TOY005)."""
    ds = toy_dataset(np.random.default_rng(8), n_participants=5, trials_per_participant=4)
    return save_dataset(tmp_path_factory.mktemp("other") / "other.npz", **ds.arrays())


def test_pretraining_sees_only_the_training_participants_and_initialises_the_model(
    data, other_task, tmp_path
):
    from drinklib.learn.model import build_model
    from drinklib.learn.train import NOT_PRETRAINED, PRETRAIN_DIR, initialise_from
    from drinklib.prep.dataset import load_dataset

    run_dir = train(
        replace(TINY_DEFAULT, pretrain_data=str(other_task)), data, tmp_path / "pre", progress=False
    )
    run, pre = load_run(run_dir), load_run(run_dir / PRETRAIN_DIR)
    ds, other = load_dataset(data), load_dataset(other_task)
    training = set(ds.participant[run.training_index].tolist())
    unseen = set(ds.participant.tolist()) - training  # validation and test participants
    assert unseen and training
    pre_seen = set(
        other.participant[
            np.concatenate([pre.record.training.array(), pre.record.validation.array()])
        ].tolist()
    )
    assert pre_seen <= training and not pre_seen & unseen and "TOY005" not in pre_seen
    # the pretrained weights, all but the normalisation and the template bank, start the model
    fresh = build_model(run.record.model_config)
    initialise_from(fresh, run_dir / PRETRAIN_DIR)
    pretrained = torch.load(run_dir / PRETRAIN_DIR / "model.pt", weights_only=True)
    for k, v in fresh.state_dict().items():
        if k not in NOT_PRETRAINED:
            torch.testing.assert_close(v, pretrained[k], rtol=0, atol=0)
    scratch = train(TINY_DEFAULT, data, tmp_path / "scratch", progress=False)
    reach = ds.joints[ds.participant == "TOY004", :30]
    assert not np.array_equal(run.generate(reach), load_run(scratch).generate(reach))
    assert run.record.train_config.pretrain_data == str(other_task)


def test_pretraining_refuses_other_architectures_and_foreign_data(data, other_task, tmp_path):
    from drinklib.learn.model import build_model
    from drinklib.learn.train import PRETRAIN_DIR, initialise_from

    run_dir = train(
        replace(TINY_DEFAULT, pretrain_data=str(other_task)), data, tmp_path / "pre", progress=False
    )
    wider = replace(load_run(run_dir).record.model_config, channels=(3, 16, 4, 16, 3))
    with pytest.raises(DataError, match="another architecture"):
        initialise_from(build_model(wider), run_dir / PRETRAIN_DIR)
    ds = toy_dataset(np.random.default_rng(9), n_participants=3, trials_per_participant=4)
    arrays = ds.arrays() | {"participant": np.char.replace(ds.participant, "TOY", "OTH")}
    foreign = save_dataset(tmp_path / "foreign.npz", **arrays)
    with pytest.raises(DataError, match="no trials of the run's training participants"):
        train(
            replace(TINY_DEFAULT, pretrain_data=str(foreign)), data, tmp_path / "f", progress=False
        )
    with pytest.raises(DataError, match="missing.npz"):
        train(
            replace(TINY_DEFAULT, pretrain_data=str(tmp_path / "missing.npz")),
            data,
            tmp_path / "m",
            progress=False,
        )


def test_resume_accepts_a_run_written_before_a_config_field_existed(run_dir, data, tmp_path):
    import shutil

    old = tmp_path / "old"
    shutil.copytree(run_dir, old)
    ck = torch.load(old / "checkpoint.pt", weights_only=True)
    stored = json.loads(ck["train_config"])
    del stored["pretrain_data"]  # a run of the library before pretraining
    ck["train_config"] = json.dumps(stored)
    torch.save(ck, old / "checkpoint.pt")
    log = (old / "log.csv").read_text()
    train(CFG, data, old, resume=True, progress=False)  # finished: reused as it is
    assert (old / "log.csv").read_text() == log
    with pytest.raises(DataError, match="train config differs"):
        train(replace(CFG, lr=0.5), data, old, resume=True, progress=False)
