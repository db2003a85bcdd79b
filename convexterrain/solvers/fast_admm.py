"""The V-step on a singular Gram matrix (U ≠ 0): ADMM in the eigenbasis of G (``fast``).

Why not FISTA there. The V-step min_V q(V) + λ1 R(V) + λ2 A(V, U) has the Hessian
2 M ⊗ G. On the simulated dataset (``default_dataset()`` with its bias column) G's
spectrum runs continuously from 1.3e6 down to rounding: 11 eigenvalues below 1e-16 λ_max,
284 below 1e-8 λ_max (colour and LBP histograms, whose bins sum to one, against the
bias). A proximal-gradient step of 1/L moves a near-flat direction by at most λ/L per
iteration, so FISTA ran its 10 000 iterations on the first V-step and stopped at a
relative gap of 0.22. The IRLS V-updates of ``mm`` solve each majoriser exactly whatever
the conditioning, but stall next to blocks that are, or should not be, zero: 200 updates
from the same start reached F = 108.53936 with the gap stuck at 1.5e-2, the bias block
held at 1e-9 while its gradient was 10 % outside the λ1-ball.

Method. Split both norms off the smooth part (Boyd et al. 2011, §6.4, with two
consensus constraints), with Û = U/‖U‖₂ so that both constraints have the scale of V:

    min q(V) + λ1 R(W1) + λ2 ‖U‖₂ Σ_j ‖W2^j‖_F   subject to  V = W1,  VÛ = W2

(the same problem: ‖V^jU‖_F = ‖U‖₂ ‖V^jÛ‖_F). With the scaled duals Λ1 (d × c), Λ2 (d × r)
and penalty ρ, one iteration is

* V-update: 2GVM + ρ1 V + ρ2 V ÛÛᵀ = 2B + ρ1 (W1 − Λ1) + ρ2 (W2 − Λ2) Ûᵀ, where M = I + UUᵀ
  (ρ1 = ρ when λ1 > 0, else 0; ρ2 likewise). In the eigenbases G = Q diag(w) Qᵀ and
  UUᵀ = P diag(s²) Pᵀ this is an elementwise division by 2w_k(1 + s_l²) + ρ1 + ρ2 s_l²/‖U‖₂²,
  exact for every G (a zero divisor only meets a zero right-hand side: B lies in
  range(G), and the ρ-terms vanish with their divisor; divisors at G's rounding level
  are cut as in G⁺);
* W1 = block soft-threshold of V + Λ1 at λ1/ρ ((modality, class) blocks, the prox of R);
* W2 = Frobenius soft-threshold of VÛ + Λ2 at λ2‖U‖₂/ρ (modality row blocks, the prox of A);
* Λ1 += V − W1, Λ2 += VÛ − W2.

Every piece is closed form and costs two d × d × c rotations, so an iteration is about
a millisecond at d = 562. ρ follows residual balancing (Boyd et al. §3.4.1: ×2 or ÷2
when one residual is 10× the other), which costs nothing here because no factorisation
depends on ρ. Measured on the simulated V-step above (from Algorithm 1's start): ρ = 0.3
reached a relative gap of 3.2e-6 in 2000 iterations (1.5 s) and 1.3e-8 in 2500, at
F = 108.5393491, below IRLS's 108.5393605.

With λ2 = 0 only the first split is used (column-wise BCD, the other λ2 = 0 method, did not
pass relative gap 0.95 in 120 s on that data: its blocks are coupled through M and through
G's flat directions across modalities; ADMM certified 1e-7 in 3.4 s). ``U=None`` (Eq. 3,
M = I) is supported, but BCD with its Newton polish is the faster there and is used.

Stopping and zeros. The point returned is W1 when λ1 > 0: its (modality, class) zero
blocks are exact, from the soft-threshold. With λ1 = 0 it is V with the rows of every
modality whose W2^j is zero projected onto the null space of Uᵀ, so that V^jU is zero to
rounding. The gap is :func:`~.fast_gap.v_step_gap` at that point with Γ = ρΛ2/‖U‖₂, the
A-part of the dual that ADMM converges to; it is sound whatever Γ is. Once the zero pattern
is the same at two gap checks, Newton's method on it (:mod:`.fast_newton`: CG, then the exact
Newton systems where CG falls short) is tried once and its point returned only when it certifies.
A warm start keeps the last V-step's duals unless V0's own dual point gives V0 a smaller gap
(:func:`_consistent_duals`).
"""

from __future__ import annotations

import time

import numpy as np

from ..tral.datafit import VStepDatafit
from ..tral.groups import group_sq_norms
from ..tral.prox import project_frobenius_balls
from .fast_gap import _RANK_RTOL, Gap, GramFactor, v_step_gap, zero_block_gammas
from .fast_newton import BlockSums, newton_and_dense_polish

GAP_EVERY = 25
# Residual balancing (Boyd et al. 2011, §3.4.1).
BALANCE_RATIO, BALANCE_FACTOR, BALANCE_EVERY = 10.0, 2.0, 10


class _Blocks(BlockSums):
    """Block soft-thresholds over (modality, class) blocks and modality row blocks."""

    def _shrink(self, Y: np.ndarray, norms: np.ndarray, a: float) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(norms > a, 1.0 - a / norms, 0.0) * Y

    def soft_r(self, Y: np.ndarray, a: float) -> np.ndarray:
        """prox of a R: each (modality, class) block shrunk by a."""
        return self._shrink(Y, np.sqrt(np.add.reduceat(Y * Y, self.starts, axis=0))[self.rows], a)

    def soft_a(self, Y: np.ndarray, a: float) -> np.ndarray:
        """prox of a Σ_j ‖Y^j‖_F: each modality's rows shrunk together by a."""
        norms = np.sqrt(np.add.reduceat((Y * Y).sum(axis=1), self.starts))[self.rows][:, None]
        return self._shrink(Y, norms, a)

    def zero_rows(self, Y: np.ndarray) -> np.ndarray:
        """Rows of the modalities whose block of Y is exactly zero."""
        return (np.add.reduceat(np.abs(Y).sum(axis=1), self.starts) == 0)[self.rows]


def initial_rho(V: np.ndarray, U: np.ndarray, blocks: _Blocks, lam1: float, lam2: float) -> float:
    """ρ from the norms' curvature at the start, λ/‖block‖ (median over non-zero blocks),
    the scale at which the penalty bends; residual balancing corrects it from there."""
    if lam1 > 0:
        norms, lam = np.sqrt(np.add.reduceat(V * V, blocks.starts, axis=0)).ravel(), lam1
    else:
        VU = V @ U
        norms, lam = np.sqrt(np.add.reduceat((VU * VU).sum(axis=1), blocks.starts)), lam2
    norms = norms[norms > 0]
    return lam / float(np.median(norms)) if norms.size else lam


def admm_v_step(
    df: VStepDatafit, factor: GramFactor, sizes: tuple[int, ...], lam1: float, lam2: float, U: np.ndarray | None,
    V0: np.ndarray, rtol: float, max_iter: int, time_limit: float | None, t0: float,
    warm: tuple[float, np.ndarray, np.ndarray] | None = None, polish: bool = True,
) -> tuple[np.ndarray, Gap, int, tuple[float, np.ndarray, np.ndarray], np.ndarray | None]:
    """ADMM on the V-step (module docstring) to a relative gap ≤ ``rtol``.

    ``warm`` is (ρ, Λ1, Λ2) from the previous V-step on the same data (U changes between
    outer iterations, the duals change little). Returns (V, gap, iterations, (ρ, Λ1, Λ2), Γ),
    Γ = ρΛ2/‖U‖₂ the A-part of the dual (None without the A-split); the gap may be above
    ``rtol`` when ``max_iter`` or ``time_limit`` ran out.
    """
    w, Q = factor.eig
    B, blocks = df.B, _Blocks(sizes)
    d, c = V0.shape
    U_gap = U  # what the gap is told (None: Eq. 3); the iteration works with U = 0 there (M = I)
    U = np.zeros((c, 1)) if U is None else U
    s2, P = np.linalg.eigh(U @ U.T)
    s2 = np.maximum(s2, 0.0)
    QtB2P = 2.0 * (Q.T @ B @ P)
    use1, use2 = lam1 > 0, lam2 > 0 and np.any(U)
    r = U.shape[1]
    # The second split is W2 = VÛ with Û = U/‖U‖₂ and threshold λ2‖U‖₂/ρ (the same problem):
    # with W2 = VU its residuals are ‖U‖₂ times those of V = W1, and one ρ cannot balance both.
    # On a draw with ‖U‖₂ = 80 the unscaled iteration ended 10 000 iterations at relative gap 0.86.
    sigma = float(np.sqrt(s2.max(initial=0.0)))
    Uh, s2h = (U / sigma, s2 / sigma**2) if use2 else (U, s2)
    lam2h = lam2 * sigma if use2 else lam2
    if warm is not None and warm[1].shape == (d, c) and warm[2].shape == (d, r):
        rho, L1, L2 = warm[0], warm[1].copy(), warm[2].copy()
        if use1 and use2:
            L1, L2 = _consistent_duals(df, factor, V0, U_gap, sizes, lam1, lam2, rho, sigma, L1, L2)
    else:
        rho, L1, L2 = initial_rho(V0, U, blocks, lam1, lam2), np.zeros((d, c)), np.zeros((d, r))

    # Divisors at G's rounding level are taken as zero, as GramFactor.solve cuts G⁺ (_RANK_RTOL).
    cut = 2.0 * _RANK_RTOL * float(w.max(initial=0.0))

    def divisor(rho: float) -> np.ndarray:
        den = 2.0 * np.outer(w, 1.0 + s2) + (rho if use1 else 0.0) + (rho * s2h[None, :] if use2 else 0.0)
        with np.errstate(divide="ignore"):
            # A zero divisor (a flat direction of G in a column that no penalty reaches: λ1 = 0 and
            # s = 0) meets a zero right-hand side, and the minimum-norm solution puts nothing there.
            # At rounding level it meets rounding: dividing by it gave F = 7e37 on the simulated data
            # at λ = (0, 0.1).
            return np.where(den > cut, 1.0 / den, 0.0)

    def gam() -> np.ndarray | None:
        return rho * L2 / sigma if use2 else None  # Γ = ρΛ2/‖U‖₂, in the λ2-balls at convergence

    inv = divisor(rho)
    V = V0.copy()
    W1 = V.copy() if use1 else None
    W2 = V @ Uh if use2 else None
    gap, it = Gap(float("inf"), float("nan")), 0
    last_pattern, tried = None, False
    for it in range(1, max_iter + 1):
        rhs = QtB2P.copy()
        if use1:
            rhs += rho * (Q.T @ (W1 - L1) @ P)
        if use2:
            rhs += rho * (Q.T @ ((W2 - L2) @ Uh.T) @ P)
        V = Q @ ((rhs * inv) @ P.T)
        W1_old, W2_old = W1, W2
        if use1:
            W1 = blocks.soft_r(V + L1, lam1 / rho)
            L1 += V - W1
        if use2:
            VU = V @ Uh
            W2 = blocks.soft_a(VU + L2, lam2h / rho)
            L2 += VU - W2
        if it % GAP_EVERY == 0 or it == max_iter:
            X = _point(V, W1, W2, U, blocks, use1, use2)
            gap = v_step_gap(df, factor, X, U_gap, sizes, lam1, lam2, Gam=gam())
            if gap.relative <= rtol:
                break
            # ADMM's tail is linear at best; once the zero pattern has settled, Newton on it
            # (:mod:`.fast_newton`) usually certifies in a few steps. Tried once per pattern and
            # returned only when it certifies: ADMM's own state goes on otherwise.
            pattern = X != 0
            if not np.array_equal(pattern, last_pattern):
                last_pattern, tried = pattern, False
            elif polish and not tried:
                tried = True
                polished = newton_and_dense_polish(df, factor, X, U, sizes, lam1, lam2 if use2 else 0.0, rtol)
                if polished is not None and polished[1].relative <= rtol:
                    return polished[0], polished[1], it, (rho, L1, L2), gam()
        if it % BALANCE_EVERY == 0:
            r_pri = (np.sum((V - W1) ** 2) if use1 else 0.0) + (np.sum((VU - W2) ** 2) if use2 else 0.0)
            dual = (W1 - W1_old if use1 else 0.0) + ((W2 - W2_old) @ Uh.T if use2 else 0.0)
            r_dual = rho * float(np.sqrt(np.sum(dual * dual)))
            r_pri = float(np.sqrt(r_pri))
            factor_ = BALANCE_FACTOR if r_pri > BALANCE_RATIO * r_dual else (
                1.0 / BALANCE_FACTOR if r_dual > BALANCE_RATIO * r_pri else 1.0)
            if factor_ != 1.0:
                rho *= factor_
                L1 /= factor_
                L2 /= factor_
                inv = divisor(rho)
        if time_limit is not None and time.perf_counter() - t0 >= time_limit:
            break
    X = _point(V, W1, W2, U, blocks, use1, use2)
    if not np.isfinite(gap.gap) or gap.relative > rtol:
        gap = v_step_gap(df, factor, X, U_gap, sizes, lam1, lam2, Gam=gam())
    return X, gap, it, (rho, L1, L2), gam()


def _consistent_duals(df: VStepDatafit, factor: GramFactor, V0: np.ndarray, U: np.ndarray, sizes: tuple[int, ...],
                      lam1: float, lam2: float, rho: float, sigma: float, L1: np.ndarray, L2: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """The warm duals (Λ1, Λ2), or the duals of V0's own dual point when V0 is nearer to that one.

    The warm duals are where the last V-step ended, at another U and, after a joint Newton step or an
    extrapolation, another V. ADMM started at V0 with duals that V0 does not satisfy first moves away
    from V0: on the simulated data at λ = (10, 10) each V-step rose in F by ~2e-4 from the joint step's
    point, more than the joint step then gained, and the fit crept upwards for 50 outer iterations.
    At a fixed point ρΛ1 = A_S and ρΛ2/‖U‖₂ = Γ (S = A_S + ΓUᵀ the dual point), so V0's dual point
    (Γ from the directions of V0^jU, A_S the block-clipped rest of −∇q) gives duals that V0 satisfies
    when it is optimal. Of the two, the one whose gap at V0 is smaller is kept.
    """
    N = -df.gradient(V0)
    Gam = zero_block_gammas(N, V0, U, sizes, lam2)
    gap_warm = v_step_gap(df, factor, V0, U, sizes, lam1, lam2, Gam=rho * L2 / sigma)
    gap_own = v_step_gap(df, factor, V0, U, sizes, lam1, lam2, Gam=Gam)
    if not gap_own.gap < gap_warm.gap:
        return L1, L2
    Gam = project_frobenius_balls(Gam, sizes, lam2)
    rem = N - Gam @ U.T
    bn = np.sqrt(group_sq_norms(rem, sizes))
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(bn > lam1, lam1 / bn, 1.0)
    return rem * np.repeat(scale, sizes, axis=0) / rho, sigma * Gam / rho


def _point(V: np.ndarray, W1: np.ndarray | None, W2: np.ndarray | None, U: np.ndarray, blocks: _Blocks,
           use1: bool, use2: bool) -> np.ndarray:
    """The iterate returned (module docstring): W1, or V with its A-zero modalities projected."""
    if use1:
        return W1.copy()
    X = V.copy()
    rows = blocks.zero_rows(W2)
    if rows.any():
        # V^j (I − UU⁺): V^jU = 0 to rounding, and the least change of V^j that achieves it.
        X[rows] -= (X[rows] @ U) @ np.linalg.pinv(U)
    return X
