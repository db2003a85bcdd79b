"""Sufficient statistics accumulated over row batches: X never has to be in memory whole.

Every TRAL problem depends on the data only through n, G = XᵀX, XᵀZ, XᵀY, ‖Z‖², ‖Y‖²
(docs/mathematics.md §1) and, for the intercept, the column sums of X, Y, Z. They are
sums over rows, so one pass over any iterator of row batches (or a numpy memmap read in
chunks) produces them exactly, in O(d²) memory whatever n is.

:meth:`SufficientStatistics.least_squares_data` turns them into the
:class:`~convexterrain.tral.stats.LeastSquaresData` every solver takes, with a square
factor A (AᵀA = G) in place of X: ``‖XV − Z‖² = ‖AV − Bz‖² + cz`` for every V, with
Bz = A⁻ᵀXᵀZ and cz = ‖Z‖² − ‖Bz‖². The constant is formed by a subtraction, so it
carries an absolute rounding error of about 1e-16·‖Z‖²; it does not depend on V and
therefore changes no minimiser, gap or zero pattern, only the last digits of F.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from .._validation import as_float_matrix, check_rows
from ..errors import DataError
from .stats import LeastSquaresData


@dataclass(eq=False)
class SufficientStatistics:
    """Running sums over rows of (X, Y, Z); see the module docstring."""

    d: int
    c: int
    r: int
    n: int = 0
    gram: np.ndarray = field(init=False)
    xtz: np.ndarray = field(init=False)
    xty: np.ndarray = field(init=False)
    zz: float = 0.0
    yy: float = 0.0
    x_sum: np.ndarray = field(init=False)
    y_sum: np.ndarray = field(init=False)
    z_sum: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.gram = np.zeros((self.d, self.d))
        self.xtz = np.zeros((self.d, self.c))
        self.xty = np.zeros((self.d, self.r))
        self.x_sum, self.y_sum, self.z_sum = np.zeros(self.d), np.zeros(self.r), np.zeros(self.c)

    def update(self, X: object, Y: object, Z: object) -> SufficientStatistics:
        """Add one batch of rows (validated like every other entry point)."""
        X = as_float_matrix(X, "X batch")
        Y = as_float_matrix(Y, "Y batch", allow_1d=True)
        Z = as_float_matrix(Z, "Z batch", allow_1d=True)
        check_rows(Y, X.shape[0], "Y batch")
        check_rows(Z, X.shape[0], "Z batch")
        if X.shape[1] != self.d or Z.shape[1] != self.c or Y.shape[1] != self.r:
            raise DataError(
                f"batch shapes X {X.shape}, Y {Y.shape}, Z {Z.shape} do not match "
                f"d = {self.d}, r = {self.r}, c = {self.c}"
            )
        self.n += X.shape[0]
        self.gram += X.T @ X
        self.xtz += X.T @ Z
        self.xty += X.T @ Y
        self.zz += float(np.sum(Z * Z))
        self.yy += float(np.sum(Y * Y))
        self.x_sum += X.sum(axis=0)
        self.y_sum += Y.sum(axis=0)
        self.z_sum += Z.sum(axis=0)
        return self

    @classmethod
    def from_batches(cls, batches: Iterable[tuple[object, object, object]]) -> SufficientStatistics:
        """One pass over an iterable of (X, Y, Z) row batches."""
        stats = None
        for X, Y, Z in batches:
            X = as_float_matrix(X, "X batch")
            Y = as_float_matrix(Y, "Y batch", allow_1d=True)
            Z = as_float_matrix(Z, "Z batch", allow_1d=True)
            if stats is None:
                stats = cls(X.shape[1], Z.shape[1], Y.shape[1])
            stats.update(X, Y, Z)
        if stats is None:
            raise DataError("no batches: the iterable of (X, Y, Z) row batches was empty")
        return stats

    @classmethod
    def from_arrays(cls, X: np.ndarray, Y: np.ndarray, Z: np.ndarray, chunk_rows: int = 65_536,
                    progress: bool = False) -> SufficientStatistics:
        """Chunked pass over arrays that may be numpy memmaps (only one chunk is read at a time)."""
        if chunk_rows < 1:
            raise DataError(f"chunk_rows must be >= 1, got {chunk_rows}")
        n = X.shape[0]
        if Y.shape[0] != n or Z.shape[0] != n:
            raise DataError(f"X, Y, Z must have the same number of rows, got {X.shape[0]}, {Y.shape[0]}, {Z.shape[0]}")
        starts = range(0, n, chunk_rows)
        if progress:
            from tqdm import tqdm

            starts = tqdm(starts, desc="sufficient statistics", unit="chunk")
        return cls.from_batches((X[a : a + chunk_rows], Y[a : a + chunk_rows], Z[a : a + chunk_rows]) for a in starts)

    def centred(self) -> SufficientStatistics:
        """The statistics of the column-centred data (the estimator's intercept, §2)."""
        if self.n == 0:
            raise DataError("no rows accumulated")
        out = SufficientStatistics(self.d, self.c, self.r, self.n)
        xm, ym, zm = self.x_sum / self.n, self.y_sum / self.n, self.z_sum / self.n
        out.gram = self.gram - self.n * np.outer(xm, xm)
        out.xtz = self.xtz - self.n * np.outer(xm, zm)
        out.xty = self.xty - self.n * np.outer(xm, ym)
        out.zz = self.zz - self.n * float(zm @ zm)
        out.yy = self.yy - self.n * float(ym @ ym)
        return out

    def least_squares_data(self) -> LeastSquaresData:
        """Square-factor least-squares data with AᵀA = G (module docstring)."""
        if self.n == 0:
            raise DataError("no rows accumulated")
        G = 0.5 * (self.gram + self.gram.T)
        try:
            L = scipy.linalg.cholesky(G, lower=True, check_finite=False)
            piv = np.abs(np.diag(L))
            if piv.min() <= 1e-7 * piv.max():
                raise np.linalg.LinAlgError("near-singular")
            A = L.T
            Bz = scipy.linalg.solve_triangular(L, self.xtz, lower=True, check_finite=False)
            By = scipy.linalg.solve_triangular(L, self.xty, lower=True, check_finite=False)
        except np.linalg.LinAlgError:
            # Singular G (d > n, or collinear features): A = Λ^{1/2} Qᵀ on the range of G;
            # XᵀZ lies in that range, so the identity of the module docstring still holds.
            w, Q = np.linalg.eigh(G)
            keep = w > max(float(w.max(initial=0.0)), 0.0) * 1e-12
            sq = np.sqrt(w[keep])
            A = sq[:, None] * Q[:, keep].T
            Bz = (Q[:, keep].T @ self.xtz) / sq[:, None]
            By = (Q[:, keep].T @ self.xty) / sq[:, None]
        cz = max(self.zz - float(np.sum(Bz * Bz)), 0.0)
        cy = max(self.yy - float(np.sum(By * By)), 0.0)
        return LeastSquaresData(A, Bz, By, cz, cy, self.n, "statistics")
