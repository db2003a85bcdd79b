"""Validation and counting of bags of words (PU paper Sec. IV-B: the counting function C)."""

from __future__ import annotations

import numpy as np

from ..._validation import check_numeric_dtype
from ...errors import DataError


def check_words(words: object, n_words: int | None = None) -> np.ndarray:
    """``words`` as an int64 ``(n_cells, n_obs)`` array of words in ``[0, n_words)``, −1 padding.

    Raises
    ------
    DataError
        Not 2-D, not integers, a value below −1, or a word outside the vocabulary.
    """
    check_numeric_dtype(words, "words")
    try:
        w = np.asarray(words)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise DataError(f"words must be a (n_cells, n_obs) array of word indices: {exc}") from None
    if w.dtype.kind == "O":
        raise DataError("words must be an integer array, got an object array")
    if w.ndim == 1:
        w = w[:, None]
    if w.ndim != 2 or w.shape[0] == 0:
        raise DataError(f"words must be a non-empty (n_cells, n_obs) array, got shape {w.shape}")
    if w.dtype.kind not in "iu":
        if w.dtype.kind != "f" or not np.all(np.isfinite(w)) or np.any(w != np.round(w)):
            raise DataError(f"words must be integers (word indices, -1 for padding), got dtype {w.dtype}")
    w = w.astype(np.int64)
    if np.any(w < -1):
        raise DataError(f"words must be >= 0, or -1 for padding; got {int(w.min())}")
    if n_words is not None and np.any(w >= n_words):
        bad = np.unique(w[w >= n_words])
        raise DataError(f"{bad.size} word(s) outside the vocabulary of size |V| = {n_words}, e.g. {bad[:5].tolist()}")
    return w


def check_labelled(labelled: object, n_cells: int) -> np.ndarray:
    """``labelled`` as a bool ``(n_cells,)`` array."""
    check_numeric_dtype(labelled, "labelled")
    try:
        y = np.asarray(labelled)
    except (TypeError, ValueError) as exc:
        raise DataError(f"labelled must be a (n_cells,) array of booleans: {exc}") from None
    if y.dtype.kind == "O":
        raise DataError("labelled must be booleans, got an object array")
    if y.shape != (n_cells,):
        raise DataError(f"labelled must have shape ({n_cells},) (one flag per cell), got {y.shape}")
    if y.dtype != bool:
        if not np.all(np.isin(y, (0, 1))):
            raise DataError("labelled must be booleans (True: under the robot's footprint)")
        y = y.astype(bool)
    return y


def counts(words: np.ndarray, n_words: int) -> np.ndarray:
    """C(f, S) for every f: occurrences, with multiplicity, of each word in the cells ``words``."""
    w = words[words >= 0]
    return np.bincount(w, minlength=n_words).astype(np.float64)
