"""TRAL solvers: one class per algorithm on one base class, same problem in, same ``SolverResult`` out.

=========== ====================================================================================
paper       ``Paper()``: Algorithm 1 exactly as printed (keeps its flaws; docs/mathematics.md §4)
mm          ``MM(linear_solver=...)``: corrected majorise–minimise / IRLS, monotone (§5)
alternating ``Alternating(conic="clarabel")``: exact conic block steps via cvxpy (§6)
fast        ``Fast()``: exact zeros, duality-gap stopping, sufficient statistics only (fast_*.py)
=========== ====================================================================================

Every solver derives from :class:`~.base.Solver`, which owns the options, the start point
and the loop, and declares its capabilities (``monotone``, ``decrease_rtol``,
``applies_to``). A new solver is its own module and one line in :data:`SOLVERS`.
"""

from __future__ import annotations

from ..tral.problem import TRALProblem
from .alternating import Alternating
from .base import Solver
from .conic_solve import CONIC_SOLVERS, solve_conic
from .fast import Fast
from .init import least_squares_init
from .mm import MM
from .paper import Paper
from .result import SolverResult
from .steps import representation_learning, solve_u_step, solve_v_step

#: The registered solvers, by the name a string shorthand uses.
SOLVERS: dict[str, type[Solver]] = {
    "paper": Paper,
    "mm": MM,
    "alternating": Alternating,
    "fast": Fast,
}


def make_solver(solver: str | Solver | type[Solver], **options: object) -> Solver:
    """A solver object from a shorthand string, a class or an instance.

    Strings are the registered names, and ``"alternating[scs]"`` for ``Alternating(conic="scs")``
    (the spelling of result labels). An instance is returned as it is (``options`` must
    then be empty: they belong in its constructor).
    """
    if isinstance(solver, Solver):
        if options:
            raise ValueError(f"options {sorted(options)} given with a solver instance; pass them to its constructor")
        return solver
    if isinstance(solver, type) and issubclass(solver, Solver):
        return solver(**options)
    spec = str(solver)
    if spec.endswith("]") and "[" in spec:  # the one place a solver label is read back
        spec, conic = spec[:-1].split("[", 1)
        if spec != "alternating":
            raise ValueError(f"unknown solver {solver!r}; only alternating takes a conic solver in brackets")
        options = {"conic": conic, **options}
    if spec not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; choose one of {', '.join(SOLVERS)}")
    return SOLVERS[spec](**options)


def solve(problem: TRALProblem, solver: str | Solver | type[Solver] = "mm", **options: object) -> SolverResult:
    """Solve Eq. (4) with a solver object or its shorthand; ``V0``, ``U0`` give the start,
    the other ``options`` go to the solver's constructor."""
    V0, U0 = options.pop("V0", None), options.pop("U0", None)
    return make_solver(solver, **options).solve(problem, V0, U0)


__all__ = [
    "CONIC_SOLVERS",
    "MM",
    "SOLVERS",
    "Alternating",
    "Fast",
    "Paper",
    "Solver",
    "SolverResult",
    "least_squares_init",
    "make_solver",
    "representation_learning",
    "solve",
    "solve_conic",
    "solve_u_step",
    "solve_v_step",
]
