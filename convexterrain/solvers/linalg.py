"""Dense symmetric solves shared by the IRLS-type solvers."""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..errors import DataError

# Relative pivot size below which a Cholesky factor is treated as singular. A singular
# PSD matrix often factors without error in floating point, with a tiny pivot, and the
# solve then returns a huge meaningless vector; the pseudo-inverse solve below is the
# correct minimiser in that case.
_PIVOT_RTOL = 1e-7
#: Eigenvalues below this fraction of the largest are treated as zero by the fallback of
#: :func:`solve_psd` (a truncated-spectrum pseudo-inverse); reported as ``psd_rcond`` in
#: the solvers' ``guards``.
PSD_RCOND = 1e-12

#: Largest dense linear system (bytes of its matrix) a solver assembles by default: 2 GiB,
#: a 16 384 × 16 384 float64 matrix. Above it the solver refuses instead of exhausting
#: memory; the ``mm`` V-step's iterative path (``linear_solver="pcg"``) needs no such matrix.
DENSE_MEMORY_BUDGET = 2 * 2**30


def check_dense_budget(size: int, what: str, budget: float, hint: str) -> None:
    """Refuse to assemble a dense ``size × size`` float64 matrix above ``budget`` bytes.

    Raises
    ------
    DataError
        Naming the system, its size in GiB, the budget, and ``hint`` (what to do instead).
    """
    need = 8.0 * size * size
    if need > budget:
        raise DataError(f"{what} is a dense {size} x {size} system ({_gib(need)}), above the memory budget of "
                        f"{_gib(budget)}; {hint}")


def _gib(nbytes: float) -> str:
    return f"{nbytes / 2**30:.2f} GiB" if nbytes >= 2**28 else f"{nbytes / 2**20:.3g} MiB"


def check_guards(eps: float, ridge: float = 0.0) -> None:
    """The IRLS guards must be usable: ε > 0 (a zero block has weight 1/(2ε), infinite at ε = 0), ridge ≥ 0."""
    if not (np.isscalar(eps) and np.isfinite(eps) and eps > 0):
        raise DataError(f"eps must be a finite number > 0 (the weight 1/(2 sqrt(|a|^2 + eps^2)) of a zero block is "
                        f"infinite at eps = 0; docs/mathematics.md §5), got {eps!r}")
    if not (np.isscalar(ridge) and np.isfinite(ridge) and ridge >= 0):
        raise DataError(f"ridge must be a finite number >= 0, got {ridge!r}")


def cholesky_or_eigh(K: np.ndarray) -> tuple[tuple | None, tuple[np.ndarray, np.ndarray] | None]:
    """(Cholesky factor, None) of symmetric PSD K when it is well positive definite (every pivot
    above ``_PIVOT_RTOL`` of the largest), else (None, (w, Q)): the eigendecomposition of
    (K + Kᵀ)/2, from which the callers build their pseudo-inverses (each with its own cut-off).

    Shared by :func:`solve_psd`, ``mm``'s PCG preconditioner blocks and the ``fast`` solver's
    :class:`~convexterrain.solvers.fast_gap.GramFactor`.
    """
    try:
        L, low = scipy.linalg.cho_factor(K, lower=True, check_finite=False)
        piv = np.abs(np.diag(L))
        if piv.size and piv.min() > _PIVOT_RTOL * piv.max():
            return (L, low), None
    except np.linalg.LinAlgError:
        pass
    return None, np.linalg.eigh(0.5 * (K + K.T))


def solve_psd(K: np.ndarray, B: np.ndarray, rcond: float = PSD_RCOND) -> np.ndarray:
    """Solve K x = B for symmetric positive semi-definite K.

    Cholesky when K is well positive definite; otherwise (a singular Gram matrix with
    d > n and no penalty, or a V with dependent columns in the U-step, e.g. after
    centring Z) the minimum-norm least-squares solution, which is still a minimiser of
    the quadratic the system comes from, so descent arguments remain valid. Eigenvalues
    below ``rcond`` times the largest count as zero there.

    K is first scaled symmetrically to unit diagonal (x = S y with S K S y = S B, S =
    diag(K)^(-1/2)). The IRLS weights of nearly-zero blocks are ~1/ε, many orders above
    the Gram entries; unscaled, the relative cut-off then discarded genuine curvature of
    the data and returned a point that increased F (found by
    tests/reliability/test_properties.py::test_mm_never_increases_the_objective). After
    scaling, what is cut is singular relative to its own diagonal. A zero diagonal entry
    of a PSD matrix means a zero row and column, which is left unscaled.
    """
    diag = np.diag(K)
    scale = np.where(diag > 0, 1.0 / np.sqrt(np.where(diag > 0, diag, 1.0)), 1.0)
    Ks = K * scale[:, None] * scale[None, :]
    Bs = B * (scale[:, None] if B.ndim == 2 else scale)
    chol, eig = cholesky_or_eigh(Ks)
    if chol is not None:
        Y = scipy.linalg.cho_solve(chol, Bs, check_finite=False)
        return Y * (scale[:, None] if B.ndim == 2 else scale)
    w, Q = eig
    keep = w > max(w.max(initial=0.0), 0.0) * rcond
    Y = Q[:, keep] @ ((Q[:, keep].T @ Bs) / (w[keep][:, None] if B.ndim == 2 else w[keep]))
    return Y * (scale[:, None] if B.ndim == 2 else scale)
