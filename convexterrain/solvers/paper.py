"""Algorithm 1 of the TRAL paper, exactly as printed (``paper`` solver).

This solver keeps the algorithm's flaws on purpose (docs/mathematics.md §4): it is what the paper
describes, so the verification suite can measure it. Every reading needed to make the
printed steps computable is marked ``READING`` where it is made. Nothing else is changed.
"""

from __future__ import annotations

import numpy as np

from ..tral.problem import TRALProblem
from .base import Solver
from .linalg import (
    DENSE_MEMORY_BUDGET,
    PSD_RCOND,
    check_dense_budget,
    check_guards,
    solve_psd,
)
from .result import SolverResult


def paper_v_update(problem: TRALProblem, V: np.ndarray, U: np.ndarray, eps: float,
                   memory_budget: float = DENSE_MEMORY_BUDGET) -> np.ndarray:
    """Step 4, 5 and 7: ``v_i = (XXᵀ + λ1 D_i + λ2 D̂)⁻¹ X z_iᵀ`` for each class i (Eq. 8)."""
    data = problem.data
    check_dense_budget(data.d, "Eq. (8) of the paper solver", memory_budget,
                       "the printed algorithm inverts a d x d matrix; use solver='mm' with linear_solver='pcg'")
    df = problem.datafit.v_step(None)  # Eq. (8) keeps only the smooth part of Eq. (3): G and B = XᵀZ
    G = df.G
    # READING (step 4): "the i-th diagonal element of D is I/(2‖v_i‖)". The R-norm has one
    # block per (class i, modality j), so D is taken per column i as
    # D_i = blockdiag_j(I_{d_j} / (2‖v_i^j(t)‖)); a single weight per class would not
    # correspond to Eq. (2) at all.
    # READING (zero blocks): 1/(2‖·‖) is infinite at a zero block; the same smoothing
    # sqrt(‖·‖² + ε²) as the `mm` solver is used, reported in `guards`.
    d_v = problem.r_norm.irls_weights(V, eps)  # (d, c)
    # Step 5: D̂ = blockdiag_j(I_{d_j} / (2‖V^j(t) U(t)‖_F)).
    d_hat = problem.a_norm.irls_weights(V, U, eps)  # (d,)
    V_new = np.empty_like(V)
    for i in range(V.shape[1]):
        # Step 7 / Eq. (8) as printed: the behaviour loss ‖XVU − Y‖² and the A-norm's
        # dependence on U do not appear in this update (docs/mathematics.md §4). Kept.
        K = G + np.diag(problem.lam1 * d_v[:, i] + problem.lam2 * d_hat)
        V_new[:, i] = solve_psd(K, df.B[:, i])
    return V_new


def paper_u_update(problem: TRALProblem, V: np.ndarray) -> np.ndarray:
    """Step 8 / Eq. (10): ``u_i = (VᵀXXᵀV + λ2 VᵀV)⁻¹ VᵀX y_iᵀ`` for each control i."""
    # READING: Eq. (10) prints "X y_i", which is d-dimensional and cannot multiply a c × c
    # inverse; the dimensionally consistent reading, from Eq. (9), is VᵀX y_i, i.e.
    # Vᵀ(XᵀY)[:, i]. Step 8 also prints "1 ≤ i ≤ c"; U has r columns, so i runs to r.
    # The λ2 VᵀV term (a penalty λ2‖VU‖²_F, not λ2‖VU‖_A) is as printed. Kept.
    df = problem.datafit.u_step(V)  # H = VᵀGV, b = VᵀXᵀY
    return solve_psd(df.H + problem.lam2 * (V.T @ V), df.b)


class Paper(Solver):
    """Algorithm 1 as printed; its ``history`` is F of Eq. (4), which this algorithm may increase.

    Parameters
    ----------
    eps : smoothing of the block weights at zero blocks (> 0).
    memory_budget : bytes allowed for the d × d system of Eq. (8).
    **options : the shared options of :class:`~convexterrain.solvers.base.Solver`. ``tol``
        is the relative change of F to stop ("while not converge", step 3: the paper gives
        no test; READING: the same relative-change rule as every solver here).
    """

    name = "paper"
    monotone = False  # Theorem 1 claims it; docs/mathematics.md §4 shows why it does not hold
    decrease_rtol = 1e-10
    default_max_iter = 200

    def __init__(self, *, eps: float = 1e-8, memory_budget: float = DENSE_MEMORY_BUDGET, **options: object) -> None:
        self.eps, self.memory_budget = eps, memory_budget
        super().__init__(**options)

    def check(self) -> None:
        super().check()
        check_guards(self.eps)

    def guards(self, problem: TRALProblem) -> dict:
        return {"eps": self.eps, "psd_rcond": PSD_RCOND, "memory_budget": self.memory_budget}

    def step(self, problem: TRALProblem, V: np.ndarray, U: np.ndarray, F: float) -> tuple[np.ndarray, np.ndarray]:
        V_new = paper_v_update(problem, V, U, self.eps, self.memory_budget)
        # READING: step 8 uses the V just computed in step 7 (Gauss–Seidel order, as the
        # proof's Eq. (12) with V(t+1) implies).
        return V_new, paper_u_update(problem, V_new)


def solve(problem: TRALProblem, *, V0: np.ndarray | None = None, U0: np.ndarray | None = None,
          **options: object) -> SolverResult:
    """``Paper(**options).solve(problem, V0, U0)`` (see :class:`Paper`)."""
    return Paper(**options).solve(problem, V0, U0)
