"""The ``fast`` solver: exact zero blocks, certified stopping, sufficient statistics only.

Method. Eq. (4) is biconvex (docs/mathematics.md §3), so the solver alternates the two
convex block steps, as ``mm`` and ``alternating`` do, but solves each one with a
first-order method that produces exact zeros and stops on a duality gap:

* V-step (and Eq. 3): exact block coordinate descent with Anderson extrapolation when
  λ2 = 0, accelerated proximal gradient with the exact prox of λ1 R + λ2 A when λ2 > 0
  (:mod:`.fast_vstep`, which says why);
* U-step: ADMM on W_j = V^jU (:mod:`.fast_ustep`).

Everything works on G = XᵀX, XᵀZ, XᵀY, ‖Z‖², ‖Y‖² (:mod:`convexterrain.tral.datafit`):
after one pass over the data (or the chunked accumulation of
:mod:`convexterrain.tral.chunked`) nothing costs more with n. G is factorised once per fit.

Stopping. The outer loop ends when (V, U) is a certified partial optimum: the V-step gap
at (V, U) and the U-step gap at U are both ≤ ``tol · max(1, |F|)``. Each inner step is
solved to that tolerance too. The result's ``certificate`` holds both gaps; the
verification suite's ``certify_*`` functions check them independently in the tests.
"""

from __future__ import annotations

import numpy as np

from ..errors import DataError, SolverError
from ..tral.datafit import UStepDatafit, VStepDatafit
from ..tral.problem import TRALProblem
from ..tral.stats import LeastSquaresData
from .base import Solver, StepInterrupted
from .fast_gap import Gap, u_step_gap, v_step_gap
from .fast_ustep import solve_u_step
from .fast_vstep import StepResult, VStepState, solve_v_step
from .result import SolverResult

DEFAULT_TOL = 1e-6


def representation_step(
    data: LeastSquaresData, sizes: tuple[int, ...], lam1: float, *, rtol: float = DEFAULT_TOL,
    V0: np.ndarray | None = None, max_iter: int = 10_000, state: VStepState | None = None,
) -> StepResult:
    """Eq. (3) (Eq. 1 when λ1 = 0) to a relative duality gap ≤ ``rtol``."""
    df = VStepDatafit.from_data(data, None)
    state = VStepState.build(df.G, sizes) if state is None else state
    V0 = np.zeros((data.d, data.c)) if V0 is None else V0
    return solve_v_step(df, state, sizes, lam1, 0.0, None, V0, rtol=rtol, max_iter=max_iter)


def v_step(
    data: LeastSquaresData, sizes: tuple[int, ...], lam1: float, lam2: float, U: np.ndarray, *,
    rtol: float = DEFAULT_TOL, V0: np.ndarray | None = None, max_iter: int = 10_000,
    state: VStepState | None = None,
) -> StepResult:
    """min_V F(V, U) to a relative duality gap ≤ ``rtol``."""
    df = VStepDatafit.from_data(data, U)
    state = VStepState.build(df.G, sizes) if state is None else state
    V0 = np.zeros((data.d, data.c)) if V0 is None else V0
    return solve_v_step(df, state, sizes, lam1, lam2, U, V0, rtol=rtol, max_iter=max_iter)


def u_step(
    data: LeastSquaresData, sizes: tuple[int, ...], lam2: float, V: np.ndarray, *,
    rtol: float = DEFAULT_TOL, U0: np.ndarray | None = None, max_iter: int = 20_000,
) -> StepResult:
    """min_U F(V, U) to a relative duality gap ≤ ``rtol``."""
    U0 = np.zeros((V.shape[1], data.r)) if U0 is None else U0
    return solve_u_step(UStepDatafit.from_data(data, V), V, sizes, lam2, U0, rtol=rtol, max_iter=max_iter)


class Fast(Solver):
    """Alternate certified V- and U-steps until (V, U) is a certified partial optimum.

    Parameters
    ----------
    tol : relative duality gap of both block steps at which to stop (default 1e-6).
    inner_max_iter : iteration limit of each block step.
    state : factorisations of G from an earlier fit on the same data (λ paths reuse it).
    **options : the other shared options of :class:`~convexterrain.solvers.base.Solver`.

    The result's ``converged`` is true iff both gaps met ``tol``; ``certificate`` holds
    them. When a block step hits ``inner_max_iter`` the loop stops with status
    ``"inner_max_iter: ..."`` and the last certified point.
    """

    name = "fast"
    monotone = True
    decrease_rtol = 1e-9
    default_tol = DEFAULT_TOL
    default_max_iter = 500

    def __init__(self, *, inner_max_iter: int = 10_000, state: VStepState | None = None, **options: object) -> None:
        self.inner_max_iter, self.state = inner_max_iter, state
        super().__init__(**options)

    def check(self) -> None:
        super().check()
        if self.tol <= 0:
            raise DataError(f"tol must be > 0 for the fast solver (it stops on a relative duality gap), "
                            f"got {self.tol!r}")

    def setup(self, problem: TRALProblem) -> None:
        self._state = VStepState.build(problem.data.gram, problem.modality_sizes) if self.state is None else self.state
        # No gap is measured before the first step (a run with max_iter = 0 certifies nothing).
        self._vgap = self._ugap = Gap(float("inf"), float("nan"))
        self._n_inner = {"v": 0, "u": 0}

    def step(self, problem: TRALProblem, V: np.ndarray, U: np.ndarray, F: float) -> tuple[np.ndarray, np.ndarray]:
        data, sizes, lam1, lam2, tol = problem.data, problem.modality_sizes, problem.lam1, problem.lam2, self.tol
        rtol_abs = tol * max(1.0, abs(F))
        df_v = VStepDatafit.from_data(data, U)
        self._vgap = v_step_gap(df_v, self._state.factor, V, U, sizes, lam1, lam2)
        if self._vgap.gap > rtol_abs:
            # Inexact alternation: far from a partial optimum, solving a block step to the
            # final tolerance is wasted; each step is solved to a tenth of the gap just
            # measured, and to tol/2 once that is below tol.
            inner = max(0.5 * tol, 0.1 * self._vgap.relative)
            try:
                res_v = solve_v_step(df_v, self._state, sizes, lam1, lam2, U, V, rtol=inner,
                                     max_iter=self.inner_max_iter)
            except SolverError as exc:
                raise StepInterrupted(f"inner_max_iter: {exc}", V, U) from exc
            V, self._n_inner["v"] = res_v.x, self._n_inner["v"] + res_v.n_iter
        df_u = UStepDatafit.from_data(data, V)
        self._ugap = u_step_gap(df_u, V, U, sizes, lam2)
        if self._ugap.gap > rtol_abs:
            inner = max(0.5 * tol, 0.1 * self._ugap.relative)
            try:
                res_u = solve_u_step(df_u, V, sizes, lam2, U, rtol=inner, max_iter=self.inner_max_iter)
            except SolverError as exc:
                raise StepInterrupted(f"inner_max_iter: {exc}", V, U) from exc
            U, self._ugap, self._n_inner["u"] = res_u.x, res_u.gap, self._n_inner["u"] + res_u.n_iter
        return V, U

    def stop(self, problem: TRALProblem, V: np.ndarray, U: np.ndarray, history: list[float]) -> bool:
        # Certified partial optimum: V optimal for this U and U optimal for this V.
        f = history[-1]
        self._vgap = v_step_gap(VStepDatafit.from_data(problem.data, U), self._state.factor, V, U,
                                problem.modality_sizes, problem.lam1, problem.lam2)
        return self._vgap.gap <= self.tol * max(1.0, abs(f)) and self._ugap.gap <= self.tol * max(1.0, abs(f))

    def finish(self, problem: TRALProblem, result: SolverResult) -> SolverResult:
        F = result.objective
        result.certificate = {
            "kind": "partial optimum (both block steps)",
            "v_step_gap": self._vgap.gap,
            "u_step_gap": self._ugap.gap,
            "relative_v_step_gap": self._vgap.gap / max(1.0, abs(F)),
            "relative_u_step_gap": self._ugap.gap / max(1.0, abs(F)),
            "rtol": self.tol,
        }
        result.guards = {"tol": self.tol, "inner_max_iter": self.inner_max_iter, "inner_iterations": self._n_inner,
                         "gram": "eigh (singular)" if self._state.factor.singular else "cholesky"}
        return result


def solve(problem: TRALProblem, *, V0: np.ndarray | None = None, U0: np.ndarray | None = None,
          **options: object) -> SolverResult:
    """``Fast(**options).solve(problem, V0, U0)`` (see :class:`Fast`)."""
    return Fast(**options).solve(problem, V0, U0)


__all__ = [
    "DEFAULT_TOL", "Fast", "UStepDatafit", "VStepDatafit", "VStepState", "representation_step", "solve", "u_step",
    "u_step_gap", "v_step", "v_step_gap",
]
