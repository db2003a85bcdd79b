"""Newton polish of the V-step with λ2 > 0 on a fixed zero pattern (the ``fast`` solver).

Why. Profiling the full TRAL fit at n = 4000, d = 1000 (10 × 100, c = 5, r = 2, paper
λ) put nearly all the time in the FISTA V-steps: about 125 iterations per V-step,
because FISTA's rate is set by the condition number of G, and G of real (and of the
bench's) features is badly conditioned. Once FISTA has found which blocks are zero, the
V-step restricted to that pattern is smooth:

    f(V) = tr(VᵀGVM) − 2⟨B, V⟩ + λ1 Σ_(j,i) ‖V[g_j, i]‖ + λ2 Σ_j ‖V^jU‖_F,

with Hessian 2 M ⊗ G plus the curvature of the norms, which is positive semi-definite.
Newton's method then converges quadratically. Each Newton system is solved by conjugate
gradients preconditioned by (2 M ⊗ G)⁻¹, which costs one Cholesky solve with the
factor of G the fit already holds and a c × c solve: the preconditioned operator is
I plus the norms' curvature relative to G, so at small λ (the paper's) a few CG
iterations suffice, and at larger λ the CG iterations are capped (an inexact Newton
step is still a descent direction). A backtracking line search on f keeps every step a
decrease of F.

What is not assumed: the zero pattern. Blocks that are zero stay zero; whether that
was the right pattern is decided by the duality gap computed afterwards
(:func:`~convexterrain.solvers.fast_gap.v_step_gap`), and the caller keeps the
polished point only when its gap is smaller. A modality with V^jU = 0 but V^j ≠ 0 is a
non-smooth point of the A-norm that this method cannot handle: it returns ``None``.

Where CG falls short (a small but non-zero V^jU puts curvature λ2/‖V^jU‖ on directions that the
preconditioner does not see), :func:`dense_newton_polish` forms and factorises the Newton system
on the free entries, after :func:`prune` has zeroed blocks at rounding level; :func:`newton_and_dense_polish`
is the two in turn, as the ADMM V-step uses them.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..tral.datafit import VStepDatafit
from .fast_gap import Gap, GramFactor, v_step_gap

CG_MAX_ITER = 50
NEWTON_MAX_ITER = 8
# Free unknowns up to which the Newton system is formed and factorised (:func:`dense_newton_polish`).
DENSE_MAX_UNKNOWNS = 2000
# Relative gap of the CG polish up to which the dense one is tried after it (:func:`newton_and_dense_polish`).
DENSE_TRIGGER = 1e-3
# R-blocks at or below this fraction of the largest are set to zero before Newton when F does not rise (:func:`prune`).
PRUNE_RTOL = 1e-6


class BlockSums:
    """Block sums over (modality, class) blocks and modality row blocks, vectorised."""

    def __init__(self, sizes: tuple[int, ...]) -> None:
        self.starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        self.rows = np.repeat(np.arange(len(sizes)), sizes)

    def block(self, A: np.ndarray) -> np.ndarray:
        """Σ over the rows of each (modality, column) block → (m, k)."""
        return np.add.reduceat(A, self.starts, axis=0)

    def expand(self, b: np.ndarray) -> np.ndarray:
        return b[self.rows]


def norm_curvature(rn: np.ndarray, an: np.ndarray, free: np.ndarray, lam1: float, lam2: float) -> float:
    """Median of λ1/‖V_b‖ over the non-zero R-blocks (λ2/‖V^jU‖ when λ1 = 0), per entry of V."""
    with np.errstate(divide="ignore"):
        c = lam1 / rn[free] if lam1 > 0 else lam2 / np.broadcast_to(an, free.shape)[free]
    c = c[np.isfinite(c) & (c > 0)]
    return float(np.median(c)) if c.size else 1.0


def armijo(base: tuple[np.ndarray, ...], direction: tuple[np.ndarray, ...], value, fx: float,
           slope: float, halvings: int = 30) -> tuple[float, tuple[np.ndarray, ...], float] | None:
    """Backtracking (Armijo) line search along ``direction`` from ``base`` (tuples of arrays
    moved together): the first t = 1, 1/2, 1/4, ... with value(*point) ≤ fx + 1e-4·t·slope,
    as (t, point, its value), or None.

    ``slope`` is the directional derivative at t = 0 (negative for a descent direction).
    Shared by the V-step polish here and the joint Newton step (:mod:`.fast_joint`).
    """
    t = 1.0
    for _ in range(halvings):
        point = tuple(b + t * d for b, d in zip(base, direction))
        fn = value(*point)
        if fn <= fx + 1e-4 * t * slope:
            return t, point, fn
        t *= 0.5
    return None


def newton_polish(df: VStepDatafit, factor: GramFactor, V: np.ndarray, U: np.ndarray, sizes: tuple[int, ...],
                  lam1: float, lam2: float, rtol: float) -> tuple[np.ndarray, Gap] | None:
    """Newton's method on the zero pattern of V (module docstring); (V, gap) or None."""
    pat = BlockSums(sizes)
    G, M, B = df.G, df.M, df.B
    Minv = np.linalg.inv(M)
    rnorm = np.sqrt(pat.block(V * V))  # (m, c)
    free = pat.expand(rnorm > 0)  # d × c mask: rows of non-zero R-blocks
    Vu = V @ U
    anorm = np.sqrt(pat.block((Vu * Vu).sum(axis=1)))  # (m,)
    vj = np.sqrt(rnorm**2).sum(axis=1)
    if lam2 > 0 and np.any((anorm <= 1e-12 * max(float(anorm.max(initial=0.0)), 1e-300)) & (vj > 0)):
        return None  # V^jU = 0 with V^j ≠ 0: A is not smooth there
    if not free.any():
        return None

    value = penalised(df, pat, U, lam1, lam2)
    X, GX = V.copy(), G @ V
    fx = value(X, GX)
    gap = None
    for _ in range(NEWTON_MAX_ITER):
        rn = pat.expand(np.sqrt(pat.block(X * X)))
        with np.errstate(divide="ignore", invalid="ignore"):
            Sdir = np.where(free, X / rn, 0.0)  # R-directions
        XU = X @ U
        an = pat.expand(np.sqrt(pat.block((XU * XU).sum(axis=1))))[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            Gam = np.where(an > 0, XU / an, 0.0)  # A-directions Γ_j
        grad = (2.0 * (GX @ M - B) + lam1 * Sdir + lam2 * (Gam @ U.T)) * free

        def hess(D: np.ndarray, rn=rn, Sdir=Sdir, Gam=Gam, an=an) -> np.ndarray:
            out = 2.0 * (G @ D) @ M
            if lam1 > 0:
                dots = pat.expand(pat.block(Sdir * D))
                with np.errstate(divide="ignore", invalid="ignore"):
                    out += lam1 * np.where(free, (D - Sdir * dots) / rn, 0.0)
            E = D @ U
            dotsA = pat.expand(pat.block((Gam * E).sum(axis=1)))[:, None]
            with np.errstate(divide="ignore", invalid="ignore"):
                out += lam2 * (np.where(an > 0, (E - Gam * dotsA) / an, 0.0) @ U.T)
            return out * free

        # G singular: (G + τI)⁻¹, τ the typical curvature of the norms, which is all the
        # curvature a flat direction has (G⁺ would keep CG out of those directions).
        tau = norm_curvature(rn, an, free, lam1, lam2) / (2.0 * float(np.linalg.eigvalsh(M)[0]))

        def precond(R: np.ndarray, tau=tau) -> np.ndarray:
            return 0.5 * (factor.solve_shifted(R * free, tau) @ Minv) * free

        # Preconditioned CG on hess(δ) = −grad, from δ = 0 (every iterate a descent direction).
        delta = np.zeros_like(X)
        r = -grad
        z = precond(r)
        p = z.copy()
        rz = float(np.vdot(r, z))
        r0 = np.sqrt(float(np.vdot(r, r)))
        for _ in range(CG_MAX_ITER if rz > 0 else 0):
            Hp = hess(p)
            pHp = float(np.vdot(p, Hp))
            if pHp <= 0:
                break
            a = rz / pHp
            delta += a * p
            r -= a * Hp
            if np.sqrt(float(np.vdot(r, r))) <= 1e-3 * r0:
                break
            z = precond(r)
            rz_new = float(np.vdot(r, z))
            if rz_new <= 0:
                break
            p = z + (rz_new / rz) * p
            rz = rz_new
        slope = float(np.vdot(grad, delta))
        if not slope < 0:
            break
        step = armijo((X, GX), (delta, G @ delta), value, fx, slope)
        if step is None:
            break
        _, (X, GX), fx = step
        gap = v_step_gap(df, factor, X, U, sizes, lam1, lam2, GV=GX)
        if gap.relative <= rtol:
            break
    if gap is None or not np.all(np.isfinite(X)):
        return None
    return X, gap


def penalised(df: VStepDatafit, pat: BlockSums, U: np.ndarray, lam1: float, lam2: float):
    """X ↦ the V-step objective q(X) + λ1 R(X) + λ2 A(X, U) (the value the line searches test)."""
    def value(X: np.ndarray, GX: np.ndarray | None = None) -> float:
        XU = X @ U
        p = lam1 * float(np.sqrt(pat.block(X * X)).sum()) if lam1 > 0 else 0.0
        if lam2 > 0:
            p += lam2 * float(np.sqrt(pat.block((XU * XU).sum(axis=1))).sum())
        return df.value(X, GX) + p
    return value


def prune(V: np.ndarray, pat: BlockSums, value) -> np.ndarray:
    """V with its R-blocks of norm ≤ ``PRUNE_RTOL`` × the largest set to zero, if that does not raise the
    objective ``value``; else V.

    Why: Newton keeps zero blocks zero and non-zero blocks non-zero, so a block that ADMM's or the alternation's
    iterate leaves at 1e-8 while it is zero at the optimum keeps Newton on the wrong pattern: on the simulated
    data at λ = (10, 10) a 23-bin modality at 4.8e-8 of the largest block held the joint step at a V-step gap
    of 2.8e-3 relative, 1.6e-7 once it was zeroed. Whether zero is right there is decided by the gap afterwards.
    """
    rn = np.sqrt(pat.block(V * V))
    tiny = (rn > 0) & (rn <= PRUNE_RTOL * float(rn.max(initial=0.0)))
    if not tiny.any():
        return V
    X = np.where(pat.expand(tiny), 0.0, V)
    return X if value(X) <= value(V) else V


def dense_newton_polish(df: VStepDatafit, factor: GramFactor, V: np.ndarray, U: np.ndarray, sizes: tuple[int, ...],
                        lam1: float, lam2: float, rtol: float, max_iter: int = NEWTON_MAX_ITER
                        ) -> tuple[np.ndarray, Gap] | None:
    """Newton's method on the zero pattern of V with the Hessian formed and factorised: (V, gap) or None.

    The same restricted problem as :func:`newton_polish` (λ1 > 0: the unknowns are the entries of the
    non-zero R-blocks), but each system H δ = −g is solved exactly. Why: the conjugate gradients of
    :func:`newton_polish`, preconditioned by (2M ⊗ (G + τI))⁻¹, do not see the curvature λ2/‖V^jU‖ of a
    modality whose V^jU is small but not zero. On the simulated data at λ = (10, 10) one such block
    (‖V^jU‖ = 6.8e-5 against ‖V^j‖ = 1.87) put 1.5e5 of curvature on about 290 directions; 8 CG-Newton steps
    ended at a gap of 3.8e-8 relative, one exact step at 2.7e-13. With k free unknowns the system costs
    k³/3 flops, a few CG-Newton steps' worth at k ≤ ``DENSE_MAX_UNKNOWNS``.

    H on the free entries (k, i), (l, i') (rows k, l; classes i, i'):
    2 G_kl M_ii' + [same R-block b] λ1 (I − u_b u_bᵀ)/‖V_b‖ + [same modality j] λ2 (δ_kl (UUᵀ)_ii' − w_ki w_li')/a_j,
    a_j = ‖V^jU‖_F, w = Γ̂_j Uᵀ with Γ̂_j = V^jU/a_j, the second derivatives of the two norms.
    """
    if lam1 <= 0:
        return None
    pat = BlockSums(sizes)
    G, M, B = df.G, df.M, df.B
    value = penalised(df, pat, U, lam1, lam2)
    X = prune(V, pat, value)
    rn = np.sqrt(pat.block(X * X))  # (m, c)
    free_blocks = np.argwhere(rn > 0)  # (j, i), ordered by modality then class
    if free_blocks.size == 0:
        return None
    starts = np.concatenate([pat.starts, [X.shape[0]]])
    rows = np.concatenate([np.arange(starts[j], starts[j + 1]) for j, _ in free_blocks])
    cls = np.concatenate([np.full(starts[j + 1] - starts[j], i) for j, i in free_blocks])
    if rows.size > DENSE_MAX_UNKNOWNS:
        return None
    mod = pat.rows[rows]
    blk = np.repeat(np.arange(len(free_blocks)), [starts[j + 1] - starts[j] for j, _ in free_blocks])
    H0 = 2.0 * G[np.ix_(rows, rows)] * M[np.ix_(cls, cls)]
    UUt = U @ U.T
    XU = X @ U
    an = np.sqrt(pat.block((XU * XU).sum(axis=1)))
    if lam2 > 0 and np.any((an <= 1e-12 * max(float(an.max(initial=0.0)), 1e-300)) & (rn.sum(axis=1) > 0)):
        return None  # V^jU = 0 with V^j ≠ 0: A is not smooth there
    fx, GX, gap, chol = value(X), G @ X, None, None
    for _ in range(max_iter):
        XU = X @ U
        an = np.sqrt(pat.block((XU * XU).sum(axis=1)))
        rn = np.sqrt(pat.block(X * X))
        if np.any(rn[free_blocks[:, 0], free_blocks[:, 1]] == 0):
            return None
        grad = 2.0 * (GX @ M - B)
        H = H0.copy()
        x = X[rows, cls]
        for b, (j, i) in enumerate(free_blocks):
            idx = np.flatnonzero(blk == b)
            u = x[idx] / rn[j, i]
            grad[rows[idx], i] += lam1 * u
            H[np.ix_(idx, idx)] += (lam1 / rn[j, i]) * (np.eye(idx.size) - np.outer(u, u))
        if lam2 > 0:
            for j in np.unique(mod):
                idx = np.flatnonzero(mod == j)
                g = slice(starts[j], starts[j + 1])
                Gh = XU[g] / an[j]
                grad[g] += lam2 * (Gh @ U.T)
                w = (Gh @ U.T)[rows[idx] - starts[j], cls[idx]]
                same_row = rows[idx][:, None] == rows[idx][None, :]
                H[np.ix_(idx, idx)] += (lam2 / an[j]) * (same_row * UUt[np.ix_(cls[idx], cls[idx])] - np.outer(w, w))
        g_free = grad[rows, cls]
        step = None if chol is None else _pcg(H, -g_free, chol)
        if step is None:
            try:
                chol = scipy.linalg.cho_factor(H, check_finite=False)
                step = -scipy.linalg.cho_solve(chol, g_free, check_finite=False)
            except np.linalg.LinAlgError:
                # Positive semi-definite only (a flat direction of G that no norm bends): the minimum-norm step.
                chol, step = None, -np.linalg.lstsq(H, g_free, rcond=1e-13)[0]
        slope = float(g_free @ step)
        if not slope < 0:
            break
        D = np.zeros_like(X)
        D[rows, cls] = step
        found = armijo((X, GX), (D, G @ D), value, fx, slope)
        if found is None:
            break
        _, (X, GX), fx = found
        gap = v_step_gap(df, factor, X, U, sizes, lam1, lam2, GV=GX)
        if gap.relative <= rtol or -slope <= 1e-15 * max(1.0, abs(fx)):
            break
    if gap is None or not np.all(np.isfinite(X)):
        return None
    return X, gap


def _pcg(H: np.ndarray, rhs: np.ndarray, chol, max_iter: int = 20, rtol: float = 1e-12) -> np.ndarray | None:
    """H⁻¹ rhs by conjugate gradients preconditioned with the Cholesky factor of an earlier Newton
    system on the same pattern (the norms' curvature changes little between Newton steps, so a
    few products with H replace a new k³/3 factorisation); None when it has not converged."""
    x = np.zeros_like(rhs)
    r = rhs.copy()
    z = scipy.linalg.cho_solve(chol, r, check_finite=False)
    p, rz, r0 = z.copy(), float(r @ z), float(np.linalg.norm(rhs))
    for _ in range(max_iter):
        Hp = H @ p
        pHp = float(p @ Hp)
        if not pHp > 0:
            return None
        a = rz / pHp
        x += a * p
        r -= a * Hp
        if np.linalg.norm(r) <= rtol * r0:
            return x
        z = scipy.linalg.cho_solve(chol, r, check_finite=False)
        rz_new = float(r @ z)
        p = z + (rz_new / rz) * p
        rz = rz_new
    return None


def newton_and_dense_polish(df: VStepDatafit, factor: GramFactor, V: np.ndarray, U: np.ndarray, sizes: tuple[int, ...],
                            lam1: float, lam2: float, rtol: float) -> tuple[np.ndarray, Gap] | None:
    """Newton on the zero pattern of V after :func:`prune`: :func:`newton_polish` (CG), then, where that
    ends short of ``rtol`` but within ``DENSE_TRIGGER`` (the pattern looks right: a wrong one leaves a
    first-order violation, 0.16 to 0.96 relative at the wrong patterns of the fit at λ = (10, 10)),
    :func:`dense_newton_polish`, the exact Newton systems. The point of smaller gap, (V, gap), or None."""
    pat = BlockSums(sizes)
    V = prune(V, pat, penalised(df, pat, U, lam1, lam2))
    out = newton_polish(df, factor, V, U, sizes, lam1, lam2, rtol)
    if out is not None and rtol < out[1].relative <= DENSE_TRIGGER:
        dense = dense_newton_polish(df, factor, V, U, sizes, lam1, lam2, rtol)
        if dense is not None and dense[1].gap < out[1].gap:
            out = dense
    return out
