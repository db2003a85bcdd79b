"""Dense symmetric solves shared by the IRLS-type solvers."""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..tral.groups import group_sq_norms

# Relative pivot size below which a Cholesky factor is treated as singular. A singular
# PSD matrix often factors without error in floating point, with a tiny pivot, and the
# solve then returns a huge meaningless vector; the pseudo-inverse solve below is the
# correct minimiser in that case.
_PIVOT_RTOL = 1e-7


def solve_psd(K: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Solve K x = B for symmetric positive semi-definite K.

    Cholesky when K is well positive definite; otherwise (a singular Gram matrix with
    d > n and no penalty, or a V with dependent columns in the U-step, e.g. after
    centring Z) the minimum-norm least-squares solution, which is still a minimiser of
    the quadratic the system comes from, so descent arguments remain valid.
    """
    try:
        L, low = scipy.linalg.cho_factor(K, lower=True, check_finite=False)
        piv = np.abs(np.diag(L))
        if piv.min() > _PIVOT_RTOL * piv.max():
            return scipy.linalg.cho_solve((L, low), B, check_finite=False)
    except np.linalg.LinAlgError:
        pass
    w, Q = np.linalg.eigh(0.5 * (K + K.T))
    keep = w > max(w.max(initial=0.0), 0.0) * 1e-12
    return Q[:, keep] @ ((Q[:, keep].T @ B) / (w[keep][:, None] if B.ndim == 2 else w[keep]))


def smoothed_inverse_weights(sq_norms: np.ndarray, eps: float) -> np.ndarray:
    """``1 / (2 sqrt(‖a‖² + ε²))``: the IRLS weight of a block with the smoothing of docs/mathematics.md §5.

    With ε > 0 the weight stays finite at zero blocks; the majorised function is then the
    smoothed norm ``sqrt(‖a‖² + ε²)``, which exceeds ``‖a‖`` by at most ε per block.
    """
    return 0.5 / np.sqrt(sq_norms + eps * eps)


def r_weights(V: np.ndarray, modality_sizes: tuple[int, ...], eps: float) -> np.ndarray:
    """Diagonals of D_1..D_c as a (d, c) array: row g_j of column i is 1/(2‖v_i^j‖) smoothed."""
    return np.repeat(smoothed_inverse_weights(group_sq_norms(V, modality_sizes), eps), modality_sizes, axis=0)


def a_weights(V: np.ndarray, U: np.ndarray, modality_sizes: tuple[int, ...], eps: float) -> np.ndarray:
    """Diagonal of D̂ as a (d,) vector: rows g_j are 1/(2‖V^jU‖_F) smoothed."""
    sq = group_sq_norms(V @ U, modality_sizes).sum(axis=1)
    return np.repeat(smoothed_inverse_weights(sq, eps), modality_sizes)
