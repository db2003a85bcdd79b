"""Solving the cvxpy problems of :mod:`convexterrain.tral.conic` with a named solver."""

from __future__ import annotations

import time
import warnings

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


#: Each solver's own wall-time limit in seconds, by its option name as cvxpy passes it on (Clarabel's
#: ``DefaultSettings.time_limit``, SCS's ``time_limit_secs``, OSQP's ``time_limit``): checked by the
#: solver between its iterations, so one solve overruns it by at most one iteration.
TIME_LIMIT_OPTION = {"clarabel": "time_limit", "scs": "time_limit_secs", "osqp": "time_limit"}


def time_limit_options(solver: str, seconds: float | None) -> dict:
    """The keyword options that limit ``solver``'s wall time to ``seconds`` (none for ``None``)."""
    if seconds is None:
        return {}
    return {TIME_LIMIT_OPTION[check_solver_name(solver, tuple(CONIC_SOLVERS))]: float(seconds)}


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
        Any status other than ``optimal`` (``optimal_inaccurate`` included), naming it; status
        ``"time_limit"`` when the solver stopped at its time-limit option (:func:`time_limit_options`).
    """
    name = check_solver_name(solver, tuple(CONIC_SOLVERS))
    if name == "osqp" and not step.problem.is_qp():
        raise ValueError("OSQP solves quadratic programs only; with lam > 0 this step is a second-order-cone program")
    opts = {**DEFAULT_OPTIONS[name], **options}
    limit = opts.get(TIME_LIMIT_OPTION[name])
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            if limit is not None:  # a run its time limit stops is reported below, as such
                warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            step.problem.solve(solver=CONIC_SOLVERS[name], **opts)
    except cp.error.SolverError as exc:
        raise SolverError(f"{name} failed: {exc}", solver=name, status="solver_error") from exc
    status = step.problem.status
    # A solver stopped by its own time limit reports user_limit (Clarabel) or optimal_inaccurate (SCS,
    # OSQP); the time spent tells that apart from a loss of accuracy. Clarabel's own clock, which its
    # limit is checked against, also counts the update of the problem data before our call returns to
    # it, so its reported solve time can exceed the wall time measured here: either one counts.
    spent = max(time.perf_counter() - t0, float(getattr(step.problem.solver_stats, "solve_time", 0.0) or 0.0))
    if status in (cp.USER_LIMIT, cp.OPTIMAL_INACCURATE) and limit is not None and spent >= limit:
        raise SolverError(f"{name} stopped by its time limit of {limit:g} s (status {status!r})", solver=name,
                          status="time_limit")
    if status != cp.OPTIMAL:
        # Every TRAL step is feasible and bounded, so 'infeasible' or 'unbounded' means the
        # solver lost accuracy; 'optimal_inaccurate' is not accepted either (docs/reliability.md).
        hint = "" if status not in (cp.OPTIMAL_INACCURATE, cp.USER_LIMIT) else (
            "; the data may be badly conditioned (standardise the features) or the iteration limit too small")
        raise SolverError(f"{name} returned status {status!r}, not 'optimal'{hint}", solver=name, status=status)
    return np.asarray(step.variable.value, dtype=float)
