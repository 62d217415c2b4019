"""One validation home for every training setting: :class:`~drinklib.learn.run.TrainConfig`, the
model override (:class:`ModelOverride`) and :class:`~drinklib.learn.model.ModelConfig` as a
trained run records it, :class:`~drinklib.learn.landmark_train.LandmarkConfig` and the fields
every run record shares.

Each setting has one rule (:class:`Rule`: its type, finiteness and range); cross-field rules
follow (e.g. the model's frames must be those of the data contract). A config is checked when
it is built -- from Python, the CLI options, a ``--config`` JSON file or a run's
``config.json`` -- and a bad value raises :class:`SettingError` naming the key, the value and
what was expected; :func:`settings_from` turns it into a one-line
:class:`~drinklib.errors.DataError` naming the file (or the option) as well. Unknown keys are
refused, naming them (:func:`check_keys`).
"""

from __future__ import annotations

import contextlib
import json
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np
import torch

from drinklib.conventions import MODEL_INPUT_FRAMES, N_DRINK, N_NODES, N_SAMPLES
from drinklib.errors import DataError

MAX_EPOCHS = 100_000
"""Upper bound on ``epochs`` (and patience-like counts): a typo such as ``1e12`` would run until
killed."""
MAX_SIZE = 100_000
"""Upper bound on batch sizes and other counts a setting gives."""


class SettingError(DataError):
    """A setting holds a value its rule refuses.

    A DataError (exit 2 where nothing names the file: ``settings: key 'lr' is NaN; ...``);
    :func:`settings_from` / :meth:`at` name the file or option it came from instead.

    Attributes
    ----------
    key : str
        The setting (``"lr"``; a nested one as ``"model_config.channels"``).
    value : object
        The value given.
    expected : str
        What the rule accepts, in words.
    """

    def __init__(self, key: str, value, expected: str, problem: str | None = None):
        super().__init__(
            "settings", problem or f"key {key!r} is {value_text(value)}", expected=expected
        )
        self.key, self.value = key, value  # after DataError's own (key=None) fields

    def __reduce__(self):  # keep the fields across a process boundary (joblib workers)
        return (SettingError, (self.key, self.value, self.expected, self.problem))

    def nested(self, prefix: str) -> SettingError:
        """The same error for the key ``prefix.key`` (a setting inside an object)."""
        if not self.key:  # the object itself
            return SettingError(
                prefix,
                self.value,
                self.expected,
                problem=f"key {prefix!r} is {value_text(self.value)}",
            )
        key = f"{prefix}.{self.key}"
        problem = self.problem.replace(f"key {self.key!r}", f"key {key!r}", 1)
        return SettingError(key, self.value, self.expected, problem)

    def at(self, where) -> DataError:
        """This error as a DataError naming ``where`` (a file, or ``"option --x"``)."""
        return DataError(where, self.problem, expected=self.expected)


def value_text(value) -> str:
    """``value`` as the user wrote it (JSON), short."""
    try:
        text = json.dumps(value)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


@contextlib.contextmanager
def settings_from(where):
    """Turn a :class:`SettingError` raised inside the block into a DataError naming ``where``."""
    try:
        yield
    except SettingError as exc:
        raise exc.at(where) from None


def _integer(value) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


@dataclass(frozen=True)
class Rule:
    """What one setting accepts.

    ``kind``: ``"int"``, ``"float"`` (finite, ints accepted), ``"bool"``, ``"str"``,
    ``"choice"`` (one of ``choices``), ``"list"`` (of ``item``, at most ``max_len``); ``lo`` /
    ``hi`` bound numbers (``open_lo`` / ``open_hi`` exclude the bound); ``optional``: None
    (JSON null) accepted too.
    """

    kind: str
    lo: float | None = None
    hi: float | None = None
    open_lo: bool = False
    open_hi: bool = False
    choices: tuple = ()
    item: Rule | None = None
    max_len: int = 64
    optional: bool = False

    def expected(self) -> str:
        if self.kind == "choice":
            text = "one of " + ", ".join(map(str, self.choices))
        elif self.kind == "list":
            text = f"a list of at most {self.max_len} items, each {self.item.expected()}"
        elif self.kind in ("bool", "str"):
            text = {"bool": "true or false", "str": "a string"}[self.kind]
        else:
            text = "an integer" if self.kind == "int" else "a finite number"
            num = (lambda v: str(int(v))) if self.kind == "int" else (lambda v: f"{v:g}")
            lo = None if self.lo is None else f"{'>' if self.open_lo else '>='} {num(self.lo)}"
            hi = None if self.hi is None else f"{'<' if self.open_hi else '<='} {num(self.hi)}"
            text += " " + " and ".join(b for b in (lo, hi) if b) if (lo or hi) else ""
        return text + (" or null" if self.optional else "")

    def fits(self, value) -> bool:
        if value is None:
            return self.optional
        if self.kind == "bool":
            return isinstance(value, bool)
        if self.kind == "str":
            return isinstance(value, str)
        if self.kind == "choice":
            return isinstance(value, str) and value in self.choices
        if self.kind == "list":
            sequence = isinstance(value, (list, tuple)) or (
                isinstance(value, np.ndarray) and value.ndim == 1
            )
            return sequence and len(value) <= self.max_len and all(self.item.fits(v) for v in value)
        number = _integer(value) if self.kind == "int" else _real(value)
        if not number or not math.isfinite(value):
            return False
        return (self.lo is None or (value > self.lo if self.open_lo else value >= self.lo)) and (
            self.hi is None or (value < self.hi if self.open_hi else value <= self.hi)
        )

    def check(self, key: str, value) -> None:
        """SettingError naming ``key`` unless ``value`` fits."""
        if not self.fits(value):
            raise SettingError(key, value, self.expected())


def Int(lo=None, hi=None, **kw) -> Rule:  # noqa: N802 (reads as a type in the tables)
    return Rule("int", lo, hi, **kw)


def Float(lo=None, hi=None, **kw) -> Rule:  # noqa: N802
    return Rule("float", lo, hi, **kw)


def Choice(*choices, **kw) -> Rule:  # noqa: N802
    return Rule("choice", choices=choices, **kw)


FRACTION = Float(0.0, 1.0)
SEED = Int(0, 2**32 - 1)
EPOCHS = Int(1, MAX_EPOCHS)
LR = Float(0.0, 10.0, open_lo=True)
WEIGHT_DECAY = Float(0.0, 1.0)
VAL_FRACTION = Float(0.0, 1.0, open_lo=True, open_hi=True)
PARTICIPANTS = Rule("list", item=Rule("str"), max_len=10_000)
BOTTLES = Rule("list", item=Int(0, MAX_SIZE), max_len=10_000)
SMOOTHING = Float(0.0, 1000.0)
DROPOUT = Float(0.0, 1.0, open_hi=True)


def check_keys(values: Mapping, known, what: str) -> None:
    """SettingError naming the first key of ``values`` not in ``known`` (``what`` they are)."""
    for key in values:
        if key not in known:
            raise SettingError(
                str(key),
                None,
                f"one of the {what} keys: " + ", ".join(known),
                problem=f"unknown key {key!r}",
            )


def check_rules(obj, rules: dict) -> None:
    """Check every attribute of ``obj`` that ``rules`` (name -> Rule) names."""
    for key, rule in rules.items():
        rule.check(key, getattr(obj, key))


def normalise(obj, rules: dict) -> None:
    """Set each checked attribute of ``obj`` to its plain type: int, float, tuple for lists
    (numpy scalars and JSON lists become what the code and ``to_dict`` expect)."""
    for key, rule in rules.items():
        value = getattr(obj, key)
        if value is None or rule.kind in ("bool", "str", "choice"):
            continue
        if rule.kind == "list":
            cast = {"int": int, "float": float, "str": str}.get(rule.item.kind, lambda v: v)
            value = tuple(cast(v) for v in value)
        else:
            value = int(value) if rule.kind == "int" else float(value)
        setattr(obj, key, value)


def known_keys(cls) -> tuple:
    """The field names of dataclass ``cls``."""
    return tuple(f.name for f in fields(cls))


def strict_kwargs(cls, values, what: str) -> dict:
    """``values`` (a JSON object) as keyword arguments of dataclass ``cls``: an object whose keys
    are all fields of ``cls`` (SettingError naming an unknown key)."""
    if not isinstance(values, Mapping):
        raise SettingError(
            "",
            values,
            f"a JSON object of {what} keys",
            problem=f"holds {value_text(values)} ({type(values).__name__})",
        )
    check_keys(values, known_keys(cls), what)
    return dict(values)


# --- models (ModelConfig fields) ----------------------------------------------------------------


def model_rules() -> dict:
    """Rule per :class:`~drinklib.learn.model.ModelConfig` field."""
    from drinklib.learn.model import MODEL_NAMES, NORMS, TEMPLATES  # model imports this module

    size = Int(1, 1024)
    return {
        "name": Choice(*MODEL_NAMES),
        "input_frames": size,
        "output_frames": size,
        "rollout_steps": size,
        "n_nodes": size,
        "channels": Rule("list", item=Int(1, 4096), max_len=32),
        "decoder_layers": Int(1, 64),
        "encoder_dropout": DROPOUT,
        "decoder_dropout": DROPOUT,
        "decoder_kernel": Int(1, 31),
        "norm": Choice(*NORMS),
        "residual_output": Rule("bool"),
        "template": Choice(*TEMPLATES),
        "template_k": Int(0, MAX_SIZE),
        "template_trials": Int(0, MAX_SIZE),
        "dct_coefficients": Int(0, N_SAMPLES),
        "mlp_blocks": Int(1, 64),
        "texture": FRACTION,
    }


def check_model(cfg) -> None:
    """Every field of a ModelConfig ``cfg`` and its cross-field rules (any frame count)."""
    check_rules(cfg, model_rules())
    if len(cfg.channels) < 2 or cfg.channels[0] != 3 or cfg.channels[-1] != 3:
        raise SettingError(
            "channels",
            list(cfg.channels),
            "at least two channel counts, the first and last 3 (x, y, z)",
        )
    if cfg.decoder_kernel % 2 == 0:
        raise SettingError(
            "decoder_kernel", cfg.decoder_kernel, "an odd integer (same-size convolution)"
        )
    total = cfg.output_frames * cfg.rollout_steps
    if cfg.dct_coefficients > total:
        raise SettingError(
            "dct_coefficients",
            cfg.dct_coefficients,
            f"0 (frames) to output_frames * rollout_steps = {total}",
        )
    if cfg.name == "ar-stsgcn" and (cfg.template != "none" or cfg.dct_coefficients):
        raise SettingError(
            "template",
            cfg.template,
            "'none' and dct_coefficients 0 for "
            "ar-stsgcn (they apply to the one-pass models stsgcn-oneshot, simlpe)",
        )
    if cfg.texture and cfg.template == "none":
        raise SettingError(
            "texture",
            cfg.texture,
            "0: texture needs a template (the nearest drink's deviation from it)",
        )


def check_model_contract(cfg) -> None:
    """A model for the data contract: 30 input frames, 120 generated, 4 nodes."""
    for key, want in (("input_frames", MODEL_INPUT_FRAMES), ("n_nodes", N_NODES)):
        if getattr(cfg, key) != want:
            raise SettingError(key, getattr(cfg, key), f"{want} (the data contract)")
    if cfg.output_frames * cfg.rollout_steps != N_DRINK:
        raise SettingError(
            "output_frames",
            cfg.output_frames,
            f"output_frames * rollout_steps "
            f"(= {cfg.rollout_steps}) = {N_DRINK}, the drink frames of the "
            "data contract",
        )


def check_trained_model(cfg) -> None:
    """A model as a trained run records it: the contract, and a template bank of >= 1 trial."""
    check_model(cfg)
    check_model_contract(cfg)
    if cfg.template != "none":
        if cfg.template_k < 1:
            raise SettingError(
                "template_k",
                cfg.template_k,
                f"an integer >= 1 (template {cfg.template!r} averages template_k neighbours)",
            )
        if cfg.template_trials < cfg.template_k:
            raise SettingError(
                "template_trials",
                cfg.template_trials,
                f"an integer >= template_k = {cfg.template_k}",
            )


# --- the model override of a TrainConfig ---------------------------------------------------------

OVERRIDE_EXCLUDED = ("name", "template_k", "template_trials")
"""ModelConfig fields a :class:`ModelOverride` does not set: the name is ``TrainConfig.model``,
the template sizes are set by the trainer from the training trials."""


@dataclass(frozen=True)
class ModelOverride(Mapping):
    """The :class:`~drinklib.learn.model.ModelConfig` fields a TrainConfig sets (its
    ``model_config``); a field left None keeps ModelConfig's default.

    A read-only mapping of the fields set (``dict(override)``, ``override | {...}``), so it
    reads and writes as the JSON object ``config.json`` has always held.
    """

    input_frames: int | None = None
    output_frames: int | None = None
    rollout_steps: int | None = None
    n_nodes: int | None = None
    channels: tuple | None = None
    decoder_layers: int | None = None
    encoder_dropout: float | None = None
    decoder_dropout: float | None = None
    decoder_kernel: int | None = None
    norm: str | None = None
    residual_output: bool | None = None
    template: str | None = None
    dct_coefficients: int | None = None
    mlp_blocks: int | None = None
    texture: float | None = None

    def __post_init__(self):
        rules = model_rules()
        for f in fields(self):
            value = getattr(self, f.name)
            if value is not None:
                rules[f.name].check(f.name, value)
        if self.channels is not None:
            object.__setattr__(self, "channels", tuple(int(c) for c in self.channels))

    @classmethod
    def of(cls, value) -> ModelOverride:
        """From a mapping (a ``config.json`` object; unknown keys refused) or an override."""
        if isinstance(value, ModelOverride):
            return value
        return cls(**strict_kwargs(cls, value, "model_config"))

    def _given(self) -> dict:
        return {
            f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) is not None
        }

    def __repr__(self) -> str:
        return f"ModelOverride({self._given()})"

    def __getitem__(self, key):
        given = self._given()
        if key not in given:
            raise KeyError(key)
        return given[key]

    def __iter__(self):
        return iter(self._given())

    def __len__(self) -> int:
        return len(self._given())

    def __or__(self, other) -> ModelOverride:
        return ModelOverride.of({**self, **dict(other)})

    def to_dict(self) -> dict:
        """The JSON object (lists for tuples)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in self.items()}


# --- TrainConfig / LandmarkConfig -----------------------------------------------------------------


def train_rules() -> dict:
    """Rule per :class:`~drinklib.learn.run.TrainConfig` field (``model_config``: its own)."""
    from drinklib.learn.model import MODEL_NAMES

    return {
        "model": Choice(*MODEL_NAMES),
        "seed": SEED,
        "epochs": EPOCHS,
        "lr": LR,
        "weight_decay": WEIGHT_DECAY,
        "milestones": Rule("list", item=FRACTION, max_len=16),
        "gamma": Float(0.0, 1.0, open_lo=True),
        "batch_size": Int(1, MAX_SIZE),
        "patience": Int(0, MAX_EPOCHS),
        "holdout_participants": PARTICIPANTS,
        "holdout_bottles": BOTTLES,
        "val_fraction": VAL_FRACTION,
        "teacher_forcing": FRACTION,
        "teacher_forcing_epochs": Int(0, MAX_EPOCHS),
        "augment_yaw_deg": Float(0.0, 180.0),
        "augment_scale": Float(0.0, 0.5),
        "smooth_velocity": Rule("float", 0.0, 1000.0, optional=True),
        "smooth_acceleration": SMOOTHING,
        "device": Rule("str"),
        "threads": Int(1, 1024),
        "pretrain_data": Rule("str", optional=True),
    }


def check_train(cfg) -> None:
    """Every field of a TrainConfig ``cfg``, its device's spelling and its model override
    against the data contract."""
    check_rules(cfg, train_rules())
    try:
        torch.device(cfg.device)
    except RuntimeError:
        raise SettingError("device", cfg.device, "a torch device: cpu, cuda, cuda:1, mps") from None
    try:
        check_model(cfg.model_cfg())
        check_model_contract(cfg.model_cfg())
    except SettingError as exc:
        raise exc.nested("model_config") from None


def landmark_rules() -> dict:
    """Rule per :class:`~drinklib.learn.landmark_train.LandmarkConfig` field."""
    from drinklib.learn.landmarks import VARIANTS

    return {
        "variant": Choice(*VARIANTS),
        "dct_k": Int(1, N_SAMPLES),
        "embed": Int(1, 4096),
        "epochs": EPOCHS,
        "patience": Int(0, MAX_EPOCHS),
        "lr": LR,
        "weight_decay": WEIGHT_DECAY,
        "ridge_alpha": Float(0.0, 1e9),
        "duration_alpha": Rule("float", 0.0, 1e9, optional=True),
        "seed": SEED,
        "val_fraction": VAL_FRACTION,
        "holdout_participants": PARTICIPANTS,
        "holdout_bottles": BOTTLES,
        "texture": FRACTION,
    }


def check_device(device: str) -> None:
    """SettingError unless torch can use ``device`` here, naming what is available."""
    dev = torch.device(device)
    available = ["cpu"]
    if torch.cuda.is_available():
        available += ["cuda"] + [f"cuda:{i}" for i in range(torch.cuda.device_count())]
    mps = getattr(torch.backends, "mps", None)
    if mps is not None and mps.is_available():
        available.append("mps")
    ok = (
        dev.type == "cpu"
        or (
            dev.type == "cuda"
            and torch.cuda.is_available()
            and (dev.index is None or dev.index < torch.cuda.device_count())
        )
        or (dev.type == "mps" and "mps" in available)
    )
    if not ok:
        why = {
            "cuda": "torch.cuda.is_available() is False"
            if not torch.cuda.is_available()
            else f"torch.cuda.device_count() is {torch.cuda.device_count()}",
            "mps": "torch.backends.mps.is_available() is False",
        }.get(dev.type, "not supported")
        raise SettingError(
            "device",
            device,
            "an available device: " + ", ".join(available),
            problem=f"{device} requested but {why}",
        )
