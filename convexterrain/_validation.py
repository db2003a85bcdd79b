"""Input validation shared by every layer (it sits beside ``errors`` at the bottom).

Every public entry point converts its arrays through these helpers so that bad input
raises a :class:`~convexterrain.errors.DataError` naming the argument and the problem,
never a bare numpy traceback or a silently wrong answer.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .errors import DataError


def as_float_matrix(a: object, name: str, *, ndim: int = 2, allow_1d: bool = False) -> np.ndarray:
    """Return ``a`` as a finite C-contiguous float64 array of ``ndim`` dimensions.

    Parameters
    ----------
    a : array_like
        The input.
    name : str
        Argument name used in error messages.
    ndim : int
        Required number of dimensions.
    allow_1d : bool
        If true and ``ndim == 2``, a 1-D input is accepted as a single column.
    """
    try:
        arr = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise DataError(f"{name} must be numeric, got {type(a).__name__}: {exc}") from None
    if allow_1d and ndim == 2 and arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != ndim:
        raise DataError(f"{name} must be {ndim}-D, got shape {arr.shape}")
    if arr.size == 0:
        raise DataError(f"{name} is empty (shape {arr.shape})")
    if not np.all(np.isfinite(arr)):
        bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
        raise DataError(f"{name} contains {bad} NaN or Inf value(s)")
    return np.ascontiguousarray(arr)


def check_modality_sizes(modality_sizes: Sequence[int], d: int) -> tuple[int, ...]:
    """Validate modality sizes: positive integers summing to the feature dimension ``d``."""
    try:
        sizes = tuple(int(s) for s in modality_sizes)
    except (TypeError, ValueError):
        raise DataError(f"modality_sizes must be a sequence of integers, got {modality_sizes!r}") from None
    if any(int(s) != s for s in np.asarray(modality_sizes, dtype=float).ravel()):
        raise DataError(f"modality_sizes must be integers, got {list(modality_sizes)}")
    if len(sizes) == 0:
        raise DataError("modality_sizes is empty: at least one modality is needed")
    empty = [j for j, s in enumerate(sizes) if s <= 0]
    if empty:
        raise DataError(f"modality {empty[0]} has size {sizes[empty[0]]}: every modality needs at least one feature")
    if sum(sizes) != d:
        raise DataError(f"modality sizes sum to {sum(sizes)} but X has d = {d} columns")
    return sizes


def check_rows(a: np.ndarray, n: int, name: str, ref: str = "X") -> None:
    """Raise if ``a`` does not have ``n`` rows (the number of rows of ``ref``)."""
    if a.shape[0] != n:
        raise DataError(f"{name} has {a.shape[0]} rows but {ref} has {n}")


def labels_to_one_hot(terrain: object, n: int, n_classes: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Convert terrain labels (``(n,)`` ints or ``(n, c)`` one-hot) to a one-hot matrix.

    Returns
    -------
    Z : ndarray of shape (n, c)
        One-hot indicator matrix (the paper's Zᵀ).
    labels : ndarray of shape (n,)
        Integer labels in ``0..c-1``.
    """
    t = np.asarray(terrain)
    if t.ndim == 2:
        Z = as_float_matrix(t, "terrain")
        check_rows(Z, n, "terrain")
        if not np.all((Z == 0) | (Z == 1)) or not np.all(Z.sum(axis=1) == 1):
            raise DataError("a 2-D terrain must be one-hot: entries in {0, 1}, exactly one 1 per row")
        labels = Z.argmax(axis=1)
        c = Z.shape[1]
    elif t.ndim == 1:
        if t.shape[0] != n:
            raise DataError(f"terrain has {t.shape[0]} entries but X has {n} rows")
        if t.dtype.kind not in "iub":
            if t.dtype.kind == "f" and np.all(np.isfinite(t)) and np.all(t == np.round(t)):
                t = t.astype(np.int64)
            else:
                raise DataError(f"terrain labels must be integers, got dtype {t.dtype}")
        labels = t.astype(np.int64)
        if labels.size and labels.min() < 0:
            raise DataError(f"terrain labels must be >= 0, got {labels.min()}")
        c = int(labels.max()) + 1 if n_classes is None else int(n_classes)
        if labels.max() >= c:
            raise DataError(f"terrain label {labels.max()} out of range for {c} classes")
        Z = np.zeros((n, c))
        Z[np.arange(n), labels] = 1.0
    else:
        raise DataError(f"terrain must be (n,) integer labels or (n, c) one-hot, got shape {t.shape}")
    missing = [i for i in range(c) if not np.any(labels == i)]
    if missing:
        raise DataError(f"terrain class {missing[0]} has no samples (classes must be 0..c-1, each present)")
    return Z, labels


def as_one_hot(Z: object, n: int) -> np.ndarray:
    """Z as an (n, c) float matrix: (n,) integer labels are one-hot encoded, 2-D is validated."""
    z = np.asarray(Z)
    if z.ndim == 1:
        return labels_to_one_hot(z, n)[0]
    Zm = as_float_matrix(z, "Z")
    check_rows(Zm, n, "Z")
    return Zm
