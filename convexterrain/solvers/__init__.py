"""TRAL solvers: one module per algorithm, same problem in, same ``SolverResult`` out.

========== =============================================================================
paper      Algorithm 1 exactly as printed (keeps its flaws; docs/mathematics.md §4)
mm         corrected majorise–minimise / IRLS, monotone (docs/mathematics.md §5)
alternating exact block minimisation, conic V- and U-steps via cvxpy (docs/mathematics.md §6)
fast       exact zeros, duality-gap stopping, sufficient statistics only (fast_*.py)
========== =============================================================================
"""

from __future__ import annotations

from collections.abc import Callable

from ..tral.problem import TRALProblem
from . import alternating, fast, mm, paper
from .conic_solve import CONIC_SOLVERS, solve_conic
from .init import least_squares_init
from .result import SolverResult
from .steps import representation_learning, solve_u_step, solve_v_step

SOLVERS: dict[str, Callable[..., SolverResult]] = {
    "paper": paper.solve,
    "mm": mm.solve,
    "alternating": alternating.solve,
    "fast": fast.solve,
}


def solve(problem: TRALProblem, solver: str = "mm", **options: object) -> SolverResult:
    """Solve Eq. (4) with the named solver; ``options`` go to that solver's ``solve``."""
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; choose one of {', '.join(SOLVERS)}")
    return SOLVERS[solver](problem, **options)


__all__ = [
    "CONIC_SOLVERS",
    "SOLVERS",
    "SolverResult",
    "least_squares_init",
    "representation_learning",
    "solve",
    "solve_conic",
    "solve_u_step",
    "solve_v_step",
]
