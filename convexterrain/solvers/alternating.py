"""Exact alternating (block-coordinate) minimisation with conic solvers (docs/mathematics.md §6).

Each V-step minimises F(·, U) exactly and each U-step F(V, ·) exactly, as cvxpy problems
posed on the compressed least-squares data and solved by Clarabel (default), SCS, or
OSQP where the step is a QP (λ = 0). Because every step is an exact block minimisation,
F decreases monotonically up to the conic solver's tolerance.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..tral.conic import u_step_problem, v_step_problem
from ..tral.problem import TRALProblem
from .conic_solve import CONIC_SOLVERS, DEFAULT_OPTIONS, check_solver_name, solve_conic
from .init import resolve_start
from .result import SolverResult, iterate
from .screening import joint_is_zero, zero_result


def solve(
    problem: TRALProblem,
    *,
    V0: np.ndarray | None = None,
    U0: np.ndarray | None = None,
    tol: float = 1e-8,
    max_iter: int = 200,
    time_limit: float | None = None,
    conic_solver: str = "clarabel",
    solver_options: dict | None = None,
    keep_iterates: bool = False,
    callback: Callable | None = None,
) -> SolverResult:
    """Alternate exact V- and U-steps, each a cvxpy problem built once (DPP parameters).

    Parameters
    ----------
    conic_solver : "clarabel", "scs" or "osqp" (the last only when every step is a QP).
    solver_options : passed to ``cp.Problem.solve``, over :data:`DEFAULT_OPTIONS`.

    Raises
    ------
    SolverError
        When a step's status is not optimal; the message names the solver and status.
    """
    name = check_solver_name(conic_solver, tuple(CONIC_SOLVERS))
    options = dict(solver_options or {})
    V, U = resolve_start(problem, V0, U0)
    v_step = v_step_problem(problem.data, problem.modality_sizes, problem.lam1, problem.lam2)
    u_step = u_step_problem(problem.data, problem.modality_sizes, problem.lam2)

    def step(V: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v_step.parameter.value = U
        V_new = solve_conic(v_step, name, **options)
        u_step.parameter.value = V_new
        return V_new, solve_conic(u_step, name, **options)

    guards = {"conic_solver": name, "solver_options": {**DEFAULT_OPTIONS[name], **options}}
    if joint_is_zero(problem):  # exact zeros instead of a conic solver's 1e-9 (screening.py)
        return zero_result(problem, V, U, f"alternating[{name}]", guards)
    return iterate(
        problem,
        step,
        V,
        U,
        solver=f"alternating[{name}]",
        tol=tol,
        max_iter=max_iter,
        time_limit=time_limit,
        guards=guards,
        keep_iterates=keep_iterates,
        callback=callback,
    )
