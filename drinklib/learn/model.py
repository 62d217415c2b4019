"""The drinking models: STS-GCN (Sofianos et al., ICCV 2021), its autoregressive drinking variant
(Lee & Spiers), the one-shot ablation and the siMLPe peer, on one metres-in / metres-out base.

One readable file, in the spirit of nanoGPT. Tensor layout follows the STS-GCN reference:
``x: (B, C, T, V)``, C = 3 coordinates, T frames, V = 4 arm nodes (``NODE_NAMES``).

* :class:`SpaceTimeGraphConv` — learned spatial A (T, V, V) and temporal B (V, T, T)
  adjacencies, no normalisation or softmax, initialised uniform in +-1/sqrt(size).
* :class:`EncoderLayer` — residual (1x1 conv + norm when channels change), graph conv, 1x1 conv,
  norm, Dropout(0.1), add residual, PReLU; four of them, channels 3->64->32->64->3.
* :class:`DecoderLayer` — "TCN": time as channels, Conv2d 3x3 'same' over (C, V), norm, PReLU;
  the first maps T_in -> T_out frames, later ones add a residual; five, as the paper says.
* :class:`STSGCN` — encoder + decoder, T_in -> T_out frames in one pass (these four layers are
  in :mod:`drinklib.learn.stsgcn`).
* :class:`ARSTSGCN` — the paper's model: a 30 -> 30 STS-GCN rolled out 4 times (the last 30
  frames, input or generated, are the next input) to the 120-frame drink.
* :class:`OneShotSTSGCN` — the same encoder, a decoder predicting 120 frames at once.
* :class:`SiMLPe` — the MLP network of :mod:`drinklib.learn.simlpe` (Guo et al. 2023).

Departures from the reference, switchable in :class:`ModelConfig` (``norm="batch",
residual_output=False`` is the reference network; :func:`drinklib.learn.run.paper_config`):
``norm`` (BatchNorm trains each rollout step on its own batch statistics but generates with
running averages of all four, and the generated drinks diverged to metres of validation MPJPE
on UE-ADL; per-trial or no normalisation behaves alike in training and inference),
``residual_output`` (the output is added to the last input frame, keeping chunks continuous),
and, for the one-pass models, ``template`` (predict the residual over the k-NN template of the
training drinks, :meth:`DrinkingModel.template`) and ``dct_coefficients`` (output projected on
the lowest DCT frequencies, so jitter cannot be expressed) and ``texture`` (at generation, a
share of the nearest demonstration's deviation from the template is added back: the average that
minimises the error is smoother and smaller than any person's drink).

Normalisation (buffers stored with the model, so ``generate`` works in metres): positions minus
the shoulder of the first input frame (known at test time), divided by one scalar ``scale`` (m),
the RMS distance of all training joints from that origin. One scalar keeps the MPJPE isotropic.
"""

from __future__ import annotations

import weakref
from dataclasses import asdict, dataclass

import torch
from torch import nn

from drinklib.conventions import MODEL_INPUT_FRAMES, MODEL_OUTPUT_FRAMES, N_NODES, ROLLOUT_STEPS
from drinklib.learn.settings import check_model, model_rules, normalise
from drinklib.learn.simlpe import SiMLPeNet, dct_matrix
from drinklib.learn.stsgcn import (
    STSGCN,
    DecoderLayer,
    EncoderLayer,
    SpaceTimeGraphConv,
    hooked,
    module_call_needed,
    one_sample_kernels,
)

MODEL_NAMES = ("ar-stsgcn", "stsgcn-oneshot", "simlpe")
NORMS = ("batch", "group", "none")
TEMPLATES = ("none", "mean", "knn", "knn-scaled")


def check_texture(value) -> None:
    """ValueError unless ``value`` is a texture weight: a number (not a bool) in [0, 1]."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
        raise ValueError(f"texture {value!r}; expected a number in [0, 1]")


@dataclass
class ModelConfig:
    """Architecture of an STS-GCN drinking model.

    Attributes
    ----------
    name : str
        ``"ar-stsgcn"`` (autoregressive, the paper) or ``"stsgcn-oneshot"`` (ablation).
    input_frames : int
        T, frames of the observed reach fed to the encoder (30).
    output_frames : int
        K, frames one decoder pass produces for the AR model (30).
    rollout_steps : int
        Autoregressive steps (4 -> 120 frames); the one-shot model predicts
        ``output_frames * rollout_steps`` frames in one pass.
    n_nodes : int
        V, graph nodes (4: shoulder, elbow, wrist, hand).
    channels : tuple of int
        Encoder channel sequence, 3 -> 64 -> 32 -> 64 -> 3 in the reference.
    decoder_layers : int
        TCN decoder layers (five in the paper).
    encoder_dropout, decoder_dropout : float
        Dropout in encoder (0.1, reference) and decoder (0.0, reference default) layers.
    decoder_kernel : int
        Square kernel of the decoder Conv2d (3).
    norm : str
        ``"batch"`` (BatchNorm2d, the reference), ``"group"`` (GroupNorm, one group: per-trial
        statistics) or ``"none"`` (see the module docstring for why not BatchNorm).
    residual_output : bool
        Add the last input frame to the decoder output, so the network predicts displacements
        from the current pose (Martinez et al. 2017's residual connection). Not in the STS-GCN
        reference (False reproduces it); with the autoregressive rollout it keeps the four steps
        continuous and stable (`docs/studies.md`).
    template : str
        One-pass models only. ``"none"``; ``"mean"`` / ``"knn"``: the network predicts the
        residual over the mean displacement from the grasp pose of all / the ``template_k``
        training drinks whose reaches are closest (:class:`drinklib.learn.baselines.KNNTemplate`);
        ``"knn-scaled"``: the same with arm-length-normalised displacements rescaled by the
        trial's arm length (body-size normalisation).
    template_k, template_trials : int
        Neighbours and bank size; set by the trainer from the training trials (``"mean"``:
        k = all of them; ``"knn"``: chosen by leave-one-participant-out inside them).
    dct_coefficients : int
        One-pass models only. 0: the network outputs frames; K > 0: its output is projected on
        the K lowest frequencies of an orthonormal DCT-II over the 120 frames (as LTD / siMLPe
        predict DCT coefficients), so frame-to-frame jitter cannot be expressed.
    mlp_blocks : int
        Temporal blocks of the siMLPe network (``name="simlpe"``).
    texture : float
        Template models only, in [0, 1]: weight of the nearest bank drink's deviation from the
        k-NN template (:meth:`DrinkingModel.template`), added at generation and not in
        training. 0 gives the error-optimal output, an average smoother and smaller than any
        person's drink; 1 restores the full individual variation of the nearest demonstration.
        Chosen by :func:`drinklib.studies.crossval.nested_texture_selection`.
    """

    name: str = "ar-stsgcn"
    input_frames: int = MODEL_INPUT_FRAMES
    output_frames: int = MODEL_OUTPUT_FRAMES
    rollout_steps: int = ROLLOUT_STEPS
    n_nodes: int = N_NODES
    channels: tuple = (3, 64, 32, 64, 3)
    decoder_layers: int = 5
    encoder_dropout: float = 0.1
    decoder_dropout: float = 0.0
    decoder_kernel: int = 3
    norm: str = "none"
    residual_output: bool = True
    template: str = "none"
    template_k: int = 0
    template_trials: int = 0
    dct_coefficients: int = 0
    mlp_blocks: int = 6
    texture: float = 0.0

    def __post_init__(self):
        # A run config is user input (config.json): every field is checked before any tensor is
        # shaped with it, in the one home of the settings' rules (drinklib.learn.settings).
        check_model(self)
        normalise(self, model_rules())

    @property
    def total_frames(self) -> int:
        """Frames the model generates: ``output_frames * rollout_steps`` (120)."""
        return self.output_frames * self.rollout_steps

    def to_dict(self) -> dict:
        d = asdict(self)
        d["channels"] = list(self.channels)
        return d


class DrinkingModel(nn.Module):
    """Common part of every variant: normalisation, template, output basis; metres in / out.

    Buffers: ``scale`` () metres per normalised unit (see the module docstring); with a
    template (``ModelConfig.template``), ``bank_reach`` (N, 3 * 30 * V) and ``bank_drink``
    (N, 3, 120, V): the training reaches and their drinks' displacements from the grasp pose, in
    model units (divided by the trial's arm length for ``"knn-scaled"``), set by the trainer
    with :meth:`set_template`.

    Subclasses define ``forward(x, target=None, teacher_forcing=0.0, generator=None,
    ops=None, exclude=None) -> (B, 3, 120, V)`` in model space.
    """

    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        self.register_buffer("scale", torch.tensor(1.0))
        if config.template != "none":
            v, t_in, t_out = config.n_nodes, config.input_frames, config.total_frames
            self.register_buffer("bank_reach", torch.zeros(config.template_trials, 3 * t_in * v))
            self.register_buffer("bank_drink", torch.zeros(config.template_trials, 3, t_out, v))
        if config.dct_coefficients:
            basis = dct_matrix(config.total_frames)[: config.dct_coefficients]
            # Projection onto the lowest DCT frequencies: derived, so not saved with the weights.
            self.register_buffer("low_pass", basis.T @ basis, persistent=False)

    def set_normalisation(self, scale: float) -> None:
        """Set the metres-per-unit scale (computed from the training trials by the trainer)."""
        self.scale.fill_(float(scale))

    def set_template(self, reach: torch.Tensor, drink: torch.Tensor) -> None:
        """Fill the template bank from the training trials (after :meth:`set_normalisation`).

        Parameters
        ----------
        reach : Tensor (N, 30, V, 3), drink : Tensor (N, 120, V, 3)
            The training trials, metres, body frame; N = ``config.template_trials``.
        """
        x, _, y = self.to_model_space(reach, drink)
        disp = y - x[:, :, -1:]
        if self.config.template == "knn-scaled":
            disp = disp / arm_length(x)[:, None, None, None]
        self.bank_reach.copy_(x.reshape(len(x), -1))
        self.bank_drink.copy_(disp)

    def _neighbours(self, x: torch.Tensor, exclude: torch.Tensor | None = None) -> torch.Tensor:
        """(B, k) bank rows of the ``template_k`` closest reaches, nearest first."""
        flat, bank = x.reshape(len(x), -1), self._buffers["bank_reach"]
        if torch.is_inference_mode_enabled() and len(bank) > 25:
            d = _bank_distances(bank, self, flat)
        else:
            d = torch.cdist(flat, bank)
        if exclude is not None:
            d = d.scatter(1, exclude[:, None], float("inf"))
        k = min(self.config.template_k, self.config.template_trials - (exclude is not None))
        return torch.topk(d, k, dim=1, largest=False).indices

    def _gain(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 1, 1, 1) factor from bank to trial units: the arm length for ``"knn-scaled"``."""
        if self.config.template == "knn-scaled":
            return arm_length(x)[:, None, None, None]
        return torch.ones(len(x), 1, 1, 1, dtype=x.dtype)

    def template(
        self, x: torch.Tensor, exclude: torch.Tensor | None = None, texture: float = 0.0
    ) -> torch.Tensor:
        """The k-NN (or mean) template displacement for normalised reaches.

        Parameters
        ----------
        x : Tensor (B, 3, 30, V), model space.
        exclude : Tensor (B,) of int, optional
            Bank row of each trial itself (training: a trial is not its own neighbour).
        texture : float
            Share of the nearest bank drink's deviation from the k-NN mean added back
            (``ModelConfig.texture``; generation only): the neighbours' mean plus ``texture``
            times (nearest - mean). Adds nothing where all neighbours move alike.

        Returns
        -------
        Tensor (B, 3, 120, V), model units: the mean displacement from the grasp pose of the
        ``template_k`` bank trials with the closest reaches (times the trial's arm length for
        ``"knn-scaled"``). The same as :class:`drinklib.learn.baselines.KNNTemplate`.
        """
        rows = self._neighbours(x, exclude)
        bank = self._buffers["bank_drink"]
        picked = bank.index_select(0, rows.reshape(-1)).view(rows.shape + bank.shape[1:])
        out = picked.mean(dim=1)
        if texture:
            out = out + texture * (picked[:, 0] - out)
        return out * self._gain(x)

    def compose(
        self,
        x: torch.Tensor,
        y: torch.Tensor,
        exclude: torch.Tensor | None = None,
        texture: float = 0.0,
    ) -> torch.Tensor:
        """Network output -> drink: low-pass ``y`` (DCT basis), add grasp pose and template.

        x : (B, 3, 30, V) normalised reach; y : (B, 3, 120, V) network output; ``exclude`` and
        ``texture`` as in :meth:`template`. Returns (B, 3, 120, V) normalised positions.
        """
        if self.config.dct_coefficients:  # einsum("bctv,ts->bcsv", y, low_pass), as its bmm
            b, c, t, v = y.shape
            low_pass = self._buffers["low_pass"]
            y = torch.bmm(y.transpose(2, 3).reshape(1, b * c * v, t), low_pass[None])
            y = y.view(b, c, v, -1).transpose(2, 3)
        if self.config.residual_output:
            y = y + x[:, :, -1:]
        if self.config.template != "none":
            y = y + self.template(x, exclude, texture)
        return y

    def to_model_space(self, reach: torch.Tensor, seq: torch.Tensor | None = None):
        """Body-frame metres -> normalised (B, 3, T, V).

        Parameters
        ----------
        reach : Tensor (B, T_in, V, 3)
            Observed reach, metres, body frame; its first-frame shoulder is the origin.
        seq : Tensor (B, T, V, 3), optional
            Another sequence of the same trials (e.g. the true drink) to normalise alike.

        Returns
        -------
        x : Tensor (B, 3, T_in, V), origin : Tensor (B, 1, 1, 3) metres, and, if ``seq`` was
        given, its normalised (B, 3, T, V) as a third element.
        """
        origin = reach[:, :1, :1, :]
        scale = self._buffers["scale"]
        x = ((reach - origin) / scale).permute(0, 3, 1, 2)
        if seq is None:
            return x, origin
        return x, origin, ((seq - origin) / scale).permute(0, 3, 1, 2)

    def to_metres(self, y: torch.Tensor, origin: torch.Tensor) -> torch.Tensor:
        """Normalised (B, 3, T, V) -> body-frame metres (B, T, V, 3)."""
        return y.permute(0, 2, 3, 1) * self._buffers["scale"] + origin

    def operators(self) -> list[torch.Tensor] | None:
        """Precomputed graph-conv operators for one inference call (None: nothing to cache)."""
        return None

    def generate(self, reach: torch.Tensor, texture: float | None = None) -> torch.Tensor:
        """Generate the drink from the observed reach (eval mode, inference mode).

        The graph-conv operators (:meth:`operators`) are computed once per call and passed down
        explicitly, not once per rollout step; the result is bitwise the same as
        ``self(x, texture=...)`` in eval mode (the texture enters through :meth:`template`).

        Parameters
        ----------
        reach : Tensor (B, 30, 4, 3)
            Reach-to-grasp, metres, body frame.
        texture : float, optional
            Overrides ``config.texture`` (e.g. to trace the accuracy/naturalness trade-off with
            one set of weights); a template model is needed for a non-zero value.

        Returns
        -------
        Tensor (B, 120, 4, 3): the drinking trajectory, metres, body frame.
        """
        was_training = self.training
        if was_training:
            self.eval()
        try:
            with torch.inference_mode(), one_sample_kernels(len(reach)):
                x, origin = self.to_model_space(reach)
                weight = self.config.texture if texture is None else float(texture)
                if weight and self.config.template == "none":
                    raise ValueError("texture needs a template model")
                extra = {"texture": weight} if weight else {}
                call = self if hooked(self) else self.forward
                y = self.to_metres(call(x, ops=self.operators(), **extra), origin)
        finally:
            if was_training:
                self.train()
        return y

    def embed(self, x: torch.Tensor) -> torch.Tensor:
        """Encoder latent of normalised input. x: (B, 3, 30, V) -> (B, 3, 30, V) (STS-GCN only)."""
        return self.net.embed(x)

    def adjacencies(self) -> list[dict[str, torch.Tensor]]:
        """Learned adjacencies, one dict per encoder layer (STS-GCN only).

        Returns
        -------
        list of {"spatial": (T, V, V), "temporal": (V, T, T)} detached tensors.
        """
        return [
            {"spatial": layer.gcn.A.detach().clone(), "temporal": layer.gcn.B.detach().clone()}
            for layer in self.net.encoder
        ]


class ARSTSGCN(DrinkingModel):
    """The paper's autoregressive STS-GCN: a 30 -> 30 network rolled out ``rollout_steps`` times.

    The input of step k+1 is the last ``input_frames`` frames of [input, generated so far]; with
    T = K = 30 that is exactly the previous step's output.
    """

    def __init__(self, config: ModelConfig):
        super().__init__(config)
        self.net = STSGCN(config, config.output_frames)

    def operators(self) -> list[torch.Tensor]:
        return self.net.operators()

    def forward(
        self,
        x: torch.Tensor,
        target: torch.Tensor | None = None,
        teacher_forcing: float = 0.0,
        generator: torch.Generator | None = None,
        ops: list[torch.Tensor] | None = None,
        exclude: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Roll out the drink in model space.

        Parameters
        ----------
        x : Tensor (B, 3, 30, V)
            Normalised reach.
        target : Tensor (B, 3, 120, V), optional
            Normalised true drink, used for scheduled sampling only.
        teacher_forcing : float
            Probability, per trial and step, that the next input is the true window instead of
            the generated one (scheduled sampling, Bengio et al. 2015). 0 = pure rollout.
        generator : torch.Generator, optional
            Source of the scheduled-sampling coin flips (seeded by the trainer).
        ops : list of Tensor, optional
            :meth:`STSGCN.operators`, computed once for all rollout steps.
        exclude : ignored (the AR model has no template).

        Returns
        -------
        Tensor (B, 3, 120, V): the generated drink, normalised; gradients flow through the whole
        rollout.
        """
        cfg = self.config
        window, outputs = x, []
        net = self._modules["net"]
        call = net if module_call_needed(net) else net.forward
        for step in range(cfg.rollout_steps):
            y = call(window, ops)
            if cfg.residual_output:
                y = y + window[:, :, -1:]
            outputs.append(y)
            seq = torch.cat([window, y], dim=2)[:, :, -cfg.input_frames :]
            if target is not None and teacher_forcing > 0.0 and step < cfg.rollout_steps - 1:
                stop = (step + 1) * cfg.output_frames
                true = torch.cat([x, target[:, :, :stop]], dim=2)[:, :, -cfg.input_frames :]
                use_true = torch.rand(x.shape[0], 1, 1, 1, generator=generator) < teacher_forcing
                seq = torch.where(use_true.to(x.device), true, seq)
            window = seq
        return torch.cat(outputs, dim=2)


class OneShotSTSGCN(DrinkingModel):
    """The same encoder, a decoder that predicts all 120 frames in one pass (then
    :meth:`compose`)."""

    def __init__(self, config: ModelConfig):
        super().__init__(config)
        self.net = STSGCN(config, config.total_frames)

    def operators(self) -> list[torch.Tensor]:
        return self.net.operators()

    def forward(
        self,
        x: torch.Tensor,
        target: torch.Tensor | None = None,
        teacher_forcing: float = 0.0,
        generator: torch.Generator | None = None,
        ops: list[torch.Tensor] | None = None,
        exclude: torch.Tensor | None = None,
        texture: float = 0.0,
    ) -> torch.Tensor:
        """x: (B, 3, 30, V) normalised -> (B, 3, 120, V); ``target`` etc. are ignored (no rollout).

        ``exclude``: (B,) template-bank rows of the trials themselves (training only);
        ``texture``: see :meth:`DrinkingModel.template` (generation only).
        """
        net = self._modules["net"]
        y = net(x, ops) if module_call_needed(net) else net.forward(x, ops)
        return self.compose(x, y, exclude, texture)


class SiMLPe(DrinkingModel):
    """siMLPe (:mod:`drinklib.learn.simlpe`) in one pass, then :meth:`compose`."""

    def __init__(self, config: ModelConfig):
        super().__init__(config)
        self.mlp = SiMLPeNet(
            config.input_frames, config.total_frames, config.n_nodes, config.mlp_blocks
        )

    def forward(
        self,
        x: torch.Tensor,
        target: torch.Tensor | None = None,
        teacher_forcing: float = 0.0,
        generator: torch.Generator | None = None,
        ops: list[torch.Tensor] | None = None,
        exclude: torch.Tensor | None = None,
        texture: float = 0.0,
    ) -> torch.Tensor:
        """x: (B, 3, 30, V) normalised -> (B, 3, 120, V); ``target`` etc. are ignored;
        ``exclude`` and ``texture`` as in :meth:`DrinkingModel.template`."""
        return self.compose(x, self.mlp(x), exclude, texture)


def arm_length(x: torch.Tensor) -> torch.Tensor:
    """Arm length per trial in model units: sum over segments of the median length over frames.

    x : (B, 3, T, V) -> (B,). The torch twin of :func:`drinklib.learn.baselines.arm_length`.
    """
    seg = torch.linalg.vector_norm(torch.diff(x, dim=3), dim=1)  # (B, T, V - 1)
    return _median(seg, dim=1).sum(dim=1)  # numpy's median (mean of the middle two)


def _median(a: torch.Tensor, dim: int) -> torch.Tensor:
    """``a.quantile(0.5, dim)`` bit for bit (the middle two sorted values, ``torch.lerp``
    half way, as quantile interpolates), without quantile's general machinery."""
    n = a.shape[dim]
    s = a.sort(dim=dim).values
    if n == 0 or bool(torch.isnan(s.select(dim, -1)).any()):
        return a.quantile(0.5, dim=dim)  # quantile's own empty / NaN rules
    return torch.lerp(s.select(dim, (n - 1) // 2), s.select(dim, n // 2), 0.5)


_BANKS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""Model -> (bank key, padded bank) for :func:`_bank_distances` (the bank's half of cdist)."""


def _bank_distances(bank: torch.Tensor, model: DrinkingModel, flat: torch.Tensor) -> torch.Tensor:
    """``torch.cdist(flat, bank)`` bit for bit, for ``model``'s template bank of more than 25
    rows (where cdist takes its matrix-product route: ``|a|^2 - 2 a.b + |b|^2``, clamped at 0):
    the bank's half of that product is kept while the bank is unchanged (same storage and
    version counter), so a call pads only the queries."""
    key = (bank.data_ptr(), bank._version, bank.shape)
    kept = _BANKS.get(model)
    if kept is None or kept[0] != key:
        norm = bank.pow(2).sum(-1, True)
        kept = _BANKS[model] = (key, torch.cat([bank, torch.ones_like(norm), norm], -1))
    norm = flat.pow(2).sum(-1, True)
    padded = torch.cat([flat.mul(-2), norm, torch.ones_like(norm)], -1)
    return padded.matmul(kept[1].mT).clamp_min_(0).sqrt_()


def build_model(config: ModelConfig) -> DrinkingModel:
    """The model ``config.name`` names, freshly initialised (uses torch's global RNG)."""
    return {"ar-stsgcn": ARSTSGCN, "stsgcn-oneshot": OneShotSTSGCN, "simlpe": SiMLPe}[config.name](
        config
    )


def count_parameters(model: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


def mpjpe(pred: torch.Tensor, true: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """Mean per-joint position error: mean over everything of the Euclidean norm along ``dim``.

    Parameters
    ----------
    pred, true : Tensor, same shape, coordinates along ``dim`` (3).

    Returns
    -------
    scalar Tensor, in the units of the input (not squared).
    """
    return torch.linalg.vector_norm(pred - true, dim=dim).mean()


def difference_error(
    pred: torch.Tensor, true: torch.Tensor, context: torch.Tensor, order: int
) -> torch.Tensor:
    """Mean Euclidean error of the ``order``-th time difference, the join to the input included.

    ``order=1`` is the velocity-matching term common in human-motion forecasting: mean over trials,
    frames and joints of ``|D pred - D true|`` with ``D`` the frame-to-frame difference, where
    the last ``order`` observed frames are prepended to both sequences so the first generated
    frame's jump from the input is penalised too. ``order=2`` does the same for accelerations
    (second differences). Not a smoothness prior on its own: a prediction whose differences
    equal the human's scores 0 however jerky the human is.

    Parameters
    ----------
    pred, true : Tensor (B, 3, T, V)
        Generated and true sequences (model space or metres; the result has the same unit per
        frame**order).
    context : Tensor (B, 3, T_in, V), T_in >= order
        The observed input; its last ``order`` frames precede frame 0 of ``pred`` and ``true``.
    order : int
        1 (velocity) or 2 (acceleration).

    Returns
    -------
    scalar Tensor, units of the input per frame**order.
    """
    if order not in (1, 2):
        raise ValueError(f"order {order}; expected 1 or 2")
    head = context[:, :, -order:]
    dp = torch.diff(torch.cat([head, pred], dim=2), n=order, dim=2)
    dt = torch.diff(torch.cat([head, true], dim=2), n=order, dim=2)
    return torch.linalg.vector_norm(dp - dt, dim=1).mean()


__all__ = [
    "MODEL_NAMES",
    "TEMPLATES",
    "ModelConfig",
    "SpaceTimeGraphConv",
    "EncoderLayer",
    "DecoderLayer",
    "STSGCN",
    "DrinkingModel",
    "ARSTSGCN",
    "OneShotSTSGCN",
    "SiMLPe",
    "arm_length",
    "build_model",
    "count_parameters",
    "mpjpe",
    "difference_error",
]
