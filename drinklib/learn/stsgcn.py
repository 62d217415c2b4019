"""The STS-GCN network (Sofianos et al., ICCV 2021) the drinking models are built from.

Tensor layout of the STS-GCN reference: ``x: (B, C, T, V)``, C channels (3 coordinates at the
ends), T frames, V arm nodes. The layers are described in :mod:`drinklib.learn.model`, whose
models (:class:`drinklib.learn.model.ARSTSGCN`, :class:`drinklib.learn.model.OneShotSTSGCN`)
wrap :class:`STSGCN` with normalisation, template and output basis; the landmark generator
(:mod:`drinklib.learn.landmarks`) reuses :class:`EncoderLayer`.
"""

from __future__ import annotations

import contextlib
import math
import weakref
from typing import TYPE_CHECKING

import torch
from torch import nn

if TYPE_CHECKING:  # the config type only; model imports this module
    from drinklib.learn.model import ModelConfig


_OPERATORS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""Graph-conv layer -> (weights key, operator) kept for inference
(:meth:`SpaceTimeGraphConv.operator`); outside the modules, so they pickle as before."""


@contextlib.contextmanager
def one_sample_kernels(batch: int):
    """Within: oneDNN (mkldnn) convolutions off when ``batch`` is 1.

    For one sample the plain CPU convolution is faster than oneDNN's and, on the drinking and
    landmark networks, gives the same result bit for bit (benchmarks/bench_personalise.py
    checks it); batches keep oneDNN. The switch is torch's process-wide flag, restored on exit.
    """
    if batch != 1 or not torch.backends.mkldnn.enabled:
        yield
        return
    torch.backends.mkldnn.enabled = False
    try:
        yield
    finally:
        torch.backends.mkldnn.enabled = True


_CONV = getattr(torch._C._nn, "thnn_conv2d", None)
"""Torch's plain CPU convolution: what ``Conv2d.forward`` dispatches one float32 CPU sample to
while oneDNN is off (:func:`one_sample_kernels`), called here without its generic checks. A
private torch entry point (torch is pinned): a torch without it takes ``Conv2d.forward``."""


def hooked(m: nn.Module) -> bool:
    """Whether ``m`` has forward (pre-)hooks: then it is called as a module, so they run."""
    return bool(m._forward_hooks or m._forward_pre_hooks)


def module_call_needed(m: nn.Module) -> bool:
    """Whether ``m`` must be called as a module (in training mode, or :func:`hooked`) rather than
    through its ``forward`` / eval path directly."""
    return m.training or hooked(m)


def plain_sample(x: torch.Tensor) -> bool:
    """Whether ``x`` is one float32 CPU sample while oneDNN is off: the case in which an
    unhooked zero-padded, undilated, ungrouped Conv2d runs torch's plain kernel
    (:data:`_CONV`), which :func:`eval_layer` then calls directly."""
    return (
        x.shape[0] == 1
        and x.dtype == torch.float32
        and x.is_cpu
        and not torch._C._get_mkldnn_enabled()
    )


def eval_layer(m: nn.Module, x: torch.Tensor, plain: bool = False) -> torch.Tensor:
    """``m(x)`` in eval mode for one one-input layer, without the module-call machinery and
    with the same arithmetic: Dropout and Identity (no-ops in eval) return ``x``; a PReLU
    calls ``torch.prelu``; with ``plain`` (:func:`plain_sample` of ``x``) a plain Conv2d calls
    the kernel its forward would (:data:`_CONV`); others their ``forward``; a layer with hooks
    is called as usual (its hooks run)."""
    if hooked(m):
        return m(x)
    kind = type(m)
    if kind is nn.Conv2d:
        if (
            plain
            and _CONV is not None
            and m.groups == 1
            and m.padding_mode == "zeros"
            and m.dilation == (1, 1)
        ):
            p = m._parameters
            w = p["weight"]
            if type(m.padding) is tuple and w.is_contiguous():
                return _CONV(x.contiguous(), w, m.kernel_size, p["bias"], m.stride, m.padding)
        return m.forward(x)
    if kind is nn.PReLU:
        return torch.prelu(x, m._parameters["weight"])
    if isinstance(m, (nn.Dropout, nn.Identity)):
        return x
    return m.forward(x)


def chain_eval(module: nn.Module, x: torch.Tensor, plain: bool = False) -> torch.Tensor:
    """``module(x)`` in eval mode for a Sequential (or Identity) of one-input layers, each by
    :func:`eval_layer` (no module-call machinery, the same arithmetic)."""
    if type(module) is not nn.Sequential:
        return eval_layer(module, x, plain)
    for m in module._modules.values():
        x = eval_layer(m, x, plain)
    return x


def norm_layer(kind: str, channels: int) -> nn.Module:
    """Normalisation over ``channels`` of a (B, channels, H, W) tensor (see
    ``ModelConfig.norm``)."""
    if kind == "batch":
        return nn.BatchNorm2d(channels)
    if kind == "group":
        return nn.GroupNorm(1, channels)
    return nn.Identity()


class SpaceTimeGraphConv(nn.Module):
    """Space-time separable graph convolution (STS-GCN eq. 4), channel count unchanged.

    Parameters
    ----------
    time_dim : int
        T.
    n_nodes : int
        V.
    """

    def __init__(self, time_dim: int, n_nodes: int):
        super().__init__()
        self.A = nn.Parameter(torch.empty(time_dim, n_nodes, n_nodes))  # spatial, one VxV per frame
        self.B = nn.Parameter(
            torch.empty(n_nodes, time_dim, time_dim)
        )  # temporal, one TxT per node
        # Reference init: uniform +-1/sqrt(size of the second axis).
        bound_a = 1.0 / math.sqrt(self.A.size(1))
        bound_b = 1.0 / math.sqrt(self.B.size(1))
        nn.init.uniform_(self.A, -bound_a, bound_a)
        nn.init.uniform_(self.B, -bound_b, bound_b)

    def operator(self) -> torch.Tensor:
        """The layer as one (T*V, T*V) matrix M, M[(t, v), (q, w)] = B[v, t, q] * A[q, v, w].

        In inference mode the matrix is kept and reused while the weights are unchanged (same
        storage and version counter: an optimiser step or ``load_state_dict`` recomputes it).
        """
        if not torch.is_inference_mode_enabled():
            return self._operator()
        p = self._parameters
        a, b = p["A"], p["B"]
        key = (a.data_ptr(), a._version, b.data_ptr(), b._version)
        kept = _OPERATORS.get(self)
        if kept is None or kept[0] != key:
            kept = _OPERATORS[self] = (key, self._operator())
        return kept[1]

    def _operator(self) -> torch.Tensor:
        t, v = self.B.shape[1], self.A.shape[1]
        return torch.einsum("vtq,qvw->tvqw", self.B, self.A).reshape(t * v, t * v)

    def forward(self, x: torch.Tensor, op: torch.Tensor | None = None) -> torch.Tensor:
        """x: (B, C, T, V) -> (B, C, T, V): mix time per node with B, then space per frame with A.

        Equal to the reference's ``einsum('nctv,vtq->ncqv', x, B)`` followed by
        ``einsum('nctv,tvw->nctw', x, A)``, computed as one matmul with :meth:`operator`
        (the two small einsums dispatched to slow strided batched matmuls, several times slower on
        CPU).
        ``op``: this layer's :meth:`operator`, when the caller computed it already (a rollout
        calls the layer four times with the same weights).
        """
        n, c, t, v = x.shape
        op = self.operator() if op is None else op
        if x.is_contiguous():  # what ``@`` does here (it folds to one mm), without its checks
            return torch.mm(x.view(n * c, t * v), op).view(n, c, t, v)
        return (x.reshape(n, c, t * v) @ op).reshape(n, c, t, v)


class EncoderLayer(nn.Module):
    """STS-GCN encoder layer: graph conv, 1x1 conv, BatchNorm, Dropout, + residual, PReLU.

    ``x: (B, C_in, T, V) -> (B, C_out, T, V)``.
    """

    def __init__(
        self,
        c_in: int,
        c_out: int,
        time_dim: int,
        n_nodes: int,
        dropout: float,
        norm: str = "batch",
    ):
        super().__init__()
        self.gcn = SpaceTimeGraphConv(time_dim, n_nodes)
        self.tcn = nn.Sequential(
            nn.Conv2d(c_in, c_out, kernel_size=1), norm_layer(norm, c_out), nn.Dropout(dropout)
        )
        if c_in != c_out:
            self.residual = nn.Sequential(
                nn.Conv2d(c_in, c_out, kernel_size=1), norm_layer(norm, c_out)
            )
        else:
            self.residual = nn.Identity()
        self.prelu = nn.PReLU()

    def forward(self, x: torch.Tensor, op: torch.Tensor | None = None) -> torch.Tensor:
        """``op``: the graph conv's precomputed operator (see
        :meth:`SpaceTimeGraphConv.forward`)."""
        if self.training:
            res = self.residual(x)
            return self.prelu(self.tcn(self.gcn(x, op)) + res)
        return self.eval_forward(x, op, plain_sample(x))

    def eval_forward(self, x: torch.Tensor, op: torch.Tensor | None, plain: bool) -> torch.Tensor:
        """:meth:`forward` in eval mode, layer by layer with :func:`eval_layer` (``plain``:
        :func:`plain_sample` of ``x``, found once by the caller)."""
        mods = self._modules
        res = chain_eval(mods["residual"], x, plain)
        gcn = mods["gcn"]
        h = gcn(x, op) if hooked(gcn) else gcn.forward(x, op)
        return eval_layer(mods["prelu"], chain_eval(mods["tcn"], h, plain) + res, plain)


class DecoderLayer(nn.Module):
    """TCN decoder layer on ``(B, T, C, V)`` (time as channels): Conv2d kxk 'same', BN, Dropout,
    PReLU.

    With ``residual`` (layers after the first) the input is added after the PReLU, as in the
    reference. ``x: (B, T_in, C, V) -> (B, T_out, C, V)``.
    """

    def __init__(
        self,
        t_in: int,
        t_out: int,
        kernel: int,
        dropout: float,
        residual: bool,
        norm: str = "batch",
    ):
        super().__init__()
        if residual and t_in != t_out:
            raise ValueError("a residual decoder layer needs t_in == t_out")
        self.conv = nn.Sequential(
            nn.Conv2d(t_in, t_out, kernel, padding=kernel // 2),
            norm_layer(norm, t_out),
            nn.Dropout(dropout),
        )
        self.prelu = nn.PReLU()
        self.residual = residual

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.training:
            y = self.prelu(self.conv(x))
            return y + x if self.residual else y
        return self.eval_forward(x, plain_sample(x))

    def eval_forward(self, x: torch.Tensor, plain: bool) -> torch.Tensor:
        """:meth:`forward` in eval mode (``plain`` as in :meth:`EncoderLayer.eval_forward`)."""
        mods = self._modules
        y = eval_layer(mods["prelu"], chain_eval(mods["conv"], x, plain), plain)
        return y + x if self.residual else y


class STSGCN(nn.Module):
    """Encoder (4 STS-GCN layers) + decoder (TCN layers): T_in frames -> T_out frames.

    Parameters
    ----------
    config : ModelConfig
    out_frames : int
        T_out of this network.
    """

    def __init__(self, config: ModelConfig, out_frames: int):
        super().__init__()
        t, v, ch = config.input_frames, config.n_nodes, config.channels
        self.encoder = nn.ModuleList(
            EncoderLayer(ch[i], ch[i + 1], t, v, config.encoder_dropout, config.norm)
            for i in range(len(ch) - 1)
        )
        self.decoder = nn.ModuleList(
            DecoderLayer(
                t if i == 0 else out_frames,
                out_frames,
                config.decoder_kernel,
                config.decoder_dropout,
                residual=i > 0,
                norm=config.norm,
            )
            for i in range(config.decoder_layers)
        )

    def operators(self) -> list[torch.Tensor]:
        """Each encoder layer's graph-conv operator (T*V, T*V), for :meth:`forward`'s ``ops``."""
        return [layer._modules["gcn"].operator() for layer in self.encoder._modules.values()]

    def embed(self, x: torch.Tensor, ops: list[torch.Tensor] | None = None) -> torch.Tensor:
        """Encoder output (the latent graph the decoder reads).

        x: (B, 3, T_in, V) -> (B, 3, T_in, V).

        ``ops``: :meth:`operators`, when computed once for several calls (else per call).
        """
        if self.training:
            for i, layer in enumerate(self.encoder):
                x = layer(x, None if ops is None else ops[i])
            return x
        plain = plain_sample(x)
        for i, layer in enumerate(self.encoder._modules.values()):
            op = None if ops is None else ops[i]
            x = layer(x, op) if module_call_needed(layer) else layer.eval_forward(x, op, plain)
        return x

    def forward(self, x: torch.Tensor, ops: list[torch.Tensor] | None = None) -> torch.Tensor:
        """x: (B, 3, T_in, V) normalised positions -> (B, 3, T_out, V) normalised positions."""
        z = self.embed(x, ops).permute(0, 2, 1, 3)  # (B, T_in, 3, V): time is the channel axis
        if self.training:
            for layer in self.decoder:
                z = layer(z)
        else:
            plain = plain_sample(z)
            for layer in self.decoder._modules.values():
                z = layer(z) if module_call_needed(layer) else layer.eval_forward(z, plain)
        return z.permute(0, 2, 1, 3)  # (B, 3, T_out, V)


__all__ = [
    "one_sample_kernels",
    "chain_eval",
    "eval_layer",
    "plain_sample",
    "hooked",
    "module_call_needed",
    "norm_layer",
    "SpaceTimeGraphConv",
    "EncoderLayer",
    "DecoderLayer",
    "STSGCN",
]
