"""The whole drinking motion from landmarks: what a robot setup knows, not a human reach.

Inputs (:class:`Landmarks`, body frame of :mod:`drinklib.conventions`, metres): the hand at rest
(``start``, frame 0), the hand at the grasp (``grasp``: the dataset's ``bottle``), the hand at the
mouth event (``mouth``: the dataset's ``mouth``) and the person's segment lengths (upper arm,
forearm, hand). Output: all 150 frames (reach 30 + drink 120, (150, 4, 3)) and the reach and drink
durations (s).

Pieces (one concept each)
-------------------------
* :class:`WarpedMean` -- the training trials' mean motion, deformed so that its hand hits the
  given start, grasp and mouth at the mean motion's own frames of those events (and returns
  with the grasp offset at the release): per-frame offsets interpolated between the key frames
  with a minimum-jerk blend (Flash & Hogan 1985), applied to the hand and wrist fully, the elbow
  by half, the shoulder not at all. A baseline, and the base the learned generator corrects.
* :class:`LandmarkGCN` -- the learned generator: the project's STS-GCN encoder layers
  (:class:`drinklib.learn.stsgcn.EncoderLayer`, reused) run on the first ``dct_k`` DCT-II
  coefficients of the base motion (the graph's "time" axis is the frequency axis, as in Mao et
  al., ICCV 2019), with a landmark embedding as extra input channels; it outputs a residual in
  the same low-frequency basis, so the motion is smooth by construction (no frequency above
  ``dct_k / 2`` cycles per 150 frames can appear). Variants (:data:`VARIANTS`) are the ablations.
* :class:`DurationModel` -- ridge regression of log reach / drink duration on the landmark
  features (closed form); the training median is the baseline it must beat.
* Baselines on the same task (:func:`fit_landmark_baselines`): population mean, nearest-landmark
  demonstration, warped mean, and the proxy pipeline :func:`minimum_jerk_reach` + a
  reach-conditioned run.

Training, run directories and generation: :mod:`drinklib.learn.landmark_train`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from drinklib.conventions import N_DRINK, N_NODES, N_REACH, N_SAMPLES, NODE_NAMES
from drinklib.learn.stsgcn import EncoderLayer, one_sample_kernels
from drinklib.prep.segmentation import mouth_frame
from drinklib.signals import dct_basis, minimum_jerk

HAND = NODE_NAMES.index("hand")
GRASP_FRAME = N_REACH - 1
NODE_WEIGHTS = np.array([0.0, 0.5, 1.0, 1.0])
"""How much of the hand's landmark offset each node (shoulder, elbow, wrist, hand) takes in the
warp: the shoulder stays, the elbow goes half way (it hinges between shoulder and wrist)."""
FEATURE_NAMES = tuple(
    f"{what}_{axis}" for what in ("start", "grasp", "mouth") for axis in "xyz"
) + ("upperarm_m", "forearm_m", "hand_m")
VARIANTS = ("gcn-dct", "gcn-dct-noembed", "gcn-dct-nowarp", "ridge-dct")
"""Learned generators: the GCN on the warped mean with the landmark embedding; without the
embedding (landmarks only through the warp); on the unwarped population mean (landmarks only
through the embedding); a ridge regression of the residual DCT coefficients (no GCN)."""


@dataclass(frozen=True)
class Landmarks:
    """Landmarks of N motions (body frame, metres).

    Attributes
    ----------
    start, grasp, mouth : ndarray (N, 3)
        Hand node at rest (frame 0), at the grasp (frame 29) and at the mouth event.
    lengths : ndarray (N, 3)
        Upper arm (shoulder -> elbow), forearm (elbow -> wrist), hand (wrist -> hand node), m.
    """

    start: np.ndarray
    grasp: np.ndarray
    mouth: np.ndarray
    lengths: np.ndarray

    def __post_init__(self):
        for name in ("start", "grasp", "mouth", "lengths"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.ndim == 1:
                a = a[None]
            if a.ndim != 2 or a.shape[1] != 3:
                raise ValueError(f"landmark {name} has shape {a.shape}; expected (N, 3) metres")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"landmark {name} is not finite")
            object.__setattr__(self, name, a)
        n = {len(getattr(self, k)) for k in ("start", "grasp", "mouth", "lengths")}
        if len(n) != 1:
            raise ValueError(f"landmark arrays have different lengths {sorted(n)}")
        if np.any(self.lengths <= 0):
            raise ValueError("segment lengths must be > 0 m")

    def __len__(self) -> int:
        return len(self.start)

    def features(self) -> np.ndarray:
        """(N, 12) start, grasp, mouth (x, y, z each), the 3 lengths (:data:`FEATURE_NAMES`)."""
        return np.concatenate([self.start, self.grasp, self.mouth, self.lengths], axis=1)

    def subset(self, index) -> Landmarks:
        """The landmarks of motions ``index`` (rows of arrays checked already: not re-checked)."""
        out = object.__new__(Landmarks)
        for name in ("start", "grasp", "mouth", "lengths"):
            a = getattr(self, name)[index]
            object.__setattr__(out, name, a[None] if a.ndim == 1 else a)
        return out

    @classmethod
    def from_dataset(cls, ds) -> Landmarks:
        """The landmarks of every trial of a :class:`drinklib.prep.dataset.Dataset`."""
        joints = np.asarray(ds.joints, dtype=float)
        return cls(
            start=joints[:, 0, HAND],
            grasp=np.asarray(ds.bottle, float),
            mouth=np.asarray(ds.mouth, float),
            lengths=segment_lengths(joints),
        )


def segment_lengths(joints: np.ndarray) -> np.ndarray:
    """Median distance between consecutive nodes over the frames of each motion.

    Parameters
    ----------
    joints : ndarray (N, T, 4, 3), metres.

    Returns
    -------
    ndarray (N, 3): upper arm, forearm, hand, metres.
    """
    j = np.asarray(joints, dtype=float)
    return np.median(np.linalg.norm(np.diff(j, axis=2), axis=-1), axis=1)


@functools.lru_cache(maxsize=64)
def _blend(n: int) -> np.ndarray:
    """(n,) minimum-jerk blend 0 -> 1 over n samples (:func:`drinklib.signals.minimum_jerk`);
    computed once per ``n`` (read-only)."""
    out = minimum_jerk(np.linspace(0.0, 1.0, n))[0]
    out.flags.writeable = False
    return out


def minimum_jerk_reach(
    start_pose: np.ndarray, grasp_pose: np.ndarray, n: int = N_REACH
) -> np.ndarray:
    """Every node from ``start_pose`` to ``grasp_pose`` along one minimum-jerk profile.

    Parameters
    ----------
    start_pose, grasp_pose : ndarray (B, 4, 3), metres, body frame.

    Returns
    -------
    ndarray (B, n, 4, 3), metres, body frame: the proxy reach (SYNTHETIC: no person made it).
    """
    s = _blend(n)[None, :, None, None]
    return start_pose[:, None] + s * (grasp_pose - start_pose)[:, None]


class WarpedMean:
    """Mean motion deformed to hit the landmarks (module docstring).

    Attributes (after :meth:`fit`)
    ------------------------------
    mean : ndarray (150, 4, 3), metres, body frame.
    key_frames : ndarray (4,) int: 0, grasp (29), the mean motion's mouth frame, 149.
    """

    name = "warped mean"

    def fit(self, joints: np.ndarray, landmarks: Landmarks | None = None) -> WarpedMean:
        """joints (N, 150, 4, 3) m. The mouth key frame is the median over the trials of
        :func:`drinklib.prep.segmentation.mouth_frame` (the one mouth-event rule)."""
        j = np.asarray(joints, dtype=float)
        self.mean = j.mean(axis=0)
        m = int(
            np.clip(np.round(np.median(mouth_frame(j[:, :, HAND]))), GRASP_FRAME + 1, N_SAMPLES - 2)
        )
        self.key_frames = np.array([0, GRASP_FRAME, m, N_SAMPLES - 1])
        return self

    def offsets(self, lm: Landmarks) -> np.ndarray:
        """(N, 150, 3) hand offsets, metres: exact at the key frames, minimum-jerk between."""
        k = self.key_frames
        at = self.mean[k[:3], HAND]
        d_start, d_grasp, d_mouth = lm.start - at[0], lm.grasp - at[1], lm.mouth - at[2]
        keys = [d_start, d_grasp, d_mouth, d_grasp]
        out = np.empty((len(lm), N_SAMPLES, 3))
        out[:, 0] = d_start
        for a, b, da, db in zip(k[:-1], k[1:], keys[:-1], keys[1:]):
            s = _blend(b - a + 1)[None, :, None]
            out[:, a : b + 1] = da[:, None] + s * (db - da)[:, None]
        return out

    def predict(self, lm: Landmarks) -> np.ndarray:
        """(N, 150, 4, 3) metres, body frame."""
        return self.mean[None] + NODE_WEIGHTS[None, None, :, None] * self.offsets(lm)[:, :, None]


class PopulationMean:
    """The training trials' mean motion, whatever the landmarks."""

    name = "population mean"

    def fit(self, joints: np.ndarray, landmarks: Landmarks) -> PopulationMean:
        self.mean = np.asarray(joints, dtype=float).mean(axis=0)
        return self

    def predict(self, lm: Landmarks) -> np.ndarray:
        """(N, 150, 4, 3) metres, body frame."""
        return np.broadcast_to(self.mean, (len(lm),) + self.mean.shape).copy()


class NearestLandmark:
    """The training demonstration whose landmarks (12 features, metres) are nearest."""

    name = "nearest-landmark demo"

    def fit(self, joints: np.ndarray, landmarks: Landmarks) -> NearestLandmark:
        self.joints = np.asarray(joints, dtype=float)
        self.features = landmarks.features()
        return self

    def predict(self, lm: Landmarks) -> np.ndarray:
        """(N, 150, 4, 3) metres, body frame."""
        d = np.linalg.norm(lm.features()[:, None] - self.features[None], axis=-1)
        return self.joints[np.argmin(d, axis=1)].copy()


class ProxyPipeline:
    """Today's deployment proxy: a minimum-jerk reach fed to a reach-conditioned run.

    The reach goes from the training mean start pose to the training mean grasp pose, each
    moved by the landmark's offset from the mean hand there (shoulder fixed, elbow half way,
    :data:`NODE_WEIGHTS`); the run generates the 120-frame drink from it.
    """

    name = "proxy (min-jerk reach + reach model)"

    def __init__(self, run):
        self.run = run

    def fit(self, joints: np.ndarray, landmarks: Landmarks) -> ProxyPipeline:
        j = np.asarray(joints, dtype=float)
        self.start_pose, self.grasp_pose = j[:, 0].mean(axis=0), j[:, GRASP_FRAME].mean(axis=0)
        return self

    def reach(self, lm: Landmarks) -> np.ndarray:
        """(N, 30, 4, 3) metres: the SYNTHETIC minimum-jerk reach."""
        w = NODE_WEIGHTS[None, :, None]
        start = self.start_pose + w * (lm.start - self.start_pose[HAND])[:, None]
        grasp = self.grasp_pose + w * (lm.grasp - self.grasp_pose[HAND])[:, None]
        return minimum_jerk_reach(start, grasp)

    def predict(self, lm: Landmarks) -> np.ndarray:
        """(N, 150, 4, 3) metres, body frame."""
        reach = self.reach(lm)
        return np.concatenate([reach, self.run.generate(reach)], axis=1)


def fit_landmark_baselines(joints: np.ndarray, landmarks: Landmarks, reach_run=None) -> dict:
    """The non-learned landmark baselines fitted on the same training trials.

    Parameters
    ----------
    joints : ndarray (N, 150, 4, 3) metres; landmarks : their Landmarks.
    reach_run : drinklib.learn.train.TrainedRun, optional
        A reach-conditioned run trained on the same trials; adds the proxy pipeline.

    Returns
    -------
    dict name -> fitted baseline (``predict(Landmarks) -> (N, 150, 4, 3)``).
    """
    out = {
        b.name: b
        for b in (
            PopulationMean().fit(joints, landmarks),
            NearestLandmark().fit(joints, landmarks),
            WarpedMean().fit(joints, landmarks),
        )
    }
    if reach_run is not None:
        out[ProxyPipeline.name] = ProxyPipeline(reach_run).fit(joints, landmarks)
    return out


class DurationModel:
    """Reach and drink durations (s) from the landmark features: ridge on log durations.

    ``alpha = None`` is the baseline: the training median per phase, whatever the landmarks.
    """

    def __init__(self, alpha: float | None = 10.0):
        self.alpha = alpha

    def fit(self, features: np.ndarray, durations_s: np.ndarray) -> DurationModel:
        """features (N, 12); durations_s (N, 2) reach, drink, s."""
        y = np.log(np.asarray(durations_s, dtype=float))
        self.mu, self.sd = features.mean(axis=0), features.std(axis=0) + 1e-9
        self.intercept = np.median(y, axis=0) if self.alpha is None else y.mean(axis=0)
        self.coef = np.zeros((features.shape[1], y.shape[1]))
        if self.alpha is not None:
            x = (features - self.mu) / self.sd
            self.coef = np.linalg.solve(
                x.T @ x + self.alpha * np.eye(x.shape[1]), x.T @ (y - self.intercept)
            )
        return self

    def predict(self, features: np.ndarray) -> np.ndarray:
        """(N, 2) reach, drink durations, s."""
        return np.exp(self.intercept + ((features - self.mu) / self.sd) @ self.coef)


class LandmarkGCN(nn.Module):
    """Landmarks -> 150-frame motion: warped (or plain) mean + a GCN residual in a DCT basis.

    Steps of :meth:`forward`, for a batch of B motions:

    1. ``base`` (B, 150, 4, 3) m: :class:`WarpedMean` output (``nowarp``: the population mean),
       from the buffers ``mean`` and ``key_frames``;
    2. its coefficients ``c = D base`` on the ``dct_k`` lowest DCT-II cosines ``D`` (k, 150),
       divided by ``scale`` (m) -> (B, 3, k, 4): channels x, y, z, "time" = frequency, nodes;
    3. the standardised landmark features (B, 12) -> a 2-layer MLP -> ``embed`` channels
       broadcast over (k, 4), concatenated to the coefficients (variant ``noembed``: none);
    4. STS-GCN encoder layers (3 [+ embed] -> 64 -> 32 -> 64 -> 3 channels), graph over
       (k frequencies, 4 nodes), no normalisation layers;
    5. output ``base + D^T (residual * scale)``: the residual has no frequency above ``dct_k``.

    The ``ridge-dct`` variant replaces steps 3-4 by a linear map (buffer ``ridge``, (13, k*12))
    from the features (and 1) to the residual coefficients, fitted in closed form.

    Texture (:meth:`generate` with ``texture > 0``): the buffers ``bank_features`` (N, 12) and
    ``bank_deviation`` (N, 150, 4, 3) m hold the training motions' landmarks and what the fitted
    generator misses of each at its own landmarks (motion minus output, set once the weights are
    final); ``texture`` times the miss of the motion with the nearest landmarks is added,
    restoring the individual variation the mean averages away. Relative to the generator's own
    output, not to step 1's base: the residual already adds part of the deviation from the base,
    and adding that deviation again counted it twice (the base-relative bank was less accurate
    at the chosen weight on every inner fold; docs/results.md).
    """

    def __init__(
        self,
        variant: str,
        dct_k: int = 12,
        embed: int = 16,
        channels: tuple = (64, 32, 64),
        dropout: float = 0.1,
        bank_size: int = 0,
    ):
        super().__init__()
        if variant not in VARIANTS:
            raise ValueError(f"variant {variant!r}; expected one of {VARIANTS}")
        self.variant, self.dct_k = variant, int(dct_k)
        n_feat = len(FEATURE_NAMES)
        self.register_buffer("mean", torch.zeros(N_SAMPLES, N_NODES, 3))
        self.register_buffer(
            "key_frames", torch.tensor([0, GRASP_FRAME, N_REACH + N_DRINK // 2, N_SAMPLES - 1])
        )
        self.register_buffer("feat_mu", torch.zeros(n_feat))
        self.register_buffer("feat_sd", torch.ones(n_feat))
        self.register_buffer("scale", torch.tensor(1.0))
        self.register_buffer(
            "basis", torch.as_tensor(dct_basis(N_SAMPLES, self.dct_k), dtype=torch.float32)
        )
        self.register_buffer("ridge", torch.zeros(n_feat + 1, self.dct_k * N_NODES * 3))
        self.register_buffer("node_weights", torch.as_tensor(NODE_WEIGHTS, dtype=torch.float32))
        self.register_buffer("bank_features", torch.zeros(int(bank_size), n_feat))
        self.register_buffer("bank_deviation", torch.zeros(int(bank_size), N_SAMPLES, N_NODES, 3))
        use_embed = variant in ("gcn-dct", "gcn-dct-nowarp")
        self.embedding = (
            nn.Sequential(nn.Linear(n_feat, 64), nn.PReLU(), nn.Linear(64, embed))
            if use_embed
            else None
        )
        if variant == "ridge-dct":
            self.encoder = nn.ModuleList()
        else:
            ch = (3 + (embed if use_embed else 0), *channels, 3)
            self.encoder = nn.ModuleList(
                EncoderLayer(ch[i], ch[i + 1], self.dct_k, N_NODES, dropout, norm="none")
                for i in range(len(ch) - 1)
            )

    def set_statistics(self, warp: WarpedMean, features: np.ndarray, scale: float) -> None:
        """Copy the fitted warp, the feature standardisation and the metres-per-unit scale in."""
        self.mean.copy_(torch.as_tensor(warp.mean, dtype=torch.float32))
        self.key_frames.copy_(torch.as_tensor(warp.key_frames))
        self.feat_mu.copy_(torch.as_tensor(features.mean(axis=0), dtype=torch.float32))
        self.feat_sd.copy_(torch.as_tensor(features.std(axis=0) + 1e-6, dtype=torch.float32))
        self.scale.fill_(float(scale))

    def set_texture_bank(self, joints: np.ndarray, lm: Landmarks) -> None:
        """Fill the texture bank from the training motions, once the weights are final.

        joints : (N, 150, 4, 3) metres, body frame; lm : their landmarks (N = ``bank_size``).
        Stores each motion minus this generator's output (no texture) at its landmarks.
        """
        self.bank_features.copy_(torch.as_tensor(lm.features(), dtype=torch.float32))
        self.bank_deviation.copy_(torch.as_tensor(joints - self.generate(lm), dtype=torch.float32))

    def nearest_in_bank(self, lm: Landmarks) -> torch.Tensor:
        """(B,) int: the bank row (training motion) with the nearest landmarks to each query
        (Euclidean over the 12 features in metres, as :class:`NearestLandmark`)."""
        if len(self.bank_features) == 0:
            raise ValueError("this generator has no texture bank (bank_size 0)")
        f = torch.as_tensor(lm.features(), dtype=torch.float32)
        return torch.cdist(f, self.bank_features).argmin(dim=1)

    def texture_offset(self, lm: Landmarks) -> torch.Tensor:
        """(B, 150, 4, 3) float32 m: the bank deviation of the motion with the nearest landmarks."""
        return self.bank_deviation[self.nearest_in_bank(lm)]

    def warp(self) -> WarpedMean:
        """The :class:`WarpedMean` held in the buffers."""
        w = WarpedMean()
        w.mean = self.mean.detach().double().numpy()
        w.key_frames = self.key_frames.numpy().astype(int)
        return w

    def base(self, lm: Landmarks) -> torch.Tensor:
        """(B, 150, 4, 3) float32 metres: step 1."""
        if self.variant == "gcn-dct-nowarp":
            return self.mean.expand(len(lm), -1, -1, -1)
        return torch.as_tensor(self.warp().predict(lm), dtype=torch.float32)

    def standardised(self, lm: Landmarks) -> torch.Tensor:
        """(B, 12) float32 standardised landmark features."""
        f = torch.as_tensor(lm.features(), dtype=torch.float32)
        return (f - self.feat_mu) / self.feat_sd

    def coefficients(self, motion: torch.Tensor) -> torch.Tensor:
        """(B, 150, 4, 3) m -> (B, 3, k, 4) normalised DCT coefficients."""
        return torch.einsum("kt,btvc->bckv", self.basis, motion) / self.scale

    def residual(self, base: torch.Tensor, feats: torch.Tensor) -> torch.Tensor:
        """(B, 3, k, 4) normalised residual coefficients (steps 2-4)."""
        if self.variant == "ridge-dct":
            x = torch.cat([feats, torch.ones(len(feats), 1)], dim=1)
            return (x @ self.ridge).reshape(len(feats), 3, self.dct_k, N_NODES)
        z = self.coefficients(base)
        if self.embedding is not None:
            e = self.embedding(feats)[:, :, None, None].expand(-1, -1, self.dct_k, N_NODES)
            z = torch.cat([z, e], dim=1)
        for layer in self.encoder:
            z = layer(z)
        return z

    def forward(self, base: torch.Tensor, feats: torch.Tensor) -> torch.Tensor:
        """base (B, 150, 4, 3) m, feats (B, 12) standardised -> (B, 150, 4, 3) m, body frame."""
        r = self.residual(base, feats)
        return base + torch.einsum("kt,bckv->btvc", self.basis, r) * self.scale

    def fit_ridge(
        self, base: torch.Tensor, feats: torch.Tensor, true: torch.Tensor, alpha: float
    ) -> None:
        """Closed-form ridge (``ridge-dct``): features -> DCT coefficients of ``true - base``."""
        y = self.coefficients(true - base).reshape(len(base), -1).double()
        x = torch.cat([feats, torch.ones(len(feats), 1)], dim=1).double()
        reg = alpha * torch.eye(x.shape[1], dtype=torch.float64)
        reg[-1, -1] = 0.0  # the intercept is not shrunk
        self.ridge.copy_(torch.linalg.solve(x.T @ x + reg, x.T @ y).float())

    def generate(self, lm: Landmarks, texture: float = 0.0) -> np.ndarray:
        """Landmarks -> (N, 150, 4, 3) float64 metres, body frame (eval + inference mode), plus
        ``texture`` (in [0, 1]) times :meth:`texture_offset`."""
        was = self.training
        if was:  # (switching modes walks every submodule: only when needed)
            self.eval()
        try:
            with torch.inference_mode(), one_sample_kernels(len(lm)):
                out = self(self.base(lm), self.standardised(lm))
                if texture:
                    out = out + float(texture) * self.texture_offset(lm)
        finally:
            if was:
                self.train()
        return out.double().numpy()
