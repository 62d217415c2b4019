"""The dataset NPZ contract (docs/architecture.md): save, load, validate, hash, split.

Splits (:func:`participant_splits`, :func:`bottle_splits`, :func:`validation_split`) are the one
split API, on scikit-learn's group splitters.

One NPZ holds N time-normalised drinking trials (see :mod:`drinklib.conventions`): ``joints``
(N, 150, 4, 3) in metres in the body frame (samples 0..29 the reach, 30..149 the drink) plus the
per-trial metadata of the contract table. :func:`save_dataset` validates every array before it
writes (atomically); :func:`load_dataset` validates again so a hand-edited or foreign file fails
with a :class:`~drinklib.errors.DataError` naming the file and the key.
"""

from __future__ import annotations

import hashlib
import zipfile
import zlib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from drinklib.conventions import (
    EVENT_NAMES,
    N_NODES,
    N_RETURN,
    N_SAMPLES,
    NODE_NAMES,
    TASK_EVENT_NAMES,
)
from drinklib.errors import DataError
from drinklib.fileio import atomic_write_npz
from drinklib.io.names import check_name, name_problem
from drinklib.prep.toy import toy_trials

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
    "task": ("U", ("N",), "U"),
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
    task : ndarray of str (N,)
        ``"drink"`` or ``"comb"`` (:data:`drinklib.conventions.TASK_EVENT_NAMES`); files written
        before the key existed load as ``"drink"``.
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
    task: np.ndarray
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
        ids = [
            f"{p}/{h}{t}" + (f"/b{b}" if b >= 0 else "")
            for p, h, t, b in zip(self.participant, self.hand, self.trial, self.bottle_index)
        ]
        return np.asarray(ids)

    def subset(self, index) -> Dataset:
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
    if "task" not in arrays and "joints" in arrays:
        # Files written before the task key held drinking trials only.
        arrays = {**arrays, "task": np.full(len(np.asarray(arrays["joints"])), "drink")}
    missing = [k for k in KEYS if k not in arrays]
    if missing:
        raise DataError(path, f"missing key(s) {missing}", expected=f"all of {list(KEYS)}")
    extra = [k for k in arrays if k not in _SPEC]
    if extra:
        raise DataError(path, f"unknown key(s) {extra}", expected=f"only {list(KEYS)}")
    n = None
    out = {}
    for key, (kind, shape, dtype) in _SPEC.items():
        out[key], n = _checked_array(path, key, np.asarray(arrays[key]), kind, shape, dtype, n)
    _check_labels(path, out)
    return out


def _checked_array(path, key: str, a: np.ndarray, kind: str, shape: tuple, dtype, n):
    """``(a cast to dtype, N)``: ``a`` checked for the key's dtype kind, shape (``"N"`` = the
    trial count, fixed by the first per-trial key: ``n``, or None before it) and finiteness."""
    if (
        a.dtype.kind != kind
        and not (kind == "f" and a.dtype.kind == "i")
        and not (kind == "i" and a.dtype.kind == "u")
    ):
        raise DataError(
            path,
            f"dtype {a.dtype} (kind {a.dtype.kind!r})",
            column=key,
            expected={"f": "float", "i": "integer", "b": "bool", "U": "str"}[kind],
        )
    if shape and shape[0] == "N":
        if a.ndim == 0:
            raise DataError(
                path,
                "scalar where a per-trial array belongs",
                column=key,
                expected=f"shape {shape}",
            )
        n = a.shape[0] if n is None else n
    want = tuple(n if s == "N" else s for s in shape)
    if a.shape != want:
        raise DataError(path, f"shape {a.shape}", column=key, expected=f"shape {want}")
    if kind == "f" and not np.isfinite(a).all():
        bad = np.argwhere(~np.isfinite(a))[0]
        raise DataError(
            path,
            f"non-finite value at index {tuple(int(i) for i in bad)}",
            column=key,
            expected="finite numbers",
        )
    return (a.astype(dtype) if dtype != "U" else a.astype(str)), n


def _check_labels(path, out: dict) -> None:
    """The names and labels of checked arrays: participant and hand names (never a path), the
    node names, known tasks with their event names, and the format version."""
    for key in ("participant", "hand"):  # names become output names: never a path
        for name in np.unique(out[key]).tolist():
            if name_problem(name) is not None:
                i = int(np.flatnonzero(out[key] == name)[0])
                check_name(path, name, column=f"{key}[{i}]", what=f"a {key} name")
    if tuple(out["node_names"]) != NODE_NAMES:
        raise DataError(
            path,
            f"node_names {list(out['node_names'])}",
            column="node_names",
            expected=str(list(NODE_NAMES)),
        )
    tasks = sorted(str(t) for t in set(out["task"]))
    unknown = [t for t in tasks if t not in TASK_EVENT_NAMES]
    if unknown:
        raise DataError(
            path, f"task {unknown[0]!r}", column="task", expected=f"one of {list(TASK_EVENT_NAMES)}"
        )
    for task in tasks:
        if tuple(out["event_names"]) != TASK_EVENT_NAMES[task]:
            raise DataError(
                path,
                f"event_names {out['event_names'].tolist()} for task {task!r}",
                column="event_names",
                expected=str(list(TASK_EVENT_NAMES[task])),
            )
    if int(out["format_version"]) != FORMAT_VERSION:
        raise DataError(
            path,
            f"format_version {int(out['format_version'])}",
            column="format_version",
            expected=str(FORMAT_VERSION),
        )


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
    atomic_write_npz(path, _validate(arrays, path))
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
    except (
        OSError,
        ValueError,
        EOFError,
        KeyError,
        zipfile.BadZipFile,
        zlib.error,
    ) as exc:  # damaged file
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
    for key in (
        "joints",
        "return_joints",
        "participant",
        "hand",
        "trial",
        "bottle_index",
        "mirrored",
    ):
        a = np.ascontiguousarray(getattr(ds, key))
        h.update(key.encode())
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


@dataclass(frozen=True)
class Split:
    """One held-out test set: participants and / or bottle grid positions never trained on.

    Attributes
    ----------
    name : str
        ``"ADL003"`` (one participant), ``"fold2"`` (a participant fold) or ``"bottle4"``.
    holdout_participants : tuple of str
    holdout_bottles : tuple of int
    test_index : ndarray of int
        The held-out trials' indices into the dataset the split was made on.
    """

    name: str
    holdout_participants: tuple = ()
    holdout_bottles: tuple = ()
    test_index: np.ndarray = field(
        default_factory=lambda: np.zeros(0, np.int64), repr=False, compare=False
    )


def participant_splits(ds: Dataset, n_folds: int | None = None) -> list[Split]:
    """Participant hold-out splits on scikit-learn's group splitters.

    ``n_folds`` None (or at least the number of participants): ``LeaveOneGroupOut``, one split
    per participant in sorted order; otherwise ``GroupKFold(n_folds)`` (deterministic: folds
    balanced by trial count, no shuffling, so nothing is tuned on the test folds).

    Returns
    -------
    list of Split, ``holdout_participants`` sorted.

    Raises
    ------
    DataError
        Fewer than two participants (nothing to hold out against).
    """
    parts = np.asarray(ds.participant)
    names = sorted(set(parts.tolist()))
    if len(names) < 2:
        raise DataError(
            ds.path or "<in-memory dataset>",
            f"{len(names)} participant(s)",
            column="participant",
            expected="at least 2 participants to hold out",
        )
    from sklearn.model_selection import GroupKFold, LeaveOneGroupOut  # only where splits are made

    loo = n_folds is None or n_folds >= len(names)
    splitter = LeaveOneGroupOut() if loo else GroupKFold(n_splits=n_folds)
    out = []
    for _, test in splitter.split(parts, groups=parts):
        held = tuple(sorted(set(parts[test].tolist())))
        out.append(
            Split(name=held[0] if loo else "", holdout_participants=held, test_index=np.sort(test))
        )
    if loo:
        return sorted(out, key=lambda s: s.name)
    out.sort(key=lambda s: s.holdout_participants)
    return [replace(s, name=f"fold{i + 1}") for i, s in enumerate(out)]


def bottle_splits(ds: Dataset) -> list[Split]:
    """One split per bottle grid position held out (``LeaveOneGroupOut`` over ``bottle_index``;
    the synthetic 2-by-3 grid protocol, the paper's unseen-bottle test).

    Raises
    ------
    DataError
        The dataset has no bottle grid (all ``bottle_index`` -1).
    """
    grid = np.flatnonzero(ds.bottle_index >= 0)
    if not len(grid):
        raise DataError(
            ds.path or "<in-memory dataset>",
            "no bottle grid positions",
            column="bottle_index",
            expected="bottle indices >= 0",
        )
    from sklearn.model_selection import LeaveOneGroupOut  # only where splits are made

    bottles = ds.bottle_index[grid]
    out = []
    for _, test in LeaveOneGroupOut().split(grid, groups=bottles):
        b = int(bottles[test[0]])
        out.append(
            Split(
                name=f"bottle{b}",
                holdout_bottles=(b,),
                test_index=np.flatnonzero(ds.bottle_index == b),
            )
        )
    return sorted(out, key=lambda s: s.holdout_bottles)


def validation_split(
    ds: Dataset, pool: np.ndarray, fraction: float, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """Training / validation indices within ``pool`` (the trials not held out for testing).

    With at least 3 participants in the pool: ``GroupShuffleSplit`` by participant,
    ``max(1, round(fraction * participants))`` of them validate; otherwise ``ShuffleSplit`` of
    the trials (at least one). Seeded by ``seed``.

    Parameters
    ----------
    ds : Dataset
    pool : ndarray of int, indices into ``ds``.
    fraction : float
    seed : int

    Returns
    -------
    (train_index, val_index) : sorted int arrays into ``ds``.
    """
    from sklearn.model_selection import (
        GroupShuffleSplit,
        ShuffleSplit,
    )  # only where splits are made

    pool = np.asarray(pool, dtype=np.int64)
    if len(pool) < 2:
        return np.sort(pool), np.zeros(0, np.int64)
    groups = ds.participant[pool]
    n_groups = len(set(groups.tolist()))
    if n_groups >= 3:
        n_val = max(1, int(round(fraction * n_groups)))
        splitter = GroupShuffleSplit(n_splits=1, test_size=n_val, random_state=seed)
        tr, va = next(splitter.split(pool, groups=groups))
        return np.sort(pool[tr]), np.sort(pool[va])
    n_val = max(1, int(round(fraction * len(pool))))
    tr, va = next(ShuffleSplit(n_splits=1, test_size=n_val, random_state=seed).split(pool))
    return np.sort(pool[tr]), np.sort(pool[va])


def split_trials(ds: Dataset, config) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Train / validation / test trial indices for a training ``config``.

    ``config`` is any run config with ``holdout_participants``, ``holdout_bottles``,
    ``val_fraction`` and ``seed`` (:class:`drinklib.learn.run.TrainConfig`,
    :class:`drinklib.learn.landmark_train.LandmarkConfig`). Test = held-out participants or
    bottles; validation = ``val_fraction`` of the remaining participants, or of the remaining
    trials when fewer than 3 participants remain (:func:`validation_split`, seeded with
    ``config.seed``).

    Returns
    -------
    (train_index, val_index, test_index) : sorted int arrays into ``ds``.

    Raises
    ------
    DataError
        A held-out participant is not in the data, or no training trials are left.
    """
    where = ds.path or "<in-memory dataset>"
    present = set(ds.participant.tolist())
    absent = [p for p in config.holdout_participants if p not in present]
    if absent:
        raise DataError(
            where,
            f"held-out participant(s) {absent} not in the data",
            column="participant",
            expected=f"some of {sorted(present)}",
        )
    test = np.isin(ds.participant, config.holdout_participants)
    if config.holdout_bottles:
        test |= np.isin(ds.bottle_index, config.holdout_bottles)
    train_idx, val_idx = validation_split(
        ds, np.flatnonzero(~test), config.val_fraction, config.seed
    )
    if len(train_idx) == 0:
        raise DataError(
            where,
            "no training trials left after hold-out and validation split",
            expected="at least one training trial",
        )
    return train_idx, val_idx, np.flatnonzero(test)


def toy_dataset(
    rng: np.random.Generator,
    n_participants: int = 4,
    trials_per_participant: int = 6,
) -> Dataset:
    """A SYNTHETIC stand-in dataset of smooth arm-like drinking curves (for tests and smoke runs).

    Not human data and not the paper's protocol (that is :mod:`drinklib.synth.protocol`): each
    trial is a shoulder at the origin, a hand that reaches to a random bottle on a desk, lifts to a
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
    joints, parts, trials, bottles, mouths = toy_trials(rng, n_participants, trials_per_participant)
    j = np.asarray(joints, dtype=np.float32)
    n = len(j)
    arrays = dict(
        joints=j[:, :N_SAMPLES],
        return_joints=j[:, N_SAMPLES:],
        node_names=np.asarray(NODE_NAMES),
        participant=np.asarray(parts),
        hand=np.full(n, "R"),
        trial=np.asarray(trials),
        bottle_index=np.full(n, -1),
        mirrored=np.zeros(n, bool),
        bottle=np.asarray(bottles, np.float32),
        mouth=np.asarray(mouths, np.float32),
        event_names=np.asarray(EVENT_NAMES),
        events=np.tile(np.array([0, 60, 150, 240, 300]), (n, 1)),
        phase_durations_s=np.tile(np.array([0.6, 1.8, 0.6], np.float32), (n, 1)),
        rate_hz=np.full(n, 100.0, np.float32),
        file=np.full(n, "<synthetic toy>"),
        source=np.asarray("toy"),
        synthetic=np.ones(n, bool),
        format_version=FORMAT_VERSION,
    )
    checked = _validate(arrays, "<synthetic toy dataset>")
    checked["source"] = str(checked["source"])
    checked["format_version"] = int(checked["format_version"])
    return Dataset(**checked)
