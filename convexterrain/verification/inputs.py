"""Input coercion shared by the checks: arrays in, validated least-squares data out.

The checks accept what the solvers accept (samples in rows): X (n, d); Y (n, r) or
(n,); Z (n, c) one-hot or (n,) integer labels. Bad input raises
:class:`~convexterrain.errors.DataError` through the package's validators.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._validation import check_modality_sizes
from ..tral.objective import check_block, check_lambdas
from ..tral.stats import LeastSquaresData, check_arrays


def least_squares_data(
    X: object, Y: object | None, Z: object | None, c: int | None = None
) -> LeastSquaresData:
    """Compressed (thin-QR) data of docs/mathematics.md §1; a missing Y or Z is taken as zero.

    ``c`` gives the number of columns of a missing Z (the U-step does not need Z). The
    arrays are validated once (:func:`~convexterrain.tral.stats.check_arrays`).
    """
    return LeastSquaresData.compressed(*check_arrays(X, Y, Z, z_labels=True, c=c), validated=True)


def sizes_and_lambdas(
    modality_sizes: Sequence[int], d: int, lam1: float | None, lam2: float | None
) -> tuple[tuple[int, ...], float, float]:
    """Validated modality sizes and λ's (None → 0)."""
    sizes = check_modality_sizes(modality_sizes, d)
    l1 = 0.0 if lam1 is None else lam1
    l2 = 0.0 if lam2 is None else lam2
    check_lambdas(l1, l2)
    return sizes, float(l1), float(l2)


def as_block(a: object, name: str, shape: tuple[int, int]) -> np.ndarray:
    """A V or U argument of the given shape (1-D accepted as one column).

    :func:`~convexterrain.tral.objective.check_block`, under the name the checks use."""
    return check_block(a, name, shape)
