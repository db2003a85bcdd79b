"""Where the zero solution is exact: the λ at and above which every modality block is zero.

The smooth part of every convex TRAL step is a least-squares term whose gradient at
V = 0 is −2B, with B = XᵀZ (Eq. 3) or B = XᵀZ + XᵀYUᵀ (the V-step at fixed U). The
subdifferential of λ1 ‖V‖_R at 0 is every S with block norms ‖S[g_j, i]‖ ≤ λ1, and that
of λ2 ‖VU‖_A contains 0, so V = 0 is a minimiser whenever

    λ1 ≥ λ1_max(B) = max_{i,j} 2 ‖B[g_j, i]‖,

whatever λ2 (sufficient; for Eq. 3 it is also necessary). For the joint problem, Eq. (4)
splits as [‖XV − Z‖² + λ1 ‖V‖_R] + [‖XW − Y‖² + λ2 ‖W‖_A] with W = VU. The first bracket is
at least ‖Z‖² when λ1 ≥ λ1_max(XᵀZ); the second is a group lasso in W, at least ‖Y‖² when
λ2 ≥ λ2_max = max_j 2 ‖(XᵀY)[g_j, :]‖_F. Both bounds are attained at V = 0, so then
(V, U) = (0, 0) is a global minimiser of the non-convex F (U is arbitrary; 0 is its
minimum-norm choice).

The IRLS solvers only approach zero blocks (at the rate of the smoothing ε), so above
these thresholds the ``mm`` and ``alternating`` solvers and the step functions return
the exact zeros instead of iterating. The ``paper`` solver runs as printed.
"""

from __future__ import annotations

import time

import numpy as np

from ..tral.penalties import ANorm, RNorm
from ..tral.problem import TRALProblem
from ..tral.stats import LeastSquaresData
from .result import SolverResult

#: λ within this relative distance below a threshold counts as at it: the threshold is
#: computed with rounding of this order, and there the optimal blocks have norms of the
#: same relative order, so the zero solution's gap is below rounding of F.
SCREEN_RTOL = 1e-12


def lam1_max(B: np.ndarray, modality_sizes: tuple[int, ...]) -> float:
    """max_{i,j} 2‖B[g_j, i]‖: λ1 at and above which V = 0 minimises the step with gradient −2B at 0.

    That is the R-norm's dual norm of ∇q(0) = −2B (:meth:`RNorm.dual_norm`)."""
    return 2.0 * RNorm(modality_sizes).dual_norm(B)


def lam2_max(data: LeastSquaresData, modality_sizes: tuple[int, ...]) -> float:
    """max_j 2‖(XᵀY)[g_j, :]‖_F: λ2 at and above which W = VU = 0 minimises the behaviour bracket."""
    return 2.0 * ANorm(modality_sizes).dual_norm(data.xty)


def v_step_is_zero(problem: TRALProblem, U: np.ndarray | None) -> bool:
    """True when V = 0 is an exact minimiser of the V-step at ``U`` (of Eq. 3 when ``U`` is None)."""
    data = problem.data
    B = data.xtz if U is None else data.xtz + data.xty @ U.T
    return problem.lam1 >= lam1_max(B, problem.modality_sizes) * (1 - SCREEN_RTOL)


def joint_is_zero(problem: TRALProblem) -> bool:
    """True when (0, 0) is a global minimiser of Eq. (4) (module docstring)."""
    sizes = problem.modality_sizes
    return (problem.lam1 >= lam1_max(problem.data.xtz, sizes) * (1 - SCREEN_RTOL)
            and problem.lam2 >= lam2_max(problem.data, sizes) * (1 - SCREEN_RTOL))


def zero_result(problem: TRALProblem, V0: np.ndarray, U0: np.ndarray, solver: str, guards: dict) -> SolverResult:
    """The exact solution (0, 0) as one completed iteration from ``(V0, U0)``."""
    t0 = time.perf_counter()
    d, c, r = problem.shape
    V, U = np.zeros((d, c)), np.zeros((c, r))
    history = [problem.objective(V0, U0), problem.objective(V, U)]
    return SolverResult(V=V, U=U, objective=history[-1], history=history, times=[time.perf_counter() - t0],
                        n_iter=1, converged=True, status="converged", solver=solver,
                        guards={**guards, "zero_screening": True})
