"""The starting point shared by all solvers: Algorithm 1, steps 1–2."""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..tral.objective import check_vu
from ..tral.problem import TRALProblem


def least_squares_init(problem: TRALProblem, rcond: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """V(1) = argmin ‖XV − Z‖² (Eq. 1), then U(1) = argmin ‖XV(1)U − Y‖² (Algorithm 1, steps 1–2).

    Minimum-norm least-squares solutions (LAPACK ``gelsd``), so the start is defined when
    X is rank-deficient (d > n) or V(1) has dependent columns (always the case after
    centring Z: its columns sum to zero, so V(1) has rank ≤ c − 1). Singular values below
    ``rcond`` times the largest are treated as zero; LAPACK's default cut-off (machine ε)
    keeps rounding-level singular values and returned a U of norm ~1e14 on centred data.
    """
    data = problem.data
    V = scipy.linalg.lstsq(data.A, data.Bz, cond=rcond, lapack_driver="gelsd")[0]
    U = scipy.linalg.lstsq(data.A @ V, data.By, cond=rcond, lapack_driver="gelsd")[0]
    return V, U


def resolve_start(problem: TRALProblem, V0: np.ndarray | None, U0: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """The user's start if given (validated), else :func:`least_squares_init`."""
    if V0 is None and U0 is None:
        return least_squares_init(problem)
    d, c, r = problem.shape
    if V0 is None or U0 is None:
        Vi, Ui = least_squares_init(problem)
        V0 = Vi if V0 is None else V0
        U0 = Ui if U0 is None else U0
    V, U = check_vu(V0, U0, d, c, r)
    return V.copy(), U.copy()
