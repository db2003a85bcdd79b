"""The TRAL objective, Eq. (4): the one function every solver and every check calls.

    F(V, U) = ‖XV − Z‖²_F + ‖XVU − Y‖²_F + λ1 ‖V‖_R + λ2 ‖VU‖_A

with raw sums of squares (no 1/n), exactly as printed. Eq. (4) writes ``λ1 ‖V‖_C``: a
typo for the R-norm of Eq. (2), which is what Eq. (3) and Sec. III-A define (docs/mathematics.md §2).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from .._validation import as_float_matrix, check_modality_sizes
from ..errors import DataError
from .penalties import ANorm, RNorm
from .stats import LeastSquaresData


@dataclass(frozen=True)
class ObjectiveTerms:
    """Per-term breakdown of Eq. (4)."""

    representation_loss: float  # ‖XV − Z‖²_F
    behavior_loss: float  # ‖XVU − Y‖²_F
    r_norm: float  # ‖V‖_R (Eq. 2)
    a_norm: float  # ‖VU‖_A (Eq. 5)
    lam1: float
    lam2: float

    @property
    def total(self) -> float:
        return self.representation_loss + self.behavior_loss + self.lam1 * self.r_norm + self.lam2 * self.a_norm

    def as_dict(self) -> dict[str, float]:
        return {**asdict(self), "total": self.total}


def objective_terms(
    V: np.ndarray, U: np.ndarray, data: LeastSquaresData, modality_sizes: Sequence[int], lam1: float, lam2: float
) -> ObjectiveTerms:
    """Eq. (4) term by term on raw or compressed data (no validation: internal hot path)."""
    sizes = tuple(modality_sizes)
    AV = data.A @ V
    rep = float(np.sum((AV - data.Bz) ** 2) + data.cz)
    beh = float(np.sum((AV @ U - data.By) ** 2) + data.cy)
    return ObjectiveTerms(rep, beh, RNorm(sizes).norm(V), ANorm(sizes).norm(V, U), float(lam1), float(lam2))


def check_lambdas(lam1: float, lam2: float | None = None) -> None:
    for name, lam in (("lam1", lam1), ("lam2", lam2)):
        if lam is None:
            continue
        if not isinstance(lam, int | float | np.integer | np.floating) or isinstance(lam, bool) or not (
            np.isfinite(lam) and lam >= 0
        ):
            raise DataError(f"{name} must be a finite number >= 0, got {lam!r}")


def check_block(a: object, name: str, shape: tuple[int, int], dims: str = "") -> np.ndarray:
    """A V or U argument of the given shape (1-D accepted as one column)."""
    m = as_float_matrix(a, name, allow_1d=True)
    if m.shape != shape:
        raise DataError(f"{name} must have shape {dims + ' = ' if dims else ''}{shape}, got {m.shape}")
    return m


def check_vu(V: object, U: object, d: int, c: int, r: int) -> tuple[np.ndarray, np.ndarray]:
    """Validate V (d × c) and U (c × r) against the data dimensions."""
    V = check_block(V, "V", (d, c), "(d, c)")
    return V, (None if U is None else check_block(U, "U", (c, r), "(c, r)"))


def tral_objective_terms(
    V: object,
    U: object,
    X: object,
    Y: object,
    Z: object,
    modality_sizes: Sequence[int],
    lam1: float,
    lam2: float,
) -> ObjectiveTerms:
    """Validated Eq. (4) with its per-term breakdown; see :func:`tral_objective`."""
    data = LeastSquaresData.raw(X, Y, Z)
    sizes = check_modality_sizes(modality_sizes, data.d)
    check_lambdas(lam1, lam2)
    V, U = check_vu(V, U, data.d, data.c, data.r)
    return objective_terms(V, U, data, sizes, lam1, lam2)


def tral_objective(
    V: object,
    U: object,
    X: object,
    Y: object,
    Z: object,
    modality_sizes: Sequence[int],
    lam1: float,
    lam2: float,
) -> float:
    """F(V, U) of Eq. (4), exactly, with no intercept.

    Parameters
    ----------
    V : (d, c) representation weights; U : (c, r) apprenticeship weights.
    X : (n, d) features; Y : (n, r) or (n,) controls; Z : (n, c) one-hot terrain.
    modality_sizes : sizes d_1..d_m summing to d.
    lam1, lam2 : the weights of the R-norm (Eq. 2) and A-norm (Eq. 5), >= 0.

    Returns
    -------
    float
    """
    return tral_objective_terms(V, U, X, Y, Z, modality_sizes, lam1, lam2).total
