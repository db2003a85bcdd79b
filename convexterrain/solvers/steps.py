"""The convex sub-problems as public functions: V-step, U-step, Eq. (1)/(3).

The public functions take raw arrays (samples in rows), validate them once, pose the
problem on the compressed least-squares data and return the exact minimiser. The
``*_on`` functions below them take a prepared :class:`TRALProblem` and trust it (the
verification suite calls those, on statistics computed once per run).
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from .._validation import as_float_matrix
from ..errors import DataError, SolverError
from ..tral.conic import representation_problem, u_step_problem, v_step_problem
from ..tral.objective import check_block
from ..tral.problem import TRALProblem
from ..tral.stats import check_arrays
from . import fast
from .conic_solve import check_solver_name, solve_conic
from .linalg import check_guards
from .mm import mm_u_update, mm_v_update
from .screening import v_step_is_zero

#: The solvers of a single convex step (the conic solvers of cvxpy, the iterated MM update, fast).
STEP_SOLVERS = ("clarabel", "scs", "osqp", "mm", "fast")
# The ``fast`` step solvers stop on a relative duality gap (option ``rtol``); the default
# here is tighter than the fast solver's own 1e-6 because these functions promise the
# exact minimiser, and Clarabel's default tolerances are ~1e-8.
FAST_STEP_RTOL = 1e-9


def _problem(X: object, Y: object | None, Z: object | None, modality_sizes: Sequence[int], lam1: float,
             lam2: float, c: int | None = None) -> TRALProblem:
    """The one validation of a step entry point: arrays, sizes and λ's (Z may be labels)."""
    X, Y, Z = check_arrays(X, Y, Z, z_labels=True, c=c)
    return TRALProblem.from_arrays(X, Y, Z, modality_sizes, lam1, lam2, validated=True)


def _mm_fixed_point(
    update, x0: np.ndarray, value, tol: float, max_iter: int, time_limit: float | None = None
) -> np.ndarray:
    """Iterate an MM update of one block to a relative value change ≤ ``tol``."""
    x, f = x0, value(x0)
    t0 = time.perf_counter()
    for _ in range(max_iter):
        if time_limit is not None and time.perf_counter() - t0 > time_limit:
            raise SolverError(f"mm stopped by its time limit of {time_limit:g} s", solver="mm", status="time_limit")
        x_new = update(x)
        f_new = value(x_new)
        done = abs(f - f_new) <= tol * max(1.0, abs(f))
        x, f = x_new, f_new
        if done:
            return x
    raise SolverError(f"mm did not reach tol={tol:g} in {max_iter} iterations", solver="mm", status="max_iter")


def mm_v_step(
    problem: TRALProblem,
    U: np.ndarray,
    *,
    tol: float = 1e-13,
    max_iter: int = 20_000,
    eps: float = 1e-10,
    time_limit: float | None = None,
) -> np.ndarray:
    """argmin_V F(V, U) on a prepared problem by the MM V-update iterated to ``tol``.

    Starts from the least-squares V of Eq. (1). Raises ``SolverError`` (status
    ``max_iter`` or ``time_limit``) when it stops before ``tol``. Returns exact zeros when
    λ1 is at or above the threshold of :mod:`~convexterrain.solvers.screening`.
    """
    check_guards(eps)
    if v_step_is_zero(problem, U):
        return np.zeros((problem.shape[0], U.shape[0]))
    V0 = np.linalg.lstsq(problem.data.A, problem.data.Bz, rcond=1e-10)[0]
    return _mm_fixed_point(
        lambda V: mm_v_update(problem, V, U, eps), V0, lambda V: problem.objective(V, U), tol, max_iter, time_limit
    )


def v_step_on(problem: TRALProblem, U: np.ndarray, solver: str = "clarabel", *, tol: float = 1e-13,
              max_iter: int = 20_000, eps: float = 1e-10, **options: object) -> np.ndarray:
    """argmin_V F(V, U) on a prepared problem (no validation; see :func:`solve_v_step`)."""
    d, c, _ = problem.shape
    if solver == "mm":
        return mm_v_step(problem, U, tol=tol, max_iter=max_iter, eps=eps)
    if solver == "fast":
        rtol = float(options.pop("rtol", FAST_STEP_RTOL))
        return fast.v_step(problem.data, problem.modality_sizes, problem.lam1, problem.lam2, U, rtol=rtol).x
    if v_step_is_zero(problem, U):  # exact zeros (screening.py), not a conic solver's 1e-9
        return np.zeros((d, c))
    step = v_step_problem(problem.data, problem.modality_sizes, problem.lam1, problem.lam2, U)
    return solve_conic(step, solver, **options)


def u_step_on(problem: TRALProblem, V: np.ndarray, solver: str = "clarabel", *, tol: float = 1e-13,
              max_iter: int = 20_000, eps: float = 1e-10, **options: object) -> np.ndarray:
    """argmin_U F(V, U) on a prepared problem (no validation; see :func:`solve_u_step`)."""
    if solver == "mm":
        check_guards(eps)
        U0 = np.linalg.lstsq(problem.data.A @ V, problem.data.By, rcond=1e-10)[0]
        return _mm_fixed_point(
            lambda U: mm_u_update(problem, V, U, eps), U0, lambda U: problem.objective(V, U), tol, max_iter
        )
    if solver == "fast":
        rtol = float(options.pop("rtol", FAST_STEP_RTOL))
        return fast.u_step(problem.data, problem.modality_sizes, problem.lam2, V, rtol=rtol).x
    step = u_step_problem(problem.data, problem.modality_sizes, problem.lam2, V)
    return solve_conic(step, solver, **options)


def representation_on(problem: TRALProblem, solver: str = "clarabel", *, tol: float = 1e-13, max_iter: int = 20_000,
                      eps: float = 1e-10, **options: object) -> np.ndarray:
    """Eq. (3) on a prepared problem at its λ1 (its Y and λ2 are not used; no validation)."""
    if solver == "mm":
        # With Y = 0 and U = 0 the V-step objective is exactly Eq. (3).
        problem = TRALProblem(problem.data.without_controls(), problem.modality_sizes, problem.lam1, 0.0)
        return mm_v_step(problem, np.zeros((problem.shape[1], 1)), tol=tol, max_iter=max_iter, eps=eps)
    if solver == "fast":
        rtol = float(options.pop("rtol", FAST_STEP_RTOL))
        return fast.representation_step(problem.data, problem.modality_sizes, problem.lam1, rtol=rtol).x
    if v_step_is_zero(problem, None):
        return np.zeros((problem.shape[0], problem.shape[1]))
    step = representation_problem(problem.data, problem.modality_sizes, problem.lam1)
    return solve_conic(step, solver, **options)


def solve_v_step(
    X: object,
    Y: object,
    Z: object,
    U: object,
    modality_sizes: Sequence[int],
    lam1: float,
    lam2: float,
    solver: str = "clarabel",
    *,
    tol: float = 1e-13,
    max_iter: int = 20_000,
    eps: float = 1e-10,
    **options: object,
) -> np.ndarray:
    """argmin_V F(V, U) for fixed U (the convex V-step of Eq. 4; docs/mathematics.md §5–6).

    Parameters
    ----------
    X (n, d), Y (n, r) or (n,), Z (n, c) one-hot or (n,) labels, U (c, r).
    solver : "clarabel" (default), "scs", "osqp" (only when lam1 == lam2 == 0), "mm"
        (the corrected IRLS V-update iterated to a relative change ≤ ``tol``, with
        smoothing ``eps``) or "fast" (exact zeros, stops on a relative duality gap
        ``rtol``, default :data:`FAST_STEP_RTOL`; :mod:`convexterrain.solvers.fast`).
    """
    name = check_solver_name(solver, STEP_SOLVERS)
    prob = _problem(X, Y, Z, modality_sizes, lam1, lam2)
    _, c, r = prob.shape
    U = check_block(U, "U", (c, r), "(c, r)")
    return v_step_on(prob, U, name, tol=tol, max_iter=max_iter, eps=eps, **options)


def solve_u_step(
    X: object,
    Y: object,
    V: object,
    modality_sizes: Sequence[int],
    lam2: float,
    solver: str = "clarabel",
    *,
    tol: float = 1e-13,
    max_iter: int = 20_000,
    eps: float = 1e-10,
    **options: object,
) -> np.ndarray:
    """argmin_U ‖XVU − Y‖² + λ2 ‖VU‖_A for fixed V (the convex U-step of Eq. 4)."""
    name = check_solver_name(solver, STEP_SOLVERS)
    V = as_float_matrix(V, "V", allow_1d=True)
    # The Z-term is constant in U: Z is c zero columns, only to give the problem its shape.
    prob = _problem(X, Y, None, modality_sizes, 0.0, lam2, c=V.shape[1])
    if V.shape[0] != prob.shape[0]:
        raise DataError(f"V must have d = {prob.shape[0]} rows, got shape {V.shape}")
    return u_step_on(prob, V, name, tol=tol, max_iter=max_iter, eps=eps, **options)


def representation_learning(
    X: object,
    Z: object,
    modality_sizes: Sequence[int],
    lam1: float,
    solver: str = "clarabel",
    *,
    tol: float = 1e-13,
    max_iter: int = 20_000,
    eps: float = 1e-10,
    **options: object,
) -> np.ndarray:
    """Eq. (1) (``lam1 == 0``: least squares) or Eq. (3): min_V ‖XV − Z‖² + λ1 ‖V‖_R.

    Eq. (3) separates over the c columns into group lassos with the modalities as groups;
    in the ``(1/2n)‖z − Xv‖² + α Σ_g ‖v_g‖`` convention of group-lasso libraries that is
    ``α = λ1 / (2n)`` (docs/mathematics.md §2). For λ1 at or above max_{i,j} 2‖X_{g_j}ᵀ z_i‖
    the minimiser is exactly zero and is returned as such (:mod:`~convexterrain.solvers.screening`).
    """
    name = check_solver_name(solver, STEP_SOLVERS)
    # With Y = 0 (one zero column) and U = 0 the V-step objective is exactly Eq. (3).
    prob = _problem(X, None, Z, modality_sizes, lam1, 0.0)
    return representation_on(prob, name, tol=tol, max_iter=max_iter, eps=eps, **options)
