"""The smooth part of a TRAL block step as a quadratic, and its exact excess over its minimum.

Both convex block steps of Eq. (4) have the form

    f(X) = ‖D X M^{1/2}‖²-type quadratic + linear,   Hessian 2 (M ⊗ DᵀD),

with D = A (the least-squares design, k × d) and M = I + UUᵀ for the V-step, and D = AV,
M = I for the U-step (docs/mathematics.md §7). For a dual candidate S the certificate needs

    q(X) + ⟨S, X⟩ − inf_X' [q(X') + ⟨S, X'⟩] = ⟨E, (DᵀD)⁺ E M⁻¹⟩,   E = (∇q(X) + S)/2,

which is finite only when S (hence E) lies in the range of DᵀD. :class:`Spectral` holds
the thin SVD of D that evaluates this without forming (DᵀD)⁻¹ (so the condition number
of X is not squared) and splits any matrix into its range and null-space parts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Spectral:
    """Thin SVD ``D = P diag(s) Qt`` of a design matrix, truncated at its numerical rank.

    Attributes
    ----------
    s : (l,) singular values above ``rank_tol``; Qt : (l, p) right singular vectors.
    p : number of columns of D; rank_tol : the truncation threshold used.

    Notes
    -----
    Directions with σ ≤ ``rank_tol = σ_max · max(k, p) · eps`` (numpy's matrix-rank
    rule) are treated as exact null directions of DᵀD. On them q is constant to
    rounding, so the dual candidate's component there is moved to the null-space part,
    which the certificates pay for explicitly (see :mod:`.certificates`).
    """

    s: np.ndarray
    Qt: np.ndarray
    p: int
    rank_tol: float

    @classmethod
    def of(cls, D: np.ndarray) -> Spectral:
        _, s, Qt = np.linalg.svd(D, full_matrices=False)
        tol = float(s.max(initial=0.0) * max(D.shape) * np.finfo(float).eps)
        keep = s > tol
        return cls(s[keep], Qt[keep], D.shape[1], tol)

    @property
    def rank(self) -> int:
        return int(self.s.size)

    @property
    def full_rank(self) -> bool:
        """Whether DᵀD is non-singular (every direction is curved)."""
        return self.rank == self.p

    @property
    def lambda_min(self) -> float:
        """Smallest eigenvalue of DᵀD: σ_min² if non-singular, else 0."""
        return float(self.s[-1] ** 2) if self.full_rank and self.rank else 0.0

    def range_part(self, X: np.ndarray) -> np.ndarray:
        """Orthogonal projection of the columns of X (p × ·) onto range(DᵀD)."""
        if self.full_rank:
            return X
        return self.Qt.T @ (self.Qt @ X)

    def excess(self, E: np.ndarray, Minv: np.ndarray | None = None) -> float:
        """``⟨E, (DᵀD)⁺ E M⁻¹⟩`` for E in range(DᵀD) (its null part is ignored).

        Computed as ``⟨H, H M⁻¹⟩`` with ``H = diag(1/s) Qt E``: one division by σ, not σ².
        """
        H = (self.Qt @ E) / self.s[:, None]
        HM = H if Minv is None else H @ Minv
        return float(max(np.sum(H * HM), 0.0))
