"""The two group norms of TRAL: the R-norm (Eq. 2) and the A-norm (Eq. 5).

Both are given the same verbs, after the penalties of skglm: ``value``, ``block_norms``,
``subgradient`` (one element of the subdifferential), ``prox`` where a closed form
exists, ``subdiff_distance`` (per-block distance of a negative gradient to the scaled
subdifferential: zero exactly at a block-wise optimum) and ``generalized_support``.
Solvers and certificates call these and nothing else, so the formulas live in one place.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .groups import group_sq_norms, modality_slices


@dataclass(frozen=True)
class RNorm:
    r"""The R-norm of Eq. (2): :math:`\|V\|_R = \sum_{i=1}^c \sum_{j=1}^m \|v_i^j\|_2`.

    ``v_i^j = V[g_j, i]`` is the block of terrain type i's weights on modality j. The
    norm separates over the c·m blocks, so it is a group lasso with one group per
    (modality, class) pair.

    Notes
    -----
    Subdifferential: block (j, i) is ``v/‖v‖`` where ``v ≠ 0`` and the unit ball at 0.
    Prox of ``t·‖·‖_R``: block soft-thresholding ``v ↦ max(0, 1 − t/‖v‖) v``.
    """

    modality_sizes: tuple[int, ...]

    def block_norms(self, V: np.ndarray) -> np.ndarray:
        """‖v_i^j‖ as an (m, c) array (row j: modality, column i: terrain)."""
        return np.sqrt(group_sq_norms(V, self.modality_sizes))

    def value(self, V: np.ndarray) -> float:
        return float(self.block_norms(V).sum())

    def subgradient(self, V: np.ndarray) -> np.ndarray:
        """The subgradient with blocks ``v/‖v‖`` and 0 at zero blocks (d × c)."""
        norms = np.repeat(self.block_norms(V), self.modality_sizes, axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(norms > 0, V / norms, 0.0)

    def prox(self, V: np.ndarray, step: float) -> np.ndarray:
        """Proximal operator of ``step · ‖·‖_R`` (block soft-thresholding)."""
        norms = np.repeat(self.block_norms(V), self.modality_sizes, axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            scale = np.where(norms > step, 1.0 - step / norms, 0.0)
        return scale * V

    def subdiff_distance(self, V: np.ndarray, grad: np.ndarray, lam: float, zero_tol: float = 0.0) -> np.ndarray:
        """Distance of ``-grad`` to ``lam · ∂‖V‖_R`` per block, as an (m, c) array.

        ``grad`` is the gradient of the smooth part at V. A non-zero block has the single
        subgradient ``lam v/‖v‖``; a zero block has the ball of radius ``lam``. Blocks of
        norm ≤ ``zero_tol`` are treated as zero: interior-point and IRLS solutions leave
        "zero" blocks at ~1e-10, where ``v/‖v‖`` is a direction of rounding noise.
        """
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


@dataclass(frozen=True)
class ANorm:
    r"""The A-norm of Eq. (5): :math:`\|VU\|_A = \sum_{j=1}^m \|V^j U\|_F`.

    ``V^j = V[g_j, :]`` is modality j's block of rows. As a function of W = VU it is a
    group lasso over row blocks of W; as a function of V (U fixed) or of U (V fixed) it is
    a convex composition of a norm with a linear map.

    Notes
    -----
    With ``Γ_j = V^jU/‖V^jU‖_F`` (any ``‖Γ_j‖_F ≤ 1`` where ``V^jU = 0``), the
    subdifferentials are ``∂_V = {[Γ_j Uᵀ]_j}`` and ``∂_U = {Σ_j V^jᵀ Γ_j}``
    (docs/mathematics.md §7). The prox in W-space is row-block soft-thresholding; in V-space for a
    general U it has no closed form.
    """

    modality_sizes: tuple[int, ...]

    def block_norms(self, V: np.ndarray, U: np.ndarray) -> np.ndarray:
        """‖V^j U‖_F as an (m,) array."""
        return np.sqrt(group_sq_norms(V @ U, self.modality_sizes).sum(axis=1))

    def value(self, V: np.ndarray, U: np.ndarray) -> float:
        return float(self.block_norms(V, U).sum())

    def gammas(self, V: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Stacked ``Γ_j`` (d × r): ``V^jU/‖V^jU‖_F`` per block, 0 at zero blocks."""
        W = V @ U
        norms = np.repeat(self.block_norms(V, U), self.modality_sizes)[:, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(norms > 0, W / norms, 0.0)

    def subgradient_v(self, V: np.ndarray, U: np.ndarray) -> np.ndarray:
        """An element of ∂_V ‖VU‖_A (d × c): ``[Γ_j Uᵀ]_j``."""
        return self.gammas(V, U) @ U.T

    def subgradient_u(self, V: np.ndarray, U: np.ndarray) -> np.ndarray:
        """An element of ∂_U ‖VU‖_A (c × r): ``Σ_j V^jᵀ Γ_j = Vᵀ Γ``."""
        return V.T @ self.gammas(V, U)

    def prox_w(self, W: np.ndarray, step: float) -> np.ndarray:
        """Prox of ``step · Σ_j ‖W^j‖_F`` in W = VU space (row-block soft-thresholding)."""
        norms = np.repeat(np.sqrt(group_sq_norms(W, self.modality_sizes).sum(axis=1)), self.modality_sizes)[:, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            scale = np.where(norms > step, 1.0 - step / norms, 0.0)
        return scale * W

    def subdiff_distance_v(
        self, V: np.ndarray, U: np.ndarray, grad: np.ndarray, lam: float, zero_tol: float = 0.0
    ) -> np.ndarray:
        """Distance of ``-grad`` (d × c) to ``lam · ∂_V ‖VU‖_A`` per modality, (m,) array.

        Non-zero blocks have a single subgradient. For a block with ``V^jU = 0`` (norm ≤
        ``zero_tol``, see :meth:`RNorm.subdiff_distance`) the distance is
        ``min_{‖Γ‖_F ≤ 1} ‖grad_j + lam Γ Uᵀ‖_F``, solved exactly by
        :func:`ball_constrained_lstsq`.
        """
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
