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
    check_numeric_dtype(a, name)
    try:
        arr = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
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


def as_real_array(a: object, name: str, *, ndim: int | None = None, allow_nan: bool = False,
                  allow_inf: bool = False) -> np.ndarray:
    """``a`` as a float64 array of real numbers, by the rule of :func:`check_numeric_dtype`.

    For the inputs of the baselines and planners, where NaN or ±inf can carry a meaning
    (an unknown cell, an obstacle): each is refused unless the caller allows it. ``None``
    is refused (``np.asarray(None, float)`` would silently be NaN); ``ndim`` is checked
    when given (0 for a scalar).
    """
    if a is None:
        raise DataError(f"{name} is None; expected {'a number' if ndim == 0 else 'an array of numbers'}")
    if isinstance(a, bool | np.bool_):
        raise DataError(f"{name} must be a number, got the boolean {a!r}")
    check_numeric_dtype(a, name)
    try:
        arr = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
        raise DataError(f"{name} must be numeric: {exc}") from None
    if ndim is not None and arr.ndim != ndim:
        raise DataError(f"{name} must be {'a scalar' if ndim == 0 else f'{ndim}-D'}, got shape {arr.shape}")
    if not allow_nan and np.isnan(arr).any():
        raise DataError(f"{name} contains {int(np.isnan(arr).sum())} NaN value(s)")
    if not allow_inf and np.isinf(arr).any():
        raise DataError(f"{name} contains {int(np.isinf(arr).sum())} infinite value(s)")
    return arr


def check_numeric_dtype(a: object, name: str) -> None:
    """Refuse arrays that are not real numbers: strings, bytes, complex, dates, records.

    scikit-learn's rule: features must already be numbers. ``np.asarray(a, float)`` would
    silently parse numeric strings (``"1.5"``) and drop imaginary parts, so a wrong
    ``dtype`` is an error, not a conversion. An object array is accepted only if no
    element is a string or bytes (it may hold Python or numpy numbers).
    """
    if isinstance(a, str | bytes):
        raise DataError(f"{name} must be a numeric array, got {type(a).__name__}")
    if hasattr(a, "toarray") and hasattr(a, "nnz"):  # scipy.sparse, without importing it here
        raise DataError(f"{name} is a sparse matrix ({type(a).__name__}); the TRAL solvers are dense: pass "
                        f"{name}.toarray()")
    try:
        raw = a if isinstance(a, np.ndarray) else np.asarray(a)
    except (TypeError, ValueError) as exc:  # ragged nesting and the like
        raise DataError(f"{name} must be a numeric array: {exc}") from None
    kind = raw.dtype.kind
    if kind in "US":
        raise DataError(f"{name} has string dtype {raw.dtype}; convert it to numbers explicitly (strings are refused, "
                        "as in scikit-learn)")
    if kind == "c":
        raise DataError(f"{name} is complex ({raw.dtype}); only real numbers are accepted")
    if kind in "mMV":
        raise DataError(f"{name} has non-numeric dtype {raw.dtype}")
    if kind == "O" and any(isinstance(v, str | bytes) for v in raw.flat):
        raise DataError(f"{name} is an object array containing strings; convert it to numbers explicitly")


#: Largest (and smallest non-zero) magnitude of an entry of the least-squares data. Beyond
#: it the sums of squares of Eq. (4) overflow float64 (or underflow to zero: a Gram matrix
#: of 1e-200 features is exactly 0), so the objective would be inf or meaningless.
MAX_MAGNITUDE = 1e100


def check_magnitude(a: np.ndarray, name: str) -> None:
    """Refuse a finite array whose non-zero entries are too large or too small to square (see MAX_MAGNITUDE)."""
    # max and −min rather than max(|a|): no temporary copy of a (a third of a fit's fixed cost at 4000 × 1000).
    amax = max(float(np.max(a)), -float(np.min(a))) if a.size else 0.0
    if amax > MAX_MAGNITUDE or 0.0 < amax < 1.0 / MAX_MAGNITUDE:
        raise DataError(f"{name} has entries of magnitude up to {amax:.3g}, outside [1e-100, 1e100]: its sums of "
                        "squares would overflow or underflow float64; rescale it (e.g. standardise the features)")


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


def encode_labels(y: object, n: int, name: str = "terrain") -> tuple[np.ndarray, np.ndarray]:
    """Map class labels to ``0..c-1`` by scikit-learn's rule.

    Any 1-D array of labels is accepted: integers, booleans, strings, or floats that are
    whole numbers; the classes are the sorted unique labels (``np.unique``), as in
    ``LabelEncoder``. Refused, with a ``DataError``: continuous (non-integral) floats,
    NaN, missing values (``None``), labels of mixed kinds (strings and numbers), and
    anything that is not 1-D of length ``n``.

    Returns
    -------
    classes : ndarray of shape (c,)
        The distinct labels in sorted order (``classes_``).
    codes : ndarray of shape (n,), int64
        ``classes[codes]`` reproduces the labels.
    """
    if isinstance(y, str | bytes):
        raise DataError(f"{name} must be an array of labels, got a single {type(y).__name__}")
    # A list goes through an object array first: np.asarray(["a", 1]) would silently turn
    # the number into the string "1", hiding a mix of label kinds.
    try:
        t = y if isinstance(y, np.ndarray) else np.asarray(y, dtype=object)
    except (TypeError, ValueError) as exc:
        raise DataError(f"{name} must be a 1-D array of labels: {exc}") from None
    if t.ndim != 1:
        raise DataError(f"{name} labels must be 1-D, got shape {t.shape}")
    if t.shape[0] != n:
        raise DataError(f"{name} has {t.shape[0]} labels but X has {n} rows")
    if n == 0:
        raise DataError(f"{name} is empty")
    if t.dtype.kind == "O":
        kinds = set()
        for v in t:
            if isinstance(v, str | np.str_):
                # numpy's fixed-width strings drop trailing NULs, so "a\x00" would come back
                # as "a" (or merge with it): refuse rather than change a label silently.
                if v.endswith("\x00"):
                    raise DataError(f"{name} label {v!r} ends with a NUL character, which numpy strings cannot "
                                    "hold")
                kinds.add("string")
            elif isinstance(v, bytes | np.bytes_):
                kinds.add("bytes")
            elif isinstance(v, bool | int | float | np.integer | np.floating | np.bool_):
                kinds.add("number")
            elif v is None:
                raise DataError(f"{name} labels contain a missing value (None)")
            else:
                raise DataError(f"{name} labels must be numbers or strings, got {type(v).__name__}")
        if len(kinds) > 1:
            raise DataError(f"{name} labels mix {' and '.join(sorted(kinds))}; use one kind (scikit-learn refuses "
                            "mixed label types too)")
        t = np.asarray(t.tolist())
    kind = t.dtype.kind
    if kind in "cmMVO":
        raise DataError(f"{name} labels have unsupported dtype {t.dtype}")
    if kind == "f":
        if not np.all(np.isfinite(t)):
            raise DataError(f"{name} labels contain NaN or Inf")
        if not np.all(t == np.round(t)):
            raise DataError(f"{name} labels are continuous (non-integral floats); class labels must be discrete "
                            "(integers, booleans or strings)")
    try:
        classes, codes = np.unique(t, return_inverse=True)
    except TypeError as exc:
        raise DataError(f"{name} labels cannot be ordered: {exc}") from None
    return classes, codes.reshape(-1).astype(np.int64)


def one_hot(codes: np.ndarray, c: int) -> np.ndarray:
    """(n, c) indicator matrix of integer codes in ``0..c-1`` (the paper's Zᵀ)."""
    Z = np.zeros((codes.shape[0], c))
    Z[np.arange(codes.shape[0]), codes] = 1.0
    return Z


def encode_terrain(terrain: object, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Terrain as ``(Z, classes)``: (n,) labels by :func:`encode_labels`, or an (n, c) one-hot matrix.

    A 2-D ``terrain`` must be one-hot with every column used; its classes are ``0..c-1``.
    """
    t = terrain if isinstance(terrain, np.ndarray) else np.asarray(terrain, dtype=object)
    if t.ndim == 2:
        Z, _ = labels_to_one_hot(np.asarray(terrain), n)
        return Z, np.arange(Z.shape[1])
    classes, codes = encode_labels(terrain, n)
    return one_hot(codes, classes.shape[0]), classes


def as_one_hot(Z: object, n: int) -> np.ndarray:
    """Z as an (n, c) float matrix: (n,) labels of any kind are one-hot encoded (:func:`encode_labels`),
    2-D is validated as numbers."""
    z = Z if isinstance(Z, np.ndarray) else np.asarray(Z, dtype=object)
    if z.ndim == 1:
        return encode_terrain(Z, n)[0]
    Zm = as_float_matrix(z, "Z")
    check_rows(Zm, n, "Z")
    return Zm
