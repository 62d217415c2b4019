"""Dataset NPZ contract: round trip, validation errors naming file and key, hash, splits."""

from __future__ import annotations

import numpy as np
import pytest
from drinklib.errors import DataError
from drinklib.prep.dataset import (
    KEYS,
    Dataset,
    bottle_splits,
    load_dataset,
    participant_splits,
    save_dataset,
    toy_dataset,
    validation_split,
)


@pytest.fixture
def toy(rng):
    return toy_dataset(rng, n_participants=3, trials_per_participant=4)


def test_round_trip_keeps_arrays_and_hash(toy, tmp_path):
    path = save_dataset(tmp_path / "d.npz", **toy.arrays())
    back = load_dataset(path)
    assert len(back) == 12
    np.testing.assert_array_equal(back.joints, toy.joints)
    assert back.joints.dtype == np.float32 and back.trial.dtype == np.int64
    assert back.data_hash == toy.data_hash
    assert back.file[0] == "<synthetic toy>" and back.synthetic.all()
    assert back.path == path
    assert not list(tmp_path.glob(".*.tmp"))


def test_hash_changes_with_content(toy):
    arrays = toy.arrays()
    arrays["joints"] = arrays["joints"].copy()
    arrays["joints"][3, 40, 2, 1] += 1e-3
    other = toy_dataset(np.random.default_rng(1234), 3, 4)
    assert other.data_hash == toy.data_hash  # same seed, same data
    from drinklib.prep.dataset import Dataset

    changed = Dataset(**{k: arrays[k] for k in KEYS})
    assert changed.data_hash != toy.data_hash


def test_missing_key_names_file_and_key(toy, tmp_path):
    arrays = toy.arrays()
    del arrays["mouth"]
    with pytest.raises(DataError, match=r"bad\.npz.*missing key.*'mouth'"):
        save_dataset(tmp_path / "bad.npz", **arrays)
    assert not (tmp_path / "bad.npz").exists()


@pytest.mark.parametrize(
    "key,value,pattern",
    [
        (
            "joints",
            np.zeros((12, 149, 4, 3), np.float32),
            r"column 'joints'.*shape \(12, 149, 4, 3\)"
            r".*expected shape \(12, 150, 4, 3\)",
        ),
        ("trial", np.zeros(12, np.float32), r"column 'trial'.*float32.*expected integer"),
        ("participant", np.zeros(11, "U6"), r"column 'participant'.*shape \(11,\)"),
        ("node_names", np.array(["a", "b", "c", "d"]), r"column 'node_names'"),
    ],
)
def test_wrong_shape_or_dtype_rejected_on_load(toy, tmp_path, key, value, pattern):
    arrays = toy.arrays()
    arrays[key] = value
    path = tmp_path / "hand_edited.npz"
    np.savez(path, **{k: v for k, v in arrays.items() if k != "file"})
    with pytest.raises(DataError, match=r"hand_edited\.npz.*missing key.*'file'"):
        load_dataset(path)
    np.savez(path, file_=0, **{k: v for k, v in arrays.items() if k != "file"})
    with pytest.raises(DataError, match="hand_edited.npz"):
        load_dataset(path)
    with pytest.raises(DataError, match=pattern):
        save_dataset(tmp_path / "x.npz", **arrays)


def test_nan_rejected_with_index(toy, tmp_path):
    arrays = toy.arrays()
    arrays["joints"] = arrays["joints"].copy()
    arrays["joints"][2, 7, 1, 0] = np.nan
    with pytest.raises(DataError, match=r"column 'joints'.*\(2, 7, 1, 0\)"):
        save_dataset(tmp_path / "nan.npz", **arrays)


def test_not_an_npz(tmp_path):
    bad = tmp_path / "garbage.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(DataError, match="garbage.npz.*not a readable NPZ"):
        load_dataset(bad)
    with pytest.raises(DataError, match="absent.npz.*no such file"):
        load_dataset(tmp_path / "absent.npz")


def test_participant_splits_loo_and_group_folds(toy):
    loo = participant_splits(toy)
    assert [s.name for s in loo] == ["TOY001", "TOY002", "TOY003"]
    for s in loo:
        assert s.holdout_participants == (s.name,)
        assert set(toy.participant[s.test_index]) == {s.name}
        assert (toy.participant == s.name).sum() == len(s.test_index)
    big = toy_dataset(np.random.default_rng(0), n_participants=5, trials_per_participant=2)
    folds = participant_splits(big, n_folds=2)
    assert [s.name for s in folds] == ["fold1", "fold2"]
    held = [p for s in folds for p in s.holdout_participants]
    assert sorted(held) == sorted(set(big.participant))  # each participant once
    assert sum(len(s.test_index) for s in folds) == len(big)
    assert participant_splits(big, n_folds=9) == participant_splits(big)  # K >= P: LOO
    with pytest.raises(DataError, match="participant.*at least 2"):
        participant_splits(toy.subset(toy.participant == "TOY001"))


def test_bottle_splits(toy):
    arrays = toy.arrays()
    arrays["bottle_index"] = np.arange(12) % 6
    ds = Dataset(**arrays)
    splits = bottle_splits(ds)
    assert [s.holdout_bottles for s in splits] == [(b,) for b in range(6)]
    assert all(set(ds.bottle_index[s.test_index]) == set(s.holdout_bottles) for s in splits)
    with pytest.raises(DataError, match="no bottle grid"):
        bottle_splits(toy)


def test_validation_split_by_participant_or_trial(toy):
    pool = np.arange(len(toy))
    tr, va = validation_split(toy, pool, 0.34, seed=0)
    assert len(set(toy.participant[va])) == 1
    assert not set(toy.participant[va]) & set(toy.participant[tr])
    assert sorted(np.r_[tr, va]) == list(pool)
    np.testing.assert_array_equal(validation_split(toy, pool, 0.34, seed=0)[1], va)
    two = np.flatnonzero(toy.participant != "TOY003")  # 2 participants: by trial
    tr2, va2 = validation_split(toy, two, 0.25, seed=1)
    assert len(va2) == 2 and not set(tr2) & set(va2)
