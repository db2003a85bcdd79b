"""The smooth parts of the two convex TRAL steps, on the sufficient statistics only.

Both losses of Eq. (4) are quadratics whose coefficients are G = XᵀX, XᵀZ, XᵀY, ‖Z‖²,
‖Y‖² (docs/mathematics.md §1), so a datafit never sees an n-sized array.

V-step (U fixed):  q(V) = ‖XV − Z‖² + ‖XVU − Y‖² = tr(VᵀGVM) − 2⟨B, V⟩ + c0,
    M = I + UUᵀ,  B = XᵀZ + XᵀYUᵀ,  c0 = ‖Z‖² + ‖Y‖²;  ∇q = 2(GVM − B).
Eq. (3) is the V-step with U = 0 (M = I, B = XᵀZ, and only ‖Z‖² in c0).

U-step (V fixed):  p(U) = ‖XVU − Y‖² = tr(UᵀHU) − 2⟨b, U⟩ + ‖Y‖²,
    H = VᵀGV,  b = VᵀXᵀY;  ∇p = 2(HU − b).

Joint (both blocks):  f(V, U) = ‖XV − Z‖² + ‖XVU − Y‖², the smooth part of Eq. (4)
(:class:`TRALDatafit`), whose partial functions are the two step datafits.

Following skglm (``skglm/datafits/group.py``, ``QuadraticGroup``), a datafit knows its
value, gradients and Lipschitz constants, nothing of the penalty or the solver. Used by
the ``mm`` and ``paper`` solvers (their right-hand sides and system matrices), the
``fast`` solver and the KKT check.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .groups import modality_slices
from .stats import LeastSquaresData


@dataclass(frozen=True, eq=False)
class VStepDatafit:
    """q(V) = tr(VᵀGVM) − 2⟨B, V⟩ + c0, the smooth part of the V-step (module docstring)."""

    G: np.ndarray  # (d, d)
    M: np.ndarray  # (c, c)
    B: np.ndarray  # (d, c)
    c0: float

    @classmethod
    def from_data(cls, data: LeastSquaresData, U: np.ndarray | None) -> VStepDatafit:
        """The V-step at U; ``U=None`` is Eq. (3) (no behaviour term, not even ‖Y‖²)."""
        if U is None:
            return cls(data.gram, np.eye(data.c), data.xtz, data.zz)
        return cls(data.gram, np.eye(data.c) + U @ U.T, data.xtz + data.xty @ U.T, data.zz + data.yy)

    def value(self, V: np.ndarray, GV: np.ndarray | None = None) -> float:
        GV = self.G @ V if GV is None else GV
        # q = ⟨V, GVM⟩ − 2⟨B, V⟩ + c0. Evaluated in this order it loses relative accuracy
        # when q ≪ c0; the solvers only use it for decisions, F itself is Eq. (4) (objective.py).
        return float(np.sum(V * (GV @ self.M)) - 2.0 * np.sum(self.B * V) + self.c0)

    def gradient(self, V: np.ndarray, GV: np.ndarray | None = None) -> np.ndarray:
        GV = self.G @ V if GV is None else GV
        return 2.0 * (GV @ self.M - self.B)

    @cached_property
    def lipschitz(self) -> float:
        """2 λ_max(G) λ_max(M): the Lipschitz constant of ∇q (Hessian 2 M ⊗ G)."""
        return 2.0 * _lmax(self.G) * _lmax(self.M)

    def block_lipschitz(self, modality_sizes: tuple[int, ...]) -> np.ndarray:
        """2 λ_max(G_jj) λ_max(M) per modality: ∇q restricted to the rows g_j."""
        lm = _lmax(self.M)
        return np.array([2.0 * _lmax(self.G[g, g]) * lm for g in modality_slices(modality_sizes)])


@dataclass(frozen=True, eq=False)
class UStepDatafit:
    """p(U) = tr(UᵀHU) − 2⟨b, U⟩ + ‖Y‖², the smooth part of the U-step (module docstring)."""

    H: np.ndarray  # (c, c)
    b: np.ndarray  # (c, r)
    yy: float

    @classmethod
    def from_data(cls, data: LeastSquaresData, V: np.ndarray) -> UStepDatafit:
        GV = data.gram @ V
        return cls(V.T @ GV, V.T @ data.xty, data.yy)

    def value(self, U: np.ndarray) -> float:
        return float(np.sum(U * (self.H @ U)) - 2.0 * np.sum(self.b * U) + self.yy)

    def gradient(self, U: np.ndarray) -> np.ndarray:
        return 2.0 * (self.H @ U - self.b)

    @cached_property
    def lipschitz(self) -> float:
        """2 λ_max(H)."""
        return 2.0 * _lmax(self.H)


@dataclass(frozen=True, eq=False)
class TRALDatafit:
    """f(V, U) = ‖XV − Z‖² + ‖XVU − Y‖² on the sufficient statistics (module docstring).

    Notes
    -----
    ``∇_V f = 2(GV(I + UUᵀ) − XᵀZ − XᵀYUᵀ)``, ``∇_U f = 2(VᵀGVU − VᵀXᵀY)``; the V-gradient
    is ``2 λ_max(G) λ_max(I + UUᵀ)``-Lipschitz for fixed U, the U-gradient
    ``2 λ_max(VᵀGV)``-Lipschitz for fixed V. f is not jointly convex (docs/mathematics.md §3).
    """

    data: LeastSquaresData

    def v_step(self, U: np.ndarray | None) -> VStepDatafit:
        """f(·, U) (``U=None``: the smooth part of Eq. 3)."""
        return VStepDatafit.from_data(self.data, U)

    def u_step(self, V: np.ndarray) -> UStepDatafit:
        """f(V, ·) up to the constant ‖XV − Z‖²."""
        return UStepDatafit.from_data(self.data, V)

    def value(self, V: np.ndarray, U: np.ndarray) -> float:
        return self.v_step(U).value(V)

    def gradient_v(self, V: np.ndarray, U: np.ndarray) -> np.ndarray:
        return self.v_step(U).gradient(V)

    def gradient_u(self, V: np.ndarray, U: np.ndarray) -> np.ndarray:
        return self.u_step(V).gradient(U)

    def lipschitz_v(self, U: np.ndarray) -> float:
        return self.v_step(U).lipschitz

    def lipschitz_u(self, V: np.ndarray) -> float:
        return self.u_step(V).lipschitz


def _lmax(S: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(S)[-1]) if S.size else 0.0
