"""The dataset NPZ contract (docs/architecture.md): save, load, validate, hash, split.

One NPZ holds N time-normalised drinking trials (see :mod:`drinklib.conventions`): ``joints``
(N, 150, 4, 3) in metres in the body frame (samples 0..29 the reach, 30..149 the drink) plus the
per-trial metadata of the contract table. :func:`save_dataset` validates every array before it
writes (atomically); :func:`load_dataset` validates again so a hand-edited or foreign file fails
with a :class:`~drinklib.errors.DataError` naming the file and the key.
"""

from __future__ import annotations

import hashlib
import io
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drinklib.conventions import (EVENT_NAMES, N_DRINK, N_NODES, N_REACH, N_RETURN, N_SAMPLES,
                                  NODE_NAMES)
from drinklib.errors import DataError
from drinklib.fileio import atomic_write

FORMAT_VERSION = 1

# key -> (dtype kind accepted, shape with "N" for the trial axis, dtype written)
# kinds: f float, i integer, b bool, U string
_SPEC: dict[str, tuple[str, tuple, str]] = {
    "joints": ("f", ("N", N_SAMPLES, N_NODES, 3), "float32"),
    "return_joints": ("f", ("N", N_RETURN, N_NODES, 3), "float32"),
    "node_names": ("U", (N_NODES,), "U"),
    "participant": ("U", ("N",), "U"),
    "hand": ("U", ("N",), "U"),
    "trial": ("i", ("N",), "int64"),
    "bottle_index": ("i", ("N",), "int64"),
    "mirrored": ("b", ("N",), "bool"),
    "bottle": ("f", ("N", 3), "float32"),
    "mouth": ("f", ("N", 3), "float32"),
    "event_names": ("U", (len(EVENT_NAMES),), "U"),
    "events": ("i", ("N", len(EVENT_NAMES)), "int64"),
    "phase_durations_s": ("f", ("N", 3), "float32"),
    "rate_hz": ("f", ("N",), "float32"),
    "file": ("U", ("N",), "U"),
    "source": ("U", (), "U"),
    "synthetic": ("b", ("N",), "bool"),
    "format_version": ("i", (), "int64"),
}
KEYS = tuple(_SPEC)
"""Every key of the dataset NPZ, in contract-table order."""


@dataclass(frozen=True)
class Dataset:
    """A validated dataset NPZ in memory (field meanings: docs/architecture.md).

    Attributes
    ----------
    joints : ndarray, float32 (N, 150, 4, 3)
        Metres, body frame, ``NODE_NAMES`` order; frames 0..29 reach, 30..149 drink.
    return_joints : ndarray, float32 (N, 30, 4, 3)
        Return phase, same frame.
    participant, hand, file : ndarray of str (N,)
    trial, bottle_index : ndarray of int64 (N,)
        ``bottle_index`` is -1 where the trial has no bottle grid (UE-ADL).
    mirrored, synthetic : ndarray of bool (N,)
    bottle, mouth : ndarray, float32 (N, 3)
        Hand node at the grasp / mouth event, metres, body frame.
    events : ndarray of int64 (N, 5)
        Source-rate sample indices of ``event_names``.
    phase_durations_s : ndarray, float32 (N, 3)
        Reach, drink, return durations in seconds.
    rate_hz : ndarray, float32 (N,)
    node_names, event_names : ndarray of str
    source : str
    format_version : int
    path : Path or None
        File it was loaded from (None when built in memory).
    """

    joints: np.ndarray
    return_joints: np.ndarray
    node_names: np.ndarray
    participant: np.ndarray
    hand: np.ndarray
    trial: np.ndarray
    bottle_index: np.ndarray
    mirrored: np.ndarray
    bottle: np.ndarray
    mouth: np.ndarray
    event_names: np.ndarray
    events: np.ndarray
    phase_durations_s: np.ndarray
    rate_hz: np.ndarray
    file: np.ndarray
    source: str
    synthetic: np.ndarray
    format_version: int
    path: Path | None = None

    def __len__(self) -> int:
        return len(self.joints)

    @property
    def data_hash(self) -> str:
        """SHA-256 (hex) of the trial content; see :func:`data_hash`."""
        return data_hash(self)

    @property
    def trial_ids(self) -> np.ndarray:
        """(N,) str ``"<participant>/<hand><trial>"`` (plus ``/b<bottle>`` on a bottle grid).

        Unique per trial in a well-formed dataset; used to record which trials a model saw.
        """
        ids = [f"{p}/{h}{t}" + (f"/b{b}" if b >= 0 else "")
               for p, h, t, b in zip(self.participant, self.hand, self.trial, self.bottle_index)]
        return np.asarray(ids)

    def subset(self, index) -> "Dataset":
        """The trials ``index`` (int array or bool mask over N) as a new Dataset."""
        index = np.asarray(index)
        fields = {k: getattr(self, k) for k in KEYS}
        for k, (_, shape, _) in _SPEC.items():
            if shape and shape[0] == "N":
                fields[k] = fields[k][index]
        return Dataset(**fields, path=self.path)

    def arrays(self) -> dict[str, np.ndarray]:
        """All contract keys as arrays, ready for :func:`save_dataset`."""
        return {k: np.asarray(getattr(self, k)) for k in KEYS}


def _validate(arrays: dict, path) -> dict[str, np.ndarray]:
    """Check ``arrays`` against the contract; return them cast to the written dtypes."""
    missing = [k for k in KEYS if k not in arrays]
    if missing:
        raise DataError(path, f"missing key(s) {missing}", expected=f"all of {list(KEYS)}")
    extra = [k for k in arrays if k not in _SPEC]
    if extra:
        raise DataError(path, f"unknown key(s) {extra}", expected=f"only {list(KEYS)}")
    n = None
    out = {}
    for key, (kind, shape, dtype) in _SPEC.items():
        a = np.asarray(arrays[key])
        if a.dtype.kind != kind and not (kind == "f" and a.dtype.kind == "i") \
                and not (kind == "i" and a.dtype.kind == "u"):
            raise DataError(path, f"dtype {a.dtype} (kind {a.dtype.kind!r})", column=key,
                            expected={"f": "float", "i": "integer", "b": "bool",
                                      "U": "str"}[kind])
        if shape and shape[0] == "N":
            if a.ndim == 0:
                raise DataError(path, "scalar where a per-trial array belongs", column=key,
                                expected=f"shape {shape}")
            n = a.shape[0] if n is None else n
        want = tuple(n if s == "N" else s for s in shape)
        if a.shape != want:
            raise DataError(path, f"shape {a.shape}", column=key, expected=f"shape {want}")
        if kind == "f" and not np.isfinite(a).all():
            bad = np.argwhere(~np.isfinite(a))[0]
            raise DataError(path, f"non-finite value at index {tuple(int(i) for i in bad)}",
                            column=key, expected="finite numbers")
        out[key] = a.astype(dtype) if dtype != "U" else a.astype(str)
    if tuple(out["node_names"]) != NODE_NAMES:
        raise DataError(path, f"node_names {list(out['node_names'])}", column="node_names",
                        expected=str(list(NODE_NAMES)))
    if tuple(out["event_names"]) != EVENT_NAMES:
        raise DataError(path, f"event_names {list(out['event_names'])}", column="event_names",
                        expected=str(list(EVENT_NAMES)))
    if int(out["format_version"]) != FORMAT_VERSION:
        raise DataError(path, f"format_version {int(out['format_version'])}",
                        column="format_version", expected=str(FORMAT_VERSION))
    return out


def save_dataset(path, **arrays) -> Path:
    """Validate the contract arrays and write them to ``path`` (.npz, atomically).

    Parameters
    ----------
    path : str or Path
        Output file.
    **arrays
        Every key of the contract table (``KEYS``) with the dtype and shape it lists, e.g.
        ``joints`` float (N, 150, 4, 3) metres, body frame. ``format_version`` may be omitted
        (it defaults to the current version).

    Returns
    -------
    Path written.

    Raises
    ------
    DataError
        Naming ``path`` and the key that is missing or has the wrong dtype or shape.
    """
    path = Path(path)
    arrays.setdefault("format_version", FORMAT_VERSION)
    checked = _validate(arrays, path)
    # np.savez cannot take a key named "file" (its own first parameter), so the NPZ (a zip of
    # .npy members) is assembled directly.
    with atomic_write(path, "wb") as f, zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as zf:
        for key, a in checked.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asanyarray(a), allow_pickle=False)
            zf.writestr(f"{key}.npy", buf.getvalue())
    return path


def load_dataset(path) -> Dataset:
    """Read and validate a dataset NPZ written by :func:`save_dataset`.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Dataset

    Raises
    ------
    DataError
        The file is missing, not an NPZ, or a key is missing / has the wrong dtype or shape.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "no such file", expected="a dataset .npz")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError) as exc:
        raise DataError(path, f"not a readable NPZ ({exc})", expected="a dataset .npz") from exc
    checked = _validate(arrays, path)
    checked["source"] = str(checked["source"])
    checked["format_version"] = int(checked["format_version"])
    return Dataset(**checked, path=path)


def data_hash(ds: Dataset) -> str:
    """SHA-256 (hex) of what a model learns from: joints, return joints and trial identity.

    File paths and source-rate metadata are left out so that moving the data directory does not
    change the hash.
    """
    h = hashlib.sha256()
    for key in ("joints", "return_joints", "participant", "hand", "trial", "bottle_index",
                "mirrored"):
        a = np.ascontiguousarray(getattr(ds, key))
        h.update(key.encode())
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def leave_one_participant_out(ds: Dataset) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Leave-one-participant-out folds.

    Returns
    -------
    list of (participant, train_index, test_index)
        One fold per participant (sorted); indices are int arrays into ``ds``.
    """
    folds = []
    for p in sorted(set(ds.participant.tolist())):
        test = ds.participant == p
        folds.append((p, np.flatnonzero(~test), np.flatnonzero(test)))
    return folds


def held_out_bottles(ds: Dataset, bottles) -> tuple[np.ndarray, np.ndarray]:
    """Split by bottle grid position (the paper's unseen-bottle test).

    Parameters
    ----------
    ds : Dataset
    bottles : iterable of int
        Bottle grid indices to hold out.

    Returns
    -------
    (train_index, test_index) : int arrays into ``ds``

    Raises
    ------
    DataError
        A requested bottle index does not occur in ``ds``.
    """
    bottles = [int(b) for b in bottles]
    present = set(ds.bottle_index.tolist())
    absent = [b for b in bottles if b not in present]
    if absent:
        raise DataError(ds.path or "<in-memory dataset>", f"bottle index {absent} not present",
                        column="bottle_index", expected=f"one of {sorted(present)}")
    test = np.isin(ds.bottle_index, bottles)
    return np.flatnonzero(~test), np.flatnonzero(test)


def toy_dataset(rng: np.random.Generator, n_participants: int = 4, trials_per_participant: int = 6,
                ) -> Dataset:
    """A SYNTHETIC stand-in dataset of smooth arm-like drinking curves (for tests and smoke runs).

    Not human data and not the paper's protocol (that is :mod:`drinklib.synth.protocol`): each trial is a
    shoulder at the origin, a hand that reaches to a random bottle on a desk, lifts to a
    participant-specific mouth point and returns to the bottle, with the elbow and wrist placed
    on a bent chain and per-participant arm length. Flagged ``synthetic`` and ``source='toy'``.

    Parameters
    ----------
    rng : numpy Generator
    n_participants, trials_per_participant : int

    Returns
    -------
    Dataset with N = n_participants * trials_per_participant trials.
    """
    n_frames = N_SAMPLES + N_RETURN
    s = np.clip(np.arange(n_frames) / (N_REACH - 1), 0.0, 1.0)
    min_jerk = 10 * s**3 - 15 * s**4 + 6 * s**5
    u = np.clip((np.arange(n_frames) - (N_REACH - 1)) / N_DRINK, 0.0, 1.0)
    joints, parts, trials = [], [], []
    bottles, mouths = [], []
    for p in range(n_participants):
        arm = rng.uniform(0.55, 0.7)
        mouth = np.array([0.15, -0.18, 0.25]) + rng.normal(0.0, 0.02, 3)
        start = np.array([0.15, -0.05, -0.45])
        for k in range(trials_per_participant):
            bottle = np.array([0.45, -0.15, -0.3]) + rng.uniform(-0.1, 0.1, 3) * [1, 1, 0.2]
            lift = np.sin(np.pi * u) ** 2
            bulge = np.array([0.0, -0.06, 0.04]) * np.sin(2 * np.pi * u)[:, None]
            hand = (start + (bottle - start) * min_jerk[:, None]
                    + (mouth - bottle) * lift[:, None] + bulge)
            hand += rng.normal(0.0, 0.001, 3)
            shoulder = np.zeros_like(hand)
            mid = hand / 2
            out = np.cross(hand, [0.0, 0.0, 1.0])
            out /= np.linalg.norm(out, axis=1, keepdims=True) + 1e-9
            half = np.linalg.norm(hand, axis=1, keepdims=True) / 2
            drop = np.sqrt(np.clip((arm * 0.45) ** 2 - half**2, 1e-4, None))
            elbow = mid - out * drop * 0.5 + np.array([0, 0, -1.0]) * drop * 0.85
            wrist = hand - (hand - elbow) / np.linalg.norm(hand - elbow, axis=1,
                                                          keepdims=True) * 0.08
            joints.append(np.stack([shoulder, elbow, wrist, hand], axis=1))
            parts.append(f"TOY{p + 1:03d}")
            trials.append(k + 1)
            bottles.append(bottle)
            mouths.append(mouth)
    j = np.asarray(joints, dtype=np.float32)
    n = len(j)
    arrays = dict(
        joints=j[:, :N_SAMPLES], return_joints=j[:, N_SAMPLES:], node_names=np.asarray(NODE_NAMES),
        participant=np.asarray(parts), hand=np.full(n, "R"), trial=np.asarray(trials),
        bottle_index=np.full(n, -1), mirrored=np.zeros(n, bool),
        bottle=np.asarray(bottles, np.float32), mouth=np.asarray(mouths, np.float32),
        event_names=np.asarray(EVENT_NAMES),
        events=np.tile(np.array([0, 60, 150, 240, 300]), (n, 1)),
        phase_durations_s=np.tile(np.array([0.6, 1.8, 0.6], np.float32), (n, 1)),
        rate_hz=np.full(n, 100.0, np.float32), file=np.full(n, "<synthetic toy>"),
        source=np.asarray("toy"), synthetic=np.ones(n, bool), format_version=FORMAT_VERSION)
    checked = _validate(arrays, "<synthetic toy dataset>")
    checked["source"] = str(checked["source"])
    checked["format_version"] = int(checked["format_version"])
    return Dataset(**checked)
