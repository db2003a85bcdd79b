"""Fenchel duality gaps the ``fast`` solver stops on, built from model-level pieces only.

V-step (U fixed; Eq. (3) is U = 0). The penalty P = λ1 R + λ2 A_U is a sum of norms of
linear images of V, so for every dual-feasible

    S = Aₛ + Γ Uᵀ,   ‖Aₛ[g_j, i]‖ ≤ λ1,   ‖Γ_j‖_F ≤ λ2,

P(V') ≥ ⟨S, V'⟩ for all V', and min F_U ≥ inf_V' q(V') + ⟨S, V'⟩ (docs/mathematics.md §7, §11).
Two dual points are used, and the smaller of their gaps returned (each is sound):

* the scaled gradient S = −θ∇q(V) (:func:`scaled_dual_gap`): θ from the largest λ1-ball
  violation of −∇q − ΓUᵀ; its gap P(V) + θ⟨∇q, V⟩ + (1 − θ)² q(V) is sound for every G,
  singular or not, because a multiple of ∇q has no part along a flat direction of q;
* −∇q clipped block by block, with the exact excess ⟨E, G⁻¹EM⁻¹⟩, E = (∇q + S)/2, when G
  is positive definite; when G is singular this point is used only for λ1 = 0, its part S_n
  off range(G) paid for by κ = F_U(V)·b/λ2, b the largest block norm of the A-part of S_n.

Γ comes from the solver's own dual variable or the directions of the non-zero blocks V^jU; for
the scaled point, a zero modality whose blocks that Γ leaves outside their λ1-balls gets the minimax
Γ_j of :func:`minimax_gamma` instead (docs/mathematics.md §11).
The clipped point with κ for λ1 > 0 (the earlier gap) is not used: with weakly curved
directions of G cut as null, its S_n does not vanish at the optimum (§11: 0.64 at a point
where the scaled gap is 1.2e-3).

U-step (V fixed): the same with q → p(U) = ‖XVU − Y‖², G → H = VᵀGV, S = VᵀΓ.

These are the solver's own stopping tests; the verification suite's ``certify_*``
functions compute independent certificates that the tests compare against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..tral.datafit import UStepDatafit, VStepDatafit
from ..tral.groups import group_sq_norms, modality_slices
from ..tral.norms import ANorm, RNorm
from ..tral.prox import project_frobenius_balls, secular_root
from .linalg import cholesky_or_eigh

# Relative eigenvalue below which a direction of a Gram matrix is treated as its null
# space. The gap stays sound whatever the cut-off: what is cut goes into κ.
_RANK_RTOL = 1e-12
# Relative block norm at or below which a block of VU counts as zero when a dual point is built.
ZERO_RTOL = 1e-9
# Lawson iterations of :func:`minimax_gamma` per zero modality whose R-blocks the given Γ leaves outside their balls.
MINIMAX_ITER = 30


class GramFactor:
    """G⁻¹ (Cholesky) or G⁺ with the projector onto range(G) (eigendecomposition), once."""

    def __init__(self, G: np.ndarray) -> None:
        self.basis = None
        self._G, self._eig = G, None
        self.chol, eig = cholesky_or_eigh(G)
        if self.chol is not None:
            return
        w, Q = eig
        keep = w > max(float(w.max(initial=0.0)), 0.0) * _RANK_RTOL
        self.basis, self.evals = Q[:, keep], w[keep]
        self._eig = (np.maximum(w, 0.0), Q)

    @property
    def singular(self) -> bool:
        return self.chol is None

    @property
    def eig(self) -> tuple[np.ndarray, np.ndarray]:
        """(max(w, 0), Q) with G = Q diag(w) Qᵀ (held when G is singular, else computed once)."""
        if self._eig is None:
            w, Q = np.linalg.eigh(0.5 * (self._G + self._G.T))
            self._eig = (np.maximum(w, 0.0), Q)
        return self._eig

    def solve(self, E: np.ndarray) -> np.ndarray:
        """G⁻¹E, or G⁺E for E in the range of G."""
        if self.chol is not None:
            return scipy.linalg.cho_solve(self.chol, E, check_finite=False)
        C = self.basis.T @ E
        return self.basis @ (C / self.evals[:, None])

    def solve_shifted(self, E: np.ndarray, tau: float) -> np.ndarray:
        """(G + τI)⁻¹E, τ > 0: a non-singular stand-in for G⁻¹ when G is singular (a
        preconditioner must not annihilate the flat directions it is meant to search)."""
        if self.chol is not None:
            return self.solve(E)
        w, Q = self._eig
        return Q @ ((Q.T @ E) / (w + tau)[:, None])

    def split(self, S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(S_r, S_n): the parts of S in the range of G and orthogonal to it."""
        if self.chol is not None:
            return S, np.zeros_like(S)
        S_r = self.basis @ (self.basis.T @ S)
        return S_r, S - S_r

    def null_part(self, S: np.ndarray) -> np.ndarray:
        return self.split(S)[1]


@dataclass(frozen=True)
class Gap:
    """A duality gap: ``gap ≥ objective − min`` of one convex step."""

    gap: float
    objective: float

    @property
    def relative(self) -> float:
        return self.gap / max(1.0, abs(self.objective))


def _kappa(F: float, a: float, lam_a: float, b: float, lam_b: float) -> float:
    def ratio(x: float, lam: float) -> float:
        if x <= 0:
            return 0.0
        return x / lam if lam > 0 else float("inf")

    return F * max(ratio(a, lam_a), ratio(b, lam_b))


def _rounding_zero(norms: np.ndarray, V: np.ndarray, U: np.ndarray, sizes: tuple[int, ...]) -> np.ndarray:
    """Blocks with ‖V^jU‖ ≤ ZERO_RTOL · ‖V^j‖ ‖U‖₂: zero up to the rounding of the product."""
    vj = np.sqrt(group_sq_norms(V, sizes).sum(axis=1))
    return norms <= ZERO_RTOL * vj * float(np.linalg.norm(U, 2))


def zero_block_gammas(N: np.ndarray, V: np.ndarray, U: np.ndarray, sizes: tuple[int, ...], lam2: float) -> np.ndarray:
    """Γ (d × r) in the λ2-balls: the direction of V^jU where it is non-zero, else the
    ball-constrained least-squares fit of N_j ≈ Γ_j Uᵀ (the best split when λ1 = 0)."""
    norms = ANorm(sizes).block_norms(V, U)
    # Blocks at rounding level are treated as zero: V^jU/‖V^jU‖ would be a direction of
    # noise there. Any Γ in the balls gives a valid bound; this only picks a good one.
    zero = _rounding_zero(norms, V, U, sizes)
    Gam = ANorm(sizes).gammas(V, U) * lam2
    for j, g in enumerate(modality_slices(sizes)):
        if zero[j]:
            Gam[g] = fit_gamma(N[g], U, lam2)
    return Gam


def fit_gamma(Nj: np.ndarray, U: np.ndarray, radius: float) -> np.ndarray:
    """argmin ‖N_j − ΓUᵀ‖_F over ‖Γ‖_F ≤ radius, exactly.

    With the thin SVD U = P S Qᵀ and a_l = N_j p_l, the minimiser is Γ = Σ_l γ_l q_lᵀ,
    γ_l = s_l a_l/(s_l² + μ), with μ = 0 when that is inside the ball and otherwise the
    root of the secular equation ‖γ(μ)‖ = radius (:func:`~convexterrain.tral.prox.secular_root`).
    """
    P, s, Qt = np.linalg.svd(U, full_matrices=False)
    keep = s > s.max(initial=0.0) * 1e-14
    P, s, Qt = P[:, keep], s[keep], Qt[keep]
    if s.size == 0 or radius <= 0:
        return np.zeros((Nj.shape[0], U.shape[1]))
    A = Nj @ P  # columns a_l
    gam = A / s
    if np.sqrt(np.sum(gam * gam)) > radius:
        e = np.broadcast_to(s**2, A.shape).reshape(-1, 1)
        beta = (A * s).reshape(-1, 1)
        mu = float(secular_root(e, beta, np.zeros(1), np.array([1.0 / radius]))[0])
        gam = A * s / (s**2 + mu)
        gam *= min(1.0, radius / max(float(np.sqrt(np.sum(gam * gam))), 1e-300))  # rounding: stay inside
    return gam @ Qt


def minimax_gamma(Nj: np.ndarray, U: np.ndarray, target: float, lam2: float, Gam0: np.ndarray,
                  max_iter: int = MINIMAX_ITER) -> np.ndarray:
    """Γ_j in the λ2-ball that brings the R-blocks of a zero modality into balls of radius ``target``
    (λ1, or the worst block elsewhere when that is larger), if it can.

    A modality with V^j = 0 enters the scaled dual point only through its blocks
    A_(j,i) = N_j[:, i] − (Γ_j Uᵀ)[:, i], N = −∇q, and θ = min(1, λ1/max_b ‖A_b‖) (:func:`scaled_dual_gap`), so
    the Γ_j it needs minimises max_i ‖N_j[:, i] − Γ_j u_i‖ (u_i the i-th row of U) over ‖Γ_j‖_F ≤ λ2, not the
    sum of squares that :func:`fit_gamma` minimises. On the simulated data at λ = (10, 10) the least-squares Γ_j
    of a zero 23-bin modality left a block at 1.02 λ1 where the minimax value is 0.914 λ1, and the V-step gap
    at the exact minimiser on its pattern stayed at 7.9e-3 relative (9.5e-9 with this Γ).

    Lawson's iteration (Lawson 1961; the IRLS form of a Chebyshev fit): weighted least squares with the weights
    multiplied by the residual norms, each solved exactly by :func:`fit_gamma` on N_j W^½ and W^½ U, stopped as
    soon as every block is within ``target``. Returns the best iterate or ``Gam0`` when none is better (any Γ_j
    in the ball is sound, so this only chooses a better one).
    """
    def worst(G: np.ndarray) -> float:
        R = Nj - G @ U.T
        return float(np.sqrt((R * R).sum(axis=0)).max(initial=0.0))

    best, f_best = Gam0, worst(Gam0)
    w = np.full(U.shape[0], 1.0 / U.shape[0])
    for _ in range(max_iter):
        if f_best <= target:
            break
        sw = np.sqrt(w)
        G = fit_gamma(Nj * sw, U * sw[:, None], lam2)
        R = Nj - G @ U.T
        bn = np.sqrt((R * R).sum(axis=0))
        if bn.max() < f_best:
            best, f_best = G, float(bn.max())
        if not np.all(np.isfinite(bn)) or bn.sum() == 0:
            break
        w = w * bn
        w /= w.sum()
    return best


def scaled_dual_gap(q: float, grad: np.ndarray, V: np.ndarray, pen: float, T: np.ndarray, sizes: tuple[int, ...],
                    lam1: float, q_floor: float = 0.0) -> float:
    """The gap at the dual point S = −θ∇q(V) (docs/mathematics.md §11), sound for every G.

    −∇q(V) = A + T with T = ΓUᵀ (Γ in the λ2-balls) and A = −∇q − T; θ = min(1, λ1/max_b ‖A_b‖)
    makes θA, θΓ feasible. Because S is a multiple of the gradient, inf_V' q(V') + ⟨S, V'⟩ is
    exactly q(V) + ⟨S, V⟩ − (1 − θ)² (q(V) − inf q), whatever the rank of G, and inf q ≥
    ``q_floor`` (q is a sum of squares, so 0 is always valid):

        gap = P(V) + θ⟨∇q(V), V⟩ + (1 − θ)² (q(V) − q_floor).

    No part of S can lie off range(G), so nothing is paid for flat directions, and at the
    optimum θ = 1 and the gap is P(V*) − ⟨S*, V*⟩ = 0.
    """
    if lam1 <= 0:
        # S = θ(−∇q) needs −∇q = ΓUᵀ exactly, which holds only at an exact least-squares
        # solution of the columns outside range(U): no useful θ.
        return float("inf")
    worst = float(np.sqrt(group_sq_norms(-grad - T, sizes)).max(initial=0.0))
    theta = min(1.0, lam1 / worst) if worst > 0 else 1.0
    return pen + theta * float(np.sum(grad * V)) + (1.0 - theta) ** 2 * max(q - q_floor, 0.0)


def _minimax_zero_modalities(N: np.ndarray, V: np.ndarray, U: np.ndarray, Gam: np.ndarray, T: np.ndarray,
                             sizes: tuple[int, ...], lam1: float, lam2: float) -> np.ndarray:
    """ΓUᵀ for the scaled dual point, with Γ_j replaced by :func:`minimax_gamma` on every modality with V^j = 0
    whose largest block of N − ΓUᵀ exceeds both λ1 and the largest block of the other modalities (elsewhere
    the given Γ, and T itself when nothing changes).

    Only the scaled point gets it: there Γ_j of a zero modality acts through θ alone, so the minimax Γ_j is never
    worse; the clipped point's excess ⟨E, G⁻¹EM⁻¹⟩ is what the least-squares Γ_j of :func:`fit_gamma` is for."""
    out = None
    zero = ~np.add.reduceat(np.abs(V).sum(axis=1), np.concatenate([[0], np.cumsum(sizes)[:-1]])).astype(bool)
    worst = np.sqrt(group_sq_norms(N - T, sizes)).max(axis=1)
    # θ is set by the worst block of all: a zero modality below the worst of the others costs nothing.
    target = max(lam1, float(worst[~zero].max(initial=0.0)))
    for j, g in enumerate(modality_slices(sizes)):
        if not zero[j] or worst[j] <= target:
            continue
        G0 = Gam[g]
        Gj = minimax_gamma(N[g], U, target, lam2, G0)
        if Gj is not G0:
            out = T.copy() if out is None else out
            out[g] = Gj @ U.T
    return T if out is None else out


def v_step_gap(
    datafit: VStepDatafit,
    factor: GramFactor,
    V: np.ndarray,
    U: np.ndarray | None,
    sizes: tuple[int, ...],
    lam1: float,
    lam2: float,
    Gam: np.ndarray | None = None,
    GV: np.ndarray | None = None,
) -> Gap:
    """Duality gap of the V-step at V (module docstring); ``U=None`` is Eq. (3).

    The smaller of two sound gaps (docs/mathematics.md §11): the scaled dual point
    S = −θ∇q (:func:`scaled_dual_gap`, any G), and the dual point clipped block by block
    with the exact excess ⟨E, G⁻¹EM⁻¹⟩ when G is positive definite. When G is singular
    and λ1 = 0 only the clipped point is available, with its null part paid for by κ
    (directions below the eigendecomposition's resolution are then taken as exactly
    null: G alone cannot tell them apart). ``Gam`` is an optional A-part of the dual
    from the solver (projected onto the balls); without it, :func:`zero_block_gammas`
    builds one.
    """
    GV = datafit.G @ V if GV is None else GV
    grad = datafit.gradient(V, GV)
    N = -grad
    use_a = U is not None and lam2 > 0
    pen = lam1 * RNorm(sizes).value(V) + (lam2 * ANorm(sizes).value(V, U) if use_a else 0.0)
    q = datafit.value(V, GV)
    F = q + pen
    if use_a:
        Gam = zero_block_gammas(N, V, U, sizes, lam2) if Gam is None else project_frobenius_balls(Gam, sizes, lam2)
        T = Gam @ U.T
    else:
        Gam, T = None, np.zeros_like(V)
    T_s = _minimax_zero_modalities(N, V, U, Gam, T, sizes, lam1, lam2) if use_a and lam1 > 0 else T
    best = scaled_dual_gap(q, grad, V, pen, T_s, sizes, lam1)
    if factor.singular and lam1 > 0:
        # The clipped dual point has a part off range(G) that does not vanish at the optimum
        # when G has weakly curved directions cut as null (its κ stayed at 0.6 on the
        # simulated data where the scaled point gives 1e-3): not used.
        return Gap(max(best, 0.0), F)
    candidates = [(Gam, T)]
    if lam1 == 0 and use_a:
        # The scaled gradient as the A-part: Γ = θ N (U⁺)ᵀ, so that ΓUᵀ = θ N P_U (P_U the projector
        # onto range(U)), θ = min(1, λ2 / max_j ‖(N (U⁺)ᵀ)_j‖_F). At the minimiser N = Γ*Uᵀ, so
        # N (U⁺)ᵀ = Γ* (U⁺U)ᵀ is in the balls and in range(G) (N is): θ → 1 and its part off range(G),
        # which κ pays for, is the rounding of N there. The solver's Γ (ADMM's scaled dual) reaches
        # range(G) only as ADMM converges: on histogram designs its κ kept 6 of 8 TRAL fits at λ1 = 0
        # from certifying (tests/solvers/test_fast_rank_deficient.py's loud instances, 4 draws × 2 λ2).
        G0 = N @ np.linalg.pinv(U).T
        top = float(np.sqrt(group_sq_norms(G0, sizes).sum(axis=1)).max(initial=0.0))
        theta = 1.0 if top <= lam2 else lam2 / top
        candidates.append((theta * G0, theta * (G0 @ U.T)))
    if not unresolved_gradient(datafit, factor, V, grad):
        for Gam_c, T_c in candidates:
            best = min(best, _clipped_gap(datafit, factor, grad, N, V, F, pen, Gam_c, T_c, sizes, lam1, lam2, use_a))
    return Gap(max(best, 0.0), F)


def unresolved_gradient(datafit: VStepDatafit, factor: GramFactor, V: np.ndarray, grad: np.ndarray) -> bool:
    """Whether ∇q(V) has more than the rounding of forming it along the directions cut from range(G).

    The clipped dual point's excess ⟨E, G⁺EM⁻¹⟩ omits E's part along those directions. That is right
    for exactly flat directions, where ∇q = 2(GVM − B) has no component but rounding. A direction of
    real but unresolved curvature g (below G's resolution, not below X's) has a component e that does
    not vanish at the V-step's minimiser (with λ1 = 0 the columns of V off range(U) are unpenalised
    least squares) and allows a decrease e²/g that G cannot bound. Along a cut direction GVM is
    rounding, so this is a property of B = XᵀZ: the data carry signal along directions G does not
    resolve. Measured on histogram designs whose bins sum to 1 + 1e-7·noise instead of 1
    (tests/solvers/test_fast_rank_deficient.py): without this test the gap claimed 1e-8 where
    Clarabel, on X, found F lower by 0.31 to 2.6; with exact histograms it certifies as before.
    """
    if not factor.singular:
        return False
    # Componentwise γ(|G||V||M| + |B|), γ = 16(d + c)u; the rounding of B itself (formed in one pass
    # over the samples) is taken to be within it.
    G, M, B = datafit.G, datafit.M, datafit.B
    scale = float(np.linalg.norm(np.abs(G) @ np.abs(V) @ np.abs(M)) + np.linalg.norm(B))
    return bool(np.linalg.norm(factor.null_part(grad)) > 16.0 * sum(V.shape) * np.finfo(float).eps * scale)


def _clipped_gap(datafit: VStepDatafit, factor: GramFactor, grad: np.ndarray, N: np.ndarray, V: np.ndarray,
                 F: float, pen: float, Gam: np.ndarray | None, T: np.ndarray, sizes: tuple[int, ...], lam1: float,
                 lam2: float, use_a: bool) -> float:
    """The gap at the clipped dual point S = A_S + T (T = ΓUᵀ), its part off range(G) paid for by κ
    (module docstring); sound only where :func:`unresolved_gradient` does not hold."""
    rem = N - T
    if lam1 > 0:
        bn = np.sqrt(group_sq_norms(rem, sizes))
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.where(bn > lam1, lam1 / bn, 1.0)
        A_s = rem * np.repeat(scale, sizes, axis=0)
    else:
        A_s = np.zeros_like(V)
    S = A_s + T
    S_r, S_n = factor.split(S)
    kappa = 0.0
    if np.any(S_n) and use_a:
        # λ1 = 0, S_n = (Π⊥Γ)Uᵀ: ⟨S_n, V*⟩ ≥ −max_j ‖(Π⊥Γ)_j‖ · A(V*), and λ2 A(V*) ≤ F(V).
        b = float(np.sqrt(group_sq_norms(factor.null_part(Gam), sizes).sum(axis=1)).max(initial=0.0))
        kappa = _kappa(F, 0.0, lam1, b, lam2)
    E = 0.5 * (grad + S_r)
    excess = float(np.sum(E * np.linalg.solve(datafit.M, factor.solve(E).T).T))
    return excess + pen - float(np.sum(S_r * V)) + kappa


def u_step_gap(datafit: UStepDatafit, V: np.ndarray, U: np.ndarray, sizes: tuple[int, ...], lam2: float,
               Gam: np.ndarray | None = None) -> Gap:
    """Duality gap of the U-step at U (module docstring), S = VᵀΓ.

    The part of S outside range(H) is rounding when null(XV) = null(V) (then range(Vᵀ) =
    range(H)); a larger one (d > n with XVu = 0 but Vu ≠ 0) has no bound here and the gap
    is reported as infinite rather than guessed.
    """
    grad = datafit.gradient(U)
    pen = lam2 * ANorm(sizes).value(V, U) if lam2 > 0 else 0.0
    F = datafit.value(U) + pen
    if lam2 > 0:
        if Gam is None:
            N = -grad
            Gam = ANorm(sizes).gammas(V, U) * lam2
            norms = ANorm(sizes).block_norms(V, U)
            zero = _rounding_zero(norms, V, U, sizes)
            if zero.any():
                slices = modality_slices(sizes)
                rows = np.concatenate([np.arange(g.start, g.stop) for j, g in enumerate(slices) if zero[j]])
                rem = N - V.T @ Gam
                Gam[rows] = np.linalg.lstsq(V[rows].T, rem, rcond=None)[0]
        Gam = project_frobenius_balls(Gam, sizes, lam2)
        S = V.T @ Gam
    else:
        S = np.zeros_like(U)
    w, Q = np.linalg.eigh(0.5 * (datafit.H + datafit.H.T))
    keep = w > max(float(w.max(initial=0.0)), 0.0) * _RANK_RTOL
    Qk, wk = Q[:, keep], w[keep]
    S_r = Qk @ (Qk.T @ S)
    if np.linalg.norm(S - S_r) > 1e-9 * max(np.linalg.norm(S), 1e-300):
        return Gap(float("inf"), F)
    E = 0.5 * (grad + S_r)
    C = Qk.T @ E
    excess = float(np.sum(C * C / wk[:, None]))
    gap = excess + pen - float(np.sum(S_r * U))
    return Gap(max(gap, 0.0), F)
