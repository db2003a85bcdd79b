"""Exact λ1 thresholds of Eq. (3) from the dual norm of the R-norm.

Eq. (3), min_V ‖XV − Z‖² + λ1 ‖V‖_R, has V = 0 as a minimiser iff 0 lies in the
subdifferential there, i.e. iff the negative gradient 2XᵀZ lies in λ1 times the unit
ball of the dual norm of R. R is a sum of ℓ2 norms over the (modality, class) blocks, so
its dual norm is the largest block ℓ2 norm (docs/mathematics.md §7):

    V = 0 is optimal  ⇔  λ1 ≥ λ_max = 2 max_{j,i} ‖X_{g_j}ᵀ z_i‖.

Per modality, λ_j = 2 max_i ‖X_{g_j}ᵀ z_i‖ is the threshold at which modality j leaves
zero when every other modality is zero: for λ1 ≥ λ_j modality j satisfies its zero
condition at V = 0, so as λ1 decreases from λ_max the modalities enter at these values,
the first one (argmax λ_j) exactly at λ_max. Below the first entry the thresholds of the
others depend on the non-zero blocks and are not given by this formula.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._validation import as_float_matrix, as_one_hot, check_modality_sizes
from .penalties import RNorm


def modality_thresholds_from_xtz(xtz: np.ndarray, modality_sizes: Sequence[int]) -> np.ndarray:
    """λ_j = 2 max_i ‖(XᵀZ)[g_j, i]‖ for every modality j, from the sufficient statistic XᵀZ."""
    # Per modality, the R-norm's dual norm restricted to that modality's blocks (penalties.RNorm).
    return 2.0 * RNorm(tuple(modality_sizes)).block_norms(np.asarray(xtz, dtype=float)).max(axis=1)


def modality_thresholds(X: object, Z: object, modality_sizes: Sequence[int]) -> np.ndarray:
    """λ_j of the module docstring, (m,) array: modality j enters Eq. (3) below λ_j (others zero).

    Parameters
    ----------
    X : (n, d) features; Z : (n, c) one-hot or (n,) integer labels; modality_sizes : d_1..d_m.
    """
    X = as_float_matrix(X, "X")
    Zm = as_one_hot(Z, X.shape[0])
    sizes = check_modality_sizes(modality_sizes, X.shape[1])
    return modality_thresholds_from_xtz(X.T @ Zm, sizes)


def lambda_max(X: object, Z: object, modality_sizes: Sequence[int]) -> float:
    """The smallest λ1 at which V = 0 solves Eq. (3): 2 max_{j,i} ‖X_{g_j}ᵀ z_i‖."""
    return float(modality_thresholds(X, Z, modality_sizes).max())
