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
the V-step polish of :mod:`.fast_newton`; (2VᵀGV)⁺ on U; an R-block stiff with its norm's curvature,
one that has just entered, by its own Hessian block instead: :func:`_stiff_blocks`), and a backtracking
(Armijo) line search on the exact F keeps every step a decrease. Near a non-degenerate minimiser on the
pattern the steps are Newton steps and converge quadratically.

What is not assumed. A stationary point of the restricted problem has both partial
gradients zero, so each block step is at its optimum there *if the pattern is right*;
that is decided by the caller, which measures both block duality gaps afterwards (the
certificate the solver stops on is unchanged). A modality with V^jU = 0 but V^j ≠ 0 is
a kink of the A-norm: this method then declines (returns ``None``).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..tral.datafit import VStepDatafit
from ..tral.norms import ANorm
from ..tral.stats import LeastSquaresData
from .fast_gap import GramFactor
from .fast_newton import BlockSums, armijo, norm_curvature, penalised, prune
from .fast_prox import RPlusAProx

CG_MAX_ITER = 40
NEWTON_MAX_ITER = 10
# On a predicted support (``damped=True``), a Newton step the line search cuts to this fraction or
# less ends the method (see the loop).
DAMPED = 1 / 16
# The preconditioner uses an explicit G⁻¹ up to this many rows (_explicit_inverse).
EXPLICIT_INVERSE_MAX_D = 400


def joint_newton(data: LeastSquaresData, factor: GramFactor, V: np.ndarray, U: np.ndarray, sizes: tuple[int, ...],
                 lam1: float, lam2: float, ftol: float, damped: bool = False,
                 rate_stop: bool = False) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Newton on (V, U) with V's zero blocks fixed (module docstring): (V, U, F) or None.

    Stops when the predicted decrease of a Newton step (from the quadratic model, or with
    ``rate_stop`` from the quadratic rate of the last two full steps) is below ``ftol`` (absolute), after
    ``NEWTON_MAX_ITER`` steps, when no step decreases F, or, with ``damped``, when the line search
    cuts a step to ``DAMPED`` or less. ``None`` when it cannot start (an A-norm kink, V = 0) or made
    no progress.
    """
    # Blocks left at 1e-8 of the rest by ADMM hold Newton on the wrong pattern (fast_newton.prune).
    pat = BlockSums(sizes)
    V = prune(V, pat, penalised(VStepDatafit.from_data(data, U), pat, U, lam1, lam2))
    mod_on = np.sqrt(pat.block(V * V).sum(axis=1)) > 0  # modalities with V^j ≠ 0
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
    # For _stiff_blocks: the largest diagonal entry of each G_jj, and λ_max(G_jj) once per call where needed.
    diag_max = np.maximum.reduceat(np.diag(G), bl.starts) if lam1 > 0 else None
    block_lmax: dict[int, float] = {}
    G_inv = _explicit_inverse(factor) if G.shape[0] <= EXPLICIT_INVERSE_MAX_D else None
    delta_prev = None  # the predicted decrease of the last full step
    for _ in range(NEWTON_MAX_ITER):
        XW, rn, an = parts(X, W)
        if lam2 > 0 and np.any((an <= 0) & mod_on):
            break
        rn_e = bl.expand(rn)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_rn = np.where(free, 1.0 / rn_e, 0.0)
            an_e = bl.expand(np.where(an > 0, an, np.inf))[:, None]
        Sdir = X * inv_rn  # R-directions of the free blocks
        Gam = XW / an_e  # Ŵ_j = V^jU / ‖V^jU‖ (zero on the zero modalities)
        M = np.eye(W.shape[0]) + W @ W.T
        H = X.T @ GX  # VᵀGV
        gV = (2.0 * (GX @ M - Cz - Cy @ W.T) + lam1 * Sdir + lam2 * (Gam @ W.T)) * free
        gU = 2.0 * (H @ W - X.T @ Cy) + lam2 * (X.T @ Gam)

        inv_an = 1.0 / an_e

        def hess(D: np.ndarray, E: np.ndarray, X=X, W=W, GX=GX, M=M, H=H, inv_rn=inv_rn, Sdir=Sdir, Gam=Gam,
                 inv_an=inv_an) -> tuple[np.ndarray, np.ndarray]:
            GD = G @ D
            # Smooth part: ∂²f applied to (D, E) (docs in the module docstring).
            hV = 2.0 * (GD @ M + GX @ (E @ W.T + W @ E.T) - Cy @ E.T)
            hU = 2.0 * (D.T @ GX @ W + X.T @ GD @ W + H @ E - D.T @ Cy)
            if lam1 > 0:
                dots = bl.expand(bl.block(Sdir * D))
                hV += lam1 * ((D - Sdir * dots) * inv_rn)
            dW = D @ W + X @ E
            dotsA = bl.expand(bl.block((Gam * dW).sum(axis=1)))[:, None]
            dGam = (dW - Gam * dotsA) * inv_an  # derivative of Ŵ_j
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

        # Blocks stiff with their norm's curvature get their own Hessian block (_stiff_blocks), the others (2M ⊗ G)⁻¹.
        stiff = _stiff_blocks(G, M, Sdir, rn, bl, sizes, lam1, tau, diag_max, block_lmax)
        soft = free.copy()
        for g, i, _ in stiff:
            soft[g, i] = False

        def precond(rV: np.ndarray, rU: np.ndarray, Minv=Minv, Hinv=Hinv, tau=tau, soft=soft,
                    stiff=stiff) -> tuple[np.ndarray, np.ndarray]:
            Rs = rV * soft
            zV = 0.5 * ((G_inv @ Rs if G_inv is not None else factor.solve_shifted(Rs, tau)) @ Minv) * soft
            for g, i, Hb_inv in stiff:
                zV[g, i] = Hb_inv @ rV[g, i]
            return zV, Hinv @ rU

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
        # −slope/2 is the decrease the quadratic model predicts for the full step. On a predicted support a
        # step cut to t ≤ DAMPED by the line search says the model is wrong at that scale: a block is running
        # into its kink at zero (on the bench's λ path, where a block entered that the V-step then zeroed, ten
        # such steps with t = 2⁻³ to 2⁻¹⁹ each lowered F by less than 1e-6 of it); the caller decides there
        # instead. Not on the alternation's own support: at the bench's half-zero λ (d = 1000) the damped
        # steps along the valley were progress, and stopping on them cost 21 outer iterations instead of 17.
        if (t == 1.0 and -0.5 * slope <= ftol) or (damped and t <= DAMPED):
            break
        # Two full steps in a row: at the quadratic rate the next decrease is δ_k³/δ_{k−1}² (the error e_k
        # squares, δ ∝ e²). When that is below ftol the step is not computed: on the bench's λ path it took
        # 39 CG iterations for a decrease 50× below ftol, at every warm point. The caller's gaps decide as
        # before; a point they do not certify gets the step after all (Fast._enter, warm starts only, hence
        # ``rate_stop``: in a cold fit an early stop costs an outer iteration, 11 instead of 9 on the simulated
        # data at λ = 0.3).
        delta = -0.5 * slope
        if (rate_stop and t == 1.0 and delta_prev is not None and delta < delta_prev
                and delta**3 <= ftol * delta_prev**2):
            break
        delta_prev = delta if t == 1.0 else None
    if not moved or not fx < f_start or not (np.all(np.isfinite(X)) and np.all(np.isfinite(W))):
        return None
    if rows is not None:
        X_full = np.zeros((data.d, X.shape[1]))
        X_full[rows] = X
        X = X_full
    return X, W, fx


def _explicit_inverse(factor: GramFactor) -> np.ndarray | None:
    """G⁻¹ from its Cholesky factor (LAPACK potri), None when G is singular.

    For the preconditioner only (any symmetric positive definite stand-in would do): at d = 200 the pair
    of triangular solves with c = 5 columns took 0.117 ms against 0.016 ms for the product with G⁻¹,
    whose potri took 0.74 ms, about 7 solves; a joint step makes 40 to 200. At d = 1000 the product
    was no faster than the solves, hence ``EXPLICIT_INVERSE_MAX_D``.
    """
    if factor.chol is None:
        return None
    c, lower = factor.chol
    inv, info = scipy.linalg.lapack.dpotri(c, lower=lower)
    if info != 0:
        return None
    tri = np.tril(inv) if lower else np.triu(inv)
    return tri + tri.T - np.diag(np.diag(tri))


def _stiff_blocks(G: np.ndarray, M: np.ndarray, Sdir: np.ndarray, rn: np.ndarray, bl: BlockSums,
                  sizes: tuple[int, ...], lam1: float, tau: float, diag_max: np.ndarray,
                  block_lmax: dict[int, float]) -> list[tuple[slice, int, np.ndarray]]:
    """The R-blocks b = (j, i) whose norm curvature λ1/‖V_b‖ exceeds the largest curvature 2 M_ii λ_max(G_jj) of the
    datafit on them, each with the inverse of its own Hessian block 2 M_ii G_jj + (λ1/‖V_b‖)(I − ûûᵀ).

    Why: a block that has just entered (‖V_b‖ = 5e-6 on the bench's λ path) is stiff across its direction û, which
    the preconditioner (2M ⊗ G)⁻¹ does not see: CG ran to its cap in every Newton iteration and Newton stopped on its
    predicted decrease at a V-step gap 10× above the certificate's. On these blocks the norm dominates the
    coupling through G that (2M ⊗ G)⁻¹ is there for, so they are preconditioned by their own block (additive:
    (2M ⊗ G)⁻¹ on the other blocks). With it the same Newton steps certified at 5e-9 and 2e-8.
    """
    if lam1 <= 0:
        return []
    out = []
    with np.errstate(divide="ignore"):
        cb = lam1 / rn  # (m, c), inf on the zero blocks (not free: excluded below)
    # λ_max(G_jj) ≥ its largest diagonal entry: most blocks are ruled out without an eigvalsh.
    curv = 2.0 * np.diag(M)[None, :]
    for j, i in zip(*np.nonzero((rn > 0) & (cb >= curv * diag_max[:, None]))):
        if j not in block_lmax:
            g = slice(int(bl.starts[j]), int(bl.starts[j]) + sizes[j])
            block_lmax[j] = float(np.linalg.eigvalsh(G[g, g])[-1])
        if cb[j, i] < curv[0, i] * block_lmax[j]:
            continue
        n_j = sizes[j]
        g = slice(int(bl.starts[j]), int(bl.starts[j]) + n_j)
        u = Sdir[g, i]
        # τ: the shift of the other blocks' (2M ⊗ (G + τI))⁻¹ when G is singular (0 otherwise).
        Hb = 2.0 * M[i, i] * (G[g, g] + tau * np.eye(n_j)) + cb[j, i] * (np.eye(n_j) - np.outer(u, u))
        try:
            L_inv = np.linalg.inv(np.linalg.cholesky(Hb))
        except np.linalg.LinAlgError:
            continue  # not positive definite (G_jj singular along û): left to (2M ⊗ G)⁻¹
        out.append((g, int(i), L_inv.T @ L_inv))
    return out


def predict_support(G: np.ndarray, M: np.ndarray, B: np.ndarray, lmax_g: float, block_lmax: np.ndarray, V: np.ndarray,
                    U: np.ndarray, sizes: tuple[int, ...], lam1: float, lam2: float) -> np.ndarray | None:
    """V with the zero blocks that violate their zero condition entered and the non-zero blocks that meet
    it removed, or None if no block does either.

    The V-step here is min_V tr(VᵀGVM) − 2⟨B, V⟩ + λ1 R(V) + λ2 A(V, U), with gradient ∇ of its smooth part.

    * Entering: a zero R-block violates its zero condition iff one proximal-gradient step from V makes it
      non-zero (the prox's zero condition at a zero block is the block's optimality condition, whatever the
      step 1/L). The entering blocks move along that step's direction D, scaled by the minimiser of the
      objective along V + tD: a t² + b t, exactly for a modality that enters whole (its norms are linear in
      t), to first order (slope ⟨Γ_j, D^jU⟩) for a block entering a modality that is already non-zero.
    * Leaving: a non-zero R-block b = (j, i) whose exact block prox with its own curvature
      L_b = 2 M_ii λ_max(G_jj) (``block_lmax``: λ_max(G_jj) per modality) is zero,
      ‖L_b V_b − ∇_b − λ2 (ΓUᵀ)_b‖ ≤ λ1 with Γ the A-directions of V: the block-coordinate step would zero
      it. On the bench's λ path this named the one block that entered and that the V-step then zeroed,
      ‖V_b‖ = 2.5e-6 after the joint step (the test's 70.8 against λ1 = 73.6), and no other.

    A prediction: the caller's duality gaps decide whether it was right.
    """
    L = 2.0 * lmax_g * float(np.linalg.eigvalsh(M)[-1])
    if not L > 0:
        return None
    bl = BlockSums(sizes)
    grad = 2.0 * ((G @ V) @ M - B)
    nonzero = bl.block(V * V) > 0
    Gam = ANorm(sizes).gammas(V, U) if lam2 > 0 else None
    leave = np.zeros_like(nonzero)
    if lam1 > 0:
        T = lam2 * (Gam @ U.T) if lam2 > 0 else 0.0
        Lb = 2.0 * block_lmax[:, None] * np.diag(M)[None, :]
        leave = nonzero & (np.sqrt(bl.block((bl.expand(Lb) * V - grad - T) ** 2)) <= lam1)
    # The prox's dual iteration warm-started at V's own A-directions; only the zero pattern of its
    # point is used, which a loose tolerance already settles (1e-10 cost 8× the iterations, same blocks).
    Vp = RPlusAProx(U, sizes)(V - grad / L, lam1 / L, lam2 / L, None if Gam is None else Gam * (lam2 / L), tol=1e-6)[0]
    enter = ~nonzero & (bl.block(Vp * Vp) > 0)
    if not (enter.any() or leave.any()):
        return None
    if leave.any():
        V = np.where(bl.expand(leave), 0.0, V)
        grad = 2.0 * ((G @ V) @ M - B)
    if not enter.any():
        return V
    D = np.where(bl.expand(enter), Vp, 0.0)
    a = float(np.sum(D * ((G @ D) @ M)))
    b = float(np.sum(grad * D)) + lam1 * float(np.sqrt(bl.block(D * D)).sum())
    if lam2 > 0:
        VU, DU = V @ U, D @ U
        an_v = np.sqrt(bl.block((VU * VU).sum(axis=1)))
        an_d = np.sqrt(bl.block((DU * DU).sum(axis=1)))
        with np.errstate(divide="ignore", invalid="ignore"):
            slope_a = np.where(an_v > 0, bl.block((VU * DU).sum(axis=1)) / an_v, an_d)
        b += lam2 * float(slope_a.sum())
    if not (a > 0 and b < 0):
        return V if leave.any() else None
    return V + (-b / (2.0 * a)) * D
