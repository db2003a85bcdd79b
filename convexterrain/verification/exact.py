"""Eq. (4) evaluated in exact rational arithmetic on float data: the referee of the certificates.

A certificate claims ``bound ≥ F(point) − min F``. The only way to test such a claim
without trusting the arithmetic that produced it is to exhibit a better point (a
*witness*) and evaluate the difference ``F(point) − F(witness)`` exactly. Every float is a
rational number, so the sums of squares of Eq. (4) are computed exactly with
:class:`fractions.Fraction`; the norms of Eqs. (2) and (5) are square roots of exact
rationals, evaluated with :mod:`decimal` to ``DIGITS`` significant digits (so the
difference of two objectives is exact to about 1e-45 relative). This is slow (pure
Python) and meant for the small instances of the tests and of
``verification/check_certificate_soundness.py``.
"""

from __future__ import annotations

import decimal
from collections.abc import Sequence
from fractions import Fraction

import numpy as np

from ..tral.groups import modality_slices

DIGITS = 50


def _frac(a: np.ndarray) -> list[list[Fraction]]:
    return [[Fraction(float(x)) for x in row] for row in np.atleast_2d(a)]


def _matmul(A: list[list[Fraction]], B: list[list[Fraction]]) -> list[list[Fraction]]:
    Bt = list(zip(*B))
    return [[sum((a * b for a, b in zip(row, col)), Fraction(0)) for col in Bt] for row in A]


def _sq_dist(A: list[list[Fraction]], B: list[list[Fraction]]) -> Fraction:
    return sum(((a - b) ** 2 for ra, rb in zip(A, B) for a, b in zip(ra, rb)), Fraction(0))


def _sqrt(x: Fraction) -> Fraction:
    with decimal.localcontext() as ctx:
        ctx.prec = DIGITS
        root = (decimal.Decimal(x.numerator) / decimal.Decimal(x.denominator)).sqrt()
    return Fraction(root)


def _block_norms(M: list[list[Fraction]], rows: slice, cols: Sequence[int]) -> Fraction:
    return _sqrt(sum((M[i][j] ** 2 for i in range(rows.start, rows.stop) for j in cols), Fraction(0)))


def _exact(Vf, Uf, Xf, Yf, Zf, modality_sizes, lam1, lam2) -> Fraction:
    XV = _matmul(Xf, Vf)
    total = _sq_dist(XV, Zf) if Zf is not None else Fraction(0)
    slices = modality_slices(modality_sizes)
    c = len(Vf[0])
    if lam1:
        total += Fraction(float(lam1)) * sum((_block_norms(Vf, g, [i]) for g in slices for i in range(c)), Fraction(0))
    if Uf is not None:
        total += _sq_dist(_matmul(XV, Uf), Yf)
        if lam2:
            VU = _matmul(Vf, Uf)
            total += Fraction(float(lam2)) * sum((_block_norms(VU, g, range(len(Uf[0]))) for g in slices), Fraction(0))
    return total


def exact_objective(
    V: np.ndarray, U: np.ndarray | None, X: np.ndarray, Y: np.ndarray | None, Z: np.ndarray | None,
    modality_sizes: Sequence[int], lam1: float, lam2: float,
) -> Fraction:
    """F(V, U) of Eq. (4) on the given float arrays, in exact rational arithmetic (norms to ``DIGITS`` digits).

    ``U = Y = None`` drops the behaviour term (Eq. 3); ``Z = None`` drops the representation
    term (the U-step objective).
    """
    return _exact(_frac(V), None if U is None else _frac(U), _frac(X), None if Y is None else _frac(Y),
                  None if Z is None else _frac(Z), modality_sizes, lam1, lam2)


def exact_u_step_objective(V, U, X, Y, modality_sizes, lam2) -> Fraction:
    """The U-step objective ‖XVU − Y‖² + λ2 ‖VU‖_A, exactly (see :func:`exact_objective`)."""
    return exact_objective(V, U, X, Y, None, modality_sizes, 0.0, lam2)


def exact_gap(f_point: Fraction, f_witness: Fraction) -> float:
    """``F(point) − F(witness)`` rounded once to the nearest float."""
    return float(f_point - f_witness)


def _solve(G: list[list[Fraction]], B: list[list[Fraction]]) -> list[list[Fraction]]:
    """Solve G X = B exactly (Gauss–Jordan with exact pivots); G must be non-singular."""
    n = len(G)
    M = [list(G[i]) + list(B[i]) for i in range(n)]
    for col in range(n):
        piv = next((i for i in range(col, n) if M[i][col] != 0), None)
        if piv is None:
            raise ZeroDivisionError("the normal equations are singular in exact arithmetic")
        M[col], M[piv] = M[piv], M[col]
        p = M[col][col]
        M[col] = [x / p for x in M[col]]
        for i in range(n):
            if i != col and M[i][col] != 0:
                f = M[i][col]
                M[i] = [a - f * b for a, b in zip(M[i], M[col])]
    return [row[n:] for row in M]


def exact_lstsq(A: np.ndarray, B: np.ndarray) -> list[list[Fraction]]:
    """argmin_W ‖AW − B‖² in exact arithmetic (normal equations; A of full column rank exactly)."""
    Af, Bf = _frac(A), _frac(B)
    At = [list(col) for col in zip(*Af)]
    return _solve(_matmul(At, Af), _matmul(At, Bf))


def exact_v_step_lstsq(X: np.ndarray, Y: np.ndarray, Z: np.ndarray, U: np.ndarray) -> list[list[Fraction]]:
    """The λ = 0 V-step minimiser V* = G⁻¹ (XᵀZ + XᵀYUᵀ)(I + UUᵀ)⁻¹, exactly."""
    Xf, Uf = _frac(X), _frac(U)
    Xt = [list(col) for col in zip(*Xf)]
    Ut = [list(col) for col in zip(*Uf)]
    G = _matmul(Xt, Xf)
    Bm = [[a + b for a, b in zip(ra, rb)] for ra, rb in zip(_matmul(Xt, _frac(Z)), _matmul(_matmul(Xt, _frac(Y)), Ut))]
    c = len(Uf)
    M = _matmul(Uf, Ut)
    for i in range(c):
        M[i][i] += 1
    W = _solve(G, Bm)  # G⁻¹ B, then right-multiply by M⁻¹ = (M⁻¹ᵀ Wᵀ)ᵀ with M symmetric
    return [list(col) for col in zip(*_solve(M, [list(col) for col in zip(*W)]))]


def exact_objective_frac(V, U, X, Y, Z, modality_sizes, lam1, lam2) -> Fraction:
    """:func:`exact_objective` for V, U given as exact rationals (lists of lists of Fraction)."""
    return _exact(V, U, _frac(X), None if Y is None else _frac(Y), None if Z is None else _frac(Z),
                  modality_sizes, lam1, lam2)


def exact_u_step_lstsq(X: np.ndarray, V: np.ndarray, Y: np.ndarray) -> list[list[Fraction]]:
    """The λ2 = 0 U-step minimiser argmin_U ‖XVU − Y‖², exactly (XV of full column rank exactly)."""
    XV = _matmul(_frac(X), _frac(V))
    XVt = [list(col) for col in zip(*XV)]
    return _solve(_matmul(XVt, XV), _matmul(XVt, _frac(Y)))


def to_float(W: list[list[Fraction]]) -> np.ndarray:
    """An exact rational matrix rounded to floats."""
    return np.array([[float(x) for x in row] for row in W])
