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
"""

from __future__ import annotations

import numpy as np

from ..tral.datafit import VStepDatafit
from .fast_gap import Gap, GramFactor, v_step_gap

CG_MAX_ITER = 50
NEWTON_MAX_ITER = 8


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

    def value(X: np.ndarray, GX: np.ndarray) -> float:
        XU = X @ U
        p = lam1 * float(np.sqrt(pat.block(X * X)).sum()) if lam1 > 0 else 0.0
        p += lam2 * float(np.sqrt(pat.block((XU * XU).sum(axis=1))).sum())
        return df.value(X, GX) + p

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
