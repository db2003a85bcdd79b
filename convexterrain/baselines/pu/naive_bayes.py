"""Positive Naive Bayes (Denis et al.) as the PU traversability paper states it (Sec. IV-B).

With PD the positive (traversed) cells, UD the unlabelled ones, C(f, S) the count of word
f in the cells S and C(S) = Σ_f C(f, S):

    P(f | trav)  = (α_p + C(f, PD)) / (α_p |V| + C(PD)),                 α_p = 1/|V|
    C_N(f)       = max{ C(f, UD) − P(f | trav) P(trav) C(UD), 0 }
    P(f | ¬trav) = (α_n + C_N(f) η) / (α_n |V| + (1 − P(trav)) C(UD)),    α_n = 1

η normalises the unsmoothed estimate C_N(f) η / ((1 − P(trav)) C(UD)) to sum to one over
the vocabulary, η = (1 − P(trav)) C(UD) / Σ_f C_N(f), so that P(· | ¬trav) sums to one.
A cell's words f_1..f_n are combined by Naive Bayes (multinomial likelihood, the
multinomial coefficient cancels):

    P(trav | f_1..f_n) = P(trav) Π P(f_i | trav) / [P(trav) Π P(f_i | trav) + (1 − P(trav)) Π P(f_i | ¬trav)].

With terrain models the classifier is one-vs-all: P(trav | f_1..f_n) = max_m P_m(trav | f_1..f_n).

Why α_p ≠ α_n: a word never seen has P(f | trav) = 1 / (|V| (1 + C(PD))) against
P(f | ¬trav) = 1 / (|V| + (1 − P(trav)) C(UD)); the first is the smaller whenever
|V| C(PD) > (1 − P(trav)) C(UD), so a cell of unseen words is classified not traversable.
With α_p = α_n = 1 it would be traversable, since C(PD) ≪ (1 − P(trav)) C(UD).
"""

from __future__ import annotations

import numpy as np
from scipy.special import expit

from ._base import PUClassifier, padded_sum


class PositiveNaiveBayes(PUClassifier):
    """Positive Naive Bayes traversability classifier (PU paper Sec. IV-B, IV-D).

    Parameters
    ----------
    prior : float
        P(trav), the class prior (Denis et al. take it as known; the paper does not state
        its value, 0.5 is the neutral default).
    n_words : int, optional
        |V|. Default: one more than the largest word seen in ``fit``.
    alpha_p, alpha_n : float, optional
        Smoothing of the positive and negative estimates; default the paper's 1/|V| and 1.
    terrain_models : bool
        Assign local maps to terrain models by the χ² test (Sec. IV-D); false: one model.
    alpha : float
        Significance level of the χ² test (the paper: 0.05).

    Attributes
    ----------
    n_words_ : int
    models_ : list of TerrainModel
    assignments_ : list of int
        Model each local map was merged into, in order.
    """

    def __init__(self, prior: float = 0.5, n_words: int | None = None, alpha_p: float | None = None,
                 alpha_n: float = 1.0, terrain_models: bool = True, alpha: float = 0.05):
        self.prior = prior
        self.n_words = n_words
        self.alpha_p = alpha_p
        self.alpha_n = alpha_n
        self.terrain_models = terrain_models
        self.alpha = alpha

    def class_conditionals(self, model: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """P(f | trav) and P(f | ¬trav), each of shape (|V|,), of terrain model ``model``."""
        m = self.models_[model]
        v = self.n_words_
        a_p = 1.0 / v if self.alpha_p is None else float(self.alpha_p)
        a_n = float(self.alpha_n)
        pi = float(self.prior)
        p_pos = (a_p + m.positive) / (a_p * v + m.positive.sum())
        c_ud = m.unlabelled.sum()
        c_n = np.maximum(m.unlabelled - p_pos * pi * c_ud, 0.0)
        # η: the unsmoothed C_N(f) η / ((1 − π) C(UD)) sums to one. Without any negative
        # evidence (Σ C_N = 0) the estimate is the smoothing alone, uniform.
        eta = (1 - pi) * c_ud / c_n.sum() if c_n.sum() > 0 else 0.0
        p_neg = (a_n + c_n * eta) / (a_n * v + (1 - pi) * c_ud)
        return p_pos, p_neg

    def _log_ratio_tables(self) -> np.ndarray:
        if "_tables" not in self.__dict__:
            self._tables = np.stack([np.log(p) - np.log(n) for p, n in
                                     (self.class_conditionals(k) for k in range(len(self.models_)))])
        return self._tables

    def predict_proba(self, words: object) -> np.ndarray:
        """P(trav | f_1..f_n) of each cell (n_cells,), the maximum over terrain models."""
        w = self._check_predict(words)
        pi = float(self.prior)
        logit = np.log(pi / (1 - pi)) + padded_sum(self._log_ratio_tables(), w)  # (M, n_cells)
        return expit(logit).max(axis=0)
