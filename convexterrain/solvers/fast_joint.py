"""Newton's method on the joint smooth problem in (V, U) once the zero pattern is known.

Why. The alternation of the ``fast`` solver moves V with U fixed and U with V fixed. At
the bench's λ that zeros half the modalities (n = 4000, d = 1000) it drifted along a
nearly flat valley of Eq. (4) for 136 alternations (‖U‖ from 7 to 19, F falling by a
few units per step while each block step was already near its own optimum): the
valley's direction changes V and U together, which no block step can follow quickly
(the "swamp" of alternating least squares). Block-wise curvature cannot see it; the
joint Hessian can.

Once the alternation has settled which blocks are zero (the same pattern at two outer
iterations), Eq. (4) restricted to that pattern — zero R-blocks of V held at zero,
every other R-block and every V^jU non-zero — is smooth in (V, U):

    F(V, U) = f(V, U) + λ1 Σ_(j,i) ‖V[g_j, i]‖ + λ2 Σ_j ‖V^jU‖_F,
    f(V, U) = tr(VᵀGV) − 2⟨XᵀZ, V⟩ + tr(UᵀVᵀGVU) − 2⟨XᵀY, VU⟩ + ‖Z‖² + ‖Y‖².

It is not convex (biconvex only), so each Newton system is solved by preconditioned
conjugate gradients truncated at the first direction of non-positive curvature (Steihaug
1983; every CG iterate is then a descent direction), with the block-diagonal
preconditioner ((2M ⊗ G)⁻¹ on V, M = I + UUᵀ, from the Cholesky factor of G the fit
holds, or (2M ⊗ (G + τI))⁻¹ when G is singular, τ the median curvature of the norms, as in
the V-step polish of :mod:`.fast_newton`; (2VᵀGV)⁺ on U), and a backtracking (Armijo) line search on the exact F keeps
every step a decrease. Near a non-degenerate minimiser on the pattern the steps are
Newton steps and converge quadratically.

What is not assumed. A stationary point of the restricted problem has both partial
gradients zero, so each block step is at its optimum there *if the pattern is right*;
that is decided by the caller, which measures both block duality gaps afterwards (the
certificate the solver stops on is unchanged). A modality with V^jU = 0 but V^j ≠ 0 is
a kink of the A-norm: this method then declines (returns ``None``).
"""

from __future__ import annotations

import numpy as np

from ..tral.datafit import VStepDatafit
from ..tral.stats import LeastSquaresData
from .fast_gap import GramFactor
from .fast_newton import BlockSums, armijo, norm_curvature, penalised, prune

CG_MAX_ITER = 40
NEWTON_MAX_ITER = 10


def joint_newton(data: LeastSquaresData, factor: GramFactor, V: np.ndarray, U: np.ndarray, sizes: tuple[int, ...],
                 lam1: float, lam2: float, ftol: float) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Newton on (V, U) with V's zero blocks fixed (module docstring): (V, U, F) or None.

    Stops when the predicted decrease of a Newton step is below ``ftol`` (absolute), after
    ``NEWTON_MAX_ITER`` steps, or when no step decreases F. ``None`` when it cannot start
    (an A-norm kink, V = 0) or made no progress.
    """
    # Blocks left at 1e-8 of the rest by ADMM hold Newton on the wrong pattern (fast_newton.prune).
    V = prune(V, BlockSums(sizes), penalised(VStepDatafit.from_data(data, U), BlockSums(sizes), U, lam1, lam2))
    mod_on = np.sqrt(BlockSums(sizes).block(V * V).sum(axis=1)) > 0  # modalities with V^j ≠ 0
    if not mod_on.any():
        return None
    G, Cz, Cy = data.gram, data.xtz, data.xty
    c0 = data.zz + data.yy
    rows = None
    if not mod_on.all():
        # Zero modalities stay zero and do not enter f: Newton runs on the rows of the others,
        # with G restricted to them and factorised here (a d_S × d_S Cholesky, d_S the rows
        # kept: at the bench's half-zero λ, 400 of 1000, and each product 6× cheaper).
        starts = np.concatenate([[0], np.cumsum(sizes)])
        rows = np.concatenate([np.arange(starts[j], starts[j + 1]) for j in np.flatnonzero(mod_on)])
        G, Cz, Cy, V = G[np.ix_(rows, rows)], Cz[rows], Cy[rows], V[rows]
        sizes = tuple(sizes[j] for j in np.flatnonzero(mod_on))
        factor = GramFactor(G)
        mod_on = np.ones(len(sizes), dtype=bool)
    bl = BlockSums(sizes)
    free = bl.expand(np.sqrt(bl.block(V * V)) > 0)  # d × c: rows of the non-zero R-blocks

    def parts(X: np.ndarray, W: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        XW = X @ W
        rn = np.sqrt(bl.block(X * X))  # (m, c)
        an = np.sqrt(bl.block((XW * XW).sum(axis=1)))  # (m,)
        return XW, rn, an

    def value(X: np.ndarray, W: np.ndarray, GX: np.ndarray) -> float:
        XW, rn, an = parts(X, W)
        GXW = GX @ W
        f = (float(np.sum(X * GX)) - 2.0 * float(np.sum(Cz * X)) + float(np.sum(XW * GXW))
             - 2.0 * float(np.sum(Cy * XW)) + c0)
        return f + lam1 * float(rn.sum()) + lam2 * float(an.sum())

    X, W, GX = V.copy(), U.copy(), G @ V
    XW, rn, an = parts(X, W)
    if lam2 > 0 and np.any((an <= 1e-12 * max(float(an.max(initial=0.0)), 1e-300)) & mod_on):
        return None
    fx = value(X, W, GX)
    f_start, moved = fx, False
    for _ in range(NEWTON_MAX_ITER):
        XW, rn, an = parts(X, W)
        if lam2 > 0 and np.any((an <= 0) & mod_on):
            break
        rn_e = bl.expand(rn)
        with np.errstate(divide="ignore", invalid="ignore"):
            Sdir = np.where(free, X / rn_e, 0.0)  # R-directions of the free blocks
            an_e = bl.expand(np.where(an > 0, an, np.inf))[:, None]
        Gam = XW / an_e  # Ŵ_j = V^jU / ‖V^jU‖ (zero on the zero modalities)
        M = np.eye(W.shape[0]) + W @ W.T
        H = X.T @ GX  # VᵀGV
        gV = (2.0 * (GX @ M - Cz - Cy @ W.T) + lam1 * Sdir + lam2 * (Gam @ W.T)) * free
        gU = 2.0 * (H @ W - X.T @ Cy) + lam2 * (X.T @ Gam)

        def hess(D: np.ndarray, E: np.ndarray, X=X, W=W, GX=GX, M=M, H=H, rn_e=rn_e, Sdir=Sdir, Gam=Gam,
                 an_e=an_e) -> tuple[np.ndarray, np.ndarray]:
            GD = G @ D
            # Smooth part: ∂²f applied to (D, E) (docs in the module docstring).
            hV = 2.0 * (GD @ M + GX @ (E @ W.T + W @ E.T) - Cy @ E.T)
            hU = 2.0 * (D.T @ GX @ W + X.T @ GD @ W + H @ E - D.T @ Cy)
            if lam1 > 0:
                dots = bl.expand(bl.block(Sdir * D))
                with np.errstate(divide="ignore", invalid="ignore"):
                    hV += lam1 * np.where(free, (D - Sdir * dots) / rn_e, 0.0)
            dW = D @ W + X @ E
            dotsA = bl.expand(bl.block((Gam * dW).sum(axis=1)))[:, None]
            dGam = (dW - Gam * dotsA) / an_e  # derivative of Ŵ_j
            hV += lam2 * (dGam @ W.T + Gam @ E.T)
            hU += lam2 * (D.T @ Gam + X.T @ dGam)
            return hV * free, hU

        Minv = np.linalg.inv(M)
        try:
            Hinv = np.linalg.pinv(2.0 * H, rcond=1e-12, hermitian=True)
        except np.linalg.LinAlgError:
            return None

        # Singular G: (G + τI)⁻¹ with τ the typical curvature of the norms, as the V-step polish
        # does (fast_newton); G⁺ would keep CG out of the flat directions.
        tau = (norm_curvature(rn_e, an_e, free, lam1, lam2) / (2.0 * float(np.linalg.eigvalsh(M)[0]))
               if factor.singular else 0.0)

        def precond(rV: np.ndarray, rU: np.ndarray, Minv=Minv, Hinv=Hinv, tau=tau) -> tuple[np.ndarray, np.ndarray]:
            return 0.5 * (factor.solve_shifted(rV * free, tau) @ Minv) * free, Hinv @ rU

        # Truncated preconditioned CG on hess(δ) = −g from δ = 0 (Steihaug).
        dV, dU = np.zeros_like(X), np.zeros_like(W)
        rV, rU = -gV, -gU
        zV, zU = precond(rV, rU)
        pV, pU = zV.copy(), zU.copy()
        rz = float(np.vdot(rV, zV) + np.vdot(rU, zU))
        rz0 = rz
        for k in range(CG_MAX_ITER if rz > 0 else 0):
            hV, hU = hess(pV, pU)
            pHp = float(np.vdot(pV, hV) + np.vdot(pU, hU))
            if pHp <= 0:
                if k == 0:  # no curvature at all along the first direction: a preconditioned gradient step
                    dV, dU = pV, pU
                break
            a = rz / pHp
            dV += a * pV
            dU += a * pU
            rV -= a * hV
            rU -= a * hU
            zV, zU = precond(rV, rU)
            rz_new = float(np.vdot(rV, zV) + np.vdot(rU, zU))
            # Forcing term (Eisenstat–Walker style): relative residual min(0.1, √(gᵀPg/|F|)), loose
            # far from the solution and tighter as the predicted decrease gᵀPg/2 shrinks.
            if rz_new <= min(1e-2, rz0 / max(abs(fx), 1.0)) * rz0 or rz_new <= 0:
                break
            pV, pU = zV + (rz_new / rz) * pV, zU + (rz_new / rz) * pU
            rz = rz_new
        slope = float(np.vdot(gV, dV) + np.vdot(gU, dU))
        if not slope < 0:
            break
        # On the exact F: every accepted step is a decrease.
        step = armijo((X, W, GX), (dV, dU, G @ dV), value, fx, slope)
        if step is None:
            break
        t, (X, W, GX), fx = step
        moved = True
        # −slope/2 is the decrease the quadratic model predicts for the full step.
        if t == 1.0 and -0.5 * slope <= ftol:
            break
    if not moved or not fx < f_start or not (np.all(np.isfinite(X)) and np.all(np.isfinite(W))):
        return None
    if rows is not None:
        X_full = np.zeros((data.d, X.shape[1]))
        X_full[rows] = X
        X = X_full
    return X, W, fx
