"""Non-learned and learned baselines for drink generation, all fitted on the training trials.

Every baseline has ``fit(train_joints, ...)`` with ``train_joints: (N, 150, 4, 3)`` metres, body
frame (frames 0..29 reach, 30..149 drink), and ``predict(reach) -> drink`` with
``reach: (B, 30, 4, 3)`` and ``drink: (B, 120, 4, 3)``, metres, body frame.

* :class:`HoldLastPose` — the grasp pose held for 120 frames (lower bound on effort).
* :class:`MeanTemplate` — the training drinks' mean displacement from their grasp pose, added
  to the observed grasp pose (no learning; the reach is used only through its last frame).
* :class:`KNNTemplate` — the same mean over the k training drinks whose reaches are closest;
  k is chosen by leave-one-participant-out inside the training trials.
* :class:`BodyScaledTemplate` — the mean template of arm-length-normalised displacements,
  rescaled by the trial's own arm length (median segment lengths over its reach).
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
from sklearn.model_selection import LeaveOneGroupOut

from drinklib.conventions import N_DRINK, N_REACH, N_SAMPLES
from drinklib.prep.segmentation import HAND, mouth_frame

KNN_CANDIDATES = (1, 2, 3, 5, 8, 13, 21, 34, 55)
"""Neighbour counts :class:`KNNTemplate` chooses among (Fibonacci, 1 to about half of the ~90
training trials of a UE-ADL fold)."""


def _check(joints: np.ndarray, frames: int, what: str) -> np.ndarray:
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 4 or joints.shape[1] != frames or joints.shape[3] != 3:
        raise ValueError(f"{what} shape {joints.shape}; expected (N, {frames}, V, 3)")
    return joints


class Baseline:
    """Interface: ``fit(train_joints (N,150,V,3), ...)``,
    ``predict(reach (B,30,V,3)) -> (B,120,V,3)``."""

    name = "baseline"

    def fit(self, train_joints: np.ndarray, **kwargs) -> Baseline:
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


def grasp_displacements(train_joints: np.ndarray) -> np.ndarray:
    """Each training drink relative to its own grasp pose (last reach frame), per joint.

    Parameters
    ----------
    train_joints : ndarray (N, 150, V, 3), metres, body frame.

    Returns
    -------
    ndarray (N, 120, V, 3), metres: ``drink[t, v] - reach[-1, v]``.
    """
    j = _check(train_joints, N_SAMPLES, "train_joints")
    return j[:, N_REACH:] - j[:, N_REACH - 1 : N_REACH]


def arm_length(joints: np.ndarray) -> np.ndarray:
    """Arm length per trial: sum of the median shoulder-elbow, elbow-wrist, wrist-hand distances.

    Parameters
    ----------
    joints : ndarray (N, T, 4, 3), metres (any frames of the trial, e.g. the 30-frame reach).

    Returns
    -------
    ndarray (N,), metres.
    """
    j = np.asarray(joints, dtype=np.float64)
    segments = np.linalg.norm(np.diff(j, axis=2), axis=-1)  # (N, T, 3) consecutive nodes
    return np.median(segments, axis=1).sum(axis=1)


def reach_features(reach: np.ndarray) -> np.ndarray:
    """Reaches relative to their first-frame shoulder, flattened (the k-NN template's metric).

    Parameters
    ----------
    reach : ndarray (N, 30, V, 3), metres, body frame.

    Returns
    -------
    ndarray (N, 30 * V * 3), metres (frame, node, xyz order).
    """
    r = np.asarray(reach, dtype=np.float64)
    return (r - r[:, :1, :1]).reshape(len(r), -1)


class MeanTemplate(Baseline):
    """The training drinks' mean displacement from the grasp pose, added to the observed grasp.

    Attributes after ``fit``: ``template_`` (120, V, 3) metres, relative to the grasp pose.
    """

    name = "mean-template"

    def fit(self, train_joints, **kwargs):
        self.template_ = grasp_displacements(train_joints).mean(axis=0)
        return self

    def predict(self, reach):
        reach = _check(reach, N_REACH, "reach")
        return reach[:, -1:] + self.template_[None]


class KNNTemplate(Baseline):
    """Mean displacement of the k training drinks with the closest reaches, added to the grasp.

    Reach distance: Euclidean over all 30 x V x 3 coordinates relative to the first-frame
    shoulder (the frame the learned models see; the body frame's origin is not at the shoulder).
    ``fit(..., groups=participant)`` chooses k among ``candidates`` by leave-one-participant-out
    MPJPE inside the training trials (each held-out participant's reaches matched against the
    other participants' trials); without groups (or with one group) k is ``candidates[0]``
    unless ``k`` is given.

    Parameters
    ----------
    k : int, optional
        Fixed neighbour count (no selection).
    candidates : tuple of int
    scaled : bool
        Average arm-length-normalised displacements and rescale them by the query's arm length
        (:func:`arm_length` of its reach), as :class:`BodyScaledTemplate` does for the mean.
    """

    name = "knn-template"

    def __init__(
        self, k: int | None = None, candidates: tuple = KNN_CANDIDATES, scaled: bool = False
    ):
        self.k = k
        self.candidates = tuple(candidates)
        self.scaled = scaled
        if scaled:
            self.name = "knn-scaled-template"

    def fit(self, train_joints, *, groups=None, **kwargs):
        j = _check(train_joints, N_SAMPLES, "train_joints")
        self.reach_ = reach_features(j[:, :N_REACH])
        self.disp_ = grasp_displacements(j)
        if self.scaled:
            self.disp_ = self.disp_ / arm_length(j[:, :N_REACH])[:, None, None, None]
        self.validation_mm_ = {}
        if self.k is not None:
            self.k_ = int(self.k)
        elif groups is None or len(set(np.asarray(groups).tolist())) < 2:
            self.k_ = self.candidates[0]
        else:
            self.k_ = self._select_k(j, np.asarray(groups))
        return self

    def _select_k(self, j: np.ndarray, groups: np.ndarray) -> int:
        err = {k: 0.0 for k in self.candidates}
        for tr, va in LeaveOneGroupOut().split(j, groups=groups):
            order = self._order(self.reach_[va], self.reach_[tr])
            gain = arm_length(j[va, :N_REACH]) if self.scaled else np.ones(len(va))
            for k in self.candidates:
                pred = j[va, N_REACH - 1 : N_REACH] + gain[:, None, None, None] * self.disp_[tr][
                    order[:, :k]
                ].mean(axis=1)
                err[k] += np.linalg.norm(pred - j[va, N_REACH:], axis=-1).mean() * len(va)
        self.validation_mm_ = {k: 1000.0 * e / len(j) for k, e in err.items()}
        return min(err, key=err.get)

    @staticmethod
    def _order(query: np.ndarray, bank: np.ndarray) -> np.ndarray:
        """(B, N_bank) bank indices sorted by distance to each query (flattened reaches)."""
        d = ((query[:, None, :] - bank[None]) ** 2).sum(axis=-1)
        return np.argsort(d, axis=1, kind="stable")

    def predict(self, reach, texture: float = 0.0):
        """(B, 120, V, 3) metres, body frame: the grasp pose plus the neighbours' mean
        displacement, plus ``texture`` times the nearest neighbour's deviation from that mean
        (the texture of :meth:`drinklib.learn.model.DrinkingModel.template`, without the learned
        residual: 0 = the template, 1 = the nearest demonstration's displacement)."""
        reach = _check(reach, N_REACH, "reach")
        k = min(self.k_, len(self.disp_))
        idx = self._order(reach_features(reach), self.reach_)[:, :k]
        gain = arm_length(reach) if self.scaled else np.ones(len(reach))
        disp = self.disp_[idx].mean(axis=1)
        if texture:
            disp = disp + texture * (self.disp_[idx[:, 0]] - disp)
        return reach[:, -1:] + gain[:, None, None, None] * disp


class BodyScaledTemplate(Baseline):
    """Mean template of arm-length-normalised displacements, times the trial's arm length.

    Each training drink's grasp displacement is divided by its trial's arm length
    (:func:`arm_length` over the reach: the frames known at test time), averaged, and multiplied
    by the query's arm length from its reach. With equal arm lengths it is :class:`MeanTemplate`.
    """

    name = "body-scaled-template"

    def fit(self, train_joints, **kwargs):
        j = _check(train_joints, N_SAMPLES, "train_joints")
        length = arm_length(j[:, :N_REACH])
        self.template_ = (grasp_displacements(j) / length[:, None, None, None]).mean(axis=0)
        return self

    def predict(self, reach):
        reach = _check(reach, N_REACH, "reach")
        return reach[:, -1:] + arm_length(reach)[:, None, None, None] * self.template_[None]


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
        shift = reach[:, -1:] - self.reach_[k][:, -1:]  # per-joint grasp-pose offset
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

    def __init__(self, n_weights_per_dim: int = 20, obs_std_m: float = 0.005, ridge: float = 1e-6):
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
        phi = self.promp_._rbfs_nd_sequence(self.t_).T  # (t * D, n_weights)
        proj = np.linalg.solve(phi.T @ phi + self.ridge * np.eye(phi.shape[1]), phi.T)
        w = (proj @ j.reshape(n, t, v * 3).transpose(0, 2, 1).reshape(n, -1).T).T
        cov = np.cov(w, rowvar=False) if n > 1 else np.zeros((w.shape[1],) * 2)
        self.promp_.from_weight_distribution(w.mean(axis=0), cov + self.ridge * np.eye(w.shape[1]))
        return self

    def predict(self, reach):
        reach = _check(reach, N_REACH, "reach")
        out = np.empty((len(reach), N_DRINK, self.n_nodes_, 3))
        cov = np.eye(self.n_nodes_ * 3) * self.obs_std_m**2
        for b, r in enumerate(reach.reshape(len(reach), N_REACH, -1)):
            p = self.promp_
            for i in range(N_REACH):
                p = p.condition_position(r[i], y_cov=cov, t=self.t_[i], t_max=1.0)
            out[b] = p.mean_trajectory(self.t_)[N_REACH:].reshape(N_DRINK, self.n_nodes_, 3)
        return out


class DMPBaseline(Baseline):
    """Two DMPs per query: grasp -> mouth pose of the nearest demo, then back to the grasp pose.

    ``fit`` finds each training trial's mouth event with
    :func:`drinklib.prep.segmentation.mouth_frame`.

    Parameters
    ----------
    n_weights_per_dim : int
        Forcing-term basis functions per coordinate.
    """

    name = "dmp"

    def __init__(self, n_weights_per_dim: int = 20):
        self.n_weights_per_dim = n_weights_per_dim

    def fit(self, train_joints, **kwargs):
        j = _check(train_joints, N_SAMPLES, "train_joints")
        self.nn_ = NearestNeighbour().fit(j)
        # (N,) mouth event as an index into the 120-frame drink, kept 5 frames off its ends.
        self.mouth_frame_ = np.clip(mouth_frame(j[:, :, HAND]) - N_REACH, 5, N_DRINK - 6)
        return self

    def _segment(self, demo: np.ndarray, start: np.ndarray, goal: np.ndarray, n: int):
        """DMP imitating ``demo`` (n, D), run from ``start`` to ``goal``; returns (n, D)."""
        dmp = DMP(
            n_dims=demo.shape[1],
            execution_time=1.0,
            dt=1.0 / (n - 1),
            n_weights_per_dim=self.n_weights_per_dim,
        )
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
                N_DRINK + 1, v * 3
            )  # grasp frame + drink
            m = self.mouth_frame_[k] + 1  # mouth index within demo
            grasp = reach[b, -1].reshape(-1)
            mouth = demo[m]
            there = self._segment(demo[: m + 1], grasp, mouth, m + 1)
            back = self._segment(demo[m:], mouth, grasp, N_DRINK + 1 - m)
            out[b] = np.concatenate([there[1:], back[1:]]).reshape(N_DRINK, v, 3)
        return out


class TrainedRunBaseline(Baseline):
    """A trained run (``drinklib.learn.run.load_run``) used as a baseline, e.g. the one-shot
    ablation."""

    def __init__(self, run):
        self.run = run
        self.name = run.name

    def fit(self, train_joints, **kwargs):
        return self

    def predict(self, reach):
        return self.run.generate(_check(reach, N_REACH, "reach"))


def fit_baselines(train_joints: np.ndarray, groups=None) -> dict[str, Baseline]:
    """All non-learned baselines fitted on the same training trials.

    Parameters
    ----------
    train_joints : ndarray (N, 150, 4, 3), metres, body frame.
    groups : ndarray (N,) of str, optional
        Participant of each training trial (k of the k-NN template is chosen by
        leave-one-participant-out among them).

    Returns
    -------
    dict name -> fitted baseline.
    """
    return {
        HoldLastPose.name: HoldLastPose().fit(train_joints),
        MeanTemplate.name: MeanTemplate().fit(train_joints),
        KNNTemplate.name: KNNTemplate().fit(train_joints, groups=groups),
        BodyScaledTemplate.name: BodyScaledTemplate().fit(train_joints),
        NearestNeighbour.name: NearestNeighbour().fit(train_joints),
        ProMPBaseline.name: ProMPBaseline().fit(train_joints),
        DMPBaseline.name: DMPBaseline().fit(train_joints),
    }
