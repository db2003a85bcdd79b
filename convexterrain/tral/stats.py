"""Least-squares data in raw or compressed (thin-QR) form (docs/mathematics.md §1).

Every TRAL loss is ``‖A V − Bz‖² + cz`` and ``‖A V U − By‖² + cy`` for one of two
equivalent data sets:

* raw: ``A = X`` (n × d), ``Bz = Z``, ``By = Y``, ``cz = cy = 0``;
* compressed: ``X = QR`` (thin QR), ``A = R`` (k × d, k = min(n, d)), ``Bz = QᵀZ``,
  ``By = QᵀY``, ``cz = ‖Z − QQᵀZ‖²``, ``cy = ‖Y − QQᵀY‖²``.

The identity ``‖XV − Z‖² = ‖RV − QᵀZ‖² + ‖(I − QQᵀ)Z‖²`` holds for every V because
``XV`` lies in the range of Q, so the compressed form is exact, and its size does not
grow with n. The QR route is used rather than the Gram matrix ``XᵀX`` because it does
not square the condition number of X.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .._validation import as_float_matrix, as_one_hot, check_magnitude, check_rows
from ..errors import DataError

#: Largest working memory of the thin QR by default: 2 GiB, the same budget as the solvers'
#: dense systems (``solvers.linalg.DENSE_MEMORY_BUDGET``, which this layer cannot import).
QR_MEMORY_BUDGET = 2 * 2**30


def qr_bytes(n: int, d: int) -> int:
    """Bytes of the arrays a thin QR of an n × d float64 X holds at once.

    LAPACK's geqrf works on a Fortran-ordered copy of X (n·d), ``mode="reduced"`` then
    forms Q (n·k) and R (k·d), k = min(n, d); the input X itself is the caller's.
    """
    k = min(n, d)
    return 8 * (n * d + n * k + k * d)


@dataclass(frozen=True, eq=False)
class LeastSquaresData:
    """The matrices of the two TRAL losses, raw or compressed (see module docstring)."""

    A: np.ndarray
    Bz: np.ndarray
    By: np.ndarray
    cz: float
    cy: float
    n_samples: int
    form: str

    @classmethod
    def raw(cls, X: np.ndarray, Y: np.ndarray, Z: np.ndarray, *, validated: bool = False) -> LeastSquaresData:
        """``validated=True``: X, Y, Z already passed :func:`check_arrays` (not repeated)."""
        X, Y, Z = (X, Y, Z) if validated else check_arrays(X, Y, Z)
        return cls(X, Z, Y, 0.0, 0.0, X.shape[0], "raw")

    @classmethod
    def compressed(cls, X: np.ndarray, Y: np.ndarray, Z: np.ndarray, *, validated: bool = False,
                   memory_budget: float = QR_MEMORY_BUDGET) -> LeastSquaresData:
        """Thin-QR compression of (X, Y, Z); ``validated=True``: X, Y, Z already passed
        :func:`check_arrays` (not repeated).

        Raises
        ------
        DataError
            When the factorisation's working arrays would exceed ``memory_budget`` bytes
            (:func:`qr_bytes`); the message points to the chunked path, which needs O(d²).
        """
        X, Y, Z = (X, Y, Z) if validated else check_arrays(X, Y, Z)
        need = qr_bytes(*X.shape)
        if need > memory_budget:
            n, d = X.shape
            raise DataError(
                f"the thin QR of X ({n} x {d}) needs about {need / 2**30:.2f} GiB, above the memory budget of "
                f"{memory_budget / 2**30:.2f} GiB; accumulate the sufficient statistics in row chunks instead "
                f"(TRALProblem(SufficientStatistics.from_arrays(X, Y, Z).least_squares_data(), sizes, lam1, lam2), "
                f"convexterrain.tral.chunked: O(d^2) memory, X may be a numpy memmap), or raise memory_budget")
        Q, R = np.linalg.qr(X, mode="reduced")  # Q (n, k), R (k, d), k = min(n, d)
        QtZ, QtY = Q.T @ Z, Q.T @ Y
        # The residual constants are computed from the projected-out part directly,
        # not as ‖Z‖² − ‖QᵀZ‖², which would cancel catastrophically when Z ≈ QQᵀZ.
        cz = float(np.sum((Z - Q @ QtZ) ** 2))
        cy = float(np.sum((Y - Q @ QtY) ** 2))
        return cls(R, QtZ, QtY, cz, cy, X.shape[0], "compressed")

    def without_controls(self) -> LeastSquaresData:
        """The same data with Y = 0 (Eq. 3's data: no behaviour term), sharing this factorisation."""
        return LeastSquaresData(self.A, self.Bz, np.zeros((self.A.shape[0], 1)), self.cz, 0.0, self.n_samples,
                                self.form)

    @property
    def d(self) -> int:
        return self.A.shape[1]

    @property
    def c(self) -> int:
        return self.Bz.shape[1]

    @property
    def r(self) -> int:
        return self.By.shape[1]

    @cached_property
    def gram(self) -> np.ndarray:
        """G = XᵀX = AᵀA (d × d)."""
        return self.A.T @ self.A

    @cached_property
    def xtz(self) -> np.ndarray:
        """XᵀZ = AᵀBz (d × c)."""
        return self.A.T @ self.Bz

    @cached_property
    def xty(self) -> np.ndarray:
        """XᵀY = AᵀBy (d × r)."""
        return self.A.T @ self.By

    @cached_property
    def zz(self) -> float:
        """‖Z‖²_F."""
        return float(np.sum(self.Bz**2) + self.cz)

    @cached_property
    def yy(self) -> float:
        """‖Y‖²_F."""
        return float(np.sum(self.By**2) + self.cy)


def check_arrays(
    X: object, Y: object | None, Z: object | None, *, z_labels: bool = False, c: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The validation of the least-squares data (finite numbers, matching rows, magnitudes that
    can be squared): once per entry point; the layers below take the result on trust.

    ``z_labels``: a 1-D Z holds terrain labels (one-hot encoded) rather than one column.
    A missing Y is one zero column; a missing Z is ``c`` zero columns (the U-step has no Z).
    """
    X = as_float_matrix(X, "X")
    n = X.shape[0]
    Y = np.zeros((n, 1)) if Y is None else as_float_matrix(Y, "Y", allow_1d=True)
    if Z is None:
        if c is None:
            raise DataError("Z is missing and the number of classes c is not given")
        Z = np.zeros((n, int(c)))
    else:
        Z = as_one_hot(Z, n) if z_labels else as_float_matrix(Z, "Z", allow_1d=True)
    check_rows(Y, X.shape[0], "Y")
    check_rows(Z, X.shape[0], "Z")
    for name, a in (("X", X), ("Y", Y), ("Z", Z)):
        check_magnitude(a, name)
    return X, Y, Z
