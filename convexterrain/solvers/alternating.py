"""Exact alternating (block-coordinate) minimisation with conic solvers (docs/mathematics.md §6).

Each V-step minimises F(·, U) exactly and each U-step F(V, ·) exactly, as cvxpy problems
posed on the compressed least-squares data and solved by Clarabel (default), SCS, or
OSQP where the step is a QP (λ = 0). Because every step is an exact block minimisation,
F decreases monotonically up to the conic solver's tolerance.
"""

from __future__ import annotations

import time

import numpy as np

from ..errors import SolverError
from ..tral.conic import u_step_problem, v_step_problem
from ..tral.problem import TRALProblem
from .base import Solver, StepInterrupted
from .conic_solve import (
    CONIC_SOLVERS,
    DEFAULT_OPTIONS,
    check_solver_name,
    conic_not_applicable,
    solve_conic,
    time_limit_options,
)
from .result import SolverResult


class Alternating(Solver):
    """Alternate exact V- and U-steps, each a cvxpy problem built once (DPP parameters).

    Parameters
    ----------
    conic : "clarabel", "scs" or "osqp" (the last only when every step is a QP).
    solver_options : passed to ``cp.Problem.solve``, over :data:`DEFAULT_OPTIONS`.
    conic_solver : the former name of ``conic`` (still accepted).
    **options : the shared options of :class:`~convexterrain.solvers.base.Solver`.

    Raises
    ------
    SolverError
        When a step's status is not optimal; the message names the solver and status.
    """

    name = "alternating"
    monotone = True
    # Clarabel stops at a relative gap of 1e-8, so an exact-in-theory block step can land up
    # to about that much above the block minimum (verification.decrease).
    decrease_rtol = 1e-7
    screens_zero = True  # exact zeros instead of a conic solver's 1e-9 (screening.py)
    default_max_iter = 200

    def __init__(self, conic: str = "clarabel", *, solver_options: dict | None = None, conic_solver: str | None = None,
                 **options: object) -> None:
        self.conic = check_solver_name(conic if conic_solver is None else conic_solver, tuple(CONIC_SOLVERS))
        self.solver_options = dict(solver_options or {})
        super().__init__(**options)

    def check(self) -> None:
        super().check()
        self.conic = check_solver_name(self.conic, tuple(CONIC_SOLVERS))

    @property
    def label(self) -> str:
        return f"alternating[{self.conic}]"

    def applies_to(self, problem: TRALProblem) -> str | None:
        return conic_not_applicable(self.conic, problem.lam1, problem.lam2)

    def guards(self, problem: TRALProblem) -> dict:
        return {"conic_solver": self.conic, "solver_options": {**DEFAULT_OPTIONS[self.conic], **self.solver_options}}

    def setup(self, problem: TRALProblem) -> None:
        self._v_step = v_step_problem(problem.data, problem.modality_sizes, problem.lam1, problem.lam2)
        self._u_step = u_step_problem(problem.data, problem.modality_sizes, problem.lam2)
        self._deadline = None if self.time_limit is None else time.perf_counter() + self.time_limit

    def _solve(self, step, V: np.ndarray, U: np.ndarray) -> np.ndarray:
        # One conic solve can take longer than the whole time limit (d·c = 2810 on the simulated
        # data: about a minute), so the solver's own time limit is set to what is left of ours; a
        # step it stops ends the run at the last complete iterate (V, U).
        left = None if self._deadline is None else max(self._deadline - time.perf_counter(), 1e-3)
        try:
            return solve_conic(step, self.conic, **{**time_limit_options(self.conic, left), **self.solver_options})
        except SolverError as exc:
            if exc.status == "time_limit":
                raise StepInterrupted("time_limit", V, U) from exc
            raise

    def step(self, problem: TRALProblem, V: np.ndarray, U: np.ndarray, F: float) -> tuple[np.ndarray, np.ndarray]:
        self._v_step.parameter.value = U
        V_new = self._solve(self._v_step, V, U)
        self._u_step.parameter.value = V_new
        return V_new, self._solve(self._u_step, V, U)


def solve(problem: TRALProblem, *, V0: np.ndarray | None = None, U0: np.ndarray | None = None,
          **options: object) -> SolverResult:
    """``Alternating(**options).solve(problem, V0, U0)`` (see :class:`Alternating`)."""
    return Alternating(**options).solve(problem, V0, U0)
