"""SMAL: sequence-based multimodal apprenticeship learning.

The TRAL paper (Sec. V-B) compares against SMAL [14], "robot adaptation based upon
optimization-based state perception and MDP-based robot decision making" over sequences of
multimodal features. It gives no further detail. This implementation has the three parts
the description names, each fixed as documented on :class:`SMAL`:

1. sequence features: each sample is described by the mean of its run's features over a
   causal temporal window (the current frame and the ``window − 1`` before it);
2. modality-sparse state perception: the terrain state is perceived by the group-lasso
   representation of Eq. (3) (modalities as groups, the same R-norm as TRAL), solved
   exactly by the conic solver Clarabel;
3. decisions over terrain states: a hidden Markov model over the terrain state, filtered
   forward along each run, and a policy mapping each state to the expert's control there;
   the control is the policy's expectation under the filtered belief.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.special import log_softmax, logsumexp
from sklearn.base import BaseEstimator

from ..errors import DataError
from ..solvers import representation_learning
from ._inputs import check_fit_inputs, check_groups, check_predict_X


def window_means(X: np.ndarray, run_ids: np.ndarray, window: int) -> np.ndarray:
    """Causal moving mean of the rows of X over ``window`` samples, restarted at every run.

    Rows of one run are taken in the order they appear (the dataset stores each run in time
    order); the first rows of a run average over the rows available so far.
    """
    out = np.empty_like(X)
    for r in np.unique(run_ids):
        idx = np.flatnonzero(run_ids == r)
        csum = np.cumsum(X[idx], axis=0)
        lagged = np.zeros_like(csum)
        if window < idx.size:
            lagged[window:] = csum[:-window]
        count = np.minimum(np.arange(1, idx.size + 1), window)[:, None]
        out[idx] = (csum - lagged) / count
    return out


class SMAL(BaseEstimator):
    """Sequence features, modality-sparse terrain perception, HMM belief and state policy.

    Perception: ``V`` solves Eq. (3), min ‖X̃V − Z̃‖² + λ Σ_i Σ_j ‖v_i^j‖, on the windowed
    features X̃ and the one-hot terrains Z̃, both centred on the training means (the intercept
    is not penalised). Terrain scores ``s(x) = (x̃ − x̄)ᵀV + z̄`` become state posteriors
    ``p(k | x) = softmax(β s(x))_k``; the temperature β > 0 is the maximum-likelihood value on
    the training samples (a one-dimensional convex fit: SMAL's perception is a regression,
    not a probability model, and the HMM needs probabilities).

    HMM: states are the training terrains. The transition matrix is estimated from the
    label sequences of the training runs with add-one (Dirichlet) smoothing, the initial
    distribution from the first label of each run, add-one smoothed. Emissions use the
    hybrid scaled likelihood p(x | k) ∝ p(k | x) / p(k), p(k) the training class frequency.
    The belief is filtered forward (causally) along each run given at prediction.

    Decision: SMAL's MDP maps terrain states to actions learned from the demonstrations; with
    the states observed only through the belief and the demonstrated action of a state
    being the expert's mean control on that terrain, the decision is the belief-weighted
    control ``ŷ_t = Σ_k b_t(k) ȳ_k`` (the TRAL paper gives no reward or action space; this is
    the expected demonstrated action under the belief).

    Parameters
    ----------
    window : int, default 10
        Samples in the causal temporal window (1: no window).
    lam : float, default 1.0
        Weight of the R-norm in the perception (Eq. 3, raw sums of squares as Eq. 4).

    Attributes
    ----------
    V_ : (d, c) perception weights.  beta_ : temperature.  transition_ : (c, c), rows sum to 1.
    initial_, prior_ : (c,).  controls_ : (c, r) policy.  classes_ : (c,) terrain labels.
    """

    def __init__(self, window: int = 10, lam: float = 1.0) -> None:
        self.window = window
        self.lam = lam

    def _check_params(self) -> None:
        if not isinstance(self.window, int | np.integer) or isinstance(self.window, bool) or self.window < 1:
            raise DataError(f"window must be a positive integer, got {self.window!r}")
        if not (np.isfinite(self.lam) and self.lam >= 0):
            raise DataError(f"lam must be a finite number >= 0, got {self.lam!r}")

    def fit(self, X: object, Y: object, terrain: object, modality_sizes: Sequence[int] | None = None,
            run_ids: object = None) -> SMAL:
        """Fit perception, HMM and policy.

        Parameters
        ----------
        X : (n, d) features, each run's rows in time order.  Y : (n, r) or (n,) expert controls.
        terrain : (n,) integer labels.  modality_sizes : d_1..d_m (None: a single modality).
        run_ids : (n,) run of each row (None: all rows are one run).
        """
        self._check_params()
        X, Y, classes, codes, sizes = check_fit_inputs(X, Y, terrain, modality_sizes)
        runs = check_groups(run_ids, X.shape[0])
        c = classes.size
        Xw = window_means(X, runs, int(self.window))
        Z = np.eye(c)[codes]
        self.x_mean_, self.z_mean_ = Xw.mean(axis=0), Z.mean(axis=0)
        # Clarabel solves the conic form of Eq. (3) exactly, several times faster than mm here.
        self.V_ = representation_learning(Xw - self.x_mean_, Z - self.z_mean_, sizes, float(self.lam),
                                          solver="clarabel")
        scores = (Xw - self.x_mean_) @ self.V_ + self.z_mean_

        def nll(log_beta: float) -> float:
            return -float(log_softmax(np.exp(log_beta) * scores, axis=1)[np.arange(codes.size), codes].sum())

        self.beta_ = float(np.exp(minimize_scalar(nll, bounds=(-5.0, 8.0), method="bounded").x))
        counts = np.ones((c, c))
        first = np.ones(c)
        for r in np.unique(runs):
            seq = codes[runs == r]
            first[seq[0]] += 1
            np.add.at(counts, (seq[:-1], seq[1:]), 1.0)
        self.transition_ = counts / counts.sum(axis=1, keepdims=True)
        self.initial_ = first / first.sum()
        self.prior_ = np.bincount(codes, minlength=c) / codes.size
        self.controls_ = np.stack([Y[codes == k].mean(axis=0) for k in range(c)])
        self.classes_ = classes
        self.modality_sizes_ = sizes
        self.n_features_in_ = X.shape[1]
        return self

    def belief(self, X: object, run_ids: object = None) -> np.ndarray:
        """Forward-filtered terrain-state belief b_t(k) = p(state_t = k | x_1..x_t), (n, c)."""
        X = check_predict_X(self, X)
        runs = check_groups(run_ids, X.shape[0])
        scores = (window_means(X, runs, int(self.window)) - self.x_mean_) @ self.V_ + self.z_mean_
        log_emit = log_softmax(self.beta_ * scores, axis=1) - np.log(self.prior_)
        log_A = np.log(self.transition_)
        out = np.empty_like(log_emit)
        for r in np.unique(runs):
            idx = np.flatnonzero(runs == r)
            log_b = np.log(self.initial_) + log_emit[idx[0]]
            log_b -= logsumexp(log_b)
            out[idx[0]] = log_b
            for t in idx[1:]:
                log_b = logsumexp(log_b[:, None] + log_A, axis=0) + log_emit[t]
                log_b -= logsumexp(log_b)
                out[t] = log_b
        return np.exp(out)

    def predict_terrain(self, X: object, run_ids: object = None) -> np.ndarray:
        """Most probable terrain state under the filtered belief, (n,)."""
        return self.classes_[np.argmax(self.belief(X, run_ids), axis=1)]

    def predict(self, X: object, run_ids: object = None) -> np.ndarray:
        """Belief-weighted demonstrated control, (n, r)."""
        return self.belief(X, run_ids) @ self.controls_
