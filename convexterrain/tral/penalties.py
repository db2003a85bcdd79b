"""The two penalties of TRAL, as objects: the R-norm (Eq. 2) and the A-norm (Eq. 5).

After skglm's ``WeightedGroupL2`` (``skglm/penalties/block_separable.py``), a penalty is
its weight λ and its groups, and owns every formula a solver or a check needs:

=========================  ==============================================================
``value``                  λ times the norm (``norm``: the norm itself)
``block_norms``            the group norms the penalty sums
``prox``                   where a closed form exists (R: block soft-thresholding; A: in W = VU)
``subgradient``            the direction part of the subdifferential (0 at zero blocks)
``subdiff_distance``       per-block distance of −∇ to λ∂‖·‖ (zero exactly at a block optimum)
``generalized_support``    which blocks are non-zero
``irls_weights``           the reweighting 1/(2 sqrt(‖a‖² + ε²)) of the ``mm`` and ``paper`` solvers
``cvxpy``                  the penalty as a cvxpy expression (the conic steps of docs/mathematics.md §6)
``dual_norm``              the dual norm (λ thresholds: V = 0 optimal iff ‖∇q(0)‖_* ≤ λ)
``project_dual_ball``      each block clipped to the λ-ball: the feasible dual candidates of §7
``block_hessian``          the Hessian of one non-zero block norm (KKT Newton steps)
=========================  ==============================================================

``lam`` defaults to 1, so ``RNorm(sizes).value(V)`` is the norm itself. Adding a penalty
means one class here with these verbs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .groups import group_sq_norms, modality_slices


def smoothed_inverse_weights(sq_norms: np.ndarray, eps: float) -> np.ndarray:
    """``1 / (2 sqrt(‖a‖² + ε²))``: the IRLS weight of a block with the smoothing of docs/mathematics.md §5.

    With ε > 0 the weight stays finite at zero blocks; the majorised function is then the
    smoothed norm ``sqrt(‖a‖² + ε²)``, which exceeds ``‖a‖`` by at most ε per block.
    """
    return 0.5 / np.sqrt(sq_norms + eps * eps)


def block_hessian(x: np.ndarray) -> np.ndarray:
    """Hessian of ``‖x‖₂`` at ``x ≠ 0`` (x flattened): ``(I − x̂x̂ᵀ)/‖x‖``."""
    x = np.ravel(x)
    nx = float(np.linalg.norm(x))
    xh = x / nx
    return (np.eye(x.size) - np.outer(xh, xh)) / nx


def _clip_rows(M: np.ndarray, norms: np.ndarray, radius: float) -> np.ndarray:
    """Scale the blocks whose norm (repeated to M's rows) exceeds ``radius`` onto the sphere."""
    if radius <= 0:
        return np.zeros_like(M)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(norms > radius, M * (radius / norms), M)


@dataclass(frozen=True)
class RNorm:
    r"""λ‖V‖_R with the R-norm of Eq. (2): :math:`\|V\|_R = \sum_{i=1}^c \sum_{j=1}^m \|v_i^j\|_2`.

    ``v_i^j = V[g_j, i]`` is the block of terrain type i's weights on modality j. The
    norm separates over the c·m blocks, so it is a group lasso with one group per
    (modality, class) pair (skglm's ``WeightedGroupL2`` with unit weights, per column).

    Parameters
    ----------
    modality_sizes : d_1..d_m.
    lam : λ ≥ 0 (default 1: the norm itself).

    Notes
    -----
    * value: ``λ Σ_{j,i} ‖v_i^j‖``.
    * Subdifferential: block (j, i) is ``λ v/‖v‖`` where ``v ≠ 0`` and the λ-ball at 0.
    * Prox of ``t·λ‖·‖_R``: block soft-thresholding ``v ↦ max(0, 1 − tλ/‖v‖) v``.
    * Dual norm: ``‖S‖_{R,*} = max_{j,i} ‖S[g_j, i]‖``; V = 0 minimises
      ``q + λ‖·‖_R`` iff ``‖∇q(0)‖_{R,*} ≤ λ`` (docs/mathematics.md §7).
    * IRLS majoriser (docs/mathematics.md §5): ``‖v‖ ≤ ‖v‖²/(2‖v_t‖) + ‖v_t‖/2``, so the
      weights are ``D_i = blockdiag_j(I/(2‖v_{i,t}^j‖))``, smoothed by ε.
    """

    modality_sizes: tuple[int, ...]
    lam: float = 1.0

    def block_norms(self, V: np.ndarray) -> np.ndarray:
        """‖v_i^j‖ as an (m, c) array (row j: modality, column i: terrain)."""
        return np.sqrt(group_sq_norms(V, self.modality_sizes))

    def norm(self, V: np.ndarray) -> float:
        """‖V‖_R."""
        return float(self.block_norms(V).sum())

    def value(self, V: np.ndarray) -> float:
        """λ‖V‖_R."""
        return self.lam * self.norm(V)

    def subgradient(self, V: np.ndarray, zero_tol: float = 0.0) -> np.ndarray:
        """Directions ``v/‖v‖`` at blocks of norm > ``zero_tol``, 0 elsewhere (d × c; unscaled by λ)."""
        norms = np.repeat(self.block_norms(V), self.modality_sizes, axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(norms > zero_tol, V / norms, 0.0)

    def prox(self, V: np.ndarray, step: float) -> np.ndarray:
        """Proximal operator of ``step · λ‖·‖_R`` (block soft-thresholding)."""
        t = step * self.lam
        norms = np.repeat(self.block_norms(V), self.modality_sizes, axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            scale = np.where(norms > t, 1.0 - t / norms, 0.0)
        return scale * V

    def subdiff_distance(self, V: np.ndarray, grad: np.ndarray, lam: float | None = None,
                         zero_tol: float = 0.0) -> np.ndarray:
        """Distance of ``-grad`` to ``λ ∂‖V‖_R`` per block, as an (m, c) array.

        ``grad`` is the gradient of the smooth part at V; ``lam`` overrides λ. A non-zero
        block has the single subgradient ``λ v/‖v‖``; a zero block has the ball of radius
        λ. Blocks of norm ≤ ``zero_tol`` are treated as zero: interior-point and IRLS
        solutions leave "zero" blocks at ~1e-10, where ``v/‖v‖`` is a direction of
        rounding noise.
        """
        lam = self.lam if lam is None else lam
        support = self.generalized_support(V, zero_tol)
        nz = np.repeat(support, self.modality_sizes, axis=0)
        norms = np.repeat(self.block_norms(V), self.modality_sizes, axis=0)
        resid = np.where(nz, grad + lam * V / np.where(nz, norms, 1.0), 0.0)
        d_nz = np.sqrt(group_sq_norms(resid, self.modality_sizes))
        d_zero = np.maximum(0.0, np.sqrt(group_sq_norms(np.where(nz, 0.0, grad), self.modality_sizes)) - lam)
        return np.where(support, d_nz, d_zero)

    def generalized_support(self, V: np.ndarray, zero_tol: float = 0.0) -> np.ndarray:
        """Boolean (m, c): which blocks have norm above ``zero_tol``."""
        return self.block_norms(V) > zero_tol

    def irls_weights(self, V: np.ndarray, eps: float) -> np.ndarray:
        """Diagonals of D_1..D_c as a (d, c) array: row g_j of column i is 1/(2‖v_i^j‖) smoothed.

        Unscaled by λ: the solvers multiply, so the products round as the printed formulas.
        """
        return np.repeat(smoothed_inverse_weights(group_sq_norms(V, self.modality_sizes), eps),
                         self.modality_sizes, axis=0)

    def cvxpy(self, V):
        """λ Σ_i Σ_j ‖V[g_j, i]‖₂ as a cvxpy expression (one column-wise norm per modality block)."""
        import cvxpy as cp  # the model does not need cvxpy unless a conic step is built

        return self.lam * cp.sum(cp.hstack([cp.sum(cp.norm(V[g, :], 2, axis=0))
                                            for g in modality_slices(self.modality_sizes)]))

    def dual_norm(self, S: np.ndarray) -> float:
        """‖S‖_{R,*} = max_{j,i} ‖S[g_j, i]‖ (the dual of a sum of ℓ2 norms)."""
        return float(np.sqrt(group_sq_norms(S, self.modality_sizes).max()))

    def project_dual_ball(self, S: np.ndarray, radius: float | None = None) -> np.ndarray:
        """Each (modality, class) block of S clipped to norm ``radius`` (default λ)."""
        radius = self.lam if radius is None else radius
        return _clip_rows(S, np.repeat(self.block_norms(S), self.modality_sizes, axis=0), radius)


@dataclass(frozen=True)
class ANorm:
    r"""λ‖VU‖_A with the A-norm of Eq. (5): :math:`\|VU\|_A = \sum_{j=1}^m \|V^j U\|_F`.

    ``V^j = V[g_j, :]`` is modality j's block of rows. As a function of W = VU it is a
    group lasso over row blocks of W; as a function of V (U fixed) or of U (V fixed) it is
    a convex composition of a norm with a linear map.

    Parameters
    ----------
    modality_sizes : d_1..d_m.
    lam : λ ≥ 0 (default 1: the norm itself).

    Notes
    -----
    * value: ``λ Σ_j ‖V^jU‖_F``.
    * With ``Γ_j = V^jU/‖V^jU‖_F`` (any ``‖Γ_j‖_F ≤ 1`` where ``V^jU = 0``) the
      subdifferentials are ``∂_V = λ{[Γ_j Uᵀ]_j}`` and ``∂_U = λ{Σ_j V^jᵀ Γ_j}``
      (docs/mathematics.md §7).
    * Prox: in W-space row-block soft-thresholding; in V-space for a general U there is no
      closed form (:mod:`convexterrain.tral.prox` solves it exactly by a secular equation).
    * Dual norm in W: ``max_j ‖S^j‖_F``; a dual candidate is ``[Γ_j]`` with ``‖Γ_j‖_F ≤ λ``.
    * IRLS weights: ``D̂ = blockdiag_j(I/(2‖V_t^jU‖_F))``, smoothed by ε (docs/mathematics.md §5).
    """

    modality_sizes: tuple[int, ...]
    lam: float = 1.0

    def block_norms(self, V: np.ndarray, U: np.ndarray) -> np.ndarray:
        """‖V^j U‖_F as an (m,) array."""
        return self.w_block_norms(V @ U)

    def w_block_norms(self, W: np.ndarray) -> np.ndarray:
        """‖W^j‖_F as an (m,) array (W = VU)."""
        return np.sqrt(group_sq_norms(W, self.modality_sizes).sum(axis=1))

    def norm(self, V: np.ndarray, U: np.ndarray) -> float:
        """‖VU‖_A."""
        return float(self.block_norms(V, U).sum())

    def value(self, V: np.ndarray, U: np.ndarray) -> float:
        """λ‖VU‖_A."""
        return self.lam * self.norm(V, U)

    def gammas(self, V: np.ndarray, U: np.ndarray, zero_tol: float = 0.0) -> np.ndarray:
        """Stacked ``Γ_j`` (d × r): ``V^jU/‖V^jU‖_F`` per block of norm > ``zero_tol``, 0 elsewhere."""
        W = V @ U
        norms = np.repeat(self.w_block_norms(W), self.modality_sizes)[:, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(norms > zero_tol, W / norms, 0.0)

    def subgradient_v(self, V: np.ndarray, U: np.ndarray) -> np.ndarray:
        """An element of ∂_V ‖VU‖_A (d × c): ``[Γ_j Uᵀ]_j`` (unscaled by λ)."""
        return self.gammas(V, U) @ U.T

    def subgradient_u(self, V: np.ndarray, U: np.ndarray) -> np.ndarray:
        """An element of ∂_U ‖VU‖_A (c × r): ``Σ_j V^jᵀ Γ_j = Vᵀ Γ`` (unscaled by λ)."""
        return V.T @ self.gammas(V, U)

    def prox_w(self, W: np.ndarray, step: float) -> np.ndarray:
        """Prox of ``step · λ Σ_j ‖W^j‖_F`` in W = VU space (row-block soft-thresholding)."""
        t = step * self.lam
        norms = np.repeat(self.w_block_norms(W), self.modality_sizes)[:, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            scale = np.where(norms > t, 1.0 - t / norms, 0.0)
        return scale * W

    def subdiff_distance_v(
        self, V: np.ndarray, U: np.ndarray, grad: np.ndarray, lam: float | None = None, zero_tol: float = 0.0
    ) -> np.ndarray:
        """Distance of ``-grad`` (d × c) to ``λ ∂_V ‖VU‖_A`` per modality, (m,) array.

        Non-zero blocks have a single subgradient. For a block with ``V^jU = 0`` (norm ≤
        ``zero_tol``, see :meth:`RNorm.subdiff_distance`) the distance is
        ``min_{‖Γ‖_F ≤ 1} ‖grad_j + λ Γ Uᵀ‖_F``, solved exactly by :func:`ball_constrained_lstsq`.
        """
        lam = self.lam if lam is None else lam
        out = np.empty(len(self.modality_sizes))
        support = self.generalized_support(V, U, zero_tol)
        gam_u = self.subgradient_v(V, U)
        for j, g in enumerate(modality_slices(self.modality_sizes)):
            if support[j]:
                out[j] = np.linalg.norm(grad[g] + lam * gam_u[g])
            else:
                _, out[j] = ball_constrained_lstsq(grad[g], U, lam)
        return out

    def generalized_support(self, V: np.ndarray, U: np.ndarray, zero_tol: float = 0.0) -> np.ndarray:
        """Boolean (m,): which blocks ``V^jU`` have Frobenius norm above ``zero_tol``."""
        return self.block_norms(V, U) > zero_tol

    def irls_weights(self, V: np.ndarray, U: np.ndarray, eps: float) -> np.ndarray:
        """Diagonal of D̂ as a (d,) vector: rows g_j are 1/(2‖V^jU‖_F) smoothed (unscaled by λ)."""
        sq = group_sq_norms(V @ U, self.modality_sizes).sum(axis=1)
        return np.repeat(smoothed_inverse_weights(sq, eps), self.modality_sizes)

    def cvxpy(self, W):
        """λ Σ_j ‖W[g_j, :]‖_F as a cvxpy expression, W = VU (Eq. 5)."""
        import cvxpy as cp

        return self.lam * cp.sum(cp.hstack([cp.norm(W[g, :], "fro") for g in modality_slices(self.modality_sizes)]))

    def dual_norm(self, S: np.ndarray) -> float:
        """max_j ‖S^j‖_F: the dual of Σ_j ‖W^j‖_F in W-space."""
        return float(np.sqrt(group_sq_norms(S, self.modality_sizes).sum(axis=1).max()))

    def project_dual_ball(self, Gam: np.ndarray, radius: float | None = None) -> np.ndarray:
        """Each row block Γ_j clipped to Frobenius norm ``radius`` (default λ)."""
        radius = self.lam if radius is None else radius
        return _clip_rows(Gam, np.repeat(self.w_block_norms(Gam), self.modality_sizes)[:, None], radius)

    def fit_zero_block(self, target: np.ndarray, U: np.ndarray, lam: float | None = None) -> tuple[np.ndarray, float]:
        """The Γ of a zero block ``V^jU = 0`` best fitting ``target`` (the minimum-norm
        subgradient problem of docs/mathematics.md §7): :func:`ball_constrained_lstsq`."""
        return ball_constrained_lstsq(target, U, self.lam if lam is None else lam)


def safe_norm(x: np.ndarray, axis: int | None = None) -> np.ndarray | float:
    """Euclidean / Frobenius norm that does not overflow or underflow (scaled by the largest entry)."""
    x = np.asarray(x, dtype=float)
    m = np.max(np.abs(x), axis=axis, keepdims=True, initial=0.0)
    safe = np.where(m > 0, m, 1.0)
    out = np.squeeze(safe, axis=axis) * np.linalg.norm(x / safe, axis=axis) if axis is not None else (
        float(safe.ravel()[0]) * float(np.linalg.norm(x / safe)))
    return out


def ball_constrained_lstsq(A: np.ndarray, U: np.ndarray, lam: float) -> tuple[np.ndarray, float]:
    """Solve ``min ‖A + lam Γ Uᵀ‖_F`` over ``‖Γ‖_F ≤ 1``; return (Γ, minimum).

    This is the per-modality minimum-norm subgradient problem of docs/mathematics.md §7 for a block
    with ``V^jU = 0``. With the thin SVD ``U = P S Qᵀ`` the objective splits into
    ``‖A(I − PPᵀ)‖² + Σ_l ‖a_l + lam s_l γ_l‖²`` (``a_l = A p_l``, ``γ_l = Γ q_l``), whose
    ball-constrained minimiser is ``γ_l = −lam s_l a_l/(lam² s_l² + μ)`` with the
    multiplier μ ≥ 0 found from the monotone secular equation ``Σ ‖γ_l‖² = 1``.

    The secular equation is solved in rescaled form, ``t = lam · s_max``, ``ŝ = lam s/t ∈ (0, 1]``,
    ``μ̂ = μ/t²``: ``‖γ_l‖ = ŝ_l (‖a_l‖/t)/(ŝ_l² + μ̂)``, evaluated as a norm of norms (never
    squaring ``‖a_l‖`` or ``lam s``), so nothing overflows for any finite input; the returned
    Γ is scaled to lie inside the unit ball in floating point.

    Parameters
    ----------
    A : ndarray (d_j, c)
    U : ndarray (c, r)
    lam : float, >= 0
    """
    P, s, Qt = np.linalg.svd(U, full_matrices=False)
    # Directions of U below 1e-14 of its largest singular value are left out: Γ restricted to
    # the others is still feasible, and those directions cannot reduce the residual measurably.
    keep = s > s.max(initial=0.0) * 1e-14 if s.size else np.zeros(0, bool)
    P, s, Qt = P[:, keep], s[keep], Qt[keep]
    AP = A @ P  # (d_j, k): columns a_l
    rest = float(safe_norm(A - AP @ P.T))
    zero = np.zeros((A.shape[0], U.shape[1]))
    t = lam * float(s[0]) if s.size else 0.0
    if lam <= 0 or s.size == 0 or not np.isfinite(t) or t <= 0:
        return zero, float(safe_norm(np.array([rest, float(safe_norm(AP))])))
    s_hat = (lam * s) / t  # in (0, 1]
    a_hat = safe_norm(AP, axis=0) / t  # ‖a_l‖/t (may be inf only if the answer is not representable)

    def gamma_norm(mu_hat: float) -> float:
        return float(safe_norm(s_hat * a_hat / (s_hat**2 + mu_hat)))

    if gamma_norm(0.0) <= 1.0:
        mu_hat = 0.0
    else:
        hi = float(safe_norm(s_hat * a_hat))  # gamma_norm(hi) ≤ 1 since s_hat² + hi ≥ hi
        if not np.isfinite(hi):
            return zero, float("inf")
        while hi > 0 and gamma_norm(0.5 * hi) <= 1.0:
            hi *= 0.5
        lo = 0.5 * hi
        for _ in range(200):  # bisection on a monotone decreasing function, to ~1e-16 relative
            mid = 0.5 * (lo + hi)
            if gamma_norm(mid) > 1.0:
                lo = mid
            else:
                hi = mid
            if hi - lo <= 1e-15 * hi:
                break
        mu_hat = hi
    coef = s_hat / (s_hat**2 + mu_hat) / t  # γ_l = −coef_l a_l, ‖γ_l‖ ≤ 1
    G_tilde = -(AP * coef)
    Gamma = G_tilde @ Qt  # (d_j, r)
    nrm = float(np.linalg.norm(Gamma))
    if nrm > 1.0 - 4 * np.finfo(float).eps:
        Gamma = Gamma * ((1.0 - 4 * np.finfo(float).eps) / nrm)
    resid = AP * (mu_hat / (s_hat**2 + mu_hat))  # a_l + lam s_l γ_l
    return Gamma, float(safe_norm(np.array([rest, float(safe_norm(resid))])))
