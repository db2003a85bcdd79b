"""The smooth part of a TRAL block step, its spectral split and the floating-point model (§7).

Both convex block steps of Eq. (4) have a smooth part

    q(X) = ‖D X − B‖²-type quadratic,   ∇q(X) = 2 Dᵀ R_M,   Hessian 2 (M ⊗ DᵀD),

with D = A (the least-squares design, k × d), M = I + UUᵀ and R_M = (AV − Bz) + (AVU − By)Uᵀ
for the V-step, and D = AV, M = I, R_M = AVU − By for the U-step (docs/mathematics.md §7).
With the thin SVD D = P diag(s) Qᵀ and the eigenvectors w_a of M (eigenvalues m_a), the
Hessian is diagonal in the basis q_l ⊗ w_a with eigenvalues 2 s_l² m_a, and for a dual
candidate S the inner infimum of the Fenchel bound separates over these directions:

    inf_Δ ⟨∇q + S, Δ⟩ + ½⟨Δ, HΔ⟩ = −Σ_{l,a} (2 s_l ρ_la + σ_la)² / (4 s_l² m_a),

where ρ = PᵀR_M W and σ = QᵀSW are the coordinates of R_M and S. :func:`split_bound` splits
the directions into *curved* ones (C), charged by this formula, and *flat* ones (T), where
S's component is paid for by the penalty (``kappa``) and q's own decrease is bounded by
Σ_T ρ_la²/m_a, which needs no division by s_l. Nothing is dropped: a direction is either
curved or paid for, and directions whose singular value is not resolved by the SVD (s_l ≤
the backward error) are always flat.

Floating-point model. LAPACK's SVD and Householder QR are backward stable: the computed
factors are exact for a matrix within ``p · u · ‖D‖₂`` of D (u the unit roundoff, p a modest
function of the dimensions). We take p = ``SAFETY`` · max(rows, columns) and use
s_l − err (``Spectral.s_low``) as the curvature of direction l, so the charged excess grows
like (s_l/(s_l − err))² ≈ 1 + 2 cond · p u: the allowance grows with the conditioning.
Rounding in the residual, the gradient and the dual candidate is bounded norm-wise by
γ = SAFETY · (sum of the dimensions) · u times the magnitudes involved (see
:func:`split_bound`); none of this relies on an absolute floor.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

EPS = float(np.finfo(float).eps)
#: Safety factor on the textbook backward-error constants (Higham, *Accuracy and Stability*,
#: Thm 19.4 for Householder QR, §20 for the SVD): the constants there are "modest" multiples
#: of the dimensions; 8 covers them with room.
SAFETY = 8.0
#: Relative singular-value levels at which a split between curved and flat directions is tried.
SPLIT_LEVELS = (1e-13, 1e-11, 1e-9, 1e-7, 1e-5, 1e-3)


def pow2(x: float) -> float:
    """The power of two nearest to ``x`` (1 for 0 or non-finite): an exact scaling factor."""
    if not np.isfinite(x) or x <= 0:
        return np.float64(1.0)
    return np.float64(2.0) ** np.round(np.log2(x))  # numpy floats: a product that overflows is inf, not an error


@dataclass(frozen=True)
class Spectral:
    """Thin SVD ``D = P diag(s) Qt`` of a design matrix, with its backward-error bound.

    Attributes
    ----------
    P : (k, l) left singular vectors; s : (l,) singular values, descending; Qt : (l, p).
    p : number of columns of D (``p − l`` directions are structurally null).
    err : bound on ‖D − P̂ diag(s) Q̂t‖₂ for exactly orthonormal P̂, Q̂t, plus any error of D
        itself (``extra_err``).
    basis_err : bound on ‖P − P̂‖₂ and ‖Qt − Q̂t‖₂, the computed factors' distance from those
        exact ones (it moves the coordinates PᵀR, QtS the certificates compute).
    measured : whether ``err`` and ``basis_err`` were measured (:meth:`measure`) or are the
        backward-error model (:meth:`of`).

    Notes
    -----
    No singular value is truncated. Directions with ``s_l ≤ err`` are not resolved by the
    factorisation; the certificates never use their curvature (``s_low`` is 0 there).
    """

    P: np.ndarray
    s: np.ndarray
    Qt: np.ndarray
    p: int
    err: float
    basis_err: float = 0.0
    measured: bool = False

    @classmethod
    def of(cls, D: np.ndarray, extra_err: float = 0.0) -> Spectral:
        """The SVD with the backward-error model: ``err = SAFETY · max(rows, columns) · u · s_max``."""
        P, s, Qt = np.linalg.svd(D, full_matrices=False)
        smax = float(s[0]) if s.size else 0.0
        model = SAFETY * max(D.shape) * EPS
        return cls(P, s, Qt, D.shape[1], model * smax + float(extra_err), model)

    @classmethod
    def measure(cls, D: np.ndarray, extra_err: float = 0.0) -> Spectral:
        """The SVD with its backward error measured on D itself (docs/mathematics.md §7, "Measured").

        With ω_P ≥ ‖PᵀP − I‖₂ and ω_Q ≥ ‖Qt Qtᵀ − I‖₂, the polar factors P = P̂H, Qt = KQ̂t have
        ‖H − I‖₂ ≤ ω_P and ‖K − I‖₂ ≤ ω_Q, so D is within ‖D − P diag(s) Qt‖₂ + s_max (ω_P + ω_Q + ω_P ω_Q)
        of P̂ diag(s) Q̂t; every norm is an upper bound computed from error-free products
        (:mod:`.accurate`), the spectral norms through the Frobenius norm.
        """
        from .accurate import U, frobenius_upper, orthonormality_defect, residual

        P, s, Qt = np.linalg.svd(D, full_matrices=False)
        smax = float(s[0]) if s.size else 0.0
        if not s.size:
            return cls(P, s, Qt, D.shape[1], float(extra_err), 0.0, True)
        M = s[:, None] * Qt  # fl(diag(s) Qt): |M − diag(s) Qt| ≤ u |M| entrywise
        R, bound = residual(D, P, M)
        w_p, w_q = orthonormality_defect(P), orthonormality_defect(Qt, rows=True)
        if max(w_p, w_q) >= 0.5:
            raise ValueError("the computed singular vectors are far from orthonormal; the SVD failed")
        e_D = frobenius_upper(R, bound) + np.sqrt(1.0 + w_p) * 2.0 * U * float(np.linalg.norm(M))
        err = (e_D + smax * (w_p + w_q + w_p * w_q)) * (1.0 + 8.0 * EPS) + float(extra_err)
        return cls(P, s, Qt, D.shape[1], err, max(w_p, w_q), True)

    @property
    def smax(self) -> float:
        return float(self.s[0]) if self.s.size else 0.0

    @property
    def s_low(self) -> np.ndarray:
        """Certified lower bounds on the singular values: ``max(s − err, 0)``."""
        return np.maximum(self.s - self.err, 0.0)

    @property
    def rank(self) -> int:
        """Number of singular values resolved by the factorisation (``s_low > 0``)."""
        return int(np.count_nonzero(self.s_low > 0))

    @property
    def full_rank(self) -> bool:
        """Whether every direction has certified curvature."""
        return self.rank == self.p

    @property
    def lambda_min(self) -> float:
        """Certified lower bound on the smallest eigenvalue of DᵀD (0 if not full rank)."""
        return float(self.s_low[-1] ** 2) if self.full_rank and self.s.size else 0.0

    def numerical(self) -> tuple[np.ndarray, np.ndarray]:
        """(s, Qt) truncated at numpy's matrix-rank rule, for diagnostics (Newton steps), never for bounds."""
        keep = self.s > self.smax * max(self.P.shape[0], self.p) * EPS
        return self.s[keep], self.Qt[keep]

    def range_part(self, X: np.ndarray, j: int | None = None) -> np.ndarray:
        """Projection of the columns of X (p × ·) onto the span of the first ``j`` right singular vectors."""
        Q = self.Qt if j is None else self.Qt[:j]
        return Q.T @ (Q @ X)


def _flat_decrease(j, l, s, err, flat_rows, rho_rows, dR, mmin, radius) -> float:
    """Bound on the decrease of q along the flat directions l ≥ j (their S-part is paid by κ).

    Two bounds, the smaller is used: Σ ρ²/m (the full decrease along them, whatever their
    curvature), and 2 s_up ‖ρ_T‖ R when every point of the sublevel set is within R of the
    point (s_up = s_j + err bounds the true singular values there, so a step Δ changes q by at
    least −2 s_up ‖ρ_T‖ ‖Δ‖). The second is what makes an exactly vanishing design (V = 0 in
    the U-step, s = err = 0) or a penalised rank-deficient one cost nothing.
    """
    if j >= l:
        return 0.0
    full = (np.sqrt(float(flat_rows[j])) + dR / np.sqrt(mmin)) ** 2
    s_up = float(s[j]) + err
    if s_up == 0.0:
        return 0.0
    if not np.isfinite(radius):
        return full
    return min(full, 2.0 * s_up * (np.sqrt(float(rho_rows[j])) + dR) * radius)


@dataclass(frozen=True)
class SplitBound:
    """The terms of one certified bound (all in the units of the step's objective).

    total = penalty_gap + curved + flat + kappa + perturbation (each with its allowance).
    ``curved_directions`` is |C|; ``reason`` is non-empty when ``total`` is infinite.
    """

    total: float
    penalty_gap: float
    curved: float
    flat: float
    kappa: float
    perturbation: float
    curved_directions: int
    reason: str = ""


def split_bound(
    spec: Spectral,
    m: np.ndarray,
    Rt: np.ndarray,
    St: np.ndarray,
    Vt: np.ndarray,
    penalty: float,
    kappa_of: Callable[[int], tuple[float, str]],
    dR: float,
    dG: float,
    dS: float,
    d_pen: float,
    radius: float,
    q_value: float,
    data_err: float,
    amplification: float,
) -> SplitBound:
    """The smallest certified bound over the curved/flat splits of :data:`SPLIT_LEVELS`.

    Parameters
    ----------
    spec, m : the design's SVD and the eigenvalues of M (≥ 1 for the V-step, 1 for the U-step).
    Rt, St, Vt : coordinates PᵀR_M W, QᵀS W, QᵀX W (l × c').
    penalty : the penalty at the point, h(X).
    kappa_of : j ↦ (κ, reason): a bound on −⟨S_T, X'⟩ over the sublevel set when the first j
        directions are curved (S_T = S minus its projection on them); κ may be inf.
    dR : norm-wise bound on the rounding error of R_M.
    dG : bound on the gradient's mismatch between the factorised and the true design,
        ‖2 (D − P diag(s) Qt)ᵀ R_M‖ ≤ 2 err ‖R_M‖.
    dS : norm-wise bound on the rounding error of S.
    d_pen : bound on the rounding error of ``penalty − ⟨S, X⟩``.
    radius : bound on ‖X' − X‖ over a part of the sublevel set on which F has the same infimum
        (inf if none; docs/mathematics.md §7, "The radius R").
    q_value, data_err, amplification : q(X) − (its constant), the data perturbation bound
        ‖D − D_true‖₂, and the factor (1 + ‖U‖²) by which a change of X moves R_M.
    """
    s, s_low = spec.s, spec.s_low
    l = s.size
    mmin = float(m.min()) if m.size else 1.0
    mmax = float(m.max()) if m.size else 1.0
    err_T = spec.err
    G = 2.0 * s[:, None] * Rt + St
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        Hc = np.where(G == 0.0, 0.0, (G / (2.0 * s_low[:, None])) ** 2 / m[None, :])
    curved_rows = np.concatenate([[0.0], np.cumsum(Hc.sum(axis=1))])
    flat_rows = np.concatenate([np.cumsum((Rt**2 / m[None, :]).sum(axis=1)[::-1])[::-1], [0.0]])
    sv_rows = np.concatenate([[0.0], np.cumsum((St * Vt).sum(axis=1))])
    rho_rows = np.concatenate([np.cumsum((Rt**2).sum(axis=1)[::-1])[::-1], [0.0]])  # Σ_{l ≥ j} ‖ρ_l‖²
    j_max = int(np.count_nonzero(s_low > 0))  # s is descending, so the resolved ones lead
    smax = spec.smax
    candidates = {j_max, 0} | {int(np.count_nonzero(s > lev * smax)) for lev in SPLIT_LEVELS}
    best: SplitBound | None = None
    for j in sorted(c for c in candidates if c <= j_max):
        kappa, why = kappa_of(j)
        pen_gap = penalty - float(sv_rows[j]) + d_pen
        if j > 0:
            ratio = float(np.max(s[:j] / s_low[:j]))
            delta_c = (ratio * dR + (dG + dS) / (2.0 * float(s_low[j - 1]))) / np.sqrt(mmin)
            curved = (np.sqrt(float(curved_rows[j])) + delta_c) ** 2
        else:
            curved = 0.0
        flat = _flat_decrease(j, l, s, spec.err, flat_rows, rho_rows, dR, mmin, radius)
        core = max(pen_gap, 0.0) + curved + flat + kappa
        # The data perturbation E = D_true − D. On C it is charged through s_low = s − err; on T
        # through s_up = s + err (the flat term). What remains is (i) 2√q ‖E Δ_C‖ + ‖E Δ_C‖² at the
        # point and at the minimiser, with ‖Δ_C‖² ≤ core / (s_min² m_min), and (ii) the coupling
        # of C and T through D_true, at most 2 ‖D Δ_C‖ ‖D_true Δ_T‖ ≤ 2 √(core m_max) s_up R.
        disp = np.sqrt(core / (float(s_low[j - 1]) ** 2 * mmin)) if j > 0 else 0.0
        e = data_err * disp * amplification
        pert = 2.0 * (2.0 * np.sqrt(max(q_value, 0.0)) * e + e * e)
        if (j < l or spec.p > l) and j > 0:
            s_up = (float(s[j]) if j < l else 0.0) + err_T
            if s_up > 0:
                pert += 2.0 * np.sqrt(core * mmax) * s_up * radius
        total = core + pert
        if not np.isfinite(total):
            total = float("inf")
        cand = SplitBound(float(total), float(pen_gap), float(curved), float(flat), float(kappa), float(pert), j,
                          why if not np.isfinite(total) else "")
        if best is None or cand.total < best.total or (not np.isfinite(best.total) and not best.reason):
            best = cand
    assert best is not None
    return best
