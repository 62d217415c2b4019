"""siMLPe-style network (Guo et al., WACV 2023, "Back to MLP: a simple baseline for human motion
prediction"), the learned peer of the STS-GCN in :mod:`drinklib.learn.model`.

The observed reach is padded to the whole 150-frame trial by repeating its last frame (as LTD,
Mao et al. 2019, does), taken to the frequency domain with an orthonormal DCT-II over time, mixed
by MLPs and taken back with the inverse DCT; frames 30..149 are the drink. Steps, for
``x: (B, 3, 30, V)`` normalised positions (D = 3 V coordinates, T = 150):

1. pad: (B, T, D), frames 30..149 equal to frame 29;
2. DCT over time: ``z = C @ seq`` with C (T, T) orthonormal;
3. a spatial fully connected layer (D -> D) per frequency;
4. ``blocks`` times: ``z = z + LayerNorm(FC_time(z))``, FC_time mixing the T frequencies per
   coordinate and LayerNorm over the D coordinates (siMLPe's temporal block);
5. a spatial FC (D -> D), zero-initialised, so an untrained network outputs zero (the drinking
   model adds the grasp pose and its template on top: :class:`drinklib.learn.model.SiMLPe`);
6. inverse DCT ``C.T @ z``, frames 30..149 -> (B, 3, 120, V).
"""

from __future__ import annotations

import torch
from torch import nn

from drinklib.signals import dct_basis


def dct_matrix(n: int) -> torch.Tensor:
    """Orthonormal DCT-II matrix C (n, n) float32 (:func:`drinklib.signals.dct_basis`): ``C @ x``
    transforms along the first axis, ``C.T`` inverts."""
    return torch.as_tensor(dct_basis(n)).float()


class TemporalBlock(nn.Module):
    """``z + LayerNorm_D(FC_T(z))`` on z: (B, T, D)."""

    def __init__(self, time_dim: int, coords: int):
        super().__init__()
        self.fc = nn.Linear(time_dim, time_dim)
        self.norm = nn.LayerNorm(coords)
        # siMLPe initialises its temporal layers near zero: each block starts as the identity.
        nn.init.xavier_uniform_(self.fc.weight, gain=1e-8)
        nn.init.zeros_(self.fc.bias)

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return z + self.norm(self.fc(z.transpose(1, 2)).transpose(1, 2))


class SiMLPeNet(nn.Module):
    """The siMLPe network: (B, 3, T_in, V) -> (B, 3, T_out, V) (module docstring, steps 1-6).

    Parameters
    ----------
    input_frames, output_frames : int
        T_in (30) and T_out (120); the DCT runs over T_in + T_out frames.
    n_nodes : int
        V.
    blocks : int
        Temporal MLP blocks.
    """

    def __init__(self, input_frames: int, output_frames: int, n_nodes: int, blocks: int):
        super().__init__()
        self.input_frames, self.output_frames = input_frames, output_frames
        total, coords = input_frames + output_frames, 3 * n_nodes
        self.register_buffer("dct", dct_matrix(total), persistent=False)
        self.fc_in = nn.Linear(coords, coords)
        self.blocks = nn.Sequential(*(TemporalBlock(total, coords) for _ in range(blocks)))
        self.fc_out = nn.Linear(coords, coords)
        nn.init.zeros_(self.fc_out.weight)
        nn.init.zeros_(self.fc_out.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c, t, v = x.shape
        seq = x.permute(0, 2, 3, 1).reshape(b, t, v * c)  # (B, T_in, D)
        seq = torch.cat([seq, seq[:, -1:].expand(b, self.output_frames, v * c)], dim=1)
        z = self.fc_out(self.blocks(self.fc_in(self.dct @ seq)))  # (B, T, D)
        out = (self.dct.T @ z)[:, self.input_frames :]  # (B, T_out, D)
        return out.reshape(b, self.output_frames, v, c).permute(0, 3, 1, 2)


__all__ = ["dct_matrix", "TemporalBlock", "SiMLPeNet"]
