"""Sequential learning over local maps with terrain models, shared by PNB and POS (Sec. IV-D, IV-E)."""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from ...errors import DataError
from ._words import check_labelled, check_words, counts
from .terrain_models import TerrainModel, assign


class PUClassifier(ClassifierMixin, BaseEstimator):
    """Base of the positive/unlabelled traversability classifiers.

    ``fit(words, labelled, local_map=None)`` learns from cells given as bags of words;
    ``partial_fit`` adds one local map at any time (the paper's retraining). Subclasses
    implement :meth:`predict_proba` from ``models_``.
    """

    def _check_params(self) -> None:
        for name in ("prior", "alpha"):
            v = getattr(self, name)
            if isinstance(v, bool | str | bytes) or not (np.isscalar(v) and np.isreal(v)):
                raise DataError(f"{name} must be a number in (0, 1), got {v!r}")
        if self.n_words is not None and (isinstance(self.n_words, bool)
                                         or not isinstance(self.n_words, int | np.integer)):
            raise DataError(f"n_words = |V| must be a positive integer or None, got {self.n_words!r}")
        if not 0 < self.prior < 1:
            raise DataError(f"prior = P(trav) must be in (0, 1), got {self.prior}")
        if not 0 < self.alpha < 1:
            raise DataError(f"alpha (the χ² test's significance level) must be in (0, 1), got {self.alpha}")
        if self.n_words is not None and int(self.n_words) < 1:
            raise DataError(f"n_words = |V| must be a positive integer, got {self.n_words}")

    def fit(self, words: object, labelled: object, local_map: object = None) -> PUClassifier:
        """Learn from cells ``words`` (n_cells, n_obs) with flags ``labelled`` (n_cells,).

        Parameters
        ----------
        words : array_like of int (n_cells, n_obs)
            Words in ``[0, |V|)`` observed in each cell, −1 for padding.
        labelled : array_like of bool (n_cells,)
            Cells under the robot's footprint (positive); the others are unlabelled.
        local_map : array_like of int (n_cells,), optional
            Local map of each cell. Maps are learnt one after the other in order of first
            appearance, each assigned to a terrain model by the χ² test (``terrain_models``
            true). Without it all cells are one local map, hence one model.
        """
        self._check_params()
        w = check_words(words, None if self.n_words is None else int(self.n_words))
        y = check_labelled(labelled, w.shape[0])
        # |V| is the vocabulary size when given; otherwise the words seen in fit define it.
        self.n_words_ = int(self.n_words) if self.n_words is not None else int(w.max()) + 1
        self.models_: list[TerrainModel] = []
        self.assignments_: list[int] = []
        if local_map is None:
            groups = [np.arange(w.shape[0])]
        else:
            g = np.asarray(local_map)
            if g.shape != (w.shape[0],):
                raise DataError(f"local_map must have shape ({w.shape[0]},), got {g.shape}")
            _, first, inv = np.unique(g, return_index=True, return_inverse=True)
            groups = [np.flatnonzero(inv.ravel() == k) for k in np.argsort(first)]
        if not np.any(w[y] >= 0):
            raise DataError("no labelled cell has a word: positive examples (cells under the footprint) are needed")
        for idx in groups:
            self._learn_map(w[idx], y[idx])
        return self

    def partial_fit(self, words: object, labelled: object) -> PUClassifier:
        """Learn one more local map (sequential retraining, Sec. IV-E)."""
        if not hasattr(self, "models_"):
            return self.fit(words, labelled)
        w = check_words(words, self.n_words_)
        self._learn_map(w, check_labelled(labelled, w.shape[0]))
        return self

    def _learn_map(self, w: np.ndarray, y: np.ndarray) -> None:
        pos, unl = counts(w[y], self.n_words_), counts(w[~y], self.n_words_)
        k = None
        if self.models_ and self.terrain_models:
            k, _ = assign(self.models_, pos, self.alpha)
        elif self.models_:
            k = 0
        if k is None:
            self.models_.append(TerrainModel(pos, unl))
            k = len(self.models_) - 1
        else:
            self.models_[k].merge(pos, unl)
        self.assignments_.append(k)
        self._invalidate()

    def _invalidate(self) -> None:
        self.__dict__.pop("_tables", None)

    def _check_predict(self, words: object) -> np.ndarray:
        if not hasattr(self, "models_"):
            raise DataError(f"{type(self).__name__} is not fitted: call fit(words, labelled) first")
        return check_words(words, self.n_words_)

    def predict(self, words: object) -> np.ndarray:
        """Traversable iff P(trav | f_1..f_n) > 0.5 (the paper's rule, Sec. V)."""
        return self.predict_proba(words) > 0.5

    @property
    def n_models_(self) -> int:
        return len(self.models_)


def padded_sum(table: np.ndarray, words: np.ndarray) -> np.ndarray:
    """Σ over each row's words of ``table[..., word]``; padding (−1) adds 0.

    ``table`` is ``(..., |V|)``; the result is ``(..., n_cells)``.
    """
    ext = np.concatenate([table, np.zeros(table.shape[:-1] + (1,))], axis=-1)
    idx = np.where(words >= 0, words, table.shape[-1])
    return ext[..., idx].sum(axis=-1)
