"""Corrected majorise–minimise (IRLS) algorithm for Eq. (4) (``mm`` solver, docs/mathematics.md §5).

Each norm is majorised at the current iterate by ``‖a‖ ≤ ‖a‖²/(2‖a_t‖) + ‖a_t‖/2``
(equality at ``a = a_t``). With the block weights

    D_i = blockdiag_j(I/(2‖v_{i,t}^j‖)),   D̂ = blockdiag_j(I/(2‖V_t^j U‖_F)),

the V-step minimises the majoriser exactly by solving

    [(I + UUᵀ) ⊗ G + λ2 (UUᵀ ⊗ D̂) + λ1 blkdiag(D_1..D_c)] vec(V) = vec(XᵀZ + XᵀYUᵀ)

(one dc × dc system: the V-step does not separate over columns), and the U-step solves
``(VᵀGV + λ2 VᵀD̂V) U = VᵀXᵀY`` with D̂ recomputed at the new V. Each step decreases the
(smoothed) objective, so F never increases beyond rounding and the smoothing bound.

Smoothing: block norms are replaced by ``sqrt(‖a‖² + ε²)`` inside the weights only, so
the weights are finite at zero blocks. The function that decreases monotonically is then
F_ε, with ``F ≤ F_ε ≤ F + ε (λ1 c m + λ2 m)``; the history reports F itself.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..tral.groups import group_sq_norms
from ..tral.problem import TRALProblem
from .init import resolve_start
from .linalg import smoothed_inverse_weights, solve_psd
from .result import SolverResult, iterate


def mm_v_update(problem: TRALProblem, V: np.ndarray, U: np.ndarray, eps: float) -> np.ndarray:
    """One majorise–minimise V-step (U fixed), the dc × dc system of docs/mathematics.md §5."""
    data, sizes = problem.data, problem.modality_sizes
    d, c, _ = problem.shape
    G = data.gram
    UUt = U @ U.T
    # (I + UUᵀ) ⊗ G, column-stacked vec: block (a, b) is (I + UUᵀ)[a, b] · G.
    K = np.kron(np.eye(c) + UUt, G)
    diag = np.zeros(d * c)
    if problem.lam1 > 0:
        d_v = np.repeat(smoothed_inverse_weights(group_sq_norms(V, sizes), eps), sizes, axis=0)
        diag += problem.lam1 * d_v.ravel(order="F")
    K[np.diag_indices_from(K)] += diag
    if problem.lam2 > 0:
        d_hat = np.repeat(smoothed_inverse_weights(group_sq_norms(V @ U, sizes).sum(axis=1), eps), sizes)
        # λ2 (UUᵀ ⊗ D̂): D̂ is diagonal, so block (a, b) only adds λ2 UUᵀ[a, b] d̂ to its diagonal.
        idx = np.arange(d)
        for a in range(c):
            for b in range(c):
                K[a * d + idx, b * d + idx] += problem.lam2 * UUt[a, b] * d_hat
    rhs = (data.xtz + data.xty @ U.T).ravel(order="F")
    return solve_psd(K, rhs).reshape((d, c), order="F")


def mm_u_update(problem: TRALProblem, V: np.ndarray, U: np.ndarray, eps: float) -> np.ndarray:
    """One majorise–minimise U-step (V fixed): ``(VᵀGV + λ2 VᵀD̂V) U = VᵀXᵀY``."""
    data, sizes = problem.data, problem.modality_sizes
    K = V.T @ data.gram @ V
    if problem.lam2 > 0:
        d_hat = np.repeat(smoothed_inverse_weights(group_sq_norms(V @ U, sizes).sum(axis=1), eps), sizes)
        K = K + problem.lam2 * (V.T * d_hat) @ V
    return solve_psd(K, V.T @ data.xty)


def solve(
    problem: TRALProblem,
    *,
    V0: np.ndarray | None = None,
    U0: np.ndarray | None = None,
    tol: float = 1e-8,
    max_iter: int = 500,
    time_limit: float | None = None,
    eps: float = 1e-8,
    keep_iterates: bool = False,
    callback: Callable | None = None,
) -> SolverResult:
    """Alternate one MM V-step and one MM U-step until the relative change of F ≤ ``tol``.

    Parameters
    ----------
    problem : TRALProblem
    V0, U0 : optional start; default Algorithm 1 steps 1–2 (least squares).
    tol, max_iter, time_limit : stopping rule (see :func:`convexterrain.solvers.result.iterate`).
    eps : smoothing ε of the block weights (reported in ``guards``).
    """
    V, U = resolve_start(problem, V0, U0)

    def step(V: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        V_new = mm_v_update(problem, V, U, eps)
        return V_new, mm_u_update(problem, V_new, U, eps)

    return iterate(
        problem,
        step,
        V,
        U,
        solver="mm",
        tol=tol,
        max_iter=max_iter,
        time_limit=time_limit,
        guards={"eps": eps},
        keep_iterates=keep_iterates,
        callback=callback,
    )
