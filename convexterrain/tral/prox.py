"""Exact proximal and block-minimisation maps of the TRAL penalties (Eqs. 2, 5).

Every map here ends in a scalar *secular equation*: after an eigen- or singular-value
rotation, the minimiser of "quadratic + λ‖·‖" is ``x_k = β_k / (e_k + t)`` for a scalar
``t ≥ 0`` fixed by the norm of x itself. :func:`secular_root` solves that equation to
machine precision (safeguarded Newton on a concave function), so these maps are exact
up to rounding and return exact zeros where the norm's subdifferential at 0 contains the
point (the threshold tests are the closed-form optimality conditions, not a tolerance).

Used by the ``fast`` solver (:mod:`convexterrain.solvers.fast`). The closed-form pieces
(block soft-thresholding, the dual-ball projection) are the penalty objects' own
(:mod:`.penalties`); what is here is what needs the secular equation.
"""

from __future__ import annotations

import numpy as np

from .penalties import ANorm, RNorm

_NEWTON_ITER = 100


def secular_root(e: np.ndarray, beta: np.ndarray, slope: np.ndarray, level: np.ndarray) -> np.ndarray:
    """Solve ``1/‖β_p/(e_p + t)‖ = slope_p · t + level_p`` for t ≥ 0, column by column p.

    ``e`` and ``beta`` are (K, P) with ``e ≥ 0``; ``slope``, ``level`` are (P,). The left
    side is concave and increasing in t (the trust-region secular function), the right
    side affine, and the callers only pass problems with exactly one root in (0, ∞):

    * exact block minimisation of ``xᵀ(E)x − 2βᵀx + λ‖x‖``: slope = 2/λ, level = 0;
    * prox of ``ρ‖S x‖``: slope = 0, level = 1/ρ.

    Newton steps are kept inside a bisection bracket, so convergence is guaranteed and
    quadratic near the root; the loop stops when every t has converged to ~1 ulp.
    """
    b2 = beta * beta
    nb = np.sqrt(b2.sum(axis=0))

    def f_and_df(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        den = e + t
        s2 = np.sum(b2 / den**2, axis=0)  # ‖x‖²
        s3 = np.sum(b2 / den**3, axis=0)
        inv = 1.0 / np.sqrt(s2)
        return inv - (slope * t + level), s3 * inv**3 - slope

    # Bracket from ‖β‖/(e_max + t) ≤ ‖x(t)‖ ≤ ‖β‖/(e_min + t).
    e_lo, e_hi = e.min(axis=0), e.max(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        # slope > 0 (block minimisation): t ∈ [e_lo, e_hi] · (λ/2)/(‖β‖ − λ/2) with λ/2 = 1/slope.
        half = np.where(slope > 0, 1.0 / slope, 0.0)
        lo_b = np.where(slope > 0, e_lo * half / (nb - half), np.maximum(nb * level - e_hi, 0.0))
        hi_b = np.where(slope > 0, e_hi * half / (nb - half), np.maximum(nb * level - e_lo, 0.0))
    lo, hi = lo_b.astype(float), hi_b.astype(float)
    hi = np.maximum(hi, lo)
    t = 0.5 * (lo + hi)
    conv = np.zeros(t.shape, dtype=bool)
    for _ in range(_NEWTON_ITER):
        f, df = f_and_df(t)
        # f is decreasing through the root for slope > 0 and increasing for slope = 0;
        # orient so that "f > 0" means "root is to the right".
        right = np.where(slope > 0, f > 0, f < 0)
        lo = np.where(right, t, lo)
        hi = np.where(right, hi, t)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = f / df
        # A Newton correction at the rounding level of t means t is the root to rounding.
        # Tested before the bracket safeguard: at the root the sign of f is rounding noise,
        # the correction can point just outside the bracket, and the bisection fallback then
        # took ~50 more halvings per column (most of Eq. (3)'s block-update time).
        conv |= np.isfinite(step) & (np.abs(step) <= 4e-16 * np.maximum(np.abs(t), 1e-300))
        t_new = t - step
        bad = ~np.isfinite(t_new) | (t_new <= lo) | (t_new >= hi)
        t_new = np.where(bad, 0.5 * (lo + hi), t_new)
        t = np.where(conv, t, t_new)
        if conv.all() or np.all(conv | (hi - lo <= 4e-16 * np.maximum(hi, 1e-300))):
            break
    return t


def block_minimize(evals: np.ndarray, beta: np.ndarray, scale: np.ndarray, lam: float) -> np.ndarray:
    """Exact minimiser, in the eigenbasis of H, of ``a_p xᵀHx − 2βᵀx + lam‖x‖`` per column p.

    ``evals`` (K,) are the eigenvalues of H (≥ 0), ``beta`` (K, P) the rotated linear
    terms, ``scale`` (P,) the positive multipliers ``a_p``. The column is exactly zero iff
    ``2‖β_p‖ ≤ lam`` (0 is in the subdifferential); otherwise ``x = β/(a_p Λ + t)`` with
    ``t = lam/(2‖x‖)``. Components along eigenvalues that are zero to rounding carry no
    curvature; the callers' β has no component there (it lies in the range of H).
    """
    out = np.zeros_like(beta)
    nb = np.sqrt(np.sum(beta * beta, axis=0))
    if lam <= 0:
        den = evals[:, None] * scale[None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(den > 0, beta / den, 0.0)
    active = 2.0 * nb > lam
    if not active.any():
        return out
    e = evals[:, None] * scale[None, active]
    b = beta[:, active]
    t = secular_root(e, b, np.full(b.shape[1], 2.0 / lam), np.zeros(b.shape[1]))
    out[:, active] = b / (e + t)
    return out


def prox_a_rotated(Yt: np.ndarray, s: np.ndarray, rho: float) -> np.ndarray:
    """Prox of ``rho ‖X̃ S‖_F`` at Ỹ, with Ỹ = Y P already rotated by the SVD ``U = P S Qᵀ``.

    ``Yt`` is (d_j, c); ``s`` (c,) the singular values padded with zeros (columns beyond
    the rank of U are not penalised and pass through). The block is zero in the A-sense
    (X̃ S = 0) iff ``‖Ỹ_k S⁻¹‖ ≤ rho`` on the penalised columns k; otherwise
    ``x̃_a = t ỹ_a/(t + s_a²)`` with t from the secular equation ``‖s ỹ/(t + s²)‖ = rho``.
    """
    out = Yt.copy()
    k = s > 0
    if rho <= 0 or not k.any():
        return out
    Yk, sk = Yt[:, k], s[k]
    if np.sqrt(np.sum((Yk / sk) ** 2)) <= rho:
        out[:, k] = 0.0
        return out
    e = np.broadcast_to(sk**2, Yk.shape).reshape(-1, 1)
    beta = (Yk * sk).reshape(-1, 1)
    t = float(secular_root(e, beta, np.zeros(1), np.array([1.0 / rho]))[0])
    out[:, k] = t * Yk / (t + sk**2)
    return out


def prox_r(V: np.ndarray, sizes: tuple[int, ...], step: float) -> np.ndarray:
    """Prox of ``step · ‖·‖_R``: :meth:`RNorm.prox` (block soft-thresholding)."""
    return RNorm(sizes).prox(V, step)


def project_frobenius_balls(Gam: np.ndarray, sizes: tuple[int, ...], radius: float) -> np.ndarray:
    """Project each row block Γ_j onto the Frobenius ball of the given radius: :meth:`ANorm.project_dual_ball`."""
    return ANorm(sizes).project_dual_ball(Gam, radius)


def prox_r_plus_a(
    Y: np.ndarray,
    U: np.ndarray,
    sizes: tuple[int, ...],
    alpha: float,
    beta: float,
    Gam0: np.ndarray | None = None,
    tol: float = 1e-13,
    max_iter: int = 2000,
) -> tuple[np.ndarray, np.ndarray]:
    """Prox of ``alpha ‖X‖_R + beta Σ_j ‖X^j U‖_F`` at Y, with its dual variable Γ.

    The two norms have no joint closed form. By duality (‖X^jU‖_F = max_{‖Γ_j‖≤1} ⟨Γ_j, X^jU⟩)

        prox(Y) = prox_{alpha R}(Y − Γ* Uᵀ),

    where Γ* maximises the concave, ‖U‖²-smooth function
    ``h(Γ) = env_{alpha R}(Y − ΓUᵀ) + ⟨ΓUᵀ, Y⟩ − ½‖ΓUᵀ‖²`` over the product of balls
    ‖Γ_j‖_F ≤ beta (∇h(Γ) = X(Γ) U). It is found by accelerated projected gradient ascent,
    warm-started at ``Gam0``; X = prox_{alpha R}(·) then has exact zero blocks. Returns (X, Γ).
    """
    d, r = Y.shape[0], U.shape[1]
    Gam = np.zeros((d, r)) if Gam0 is None else project_frobenius_balls(Gam0, sizes, beta)
    L = float(np.linalg.norm(U, 2) ** 2)
    if beta <= 0 or L == 0:
        return prox_r(Y, sizes, alpha), np.zeros((d, r))
    step = 1.0 / L
    Z, t = Gam.copy(), 1.0
    scale = max(beta, 1e-300)
    for _ in range(max_iter):
        X = prox_r(Y - Z @ U.T, sizes, alpha)
        Gam_new = project_frobenius_balls(Z + step * (X @ U), sizes, beta)
        t_new = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
        diff = Gam_new - Gam
        Z = Gam_new + ((t - 1.0) / t_new) * diff
        # Restart the momentum when it points against the ascent direction (O'Donoghue–Candès).
        if np.sum(diff * (X @ U)) < 0:
            Z, t_new = Gam_new.copy(), 1.0
        Gam, t = Gam_new, t_new
        if np.sqrt(np.sum(diff * diff)) <= tol * scale:
            break
    return prox_r(Y - Gam @ U.T, sizes, alpha), Gam
