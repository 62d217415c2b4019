"""Dataset NPZ contract: round trip, validation errors naming file and key, hash, splits."""

from __future__ import annotations

import numpy as np
import pytest

from drinklib.prep.dataset import (KEYS, held_out_bottles, leave_one_participant_out, load_dataset,
                              save_dataset, toy_dataset)
from drinklib.errors import DataError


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
    assert other.data_hash == toy.data_hash        # same seed, same data
    from drinklib.prep.dataset import Dataset
    changed = Dataset(**{k: arrays[k] for k in KEYS})
    assert changed.data_hash != toy.data_hash


def test_missing_key_names_file_and_key(toy, tmp_path):
    arrays = toy.arrays()
    del arrays["mouth"]
    with pytest.raises(DataError, match=r"bad\.npz.*missing key.*'mouth'"):
        save_dataset(tmp_path / "bad.npz", **arrays)
    assert not (tmp_path / "bad.npz").exists()


@pytest.mark.parametrize("key,value,pattern", [
    ("joints", np.zeros((12, 149, 4, 3), np.float32), r"column 'joints'.*shape \(12, 149, 4, 3\)"
                                                      r".*expected shape \(12, 150, 4, 3\)"),
    ("trial", np.zeros(12, np.float32), r"column 'trial'.*float32.*expected integer"),
    ("participant", np.zeros(11, "U6"), r"column 'participant'.*shape \(11,\)"),
    ("node_names", np.array(["a", "b", "c", "d"]), r"column 'node_names'"),
])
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


def test_leave_one_participant_out(toy):
    folds = leave_one_participant_out(toy)
    assert [f[0] for f in folds] == ["TOY001", "TOY002", "TOY003"]
    for p, tr, te in folds:
        assert set(toy.participant[te]) == {p} and p not in set(toy.participant[tr])
        assert len(tr) + len(te) == len(toy)


def test_held_out_bottles(toy):
    arrays = toy.arrays()
    arrays["bottle_index"] = np.arange(12) % 6
    from drinklib.prep.dataset import Dataset
    ds = Dataset(**arrays)
    tr, te = held_out_bottles(ds, [2, 5])
    assert sorted(set(ds.bottle_index[te])) == [2, 5] and len(te) == 4 and len(tr) == 8
    with pytest.raises(DataError, match=r"bottle index \[7\] not present"):
        held_out_bottles(ds, [7])
