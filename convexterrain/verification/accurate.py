"""Matrix residuals with a proven error bound, from error-free products (docs/mathematics.md §7).

The certificates need ‖D − P diag(s) Qᵀ‖ and ‖PᵀP − I‖ for a computed SVD, measured rather
than modelled. Computed naively in double precision, such a residual carries a rounding
error of up to γ_k |P| diag(s) |Qᵀ| (k the inner dimension, γ_k ≈ k u): as large as the
a-priori backward-error model it is meant to replace. Here the products are computed
*exactly* by splitting (after Ozaki, Ogita, Oishi and Rump, *Error-free transformations of
matrix multiplication*, Numer. Algorithms 59, 2012): each factor is cut into slices

    A = A_1 + A_2 + A_3 + A_rem,   A_t[i, j] = m · 2^(e_i − t·b),  |m| ≤ 2^b  (integer m),

row by row for the left factor and column by column for the right one (e_i the exponent of
the row's largest entry), with 2b + ⌈log₂ k⌉ ≤ 53. Every entry of a slice product A_s B_t is
then a sum of k integers times one power of two, each below 2^(2b), so the whole sum is an
integer below 2^53 times that power: BLAS computes it without rounding. The remainder
|A_rem| ≤ 2^(e_i − 3b) is bounded, not dropped, and the additions that combine the slice
products are charged u per operation on the magnitudes they produce. What comes out is
a computed residual and a componentwise bound on its distance from the exact one.
"""

from __future__ import annotations

import numpy as np

EPS = float(np.finfo(float).eps)
U = EPS / 2  # unit roundoff of round-to-nearest
_SLICES = 3


def _bits(inner: int) -> int:
    return (53 - int(np.ceil(np.log2(max(inner, 2))))) // 2


def _exponents(A: np.ndarray, axis: int) -> np.ndarray:
    """Per row (axis=1) or column (axis=0): the smallest e with max |a| ≤ 2^e (0 for a zero line)."""
    m = np.abs(A).max(axis=axis, keepdims=True)
    _, e = np.frexp(np.where(m > 0, m, 1.0))  # m = f·2^e with 0.5 ≤ f < 1, so m < 2^e
    return e.astype(np.int64)


def _slices(A: np.ndarray, axis: int, bits: int) -> tuple[list[np.ndarray], np.ndarray]:
    """Exact slices of A (each an integer times 2^(e − t·bits), |integer| < 2^bits) and the bound on the remainder."""
    e = _exponents(A, axis)
    # Both factors within 2^±500: the products' units (at least 2^(e_A + e_B − 6b)) stay normal numbers
    # and nothing overflows, so every slice product is exact.
    if e.min(initial=0) - _SLICES * bits < -500 or e.max(initial=0) > 500:
        raise ValueError("entries out of range for error-free slicing; rescale the matrix by a power of two first")
    rest = A.astype(float, copy=True)
    out = []
    for t in range(1, _SLICES + 1):
        scale = e - t * bits
        sl = np.ldexp(np.trunc(np.ldexp(rest, -scale)), scale)  # exact: scaling by 2^k and truncation
        rest = rest - sl  # exact: sl is rest with its low bits cleared
        out.append(sl)
    return out, np.abs(rest)


def residual(C: np.ndarray, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(R, bound)`` with ``|R − (C − A B)| ≤ bound`` componentwise, in exact arithmetic on the float inputs.

    Parameters
    ----------
    C : (m, p); A : (m, k); B : (k, p), float64.
    """
    k = A.shape[1]
    b = _bits(k)
    As, Ar = _slices(A, 1, b)
    Bs, Br = _slices(B, 0, b)
    R = np.array(C, dtype=float, copy=True)
    ops = np.zeros_like(R)  # Σ |intermediate results|: each subtraction rounds by at most u of its result
    # Largest terms first, so that the intermediate results (and their rounding) shrink.
    for s, t in sorted(((s, t) for s in range(_SLICES) for t in range(_SLICES)), key=lambda st: st[0] + st[1]):
        R = R - As[s] @ Bs[t]
        ops += np.abs(R)
    # What the slices leave out: A B − Σ A_s B_t = A_rem B + (A − A_rem) B_rem, bounded by |A_rem||B| + |A||B_rem|
    # (truncation keeps signs, so |A − A_rem| ≤ |A|).
    dropped = Ar @ np.abs(B) + np.abs(A) @ Br
    # The bound itself is computed in floating point: inflate it by more than its own rounding (k + 2 terms).
    bound = (U * ops + dropped) * (1.0 + 4.0 * (k + 2) * U)
    return R, bound


def frobenius_upper(R: np.ndarray, bound: np.ndarray) -> float:
    """An upper bound on ‖R_exact‖_F given the computed R and ``|R − R_exact| ≤ bound``."""
    tot = float(np.sqrt(np.sum((np.abs(R) + bound) ** 2)))
    return tot * (1.0 + 4.0 * (R.size + 2) * U)


def orthonormality_defect(P: np.ndarray, rows: bool = False) -> float:
    """An upper bound on ‖PᵀP − I‖₂ (``rows``: ‖PPᵀ − I‖₂), via its Frobenius norm."""
    M = P if rows else P.T
    n = M.shape[0]
    R, bound = residual(-np.eye(n), -M, M.T)  # −I − (−M)Mᵀ = MMᵀ − I
    return frobenius_upper(R, bound)
