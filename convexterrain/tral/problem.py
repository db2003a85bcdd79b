"""``TRALProblem``: Eq. (4) as data. Every solver takes one and returns a ``SolverResult``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validation import check_modality_sizes
from .datafit import TRALDatafit
from .objective import ObjectiveTerms, check_lambdas, objective_terms
from .penalties import ANorm, RNorm
from .stats import LeastSquaresData


@dataclass(frozen=True, eq=False)
class TRALProblem:
    """min_{V,U} ‖XV − Z‖² + ‖XVU − Y‖² + λ1 ‖V‖_R + λ2 ‖VU‖_A   (Eq. 4).

    Parameters
    ----------
    data : LeastSquaresData
        Raw or compressed least-squares data (``LeastSquaresData.compressed`` by default
        in :meth:`from_arrays`; both give the same F to rounding).
    modality_sizes : tuple of int
    lam1, lam2 : float
    """

    data: LeastSquaresData
    modality_sizes: tuple[int, ...]
    lam1: float
    lam2: float

    @classmethod
    def from_arrays(
        cls,
        X: object,
        Y: object,
        Z: object,
        modality_sizes: Sequence[int],
        lam1: float,
        lam2: float,
        form: str = "compressed",
        *,
        validated: bool = False,
    ) -> TRALProblem:
        """Validate the arrays (unless ``validated``: they passed :func:`~.stats.check_arrays`),
        the sizes and the λ's, and compute the least-squares data once."""
        if form not in ("compressed", "raw"):
            raise ValueError(f"form must be 'compressed' or 'raw', got {form!r}")
        build = LeastSquaresData.compressed if form == "compressed" else LeastSquaresData.raw
        data = build(X, Y, Z, validated=validated)
        sizes = check_modality_sizes(modality_sizes, data.d)
        check_lambdas(lam1, lam2)
        return cls(data, sizes, float(lam1), float(lam2))

    @property
    def shape(self) -> tuple[int, int, int]:
        """(d, c, r)."""
        return self.data.d, self.data.c, self.data.r

    @property
    def datafit(self) -> TRALDatafit:
        """The smooth part ‖XV − Z‖² + ‖XVU − Y‖² (its value, gradients, Lipschitz constants)."""
        return TRALDatafit(self.data)

    @property
    def r_norm(self) -> RNorm:
        """The penalty λ1 ‖V‖_R (Eq. 2)."""
        return RNorm(self.modality_sizes, self.lam1)

    @property
    def a_norm(self) -> ANorm:
        """The penalty λ2 ‖VU‖_A (Eq. 5)."""
        return ANorm(self.modality_sizes, self.lam2)

    def terms(self, V: np.ndarray, U: np.ndarray) -> ObjectiveTerms:
        return objective_terms(V, U, self.data, self.modality_sizes, self.lam1, self.lam2)

    def objective(self, V: np.ndarray, U: np.ndarray) -> float:
        """F(V, U), Eq. (4)."""
        return self.terms(V, U).total
