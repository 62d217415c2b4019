"""Non-learned and learned baselines for drink generation, all fitted on the training trials.

Every baseline has ``fit(train_joints, ...)`` with ``train_joints: (N, 150, 4, 3)`` metres, body
frame (frames 0..29 reach, 30..149 drink), and ``predict(reach) -> drink`` with
``reach: (B, 30, 4, 3)`` and ``drink: (B, 120, 4, 3)``, metres, body frame.

* :class:`HoldLastPose` — the grasp pose held for 120 frames (lower bound on effort).
* :class:`NearestNeighbour` — the training demo whose reach is closest (Euclidean over all
  30 x 4 x 3 coordinates); its drink, translated by the difference of the grasp poses.
* :class:`ProMPBaseline` — a ProMP (Paraschos et al. 2013; ``movement_primitives.ProMP``) over the
  full 150-frame trajectory of all 12 coordinates, conditioned on the 30 observed frames.
* :class:`DMPBaseline` — DMPs (Ijspeert et al. 2013; ``movement_primitives.DMP``) with the goal at
  the mouth: the drink of the nearest training demo is split at its mouth event; one DMP goes from
  the observed grasp pose to that demo's mouth pose (the true mouth is not known at test time),
  a second from there back to the observed grasp pose (the cup is put back where it was taken).
* :class:`TrainedRunBaseline` — a trained run (e.g. the one-shot STS-GCN ablation).
"""

from __future__ import annotations

import numpy as np
from movement_primitives.dmp import DMP
from movement_primitives.promp import ProMP

from drinklib.conventions import N_DRINK, N_REACH, N_SAMPLES


def _check(joints: np.ndarray, frames: int, what: str) -> np.ndarray:
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 4 or joints.shape[1] != frames or joints.shape[3] != 3:
        raise ValueError(f"{what} shape {joints.shape}; expected (N, {frames}, V, 3)")
    return joints


class Baseline:
    """Interface: ``fit(train_joints (N,150,V,3), ...)``, ``predict(reach (B,30,V,3)) -> (B,120,V,3)``."""

    name = "baseline"

    def fit(self, train_joints: np.ndarray, **kwargs) -> "Baseline":
        raise NotImplementedError

    def predict(self, reach: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class HoldLastPose(Baseline):
    """Hold the last observed (grasp) pose for all 120 drink frames."""

    name = "hold-last-pose"

    def fit(self, train_joints, **kwargs):
        return self

    def predict(self, reach):
        reach = _check(reach, N_REACH, "reach")
        return np.repeat(reach[:, -1:], N_DRINK, axis=1)


class NearestNeighbour(Baseline):
    """Nearest training demo by reach (Euclidean over all coordinates), translated to the grasp."""

    name = "nearest-neighbour"

    def fit(self, train_joints, **kwargs):
        j = _check(train_joints, N_SAMPLES, "train_joints")
        self.reach_ = j[:, :N_REACH]
        self.drink_ = j[:, N_REACH:]
        return self

    def neighbours(self, reach: np.ndarray) -> np.ndarray:
        """(B,) index of the nearest training demo for each reach (B, 30, V, 3)."""
        reach = _check(reach, N_REACH, "reach")
        d = ((reach[:, None] - self.reach_[None]) ** 2).sum(axis=(2, 3, 4))
        return d.argmin(axis=1)

    def predict(self, reach):
        reach = _check(reach, N_REACH, "reach")
        k = self.neighbours(reach)
        shift = reach[:, -1:] - self.reach_[k][:, -1:]     # per-joint grasp-pose offset
        return self.drink_[k] + shift


class ProMPBaseline(Baseline):
    """ProMP over 150 frames x 12 coordinates, conditioned on the observed 30-frame reach.

    Parameters
    ----------
    n_weights_per_dim : int
        Gaussian basis functions per coordinate.
    obs_std_m : float
        Standard deviation (m) of the observation noise assumed when conditioning; a few mm keeps
        conditioning on 30 consecutive frames well posed.
    ridge : float
        Ridge coefficient of the per-demo weight regression and diagonal loading (m^2) of the
        weight covariance.

    Notes
    -----
    The weight distribution is the maximum-likelihood Gaussian over per-demo ridge-regression
    weights (Paraschos et al. 2013, sec. 2.1) rather than ``ProMP.imitate``'s EM, which took
    about a minute for 50 demos of 12 coordinates on this machine.
    """

    name = "promp"

    def __init__(self, n_weights_per_dim: int = 20, obs_std_m: float = 0.005,
                 ridge: float = 1e-6):
        self.n_weights_per_dim = n_weights_per_dim
        self.obs_std_m = obs_std_m
        self.ridge = ridge

    def fit(self, train_joints, **kwargs):
        j = _check(train_joints, N_SAMPLES, "train_joints")
        n, t, v, _ = j.shape
        self.n_nodes_ = v
        self.t_ = np.linspace(0.0, 1.0, t)
        self.promp_ = ProMP(n_dims=v * 3, n_weights_per_dim=self.n_weights_per_dim)
        # ProMP.weights() recomputes the same pseudo-inverse per demo; it is solved once here
        # for all demos with the library's own basis (same formula, ~50x faster).
        phi = self.promp_._rbfs_nd_sequence(self.t_).T            # (t * D, n_weights)
        proj = np.linalg.solve(phi.T @ phi + self.ridge * np.eye(phi.shape[1]), phi.T)
        w = (proj @ j.reshape(n, t, v * 3).transpose(0, 2, 1).reshape(n, -1).T).T
        cov = np.cov(w, rowvar=False) if n > 1 else np.zeros((w.shape[1],) * 2)
        self.promp_.from_weight_distribution(w.mean(axis=0),
                                             cov + self.ridge * np.eye(w.shape[1]))
        return self

    def predict(self, reach):
        reach = _check(reach, N_REACH, "reach")
        out = np.empty((len(reach), N_DRINK, self.n_nodes_, 3))
        cov = np.eye(self.n_nodes_ * 3) * self.obs_std_m ** 2
        for b, r in enumerate(reach.reshape(len(reach), N_REACH, -1)):
            p = self.promp_
            for i in range(N_REACH):
                p = p.condition_position(r[i], y_cov=cov, t=self.t_[i], t_max=1.0)
            out[b] = p.mean_trajectory(self.t_)[N_REACH:].reshape(N_DRINK, self.n_nodes_, 3)
        return out


class DMPBaseline(Baseline):
    """Two DMPs per query: grasp -> mouth pose of the nearest demo, then back to the grasp pose.

    ``fit`` needs ``mouth_frame``: the mouth event's index in the 120-frame drink of each
    training trial (see :func:`mouth_frames`).

    Parameters
    ----------
    n_weights_per_dim : int
        Forcing-term basis functions per coordinate.
    """

    name = "dmp"

    def __init__(self, n_weights_per_dim: int = 20):
        self.n_weights_per_dim = n_weights_per_dim

    def fit(self, train_joints, *, mouth_frame=None, **kwargs):
        j = _check(train_joints, N_SAMPLES, "train_joints")
        if mouth_frame is None:
            raise ValueError("DMPBaseline.fit needs mouth_frame (N,) (see mouth_frames())")
        self.nn_ = NearestNeighbour().fit(j)
        self.mouth_frame_ = np.clip(np.asarray(mouth_frame, dtype=int), 5, N_DRINK - 6)
        return self

    def _segment(self, demo: np.ndarray, start: np.ndarray, goal: np.ndarray, n: int):
        """DMP imitating ``demo`` (n, D), run from ``start`` to ``goal``; returns (n, D)."""
        dmp = DMP(n_dims=demo.shape[1], execution_time=1.0, dt=1.0 / (n - 1),
                  n_weights_per_dim=self.n_weights_per_dim)
        dmp.imitate(np.linspace(0.0, 1.0, n), demo)
        dmp.configure(start_y=start, goal_y=goal)
        t, y = dmp.open_loop()
        tt = np.linspace(0.0, 1.0, n)
        return np.stack([np.interp(tt, t, y[:, d]) for d in range(y.shape[1])], axis=1)

    def predict(self, reach):
        reach = _check(reach, N_REACH, "reach")
        v = reach.shape[2]
        out = np.empty((len(reach), N_DRINK, v, 3))
        for b, k in enumerate(self.nn_.neighbours(reach)):
            demo = np.concatenate([self.nn_.reach_[k][-1:], self.nn_.drink_[k]]).reshape(
                N_DRINK + 1, v * 3)                            # grasp frame + drink
            m = self.mouth_frame_[k] + 1                       # mouth index within demo
            grasp = reach[b, -1].reshape(-1)
            mouth = demo[m]
            there = self._segment(demo[:m + 1], grasp, mouth, m + 1)
            back = self._segment(demo[m:], mouth, grasp, N_DRINK + 1 - m)
            out[b] = np.concatenate([there[1:], back[1:]]).reshape(N_DRINK, v, 3)
        return out


class TrainedRunBaseline(Baseline):
    """A trained run (``drinklib.learn.train.load_run``) used as a baseline, e.g. the one-shot ablation."""

    def __init__(self, run):
        self.run = run
        self.name = run.name

    def fit(self, train_joints, **kwargs):
        return self

    def predict(self, reach):
        return self.run.generate(_check(reach, N_REACH, "reach"))


def mouth_frames(events: np.ndarray) -> np.ndarray:
    """Mouth event index within the time-normalised 120-frame drink.

    Parameters
    ----------
    events : ndarray (N, 5) int
        Source-rate onset, grasp, mouth, release, offset (``EVENT_NAMES`` order).

    Returns
    -------
    ndarray (N,) int in [0, 119]: frame of the drink (grasp -> release, 120 samples) closest to
    the mouth event.
    """
    events = np.asarray(events, dtype=float)
    grasp, mouth, release = events[:, 1], events[:, 2], events[:, 3]
    frac = (mouth - grasp) / np.maximum(release - grasp, 1.0)
    return np.clip(np.round(frac * N_DRINK).astype(int) - 1, 0, N_DRINK - 1)


def fit_baselines(train_joints: np.ndarray, events: np.ndarray) -> dict[str, Baseline]:
    """All non-learned baselines fitted on the same training trials.

    Parameters
    ----------
    train_joints : ndarray (N, 150, 4, 3), metres, body frame.
    events : ndarray (N, 5) int, the trials' source-rate events.

    Returns
    -------
    dict name -> fitted baseline.
    """
    return {
        HoldLastPose.name: HoldLastPose().fit(train_joints),
        NearestNeighbour.name: NearestNeighbour().fit(train_joints),
        ProMPBaseline.name: ProMPBaseline().fit(train_joints),
        DMPBaseline.name: DMPBaseline().fit(train_joints, mouth_frame=mouth_frames(events)),
    }
