"""A certificate that Eq. (4) has a minimiser, and bounds on every point below a level (docs/mathematics.md §10).

F is not coercive on all of (V, U): F(0, U) = ‖Z‖² + ‖Y‖² for every U. What can be proven
is that every *sublevel set below* L_∞ is compact, where (compressed data of §1)

    L_∞ = cz + cy + σ_c(QᵀZ)²,

σ_c the c-th singular value (0 if QᵀZ has fewer than c rows). Proof sketch (§10): if
rank(XV) < c then ‖XV − Z‖² ≥ cz + σ_c(QᵀZ)² (Eckart–Young), so F ≥ L_∞; if F(V, U) ≤ F0 <
L_∞ then ‖AV − Bz‖ ≤ ρ := √(F0 − cz − cy) < σ_c(Bz), hence σ_c(AV) ≥ σ_c(Bz) − ρ > 0 (Weyl)
and ‖U‖_F ≤ ‖AVU‖_F/σ_c(AV) ≤ (‖By‖_F + ρ)/(σ_c(Bz) − ρ). V is bounded on the set when λ1 > 0
(‖V‖_F ≤ R(V) ≤ F0/λ1) or X has full column rank. Then the sublevel set is closed and bounded
and F attains its minimum there. One point with F < L_∞ (a solver's iterate) is the witness.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .problem import TRALProblem

# F0 must be below L_∞ by more than the rounding of the two values (relative).
MARGIN = 1e-10


@dataclass(frozen=True)
class Existence:
    """Outcome of :func:`existence_certificate`.

    Attributes
    ----------
    level : L_∞ = cz + cy + σ_c(QᵀZ)², below which sublevel sets are bounded in U.
    value : the F0 tested (F at the witness point).
    bounded : F0 < L_∞: every (V, U) with F ≤ F0 has σ_c(XV) ≥ ``sigma_lower`` and ‖U‖_F ≤ ``u_bound``.
    v_bounded : V is bounded on the sublevel set (λ1 > 0 or X of full column rank).
    minimiser_exists : bounded and v_bounded: F attains its minimum (and every minimiser obeys the bounds).
    """

    level: float
    value: float
    bounded: bool
    v_bounded: bool
    sigma_lower: float
    u_bound: float

    @property
    def minimiser_exists(self) -> bool:
        return self.bounded and self.v_bounded

    def summary(self) -> str:
        head = f"F = {self.value:.6g} {'<' if self.bounded else '>='} L_inf = {self.level:.6g}"
        if self.minimiser_exists:
            return (f"{head}: F has a minimiser; on {{F <= {self.value:.6g}}} sigma_c(XV) >= {self.sigma_lower:.3g} "
                    f"and ||U||_F <= {self.u_bound:.3g} (docs/mathematics.md §10)")
        if self.bounded:
            return (f"{head}: U is bounded (||U||_F <= {self.u_bound:.3g}) but V is not (lam1 = 0 and X "
                    "rank-deficient), so existence is not proven (docs/mathematics.md §10)")
        return (f"{head}: existence of a minimiser is not established at this point; U may grow without bound "
                "(docs/mathematics.md §9, §10)")


def existence_certificate(problem: TRALProblem, value: float) -> Existence:
    """Test F0 = ``value`` (F at some point) against L_∞ of :mod:`this module <.existence>`."""
    data = problem.data
    Bz = data.Bz
    c = Bz.shape[1]
    sv = np.linalg.svd(Bz, compute_uv=False)
    sigma_c = float(sv[c - 1]) if sv.size >= c else 0.0
    base = data.cz + data.cy
    level = base + sigma_c**2
    value = float(value)
    bounded = bool(np.isfinite(value) and value < level - MARGIN * max(level, 1e-300))
    if bounded:
        rho = float(np.sqrt(max(value - base, 0.0)))
        s_lo = sigma_c - rho
        u_bound = (float(np.linalg.norm(data.By)) + rho) / s_lo
    else:
        s_lo, u_bound = 0.0, float("inf")
    s_A = np.linalg.svd(data.A, compute_uv=False)
    full_col = s_A.size == data.d and s_A[-1] > s_A[0] * max(data.A.shape) * np.finfo(float).eps
    return Existence(level, value, bounded, bool(problem.lam1 > 0 or full_col), float(s_lo), float(u_bound))
