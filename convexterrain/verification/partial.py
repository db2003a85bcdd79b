"""Partial optimality of a final (V, U) (docs/mathematics.md §3, §7).

F is biconvex, so what a correct descent method can guarantee at a limit point is that
each block is optimal given the other: V minimises F(·, U) and U minimises F(V, ·). This
module certifies both with the step certificates of :mod:`.certificates`; a point that
passes is a certified partial optimum (not a certified global one: see :mod:`.convexity`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..tral.problem import TRALProblem
from .certificates import DEFAULT_RTOL, CertificateReport, UStepCertifier, VStepCertifier
from .inputs import as_block, least_squares_data, sizes_and_lambdas
from .reports import Report, fmt


@dataclass
class PartialReport(Report):
    """Certificates of both blocks at one point.

    Attributes
    ----------
    v_step : certificate of V given U; u_step : certificate of U given V.
    objective : F(V, U) of Eq. (4).
    """

    v_step: CertificateReport | None = None
    u_step: CertificateReport | None = None
    objective: float = float("nan")

    @property
    def bound(self) -> float:
        """The larger of the two block bounds."""
        return max(self.v_step.bound, self.u_step.bound)


def certify_partial_problem(problem: TRALProblem, V: np.ndarray, U: np.ndarray, rtol: float = DEFAULT_RTOL,
                            v_certifier: VStepCertifier | None = None, label: str = "") -> PartialReport:
    """:func:`certify_partial` on a :class:`TRALProblem` (reuses a V-step certifier if given)."""
    vc = v_certifier or VStepCertifier(problem.data, problem.modality_sizes, problem.lam1, problem.lam2)
    rv = vc.certify(V, U, rtol)
    ru = UStepCertifier(problem.data, problem.modality_sizes, problem.lam2, V).certify(U, rtol)
    F = problem.objective(V, U)
    ok = rv.ok and ru.ok
    name = f"partial_optimality[{label}]" if label else "partial_optimality"
    summary = (f"F = {fmt(F)}; V given U: bound {fmt(rv.bound)} (relative {fmt(rv.relative_bound)}), "
               f"U given V: bound {fmt(ru.bound)} (relative {fmt(ru.relative_bound)}); tolerance {rtol:g} relative: "
               + ("certified partial optimum" if ok else "NOT certified"))
    figures = {"objective": F, "v_step_bound": rv.bound, "u_step_bound": ru.bound,
               "v_step_relative": rv.relative_bound, "u_step_relative": ru.relative_bound,
               "v_step": rv.figures, "u_step": ru.figures, "rtol": rtol}
    return PartialReport(name=name, ok=ok, summary=summary, figures=figures, v_step=rv, u_step=ru, objective=F)


def certify_partial(
    V: object, U: object, X: object, Y: object, Z: object, modality_sizes: Sequence[int], lam1: float, lam2: float,
    *, rtol: float = DEFAULT_RTOL,
) -> PartialReport:
    """Certify each block of (V, U) given the other (V-step and U-step certificates).

    Returns
    -------
    PartialReport
        ``ok`` iff both blocks are certified to ``rtol · max(1, |F|)``.
    """
    data = least_squares_data(X, Y, Z)
    sizes, l1, l2 = sizes_and_lambdas(modality_sizes, data.d, lam1, lam2)
    Vm = as_block(V, "V", (data.d, data.c))
    Um = as_block(U, "U", (data.c, data.r))
    return certify_partial_problem(TRALProblem(data, sizes, l1, l2), Vm, Um, rtol)
