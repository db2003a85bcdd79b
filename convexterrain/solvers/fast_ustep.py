"""The U-step min_U ‖XVU − Y‖² + λ2 Σ_j ‖V^jU‖_F of the ``fast`` solver.

U is only c × r, but the A-norm is a sum of norms of m different linear images of U, so
it has no usable prox in U. ADMM on the splitting W_j = V^jU (Boyd et al. 2011, §6.4)
makes every piece exact: the U-update solves a c × c system, the W-update is row-block
soft-thresholding (exact zeros), and the scaled multiplier gives the dual Γ = ρΛ that the
duality gap (:func:`~convexterrain.solvers.fast_gap.u_step_gap`) is computed from; the
iteration stops on that gap. Blocks with V^j = 0 (zeroed by the V-step) do not enter.
When ADMM ends with W_j = 0 but V^jU small and non-zero, U is projected onto
{U : V^jU = 0 for those j} (the exact zero pattern); the projection is kept only when the
gap at the projected point still meets the tolerance.
"""

from __future__ import annotations

import time

import numpy as np

from ..errors import SolverError
from ..tral.datafit import UStepDatafit
from ..tral.groups import group_sq_norms, modality_slices
from .fast_admm import BALANCE_EVERY, BALANCE_FACTOR, BALANCE_RATIO
from .fast_gap import Gap, u_step_gap
from .fast_vstep import StepResult

GAP_EVERY = 10


def solve_u_step(
    df: UStepDatafit,
    V: np.ndarray,
    sizes: tuple[int, ...],
    lam2: float,
    U0: np.ndarray,
    *,
    rtol: float = 1e-6,
    max_iter: int = 20_000,
    time_limit: float | None = None,
) -> StepResult:
    """Minimise the U-step to a relative duality gap ≤ ``rtol`` (module docstring)."""
    t0 = time.perf_counter()
    if lam2 == 0:
        U = np.linalg.lstsq(df.H, df.b, rcond=1e-12)[0]
        return StepResult(U, u_step_gap(df, V, U, sizes, lam2), 1, time.perf_counter() - t0, "normal-equations")
    slices = modality_slices(sizes)
    active = [g for g in slices if np.any(V[g])]
    if not active:
        # V = 0: the objective does not depend on U; U = 0 is a minimiser with gap 0.
        U = np.zeros_like(U0)
        return StepResult(U, u_step_gap(df, V, U, sizes, lam2), 0, time.perf_counter() - t0, "admm")
    rows = np.concatenate([np.arange(g.start, g.stop) for g in active])
    act_sizes = tuple(g.stop - g.start for g in active)
    Va = V[rows]
    VtV = Va.T @ Va
    # ρ balances the two quadratics of the U-update; the ratio of their scales is the
    # usual choice when no better one is known (ADMM converges for every ρ > 0).
    rho = max(float(np.trace(df.H)) / max(float(np.trace(VtV)), 1e-300), 1e-12)
    Kinv = np.linalg.pinv(2.0 * df.H + rho * VtV, rcond=1e-13, hermitian=True)
    U = U0.copy()
    W = Va @ U
    Lam = np.zeros_like(W)
    gap = Gap(float("inf"), float("nan"))
    Gam = np.zeros((V.shape[0], U.shape[1]))
    W_old = W
    for it in range(1, max_iter + 1):
        U = Kinv @ (2.0 * df.b + rho * Va.T @ (W - Lam))
        VU = Va @ U
        Wt = VU + Lam
        norms = np.repeat(np.sqrt(group_sq_norms(Wt, act_sizes).sum(axis=1)), act_sizes)[:, None]
        thr = lam2 / rho
        with np.errstate(divide="ignore", invalid="ignore"):
            W = np.where(norms > thr, (1.0 - thr / norms) * Wt, 0.0)
        Lam += VU - W
        if it % BALANCE_EVERY == 0:
            # Residual balancing (as in the V-step's ADMM, :mod:`.fast_admm`): with ρ fixed at the
            # trace ratio the iteration stalled at relative gap 2.7e-7 (tests/solvers/
            # test_fast_rank_deficient.py, histogram seed 7, ‖U‖ ≈ 20) for 10 000 iterations.
            r_pri = float(np.sqrt(np.sum((VU - W) ** 2)))
            r_dual = rho * float(np.sqrt(np.sum((Va.T @ (W - W_old)) ** 2)))
            scale = BALANCE_FACTOR if r_pri > BALANCE_RATIO * r_dual else (
                1.0 / BALANCE_FACTOR if r_dual > BALANCE_RATIO * r_pri else 1.0)
            if scale != 1.0:
                rho *= scale
                Lam /= scale
                Kinv = np.linalg.pinv(2.0 * df.H + rho * VtV, rcond=1e-13, hermitian=True)
        W_old = W
        if it % GAP_EVERY == 0:
            Gam[rows] = rho * Lam
            gap = u_step_gap(df, V, U, sizes, lam2, Gam=Gam)
            if gap.relative <= rtol:
                break
        if time_limit is not None and time.perf_counter() - t0 >= time_limit:
            break
    if gap.relative > rtol:
        raise SolverError(
            f"fast U-step (admm) stopped after {it} iterations at relative gap {gap.relative:.3g} > {rtol:g}",
            solver="fast", status="max_iter",
        )
    zero_rows = [g for g, nw in zip(active, np.sqrt(group_sq_norms(W, act_sizes).sum(axis=1))) if nw == 0]
    if zero_rows:
        Vz = V[np.concatenate([np.arange(g.start, g.stop) for g in zero_rows])]
        U_p = U - np.linalg.pinv(Vz) @ (Vz @ U)
        gap_p = u_step_gap(df, V, U_p, sizes, lam2, Gam=Gam)
        if gap_p.relative <= rtol:
            U, gap = U_p, gap_p
    return StepResult(U, gap, it, time.perf_counter() - t0, "admm")
