"""First-order (``fast``) solver: not implemented yet.

Planned as its own issue: an accelerated proximal-gradient method on the V-step needs
the prox of ``λ2 Σ_j ‖V^j U‖_F`` in V-space, which has no closed form for general U.
Until it lands, selecting it raises ``NotImplementedError`` rather than running
something else under its name.
"""

from __future__ import annotations

from ..tral.problem import TRALProblem
from .result import SolverResult


def solve(problem: TRALProblem, **options: object) -> SolverResult:
    raise NotImplementedError(
        "the 'fast' (first-order) TRAL solver is not implemented yet; use solver='mm' "
        "(corrected majorise-minimise) or 'alternating' (exact conic block steps)"
    )
