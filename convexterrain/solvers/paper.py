"""Algorithm 1 of the TRAL paper, exactly as printed (``paper`` solver).

This solver keeps the algorithm's flaws on purpose (docs/mathematics.md §4): it is what the paper
describes, so the verification suite can measure it. Every reading needed to make the
printed steps computable is marked ``READING`` where it is made. Nothing else is changed.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..tral.problem import TRALProblem
from .init import resolve_start
from .linalg import (
    DENSE_MEMORY_BUDGET,
    PSD_RCOND,
    a_weights,
    check_dense_budget,
    check_guards,
    r_weights,
    solve_psd,
)
from .result import SolverResult, iterate


def paper_v_update(problem: TRALProblem, V: np.ndarray, U: np.ndarray, eps: float,
                   memory_budget: float = DENSE_MEMORY_BUDGET) -> np.ndarray:
    """Step 4, 5 and 7: ``v_i = (XXᵀ + λ1 D_i + λ2 D̂)⁻¹ X z_iᵀ`` for each class i (Eq. 8)."""
    data, sizes = problem.data, problem.modality_sizes
    check_dense_budget(data.d, "Eq. (8) of the paper solver", memory_budget,
                       "the printed algorithm inverts a d x d matrix; use solver='mm' with linear_solver='pcg'")
    G = data.gram
    # READING (step 4): "the i-th diagonal element of D is I/(2‖v_i‖)". The R-norm has one
    # block per (class i, modality j), so D is taken per column i as
    # D_i = blockdiag_j(I_{d_j} / (2‖v_i^j(t)‖)); a single weight per class would not
    # correspond to Eq. (2) at all.
    # READING (zero blocks): 1/(2‖·‖) is infinite at a zero block; the same smoothing
    # sqrt(‖·‖² + ε²) as the `mm` solver is used, reported in `guards`.
    d_v = r_weights(V, sizes, eps)  # (d, c)
    # Step 5: D̂ = blockdiag_j(I_{d_j} / (2‖V^j(t) U(t)‖_F)).
    d_hat = a_weights(V, U, sizes, eps)  # (d,)
    V_new = np.empty_like(V)
    for i in range(V.shape[1]):
        # Step 7 / Eq. (8) as printed: the behaviour loss ‖XVU − Y‖² and the A-norm's
        # dependence on U do not appear in this update (docs/mathematics.md §4). Kept.
        K = G + np.diag(problem.lam1 * d_v[:, i] + problem.lam2 * d_hat)
        V_new[:, i] = solve_psd(K, data.xtz[:, i])
    return V_new


def paper_u_update(problem: TRALProblem, V: np.ndarray) -> np.ndarray:
    """Step 8 / Eq. (10): ``u_i = (VᵀXXᵀV + λ2 VᵀV)⁻¹ VᵀX y_iᵀ`` for each control i."""
    data = problem.data
    # READING: Eq. (10) prints "X y_i", which is d-dimensional and cannot multiply a c × c
    # inverse; the dimensionally consistent reading, from Eq. (9), is VᵀX y_i, i.e.
    # Vᵀ(XᵀY)[:, i]. Step 8 also prints "1 ≤ i ≤ c"; U has r columns, so i runs to r.
    # The λ2 VᵀV term (a penalty λ2‖VU‖²_F, not λ2‖VU‖_A) is as printed. Kept.
    K = V.T @ data.gram @ V + problem.lam2 * (V.T @ V)
    return solve_psd(K, V.T @ data.xty)


def solve(
    problem: TRALProblem,
    *,
    V0: np.ndarray | None = None,
    U0: np.ndarray | None = None,
    tol: float = 1e-8,
    max_iter: int = 200,
    time_limit: float | None = None,
    eps: float = 1e-8,
    memory_budget: float = DENSE_MEMORY_BUDGET,
    keep_iterates: bool = False,
    callback: Callable | None = None,
) -> SolverResult:
    """Run Algorithm 1 as printed.

    Parameters
    ----------
    problem : TRALProblem
    V0, U0 : optional start; default Algorithm 1 steps 1–2 (least squares).
    tol : relative change of F to stop ("while not converge", step 3: the paper gives no
        test; READING: the same relative-change rule as every solver here).
    max_iter, time_limit : iteration and wall-time limits.
    eps : smoothing of the block weights at zero blocks (> 0).
    memory_budget : bytes allowed for the d × d system of Eq. (8).

    Returns
    -------
    SolverResult
        Its ``history`` is F of Eq. (4), which this algorithm may increase.
    """
    check_guards(eps)
    V, U = resolve_start(problem, V0, U0)

    def step(V: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        V_new = paper_v_update(problem, V, U, eps, memory_budget)
        # READING: step 8 uses the V just computed in step 7 (Gauss–Seidel order, as the
        # proof's Eq. (12) with V(t+1) implies).
        return V_new, paper_u_update(problem, V_new)

    return iterate(
        problem,
        step,
        V,
        U,
        solver="paper",
        tol=tol,
        max_iter=max_iter,
        time_limit=time_limit,
        guards={"eps": eps, "psd_rcond": PSD_RCOND, "memory_budget": memory_budget},
        keep_iterates=keep_iterates,
        callback=callback,
    )
