"""Solving the cvxpy problems of :mod:`convexterrain.tral.conic` with a named solver."""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from ..errors import SolverError
from ..tral.conic import ConicStep

CONIC_SOLVERS = {"clarabel": cp.CLARABEL, "scs": cp.SCS, "osqp": cp.OSQP}

# Tolerances tight enough that the cross-checks of the test suite (1e-6 relative on the
# optimal value) measure the formulation, not the stopping rule. Clarabel's defaults
# (1e-8 gap and feasibility) already are; the first-order solvers need tightening. SCS is
# left at 1e-7: at 1e-8 it stalled at max_iters on the λ = 0 compressed V-step of the
# tests although its objective was already correct to 1e-14; OSQP likewise at 1e-9.
DEFAULT_OPTIONS: dict[str, dict] = {
    "clarabel": {},
    "scs": {"eps_abs": 1e-7, "eps_rel": 1e-7, "max_iters": 100_000},
    "osqp": {"eps_abs": 1e-8, "eps_rel": 1e-8, "max_iter": 100_000, "polishing": True},
}


#: Conic solvers that accept only quadratic programs (no second-order cones).
QP_ONLY = frozenset({"osqp"})


def conic_not_applicable(name: str, lam1: float, lam2: float) -> str | None:
    """Why the conic solver ``name`` cannot solve the TRAL steps at (λ1, λ2), or ``None``.

    The V-step is a QP only when λ1 = λ2 = 0, the U-step when λ2 = 0 (docs/mathematics.md §6);
    an alternating run needs both, so a QP-only solver applies only at λ1 = λ2 = 0. This is
    the one place that rule is written.
    """
    if name in QP_ONLY and not (lam1 == 0 and lam2 == 0):
        return (f"{name.upper()} solves quadratic programs only; with lam > 0 the TRAL steps are "
                "second-order-cone programs")
    return None


def check_solver_name(solver: str, allowed: tuple[str, ...]) -> str:
    name = str(solver).lower()
    if name not in allowed:
        raise ValueError(f"unknown solver {solver!r}; choose one of {', '.join(allowed)}")
    return name


def solve_conic(step: ConicStep, solver: str = "clarabel", **options: object) -> np.ndarray:
    """Solve ``step.problem`` and return the variable's value.

    Raises
    ------
    ValueError
        Unknown solver, or OSQP asked to solve a problem that is not a QP.
    SolverError
        Any status other than ``optimal`` (``optimal_inaccurate`` included), naming it.
    """
    name = check_solver_name(solver, tuple(CONIC_SOLVERS))
    if name == "osqp" and not step.problem.is_qp():
        raise ValueError("OSQP solves quadratic programs only; with lam > 0 this step is a second-order-cone program")
    opts = {**DEFAULT_OPTIONS[name], **options}
    try:
        step.problem.solve(solver=CONIC_SOLVERS[name], **opts)
    except cp.error.SolverError as exc:
        raise SolverError(f"{name} failed: {exc}", solver=name, status="solver_error") from exc
    status = step.problem.status
    if status != cp.OPTIMAL:
        # Every TRAL step is feasible and bounded, so 'infeasible' or 'unbounded' means the
        # solver lost accuracy; 'optimal_inaccurate' is not accepted either (docs/reliability.md).
        hint = "" if status not in (cp.OPTIMAL_INACCURATE, cp.USER_LIMIT) else (
            "; the data may be badly conditioned (standardise the features) or the iteration limit too small")
        raise SolverError(f"{name} returned status {status!r}, not 'optimal'{hint}", solver=name, status=status)
    return np.asarray(step.variable.value, dtype=float)
