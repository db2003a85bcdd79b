"""Monotone decrease of F over a solver's history (Theorem 1's first claim).

Theorem 1 states that Algorithm 1 "iteratively decreases the value of the objective
function in Eq. (4)". For a history F_0, F_1, … an *increase* at iteration t (1-based,
as :meth:`SolverResult.increases`) is F_t − F_{t−1} > rtol · max(1, |F_{t−1}|). The
tolerance absorbs rounding in evaluating F (≈1e-15 relative) and, for the
``alternating`` solver, the conic solver's own optimality tolerance (Clarabel stops at a
relative gap of 1e-8, so an exact-in-theory block step can land up to that much above
the block minimum); it is stated in every report.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..solvers import SOLVERS, Solver, make_solver
from ..solvers.result import relative_steps
from .reports import Report, fmt

DEFAULT_RTOL = 1e-9

# Tolerance per registered solver, and whether it claims monotone decrease: read from the
# solver classes (their ``decrease_rtol`` and ``monotone`` capabilities), never kept here.
SOLVER_RTOL = {name: cls.decrease_rtol for name, cls in SOLVERS.items()}
MONOTONE_CLAIMED = {name: cls.monotone for name, cls in SOLVERS.items()}


def family(solver: str) -> str:
    """``"alternating[clarabel]"`` → ``"alternating"``."""
    return solver.split("[", 1)[0]


def decrease_facts(solver: str | Solver) -> tuple[bool, float]:
    """(claims monotone decrease, tolerance of the claim) of a solver or its shorthand."""
    s = solver if isinstance(solver, Solver) else make_solver(solver)
    return s.monotone, s.decrease_rtol


@dataclass
class DecreaseReport(Report):
    """Increases of F along a history.

    Attributes
    ----------
    increases : list of dicts ``{iteration, before, after, absolute, relative}``.
    n_iter : iterations in the history; rtol : the tolerance used.
    largest_relative : the largest relative step up (may be ≤ 0: no step went up).
    """

    increases: list = field(default_factory=list)
    n_iter: int = 0
    rtol: float = DEFAULT_RTOL
    largest_relative: float = float("-inf")


def objective_decrease(history: object, rtol: float = DEFAULT_RTOL, label: str = "history") -> DecreaseReport:
    """Check that ``history`` (a sequence of F values or a ``SolverResult``) never increases.

    Parameters
    ----------
    history : sequence of float, or an object with a ``history`` attribute.
    rtol : an increase counts when F_t − F_{t−1} > rtol · max(1, |F_{t−1}|).
    label : name used in the report (e.g. the solver).

    Returns
    -------
    DecreaseReport
        ``ok`` is true iff there is no increase; every increase is listed with its
        iteration t (1-based), F_{t−1}, F_t, the absolute and the relative size.
    """
    h = np.asarray(getattr(history, "history", history), dtype=float).ravel()
    if h.size and not np.all(np.isfinite(h)):
        bad = int(np.flatnonzero(~np.isfinite(h))[0])
        return DecreaseReport(name=f"decrease[{label}]", ok=False,
                              summary=f"{label}: F is not finite at iteration {bad}", figures={"non_finite_at": bad},
                              n_iter=max(h.size - 1, 0), rtol=rtol)
    steps = np.diff(h)
    rel = relative_steps(h)
    ups = np.flatnonzero(rel > rtol)
    increases = [
        {"iteration": int(t) + 1, "before": float(h[t]), "after": float(h[t + 1]),
         "absolute": float(steps[t]), "relative": float(rel[t])}
        for t in ups
    ]
    largest = float(rel.max()) if rel.size else float("-inf")
    total_up = float(sum(x["absolute"] for x in increases))
    ok = not increases
    if ok:
        summary = (f"{label}: F never increased over {h.size - 1} iterations (tolerance {rtol:g} relative; "
                   f"largest relative step up {fmt(largest)})")
    else:
        first = ", ".join(
            f"t={x['iteration']} (+{fmt(x['absolute'])}, rel {fmt(x['relative'])})" for x in increases[:5]
        )
        more = f", ... {len(increases) - 5} more" if len(increases) > 5 else ""
        summary = (f"{label}: F increased at {len(increases)} of {h.size - 1} iterations (tolerance {rtol:g} "
                   f"relative; total rise {fmt(total_up)}): {first}{more}")
    figures = {"n_iter": int(max(h.size - 1, 0)), "n_increases": len(increases), "increases": increases,
               "rtol": rtol, "largest_relative_step_up": largest, "total_rise": total_up,
               "first": float(h[0]) if h.size else None, "last": float(h[-1]) if h.size else None}
    return DecreaseReport(name=f"decrease[{label}]", ok=ok, summary=summary, figures=figures,
                          increases=increases, n_iter=int(max(h.size - 1, 0)), rtol=rtol, largest_relative=largest)
