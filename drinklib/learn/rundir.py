"""One run directory for every generator: the record fields all runs share
(:class:`RunFields`), one writer (:func:`write_run`), one loader of ``config.json`` and of the
weights (:func:`read_config_json`, :func:`load_state`, :func:`load_generator`) and one
deterministic-torch context (:func:`deterministic_torch`).

A run directory holds at least ``config.json`` (the record: the generator's own fields --
:class:`drinklib.learn.run.RunRecord` for the reach-conditioned models,
:class:`drinklib.learn.landmark_train.LandmarkRunRecord` for the landmark generator -- and the
shared ones below), ``model.pt`` (a ``state_dict``, read with ``weights_only=True``) and
``log.csv``. Everything read back is validated: a hand-edited file is refused with one line
naming the file and the key.
"""

from __future__ import annotations

import contextlib
import json
import math
import pickle
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from drinklib import __version__
from drinklib.errors import DataError
from drinklib.fileio import read_json, write_file_set
from drinklib.learn.settings import Float, Int, Rule, SettingError, check_keys, settings_from

CONFIG_FILE = "config.json"
WEIGHTS_FILE = "model.pt"
CONFIG_MAX_BYTES = 50_000_000
"""config.json holds trial ids and participant profiles: generous, but bounded."""
SCALE = Float(1e-4, 10.0)
"""A normalisation scale (metres per unit) a run may hold."""
SHARED_KEYS = (
    "library",
    "version",
    "condition",
    "data",
    "training_trials",
    "validation_trials",
    "test_trials",
    "best_epoch",
    "best_val_mm",
    "finished",
)
"""Top-level ``config.json`` keys every run has (each generator adds its own)."""


@contextlib.contextmanager
def deterministic_torch(threads: int = 1, device: str = "cpu", algorithms: bool = True):
    """Run the block with torch's deterministic algorithms (``algorithms``) and ``threads``
    intra-op threads on CPU, restoring both after: the same seed gives the same weights on any
    core count. cuBLAS refuses deterministic mode without CUBLAS_WORKSPACE_CONFIG, so off the
    CPU it only warns."""
    before = (
        torch.are_deterministic_algorithms_enabled(),
        torch.is_deterministic_algorithms_warn_only_enabled(),
        torch.get_num_threads(),
    )
    if algorithms:
        torch.use_deterministic_algorithms(True, warn_only=device != "cpu")
    if device == "cpu":
        torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.use_deterministic_algorithms(before[0], warn_only=before[1])
        torch.set_num_threads(before[2])


@dataclass(frozen=True)
class TrialSet:
    """Trials of one role in a run (training, validation or test).

    Attributes
    ----------
    index : tuple of int
        Indices into the run's training dataset.
    ids : tuple of str
        Their ``Dataset.trial_ids``.
    """

    index: tuple
    ids: tuple

    @classmethod
    def of(cls, index: np.ndarray, ids: np.ndarray) -> TrialSet:
        return cls(tuple(int(i) for i in index), tuple(str(i) for i in ids[index]))

    @classmethod
    def from_json(cls, obj, key: str = "trials", n_trials: int | None = None) -> TrialSet:
        """From the ``{"index": [...], "ids": [...]}`` object a run's ``config.json`` holds;
        SettingError naming ``key`` on a bad one (indices outside ``0..n_trials-1``, ids not
        strings, lengths that differ)."""
        hi = None if n_trials is None else n_trials - 1
        if not isinstance(obj, dict):
            raise SettingError(key, obj, '{"index": [...], "ids": [...]}')
        check_keys(obj, ("index", "ids"), key)
        Rule("list", item=Int(0, hi), max_len=10**6).check(f"{key}.index", obj.get("index"))
        Rule("list", item=Rule("str"), max_len=10**6).check(f"{key}.ids", obj.get("ids"))
        if len(obj["index"]) != len(obj["ids"]):
            raise SettingError(
                f"{key}.ids", f"{len(obj['ids'])} ids", f"one id per index ({len(obj['index'])})"
            )
        return cls(tuple(int(i) for i in obj["index"]), tuple(obj["ids"]))

    def to_json(self) -> dict:
        return {"index": list(self.index), "ids": list(self.ids)}

    def array(self) -> np.ndarray:
        """(N,) int64 indices."""
        return np.asarray(self.index, dtype=np.int64)


def get_checked(obj: dict, key: str, rule: Rule, prefix: str = ""):
    """``obj[key]`` checked by ``rule`` (SettingError naming ``prefix + key``; missing = None)."""
    if key not in obj and not rule.optional:
        raise SettingError(
            prefix + key, None, rule.expected(), problem=f"key {prefix + key!r} is missing"
        )
    value = obj.get(key)
    rule.check(prefix + key, value)
    return value


@dataclass(frozen=True, kw_only=True)
class RunFields:
    """The record fields every run shares.

    Attributes
    ----------
    data_path : str
        The training dataset as given (resolved).
    data_hash : str
        Its :func:`drinklib.prep.dataset.data_hash`.
    n_trials : int
    data_source : str
    synthetic : bool
        The training data were (partly) synthetic.
    training, validation, test : TrialSet
    best_epoch : int or None
    best_val_mm : float or None
        Validation MPJPE (mm) at the best epoch.
    finished : bool
    version : str
        drinklib version that trained it.
    """

    data_path: str
    data_hash: str
    n_trials: int
    data_source: str
    synthetic: bool
    training: TrialSet
    validation: TrialSet
    test: TrialSet
    best_epoch: int | None = None
    best_val_mm: float | None = None
    finished: bool = False
    version: str = __version__

    def shared_json(self, condition: str) -> dict:
        """The shared part of the ``config.json`` object."""
        return {
            "library": "drinklib",
            "version": self.version,
            "condition": condition,
            "data": {
                "path": self.data_path,
                "hash": self.data_hash,
                "n_trials": self.n_trials,
                "source": self.data_source,
                "synthetic": self.synthetic,
            },
            **{
                f"{k}_trials": getattr(self, k).to_json()
                for k in ("training", "validation", "test")
            },
            "best_epoch": self.best_epoch,
            "best_val_mm": self.best_val_mm,
            "finished": self.finished,
        }

    @staticmethod
    def fields_from_json(meta: dict) -> dict:
        """The shared fields of a ``config.json`` object, checked (SettingError naming the key)."""
        data = meta.get("data")
        if not isinstance(data, dict):
            raise SettingError(
                "data", data, "an object with path, hash, n_trials, source, synthetic"
            )
        check_keys(data, ("path", "hash", "n_trials", "source", "synthetic"), "data")
        n = get_checked(data, "n_trials", Int(1, 10**7), "data.")
        sets = {
            k: TrialSet.from_json(meta.get(f"{k}_trials"), f"{k}_trials", n)
            for k in ("training", "validation", "test")
        }
        if not sets["training"].index:
            raise SettingError("training_trials.index", [], "at least one training trial")
        return dict(
            data_path=get_checked(data, "path", Rule("str"), "data."),
            data_hash=get_checked(data, "hash", Rule("str"), "data."),
            n_trials=n,
            data_source=get_checked(data, "source", Rule("str"), "data."),
            synthetic=get_checked(data, "synthetic", Rule("bool"), "data."),
            **sets,
            best_epoch=get_checked(meta, "best_epoch", Int(0, 10**7, optional=True)),
            best_val_mm=get_checked(meta, "best_val_mm", Float(0.0, None, optional=True)),
            finished=get_checked(meta, "finished", Rule("bool")),
            version=get_checked(meta, "version", Rule("str")),
        )


MIN_TRIALS = 3
"""Trials a run needs outside the test set: 2 to train on (a batch), 1 to validate on."""


def check_split(ds, config) -> None:
    """Refuse, before anything is trained, a split that cannot train and validate: fewer than
    :data:`MIN_TRIALS` trials outside the held-out ones, or a ``val_fraction`` that leaves no
    training participant / trial (the rule of :func:`drinklib.prep.dataset.validation_split`).

    Raises
    ------
    DataError naming the dataset and, for the fraction, the key.
    """
    where = ds.path or "<in-memory dataset>"
    test = np.isin(ds.participant, config.holdout_participants)
    if config.holdout_bottles:
        test |= np.isin(ds.bottle_index, config.holdout_bottles)
    pool = np.flatnonzero(~test)
    if len(pool) < MIN_TRIALS:
        raise DataError(
            where,
            f"{len(pool)} trial(s) outside the held-out ones: too few for a "
            "training / validation split",
            expected=f"at least {MIN_TRIALS} (2 to train on, 1 to validate on)",
        )
    groups = len(set(ds.participant[pool].tolist()))
    units, what = (groups, "participants") if groups >= 3 else (len(pool), "trials")
    if max(1, int(round(config.val_fraction * units))) >= units:
        raise DataError(
            where,
            f"key 'val_fraction' is {config.val_fraction:g}: it validates on "
            f"all {units} {what} outside the held-out ones",
            expected="a fraction "
            f"that leaves {what} to train on (below {(units - 0.5) / units:.3f})",
        )


def parse_record(path, meta: dict, own_keys: tuple, parse) -> object:
    """``parse(meta)`` (a generator's record from its ``config.json`` object), with unknown
    top-level keys refused and every SettingError / bad value a DataError naming ``path``."""
    with settings_from(path):
        check_keys(meta, SHARED_KEYS + own_keys, "run config.json")
        return parse(meta)


def write_run(out_dir, record: dict, files: dict) -> list[Path]:
    """Write a run directory as one set: ``config.json`` (``record``, strict JSON: a NaN cannot
    be written) and ``files`` (name -> bytes or str). A kill or a full disk never leaves weights
    without the config that reads them."""
    text = json.dumps(record, indent=2, allow_nan=False)
    return write_file_set(out_dir, {CONFIG_FILE: text, **files})


def read_config_json(run_dir) -> tuple[dict, Path]:
    """The parsed ``run_dir/config.json`` object of any run and its path.

    Raises
    ------
    DataError
        Missing file, too large or too deeply nested, not UTF-8 JSON, or not a JSON object.
    """
    path = Path(run_dir) / CONFIG_FILE
    meta = read_json(path, what="config.json written by drinklib train", max_bytes=CONFIG_MAX_BYTES)
    if not isinstance(meta, dict):
        raise DataError(
            path,
            "not a valid run config (not a JSON object)",
            expected="config.json written by drinklib train",
        )
    return meta, path


def run_condition(run_dir) -> str:
    """The ``condition`` recorded in ``run_dir/config.json`` (``"reach"`` when absent).

    Raises
    ------
    DataError
        Missing or unparsable ``config.json``, or a condition that is not a string.
    """
    meta, path = read_config_json(run_dir)
    condition = meta.get("condition", "reach")
    if not isinstance(condition, str):
        raise DataError(
            path, f"key 'condition' is {json.dumps(condition)}", expected='"reach" or "landmarks"'
        )
    return condition


def load_torch_file(path: Path):
    """torch.load(weights_only=True) with a DataError naming ``path`` on a bad file."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "no such file", expected="a torch checkpoint")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except (
        RuntimeError,
        EOFError,
        OSError,
        ValueError,
        pickle.UnpicklingError,
        zipfile.BadZipFile,
    ) as exc:
        raise DataError(
            path,
            f"unreadable or truncated checkpoint ({type(exc).__name__}: "
            f"{str(exc).splitlines()[0] if str(exc) else ''})",
            expected="a file written by drinklib train",
        ) from exc


def check_state(state, path) -> None:
    """A ``state_dict`` as read from ``path``: tensors only, every float one finite, a
    ``scale`` buffer within :data:`SCALE`.

    Raises
    ------
    DataError naming the file and the key.
    """
    if not isinstance(state, dict):
        raise DataError(path, f"holds a {type(state).__name__}", expected="a state_dict")
    for key, value in state.items():
        if not isinstance(value, torch.Tensor):
            raise DataError(
                path, f"key {key!r} holds a {type(value).__name__}", expected="a tensor"
            )
        if value.is_floating_point() and not bool(torch.isfinite(value).all()):
            raise DataError(
                path,
                f"key {key!r} holds non-finite values (NaN or inf)",
                expected="finite weights and buffers",
            )
    if "scale" in state:
        scale = state["scale"]
        value = float(scale) if scale.numel() == 1 else math.nan
        if not SCALE.fits(value):
            raise DataError(
                path,
                f"key 'scale' is {value:g}",
                expected=f"a normalisation scale, {SCALE.expected()} m",
            )


def load_weights(model: torch.nn.Module, state: dict, path: Path) -> None:
    """Load ``state`` (checked by :func:`check_state`) into ``model``, strictly: a DataError
    naming ``path`` when the weights do not fit the configured architecture."""
    check_state(state, path)
    try:
        model.load_state_dict(state, strict=True)
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise DataError(
            path,
            f"weights do not fit the model in config.json ({str(exc).splitlines()[0]} ...)",
            expected="weights of the configured architecture",
        ) from exc


def load_state(model: torch.nn.Module, run_dir) -> Path:
    """``run_dir/model.pt`` into ``model`` (:func:`load_weights`), eval mode; returns the path."""
    weights = Path(run_dir) / WEIGHTS_FILE
    load_weights(model, load_torch_file(weights), weights)
    model.eval()
    return weights


def load_generator(run_dir):
    """Any run directory, loaded by its condition's loader: a
    :class:`~drinklib.learn.run.TrainedRun` (``"reach"``) or a
    :class:`~drinklib.learn.landmark_train.LandmarkRun` (``"landmarks"``).

    Raises
    ------
    DataError
        An unknown condition, or what the loader refuses (names the file).
    """
    from drinklib.learn.landmark_train import CONDITION, load_landmark_run
    from drinklib.learn.run import load_run

    loaders = {"reach": load_run, CONDITION: load_landmark_run}
    condition = run_condition(run_dir)
    if condition not in loaders:
        raise DataError(
            Path(run_dir) / CONFIG_FILE,
            f"key 'condition' is {condition!r}",
            expected="one of " + ", ".join(loaders),
        )
    return loaders[condition](run_dir)
