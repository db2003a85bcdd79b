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

from .._validation import as_float_matrix, check_numeric_dtype, check_rows
from ..errors import DataError
from .stats import LeastSquaresData


def _width(a: object, name: str, allow_1d: bool = False) -> int:
    """Columns of a batch (1 for a 1-D one where allowed); a malformed batch raises the usual DataError."""
    check_numeric_dtype(a, name)
    shape = np.shape(a)
    if allow_1d and len(shape) == 1:
        return 1
    if len(shape) != 2:
        as_float_matrix(a, name, allow_1d=allow_1d)  # raises, naming the shape
    return int(shape[1])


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
    _buffers: dict[str, np.ndarray] = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        self.gram = np.zeros((self.d, self.d))
        self.xtz = np.zeros((self.d, self.c))
        self.xty = np.zeros((self.d, self.r))
        self.x_sum, self.y_sum, self.z_sum = np.zeros(self.d), np.zeros(self.r), np.zeros(self.c)

    def update(self, X: object, Y: object, Z: object) -> SufficientStatistics:
        """Add one batch of rows, validated like every other entry point.

        float32 and float64 batches are read as they are (a memmap chunk is not copied);
        float32 is widened to float64 one batch at a time, because sums over millions of
        rows in float32 would lose about half the digits of G. The finite check is fused
        into the products: diag(XᵀX) = Σ x² over each column is NaN or inf exactly when a
        column holds a NaN, an inf or a value whose square overflows (all terms are ≥ 0,
        nothing cancels), and likewise ‖Y‖², ‖Z‖², so no separate pass over the batch
        (np.isfinite cost 30 % of a chunk's XᵀX) is needed; only a batch that fails it is
        examined again, to name the problem. A refused batch leaves the sums unchanged.
        """
        X = self._batch(X, "X batch", self.d)
        n = X.shape[0]
        Y = self._batch(Y, "Y batch", self.r, allow_1d=True)
        Z = self._batch(Z, "Z batch", self.c, allow_1d=True)
        check_rows(Y, n, "Y batch")
        check_rows(Z, n, "Z batch")
        # One product for XᵀZ, XᵀY and the column sums of X: [Z | Y | 1] (n × (c + r + 1)).
        right = np.empty((n, self.c + self.r + 1))
        right[:, : self.c], right[:, self.c : self.c + self.r], right[:, -1] = Z, Y, 1.0
        with np.errstate(over="ignore", invalid="ignore"):  # a bad batch is refused below, not warned about
            gram = X.T @ X
            cross = X.T @ right
            zz, yy = float(np.einsum("ij,ij->", Z, Z)), float(np.einsum("ij,ij->", Y, Y))
        if not (np.all(np.isfinite(np.diagonal(gram))) and np.isfinite(zz) and np.isfinite(yy)):
            for a, name in ((X, "X batch"), (Y, "Y batch"), (Z, "Z batch")):
                as_float_matrix(a, name)  # names the NaN or inf
            raise DataError("a batch has entries whose squares overflow float64 (beyond about 1e154); rescale the "
                            "data (e.g. standardise the features)")
        self.n += n
        self.gram += gram
        self.xtz += cross[:, : self.c]
        self.xty += cross[:, self.c : self.c + self.r]
        self.x_sum += cross[:, -1]
        self.zz += zz
        self.yy += yy
        self.y_sum += Y.sum(axis=0)
        self.z_sum += Z.sum(axis=0)
        return self

    def _batch(self, a: object, name: str, width: int, allow_1d: bool = False) -> np.ndarray:
        """A batch as a 2-D float64 array, without copying float64 input and without the
        finite check (fused into :meth:`update`); dtype, shape and emptiness checked here."""
        check_numeric_dtype(a, name)
        arr = a if isinstance(a, np.ndarray) else np.asarray(a)
        if arr.dtype not in (np.float64, np.float32):
            return as_float_matrix(arr, name, allow_1d=allow_1d)  # ints, bools, objects: the general rule
        if allow_1d and arr.ndim == 1:
            arr = arr[:, None]
        if arr.ndim != 2 or arr.size == 0:
            return as_float_matrix(arr, name, allow_1d=allow_1d)  # raises the usual shape / emptiness error
        if arr.shape[1] != width:
            raise DataError(f"{name} has {arr.shape[1]} columns, expected {width} (d = {self.d}, r = {self.r}, "
                            f"c = {self.c})")
        if arr.dtype == np.float64:
            return arr
        # float32: widened into a buffer per argument, reused across batches (a fresh 250 MB
        # array per chunk cost more in page faults than the cast itself).
        buf = self._buffers.get(name)
        if buf is None or buf.shape[0] < arr.shape[0] or buf.shape[1] != arr.shape[1]:
            buf = self._buffers[name] = np.empty(arr.shape)
        out = buf[: arr.shape[0]]
        np.copyto(out, arr)
        return out

    @classmethod
    def from_batches(cls, batches: Iterable[tuple[object, object, object]]) -> SufficientStatistics:
        """One pass over an iterable of (X, Y, Z) row batches."""
        stats = None
        for X, Y, Z in batches:
            if stats is None:  # the widths from the first batch; update() validates every batch
                stats = cls(_width(X, "X batch"), _width(Z, "Z batch", True), _width(Y, "Y batch", True))
            stats.update(X, Y, Z)
        if stats is None:
            raise DataError("no batches: the iterable of (X, Y, Z) row batches was empty")
        stats._buffers.clear()  # the float32 widening buffers (one chunk each) are not kept with the sums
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
