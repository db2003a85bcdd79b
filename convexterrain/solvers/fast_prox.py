"""The prox of λ1 R + λ2 A_U in the inner loop of the ``fast`` V-step, with its set-up hoisted.

:func:`convexterrain.tral.prox.prox_r_plus_a` is the reference map (prox of the sum
through its dual, accelerated projected gradient on Γ). FISTA calls it once per
iteration with the same U and modality sizes, and profiling a full fit (n = 2000, d = 300,
paper λ) put 60 % of the time in that call, almost all of it in per-call set-up: the
block start indices, ``np.repeat`` of block norms, and the spectral norm of U (an SVD) on
every call. :class:`RPlusAProx` computes those once per V-step and runs the same
iteration on preallocated index arrays; it returns the same (X, Γ) as the reference
(tested in ``tests/solvers/test_fast.py``).
"""

from __future__ import annotations

import numpy as np


class RPlusAProx:
    """prox of ``alpha ‖X‖_R + beta Σ_j ‖X^j U‖_F`` for a fixed U and modality sizes."""

    def __init__(self, U: np.ndarray, sizes: tuple[int, ...]) -> None:
        self.U, self.Ut = U, U.T
        self.starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        self.row_group = np.repeat(np.arange(len(sizes)), sizes)
        self.L = float(np.linalg.norm(U, 2) ** 2)

    def _soft(self, Y: np.ndarray, alpha: float) -> np.ndarray:
        """Block soft-thresholding of every (modality, class) block (prox of alpha R)."""
        norms = np.sqrt(np.add.reduceat(Y * Y, self.starts, axis=0))[self.row_group]
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(norms > alpha, 1.0 - alpha / norms, 0.0) * Y

    def _project(self, Gam: np.ndarray, beta: float) -> np.ndarray:
        """Project every row block Γ_j onto the Frobenius ball of radius beta."""
        norms = np.sqrt(np.add.reduceat((Gam * Gam).sum(axis=1), self.starts))[self.row_group][:, None]
        return np.where(norms > beta, Gam * (beta / np.maximum(norms, 1e-300)), Gam)

    def __call__(self, Y: np.ndarray, alpha: float, beta: float, Gam0: np.ndarray | None = None,
                 tol: float = 1e-13, max_iter: int = 2000) -> tuple[np.ndarray, np.ndarray]:
        """(X, Γ): the prox at Y and its dual variable, as ``prox_r_plus_a`` computes them."""
        d, r = Y.shape[0], self.U.shape[1]
        if beta <= 0 or self.L == 0:
            return self._soft(Y, alpha), np.zeros((d, r))
        Gam = np.zeros((d, r)) if Gam0 is None else self._project(Gam0, beta)
        step, Z, t = 1.0 / self.L, Gam.copy(), 1.0
        thresh = tol * max(beta, 1e-300)
        for _ in range(max_iter):
            XU = self._soft(Y - Z @ self.Ut, alpha) @ self.U
            Gam_new = self._project(Z + step * XU, beta)
            t_new = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
            diff = Gam_new - Gam
            # Restart the momentum when it points against the ascent direction (O'Donoghue–Candès).
            if np.vdot(diff, XU) < 0:
                Z, t_new = Gam_new, 1.0
            else:
                Z = Gam_new + ((t - 1.0) / t_new) * diff
            Gam, t = Gam_new, t_new
            if np.sqrt(np.vdot(diff, diff)) <= thresh:
                break
        return self._soft(Y - Gam @ self.Ut, alpha), Gam
