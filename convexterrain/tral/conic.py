"""cvxpy formulations of the convex TRAL sub-problems (docs/mathematics.md §6).

Each builder returns a small object holding the ``cp.Problem`` and its variable, so a
user can hand the problem to any installed solver, print it, or inspect its size. The
problems are posed on :class:`LeastSquaresData`; with ``LeastSquaresData.compressed``
their size does not grow with n (docs/mathematics.md §1), with ``LeastSquaresData.raw`` they are the
naive form kept for cross-checking. The constants ``cz``, ``cy`` are included, so the
optimal value of a V-step problem equals ``min_V F(V, U)`` on the scale of Eq. (4).

The V-step and the U-step are built once with the fixed block as a ``cp.Parameter``
(both are DPP), so an alternating solver re-solves without re-canonicalising.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from .penalties import ANorm, RNorm
from .stats import LeastSquaresData


@dataclass(frozen=True, eq=False)
class ConicStep:
    """A cvxpy problem, its variable and (for the block steps) the fixed block parameter."""

    problem: cp.Problem
    variable: cp.Variable
    parameter: cp.Parameter | None = None


def representation_problem(data: LeastSquaresData, modality_sizes: Sequence[int], lam1: float) -> ConicStep:
    """Eq. (1) (``lam1 == 0``, a least-squares QP) or Eq. (3): min ‖XV − Z‖² + λ1 ‖V‖_R."""
    V = cp.Variable((data.d, data.c), name="V")
    obj = cp.sum_squares(data.A @ V - data.Bz) + data.cz
    if lam1 > 0:
        obj = obj + RNorm(tuple(modality_sizes), lam1).cvxpy(V)
    return ConicStep(cp.Problem(cp.Minimize(obj)), V)


def v_step_problem(
    data: LeastSquaresData, modality_sizes: Sequence[int], lam1: float, lam2: float, U: np.ndarray | None = None
) -> ConicStep:
    """min_V ‖XV − Z‖² + ‖XVU − Y‖² + λ1 ‖V‖_R + λ2 ‖VU‖_A with U a parameter (docs/mathematics.md §6)."""
    V = cp.Variable((data.d, data.c), name="V")
    Up = cp.Parameter((data.c, data.r), name="U")
    if U is not None:
        Up.value = np.asarray(U, dtype=float)
    AV = data.A @ V
    obj = cp.sum_squares(AV - data.Bz) + cp.sum_squares(AV @ Up - data.By) + (data.cz + data.cy)
    if lam1 > 0:
        obj = obj + RNorm(tuple(modality_sizes), lam1).cvxpy(V)
    if lam2 > 0:
        obj = obj + ANorm(tuple(modality_sizes), lam2).cvxpy(V @ Up)
    return ConicStep(cp.Problem(cp.Minimize(obj)), V, Up)


def u_step_problem(
    data: LeastSquaresData, modality_sizes: Sequence[int], lam2: float, V: np.ndarray | None = None
) -> ConicStep:
    """min_U ‖XVU − Y‖² + λ2 ‖VU‖_A with V a parameter (the V-only terms are constant).

    The optimal value therefore excludes ``‖XV − Z‖² + λ1 ‖V‖_R``; add them to compare
    with F.
    """
    U = cp.Variable((data.c, data.r), name="U")
    Vp = cp.Parameter((data.d, data.c), name="V")
    if V is not None:
        Vp.value = np.asarray(V, dtype=float)
    # A @ Vp is parameter-affine, U parameter-free: DPP-compliant.
    obj = cp.sum_squares(data.A @ Vp @ U - data.By) + data.cy
    if lam2 > 0:
        obj = obj + ANorm(tuple(modality_sizes), lam2).cvxpy(Vp @ U)
    return ConicStep(cp.Problem(cp.Minimize(obj)), U, Vp)
