"""Input checks shared by the TRAL comparison baselines (NoChar, LfD, SMAL)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._validation import as_float_matrix, check_modality_sizes, check_rows, encode_labels
from ..errors import DataError


def check_fit_inputs(
    X: object, Y: object, terrain: object, modality_sizes: Sequence[int] | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[int, ...]]:
    """Validate a baseline's training data.

    Returns
    -------
    X : (n, d) float.  Y : (n, r) float.
    classes : (c,) the distinct terrain labels, sorted (any kind ``encode_labels`` accepts).
    codes : (n,) labels as 0..c-1.
    sizes : modality sizes (one modality of size d when ``modality_sizes`` is None).
    """
    X = as_float_matrix(X, "X")
    n, d = X.shape
    Y = as_float_matrix(Y, "Y", allow_1d=True)
    check_rows(Y, n, "Y")
    # One label rule for every estimator, scikit-learn's (as TRAL): integers, booleans,
    # strings or whole-number floats, mapped to the sorted classes.
    classes, codes = encode_labels(terrain, n, "terrain")
    if classes.size < 2:
        raise DataError("terrain has a single class; a terrain classifier needs at least two terrain types")
    sizes = (d,) if modality_sizes is None else check_modality_sizes(modality_sizes, d)
    return X, Y, classes, codes.astype(np.int64), sizes


def check_predict_X(estimator: object, X: object) -> np.ndarray:
    """``X`` for ``predict``: fitted estimator, finite 2-D array with the training width."""
    if not hasattr(estimator, "n_features_in_"):
        raise DataError(f"this {type(estimator).__name__} instance is not fitted yet; call fit first")
    X = as_float_matrix(X, "X")
    if X.shape[1] != estimator.n_features_in_:
        raise DataError(f"X has {X.shape[1]} features but the model was fitted with {estimator.n_features_in_}")
    return X


def check_groups(groups: object, n: int, name: str = "run_ids") -> np.ndarray:
    """Integer sequence ids of shape (n,) (all zeros when None: one sequence)."""
    if groups is None:
        return np.zeros(n, dtype=np.int64)
    g = np.asarray(groups)
    if g.shape != (n,) or g.dtype.kind not in "iu":
        raise DataError(f"{name} must be integers of shape ({n},), got {g.dtype} {g.shape}")
    return g.astype(np.int64)
