"""NoChar: imitation through multiclass terrain classification, no representation learning.

The TRAL paper (Sec. V-B) compares against "an imitation learning method using
optimization-based multiclass classification [54] with no representation learning
(NoChar)": classify the terrain from the raw feature vector, then act as the expert acted
on that terrain. It gives no further detail (neither the classifier's loss nor how a class
becomes a control), so this implementation fixes both, and says so here.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from sklearn.base import BaseEstimator
from sklearn.linear_model import LogisticRegression

from ..errors import DataError
from ._inputs import check_fit_inputs, check_predict_X

OUTPUTS = ("class", "expected")


class NoChar(BaseEstimator):
    """Terrain classifier on raw features whose predicted class selects a demonstrated control.

    Classifier: L2-regularised multinomial logistic regression on the concatenated raw
    features (scikit-learn's ``LogisticRegression``, lbfgs), a convex optimisation-based
    multiclass classifier as [54] is described; modality structure is ignored (that is the
    point of the baseline: no representation learning). Each class's control is the mean
    expert control over the training samples of that terrain.

    Two readings of "output that class's control" are offered:

    * ``output="class"`` (default, the one the reproduction's tables use): the control of
      the most probable terrain, ``ŷ = ȳ_{argmax_k p(k|x)}``;
    * ``output="expected"``: the probability-weighted control ``ŷ = Σ_k p(k|x) ȳ_k``.

    Parameters
    ----------
    C : float, default 1.0
        Inverse L2 regularisation strength of the classifier.
    output : {"class", "expected"}, default "class"
    max_iter : int, default 1000
        Iteration limit of lbfgs.

    Attributes
    ----------
    classifier_ : the fitted ``LogisticRegression``.
    classes_ : (c,) terrain labels.  controls_ : (c, r) mean demonstrated control per terrain.
    n_features_in_ : d.
    """

    def __init__(self, C: float = 1.0, output: str = "class", max_iter: int = 1000) -> None:
        self.C = C
        self.output = output
        self.max_iter = max_iter

    def fit(self, X: object, Y: object, terrain: object, modality_sizes: Sequence[int] | None = None) -> NoChar:
        """Fit the terrain classifier and the per-terrain controls.

        Parameters
        ----------
        X : (n, d) features.  Y : (n, r) or (n,) expert controls.  terrain : (n,) integer labels.
        modality_sizes : accepted for a common interface and checked; not used.
        """
        if self.output not in OUTPUTS:
            raise DataError(f"output must be one of {OUTPUTS}, got {self.output!r}")
        if not (np.isfinite(self.C) and self.C > 0):
            raise DataError(f"C must be a positive finite number, got {self.C!r}")
        X, Y, classes, codes, _ = check_fit_inputs(X, Y, terrain, modality_sizes)
        self.classifier_ = LogisticRegression(C=self.C, max_iter=self.max_iter).fit(X, codes)
        self.classes_ = classes
        self.controls_ = np.stack([Y[codes == k].mean(axis=0) for k in range(classes.size)])
        self.n_features_in_ = X.shape[1]
        return self

    def predict_terrain(self, X: object) -> np.ndarray:
        """Most probable terrain label, (n,)."""
        X = check_predict_X(self, X)
        return self.classes_[self.classifier_.predict(X)]

    def predict(self, X: object) -> np.ndarray:
        """Controls (n, r): the demonstrated control of the predicted terrain (see ``output``)."""
        X = check_predict_X(self, X)
        if self.output == "class":
            return self.controls_[self.classifier_.predict(X)]
        return self.classifier_.predict_proba(X) @ self.controls_
