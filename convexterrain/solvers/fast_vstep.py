"""The V-step min_V q(V) + λ1 R(V) + λ2 A(V, U) of the ``fast`` solver (Eq. (3) is U = 0).

Two methods, chosen by which penalty is present, both on the sufficient statistics
(:class:`~convexterrain.tral.datafit.VStepDatafit`) and both stopping on the duality gap
of :func:`~convexterrain.solvers.fast_gap.v_step_gap`:

* λ2 = 0 (Eq. 3, and the V-step of the λ2 = 0 variant). R separates over the
  (modality, class) blocks, so block coordinate descent (BCD) converges to the minimum
  (Tseng 2001). Each block is minimised *exactly*, not by one gradient step: in the
  eigenbasis of G_jj (computed once per modality) the block problem
  ``M_ii xᵀG_jj x − 2bᵀx + λ1‖x‖`` is a scalar secular equation
  (:func:`~convexterrain.tral.prox.block_minimize`), so the badly conditioned image
  blocks (HOG, LBP) cost no more than well conditioned ones, and zero blocks are exact.
  When M = I (Eq. 3) the c columns are independent and are updated together. Every few
  epochs the last iterates are Anderson-extrapolated (kept only when F decreases), as
  skglm does for its working-set BCD. Once the support is the same at two gap checks,
  Newton's method on it, column by column, in rounds between which the zero blocks that
  violate their zero condition enter (:func:`_polish_rounds`, a working set grown from the
  support).
* λ2 > 0. The A-norm couples the c columns of a modality block and its prox in V-space
  has no closed form for general U, so BCD over (j, i) blocks would not be valid.
  Accelerated proximal gradient (FISTA with function-value restart) on the whole V is
  used, with the exact prox of the penalty: for λ1 = 0 it is closed form after rotating
  by the SVD of U (:func:`~convexterrain.tral.prox.prox_a_rotated`); for λ1, λ2 > 0 it is
  prox_{λ1R}(Y − Γ*Uᵀ) with Γ* from the dual of the prox
  (:func:`~convexterrain.tral.prox.prox_r_plus_a`, run by :class:`.fast_prox.RPlusAProx`),
  whose Γ is also the A-part of the dual point the gap is computed from. R-blocks are
  exactly zero through the soft-threshold, A-blocks through the rotated threshold. Once
  the zero pattern is the same at two gap checks, Newton's method on that pattern
  (:mod:`.fast_newton`) is tried once; its point is kept only when its gap is smaller.
  FISTA's rate is set by the condition number of G; Newton's is not.
* G singular and U ≠ 0 (any λ): FISTA cannot move along G's flat directions (a step of 1/L
  moves a direction of curvature g by g/L), and column-wise BCD is slowed by the coupling of
  the columns through M; ADMM in the eigenbasis of G (:mod:`.fast_admm`) solves along them
  exactly.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property, partial

import numpy as np
import scipy.linalg
import scipy.sparse.linalg

from ..errors import SolverError
from ..tral.datafit import VStepDatafit
from ..tral.groups import modality_slices
from ..tral.norms import ANorm, RNorm
from ..tral.prox import block_minimize, prox_a_rotated
from .fast_admm import admm_v_step
from .fast_gap import Gap, GramFactor, unresolved_gradient, v_step_gap
from .fast_newton import newton_polish
from .fast_prox import RPlusAProx

ANDERSON_K = 5
GAP_EVERY = 5
# Newton polishes of one BCD gap check, each after the violating zero blocks entered (_polish_rounds).
POLISH_ROUNDS = 3


@dataclass
class VStepState:
    """What is reused between V-steps on the same data: factorisations and the dual Γ."""

    factor: GramFactor
    block_eigs: list[tuple[np.ndarray, np.ndarray]]
    gram: np.ndarray = field(repr=False)
    Gam: np.ndarray | None = None
    admm: tuple[float, np.ndarray, np.ndarray] | None = None  # (ρ, Λ1, Λ2) of the last ADMM V-step

    @classmethod
    def build(cls, G: np.ndarray, sizes: tuple[int, ...]) -> VStepState:
        eigs = []
        for g in modality_slices(sizes):
            w, Q = np.linalg.eigh(G[g, g])
            eigs.append((np.maximum(w, 0.0), Q))
        return cls(GramFactor(G), eigs, G)

    @cached_property
    def gram_lmax(self) -> float:
        """λ_max(G), once per fit and on first use: the V-step's Lipschitz constant is
        2 λ_max(G) λ_max(M) and only M changes between outer iterations (an eigvalsh of G each
        time was ~8 % of a fit). Only FISTA needs it: BCD (Eq. 3) never computes it, which
        saved its Lanczos run, ~5 % of Eq. (3) at the bench's n = 4000, d = 528."""
        return _lambda_max(self.gram)

    @cached_property
    def block_lmax(self) -> np.ndarray:
        """λ_max(G_jj) per modality, from the blocks' eigendecompositions held for BCD."""
        return np.array([float(w.max(initial=0.0)) for w, _ in self.block_eigs])


def _lambda_max(G: np.ndarray) -> float:
    """An upper bound on λ_max(G), tight to 0.1 %: Lanczos above d = 200 (a full eigvalsh
    costs as much as the Cholesky there), its 1e-6 estimate raised by 0.1 % because
    Lanczos converges from below and FISTA needs L ≥ the true Lipschitz constant."""
    if G.shape[0] > 200:
        try:
            return 1.001 * max(float(scipy.sparse.linalg.eigsh(G, k=1, which="LA", return_eigenvectors=False,
                                                                tol=1e-6)[0]), 0.0)
        except scipy.sparse.linalg.ArpackError:
            pass
    return max(float(np.linalg.eigvalsh(G)[-1]), 0.0) if G.size else 0.0


@dataclass
class StepResult:
    """A solved convex step: the point, the gap it stopped on, iterations, wall time."""

    x: np.ndarray
    gap: Gap
    n_iter: int
    seconds: float
    method: str


def _penalty(V: np.ndarray, U: np.ndarray | None, sizes: tuple[int, ...], lam1: float, lam2: float) -> float:
    p = lam1 * RNorm(sizes).value(V) if lam1 > 0 else 0.0
    if U is not None and lam2 > 0:
        p += lam2 * ANorm(sizes).value(V, U)
    return p


def solve_v_step(
    df: VStepDatafit,
    state: VStepState,
    sizes: tuple[int, ...],
    lam1: float,
    lam2: float,
    U: np.ndarray | None,
    V0: np.ndarray,
    *,
    rtol: float = 1e-6,
    max_iter: int = 10_000,
    time_limit: float | None = None,
    polish: bool = True,
) -> StepResult:
    """Minimise the V-step to a relative duality gap ≤ ``rtol`` (module docstring).

    ``polish=False`` skips FISTA's Newton polish (:mod:`.fast_newton`): the outer loop of
    :class:`~.fast.Fast` does so while its joint Newton step (:mod:`.fast_joint`) applies.

    Raises
    ------
    SolverError
        When ``max_iter`` epochs or ``time_limit`` pass before the gap is reached.
    """
    t0 = time.perf_counter()
    if lam1 == 0 and (U is None or lam2 == 0):
        # No penalty: the minimiser of the quadratic is G⁺ B M⁻¹ (minimum norm), exactly.
        V = np.linalg.solve(df.M, state.factor.solve(df.B).T).T
        return StepResult(V, v_step_gap(df, state.factor, V, U, sizes, lam1, lam2), 1, time.perf_counter() - t0,
                          "normal-equations")
    coupled = U is not None and bool(np.any(U))  # M = I + UUᵀ couples the c columns
    if state.factor.singular and coupled:
        # Measured on the simulated dataset (G singular), λ1 = 0.1, λ2 = 0, the U of Algorithm 1's
        # start: column-wise BCD did not pass relative gap 0.95 in 120 s (5757 epochs: its blocks
        # are coupled through M and through G's flat directions across modalities), ADMM certified
        # 1e-7 in 1275 iterations, 3.4 s. For Eq. (3) (M = I) BCD with its Newton polish was the
        # faster (75 epochs, 3.1 s, against ADMM's 10.4 s) and stays.
        run, method = partial(_admm, polish=polish), "admm"
    elif U is None or lam2 == 0:
        run, method = _bcd, "bcd"
    else:
        run, method = partial(_fista, polish=polish), "fista"
    V, gap, n_iter = run(df, state, sizes, lam1, lam2, U, V0.copy(), rtol, max_iter, time_limit, t0)
    if gap.relative > rtol:
        why = ""
        if lam1 == 0 and coupled and unresolved_gradient(df, state.factor, V, df.gradient(V)):
            why = ("; λ1 = 0 and XᵀZ has a component along directions of G = XᵀX below its resolution (features "
                   "collinear up to a small perturbation, e.g. histogram bins that sum to 1 only approximately, beside "
                   "the constant feature): the least-squares part of this V-step is not determined from G and no gap "
                   "can certify it; λ1 > 0 certifies (docs/mathematics.md §11)")
        err = SolverError(
            f"fast V-step ({method}) stopped after {n_iter} iterations at relative gap {gap.relative:.3g} > {rtol:g}"
            f"{why}",
            solver="fast", status="time_limit" if time_limit and time.perf_counter() - t0 >= time_limit else "max_iter",
        )
        err.x = V  # the last point, which the caller may keep if it is better than its start
        raise err
    return StepResult(V, gap, n_iter, time.perf_counter() - t0, method)


def _anderson(history: list[np.ndarray]) -> np.ndarray | None:
    """Anderson extrapolation of the last iterates: Σ c_k V_k with Σ c_k = 1 minimising
    ‖Σ c_k (V_k − V_{k−1})‖ (Anderson 1965; the regularised-free form skglm uses)."""
    D = np.stack([(b - a).ravel() for a, b in zip(history[:-1], history[1:])], axis=1)
    C = D.T @ D
    try:
        z = np.linalg.solve(C + 1e-12 * np.trace(C) * np.eye(C.shape[0]), np.ones(C.shape[0]))
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(z)) or z.sum() == 0:
        return None
    c = z / z.sum()
    return sum(ck * Vk for ck, Vk in zip(c, history[1:]))


def _bcd(df, state, sizes, lam1, lam2, U, V, rtol, max_iter, time_limit, t0):
    G, M, B = df.G, df.M, df.B
    slices = modality_slices(sizes)
    diag_m = np.allclose(M, np.diag(np.diag(M)))
    mdiag = np.diag(M).copy()
    GV = G @ V
    hist = [V.copy()]
    F = df.value(V, GV) + _penalty(V, U, sizes, lam1, lam2)
    gap = Gap(float("inf"), F)
    last_support = None
    for epoch in range(1, max_iter + 1):
        for j, g in enumerate(slices):
            w, Q = state.block_eigs[j]
            Vj = V[g]
            Hj = G[g, g]
            if diag_m:
                b = B[g] - GV[g] * mdiag + (Hj @ Vj) * mdiag
                x = Q @ block_minimize(w, Q.T @ b, mdiag, lam1)
                delta = x - Vj
                if np.any(delta):
                    V[g] = x
                    GV += G[:, g] @ delta
            else:
                for i in range(V.shape[1]):
                    b = B[g, i] - GV[g] @ M[:, i] + mdiag[i] * (Hj @ V[g, i])
                    x = Q @ block_minimize(w, (Q.T @ b)[:, None], mdiag[i : i + 1], lam1)[:, 0]
                    delta = x - V[g, i]
                    if np.any(delta):
                        V[g, i] = x
                        GV[:, i] += G[:, g] @ delta
        hist.append(V.copy())
        if len(hist) > ANDERSON_K + 1:
            hist.pop(0)
        if len(hist) == ANDERSON_K + 1 and epoch % ANDERSON_K == 0:
            V_acc = _anderson(hist)
            if V_acc is not None:
                GV_acc = G @ V_acc
                F_acc = df.value(V_acc, GV_acc) + _penalty(V_acc, U, sizes, lam1, lam2)
                if F_acc < df.value(V, GV) + _penalty(V, U, sizes, lam1, lam2):
                    V, GV = V_acc, GV_acc
                    hist = [V.copy()]
        if epoch % GAP_EVERY == 0 or epoch == max_iter:
            GV = G @ V  # drop the drift of the incremental updates before certifying
            gap = v_step_gap(df, state.factor, V, U, sizes, lam1, lam2, GV=GV)
            if gap.relative <= rtol:
                return V, gap, epoch
            support = V != 0
            stable = last_support is not None and np.array_equal(support, last_support)
            last_support = support
            if diag_m and stable:
                V_pol, GV_pol, gap_pol = _polish_rounds(df, state, V, GV, gap, sizes, lam1, lam2, U, mdiag, rtol)
                if V_pol is not V:
                    V, GV, gap, hist = V_pol, GV_pol, gap_pol, [V_pol.copy()]
                    if gap.relative <= rtol:
                        return V, gap, epoch
        if time_limit is not None and time.perf_counter() - t0 >= time_limit:
            break
    gap = v_step_gap(df, state.factor, V, U, sizes, lam1, lam2)
    return V, gap, epoch


def _polish_rounds(df, state, V, GV, gap, sizes, lam1, lam2, U, mdiag, rtol):
    """Newton on the support of V (:func:`_newton_polish`), then the zero blocks that violate
    their zero condition enter by one exact block update each and Newton runs again: a working
    set grown from the support, as celer's. Returns the point of smallest gap, (V, GV, gap) as
    given when no round lowered it, after at most ``POLISH_ROUNDS`` rounds.

    Why: Newton keeps zero blocks at zero, so when a block enters late (on Eq. (3) at the bench's
    n = 4000, d = 528, one block of 64 entered after the first polish) BCD had to run five more
    epochs to a second stable support check before the next polish. The zero condition of a
    block b = (j, i) of column i is 2‖B_b − M_ii (GV)_b‖ ≤ λ1, a by-product of GV.
    """
    G, B = df.G, df.B
    best, columns = (V, GV, gap), None
    for _ in range(POLISH_ROUNDS):
        # After the first round only the columns where a block entered are off their optimum.
        V_pol = _newton_polish(df, V, sizes, lam1, columns=columns)
        if V_pol is None:
            break
        GV_pol = G @ V_pol
        gap_pol = v_step_gap(df, state.factor, V_pol, U, sizes, lam1, lam2, GV=GV_pol)
        if not gap_pol.gap < best[2].gap:
            break
        best = (V_pol, GV_pol, gap_pol)
        if gap_pol.relative <= rtol:
            break
        V, GV, columns = V_pol.copy(), GV_pol.copy(), np.zeros(V.shape[1], dtype=bool)
        for j, g in enumerate(modality_slices(sizes)):
            zero = ~V[g].any(axis=0)
            R = B[g] - GV[g] * mdiag
            enter = zero & (2.0 * np.sqrt((R * R).sum(axis=0)) > lam1)
            if not enter.any():
                continue
            w, Q = state.block_eigs[j]
            x = Q @ block_minimize(w, Q.T @ R[:, enter], mdiag[enter], lam1)
            V[g, enter] = x
            GV[:, enter] += G[:, g] @ x
            columns |= enter
        if not columns.any():
            break
    return best


def _newton_polish(df: VStepDatafit, V: np.ndarray, sizes: tuple[int, ...], lam1: float,
                   max_newton: int = 30, columns: np.ndarray | None = None) -> np.ndarray | None:
    """Newton's method on the support of V, column by column (M diagonal), or None.

    On the set where the non-zero blocks of a column stay non-zero, Eq. (3)'s column
    objective ``a vᵀGv − 2bᵀv + λ1 Σ_g ‖v_g‖`` is smooth, with Hessian
    ``2aG_SS + λ1 blockdiag((I − ûûᵀ)/‖v_g‖)``. Once BCD has found the support, a few damped
    Newton steps reach the minimum on it to rounding, instead of the hundreds of epochs
    BCD needs on correlated modalities. Zero blocks stay exactly zero; whether the
    support was right is decided by the duality gap afterwards, not assumed.
    ``columns`` (default all): the columns to polish; the others are returned as given.
    """
    G, B = df.G, df.B
    slices = modality_slices(sizes)
    out = V.copy()
    for i in range(V.shape[1]) if columns is None else np.flatnonzero(columns):
        a = df.M[i, i]
        blocks = [g for g in slices if np.any(V[g, i])]
        if not blocks:
            continue
        idx = np.concatenate([np.arange(g.start, g.stop) for g in blocks])
        starts = np.cumsum([0] + [g.stop - g.start for g in blocks])
        local = [slice(int(p), int(q)) for p, q in zip(starts[:-1], starts[1:])]
        H0, b, v = 2.0 * a * G[np.ix_(idx, idx)], 2.0 * B[idx, i], V[idx, i].copy()

        def f(v: np.ndarray, H0=H0, b=b, local=local) -> float:
            return 0.5 * float(v @ (H0 @ v)) - float(b @ v) + lam1 * sum(float(np.linalg.norm(v[g])) for g in local)

        fv = f(v)
        for _ in range(max_newton):
            H = H0.copy()
            grad = H0 @ v - b
            for g in local:
                nv = float(np.linalg.norm(v[g]))
                if nv == 0.0:
                    return None
                u = v[g] / nv
                grad[g] += lam1 * u
                H[g, g] += (lam1 / nv) * (np.eye(u.size) - np.outer(u, u))
            try:  # H is positive definite on a support where G_SS is
                step = scipy.linalg.cho_solve(scipy.linalg.cho_factor(H, check_finite=False), grad, check_finite=False)
            except np.linalg.LinAlgError:
                return None
            tstep, improved = 1.0, False
            for _ in range(30):  # backtracking (Armijo) on the exact column objective
                v_new = v - tstep * step
                f_new = f(v_new)
                if f_new <= fv - 1e-4 * tstep * float(grad @ step):
                    improved = True
                    break
                tstep *= 0.5
            if not improved:
                break
            # Stop once the Newton decrement is at rounding level: quadratic convergence
            # makes this a handful of steps from where BCD hands over. A full step whose
            # decrement δ is below 1e-10 |f| leaves about δ² (below rounding): on the bench's
            # Eq. (3) the next step's δ was 1e-17 to 1e-25, a Cholesky for nothing.
            decrement = float(grad @ step)
            done = decrement <= 1e-15 * max(1.0, abs(fv)) or (tstep == 1.0 and decrement <= 1e-10 * max(1.0, abs(fv)))
            v, fv = v_new, f_new
            if done:
                break
        if not np.all(np.isfinite(v)):
            return None
        out[:, i] = 0.0
        out[idx, i] = v
    return out


def _admm(df, state, sizes, lam1, lam2, U, V, rtol, max_iter, time_limit, t0, polish=True):
    """ADMM in the eigenbasis of a singular G (:mod:`.fast_admm` says why not FISTA there)."""
    X, gap, it, state.admm, state.Gam = admm_v_step(df, state.factor, sizes, lam1, lam2, U, V, rtol, max_iter,
                                                    time_limit, t0, warm=state.admm, polish=polish)
    return X, gap, it


def _fista(df, state, sizes, lam1, lam2, U, V, rtol, max_iter, time_limit, t0, polish=True):
    G, M, B = df.G, df.M, df.B
    L = 2.0 * state.gram_lmax * float(np.linalg.eigvalsh(M)[-1])
    if L <= 0:
        L = 1.0
    P, s, _ = np.linalg.svd(U, full_matrices=True)
    s_pad = np.zeros(U.shape[0])
    s_pad[: s.size] = s
    slices = modality_slices(sizes)
    Gam = state.Gam
    prox_ra = RPlusAProx(U, sizes)
    # The prox's inner dual iteration to 10⁻⁴ of this step's target (within [1e-13, 1e-8]):
    # the point it returns is exact in its zeros either way, and far tighter than the
    # target needs; at the bench's half-zero λ this halved to thirded the prox's work with
    # the same FISTA iterations and the same F. The gap stays sound (any Γ in the balls).
    prox_tol = min(1e-8, max(1e-13, 1e-4 * rtol))

    def prox(Z: np.ndarray) -> np.ndarray:
        nonlocal Gam
        if lam1 == 0:
            Zt = Z @ P
            Xt = np.empty_like(Zt)
            for g in slices:
                Xt[g] = prox_a_rotated(Zt[g], s_pad, lam2 / L)
            return Xt @ P.T
        X, Gam_p = prox_ra(Z, lam1 / L, lam2 / L, None if Gam is None else Gam / L, tol=prox_tol)
        Gam = L * Gam_p
        return X

    def value(X, GX):
        return df.value(X, GX) + _penalty(X, U, sizes, lam1, lam2)

    X, GX = V, G @ V
    F = value(X, GX)
    X_prev, GX_prev, t = X, GX, 1.0
    gap = Gap(float("inf"), F)
    last_support, tried = None, False
    for it in range(1, max_iter + 1):
        mom = (t - 1.0) / (0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t)))
        Y = X + mom * (X - X_prev)
        GY = GX + mom * (GX - GX_prev)
        X_new = prox(Y - (2.0 / L) * (GY @ M - B))
        GX_new = G @ X_new
        F_new = value(X_new, GX_new)
        if F_new > F and mom > 0:
            # Function-value restart (O'Donoghue & Candès 2015): drop the momentum and take
            # a plain proximal-gradient step, which cannot increase F.
            t = 1.0
            X_new = prox(X - (2.0 / L) * (GX @ M - B))
            GX_new = G @ X_new
            F_new = value(X_new, GX_new)
        else:
            t = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
        X_prev, GX_prev, X, GX, F = X, GX, X_new, GX_new, F_new
        if it % GAP_EVERY == 0 or it == max_iter:
            gap = v_step_gap(df, state.factor, X, U, sizes, lam1, lam2, Gam=Gam, GV=GX)
            if gap.relative <= rtol:
                break
            # Once the zero pattern has stopped changing, Newton on it (fast_newton says why);
            # kept only when its gap is smaller, tried once per pattern.
            support = X != 0
            if polish and last_support is not None and np.array_equal(support, last_support) and not tried:
                tried = True
                polished = newton_polish(df, state.factor, X, U, sizes, lam1, lam2, rtol)
                if polished is not None and polished[1].gap < gap.gap:
                    X, gap = polished
                    GX = G @ X
                    X_prev, GX_prev, F, t = X, GX, value(X, GX), 1.0
                    if gap.relative <= rtol:
                        break
            elif last_support is None or not np.array_equal(support, last_support):
                tried = False
            last_support = support
        if time_limit is not None and time.perf_counter() - t0 >= time_limit:
            break
    state.Gam = Gam
    if not np.isfinite(gap.gap) or gap.relative > rtol:
        gap = v_step_gap(df, state.factor, X, U, sizes, lam1, lam2, Gam=Gam)
    return X, gap, it
