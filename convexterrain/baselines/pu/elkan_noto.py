"""Learning from positive and unlabelled data (Elkan and Noto), as the PU paper uses it (Sec. IV-C).

P(label | f) is learnt by Naive Bayes from labelled (PD) against unlabelled (UD)
observations, with the smoothing of Sec. IV-B:

    P(f | label) = (α_p + C(f, PD)) / (α_p |V| + C(PD)),   P(f | unl) = (α_n + C(f, UD)) / (α_n |V| + C(UD)),
    P(label)     = C(PD) / (C(PD) + C(UD)),
    g(f) = P(label | f) = P(f | label) P(label) / (P(f | label) P(label) + P(f | unl) (1 − P(label))).

Under "selected completely at random", P(trav | f) = P(label | f) / c. The paper takes c by
the maximum estimate of Elkan and Noto (their e₃ = max g over the examples, here over the
words observed in training: the largest c, the most conservative P(trav | f)), and caps

    P(trav | f) = min{ g(f) / c, 1 − ε }.

With terrain models the combination is feature-wise, P(trav | f) = max_m P_m(trav | f). The
words of a cell are fused by the log-odds update of the static-map assumption

    logodds(trav | f_1..f_n) = logodds(trav | f_n) + logodds(trav | f_1..f_{n−1}) − logodds(trav).

The paper prints ``+ logodds(trav)``; Bayes' rule with conditionally independent
observations gives ``−`` (each logodds(trav | f_i) contains the prior once; the fused value
must contain it once). With the default prior 0.5, logodds(trav) = 0 and the two agree.
"""

from __future__ import annotations

import numpy as np
from scipy.special import expit, logit

from ...errors import DataError
from ._base import PUClassifier, padded_sum


class ElkanNoto(PUClassifier):
    """POS traversability classifier: Elkan–Noto on Naive Bayes, log-odds fusion (PU paper Sec. IV-C, IV-D).

    Parameters
    ----------
    prior : float
        P(trav) in the log-odds fusion.
    eps : float
        ε of the cap P(trav | f) ≤ 1 − ε.
    n_words, alpha_p, alpha_n, terrain_models, alpha
        As for :class:`~convexterrain.baselines.pu.PositiveNaiveBayes`.

    Attributes
    ----------
    c_ : list of float
        The constant c of each terrain model.
    """

    def __init__(self, prior: float = 0.5, eps: float = 1e-3, n_words: int | None = None,
                 alpha_p: float | None = None, alpha_n: float = 1.0, terrain_models: bool = True,
                 alpha: float = 0.05):
        self.prior = prior
        self.eps = eps
        self.n_words = n_words
        self.alpha_p = alpha_p
        self.alpha_n = alpha_n
        self.terrain_models = terrain_models
        self.alpha = alpha

    def _check_params(self) -> None:
        super()._check_params()
        if not 0 < self.eps < 1:
            raise DataError(f"eps must be in (0, 1), got {self.eps}")

    def label_proba(self, model: int = 0) -> np.ndarray:
        """g(f) = P(label | f) for every word (|V|,), terrain model ``model``."""
        m = self.models_[model]
        v = self.n_words_
        a_p = 1.0 / v if self.alpha_p is None else float(self.alpha_p)
        a_n = float(self.alpha_n)
        c_pd, c_ud = m.positive.sum(), m.unlabelled.sum()
        p_l = c_pd / (c_pd + c_ud) if c_pd + c_ud > 0 else 0.0
        like_l = (a_p + m.positive) / (a_p * v + c_pd) * p_l
        like_u = (a_n + m.unlabelled) / (a_n * v + c_ud) * (1 - p_l)
        return like_l / (like_l + like_u)

    @property
    def c_(self) -> list[float]:
        """c of each model: the maximum of g over the words observed in its training data."""
        out = []
        for k, m in enumerate(self.models_):
            seen = (m.positive + m.unlabelled) > 0
            out.append(float(self.label_proba(k)[seen].max()) if seen.any() else 0.0)
        return out

    def trav_proba_words(self) -> np.ndarray:
        """P(trav | f) for every word (|V|,): min(g/c, 1 − ε) per model, maximum over models."""
        if "_tables" not in self.__dict__:
            # A model without positive words (a local map with an empty footprint started it)
            # has c = 0 and says nothing is traversable.
            per_model = [np.minimum(self.label_proba(k) / c, 1 - self.eps) if c > 0 else np.zeros(self.n_words_)
                         for k, c in enumerate(self.c_)]
            self._tables = np.max(per_model, axis=0)
        return self._tables

    def predict_proba(self, words: object) -> np.ndarray:
        """P(trav | f_1..f_n) of each cell (n_cells,) by the log-odds fusion of its words."""
        w = self._check_predict(words)
        l0 = float(logit(self.prior))
        n = (w >= 0).sum(axis=1)
        # Σ_i logodds(trav | f_i) − (n − 1) logodds(trav); a cell without words keeps the prior.
        with np.errstate(divide="ignore"):  # P(trav | f) = 0 gives log-odds -inf: not traversable
            fused = padded_sum(logit(self.trav_proba_words()), w) - (n - 1) * l0
        return expit(np.where(n > 0, fused, l0))
