"""The ``fast`` solver: exact zero blocks, certified stopping, sufficient statistics only.

Method. Eq. (4) is biconvex (docs/mathematics.md §3), so the solver alternates the two
convex block steps, as ``mm`` and ``alternating`` do, but solves each one with a
first-order method that produces exact zeros and stops on a duality gap:

* V-step (and Eq. 3): exact block coordinate descent with Anderson extrapolation when
  λ2 = 0; when λ2 > 0, accelerated proximal gradient with the exact prox of λ1 R + λ2 A
  until the zero pattern settles, then Newton's method on that pattern
  (:mod:`.fast_vstep`, :mod:`.fast_newton`, which say why);
* U-step: ADMM on W_j = V^jU (:mod:`.fast_ustep`).

Why these choices, from profiles of the full fit (cProfile, one BLAS thread; n = 2000,
d = 300 and n = 4000, d = 1000 in 10 equal modalities, c = 5, r = 2, paper λ):

1. The plain alternation crept: 127 outer iterations at n = 2000, d = 300, each V-step
   solved afresh. A safeguarded Anderson extrapolation of the outer sequence (V_t, U_t)
   every ``OUTER_ANDERSON_K`` alternations, kept only when it lowers F (the
   extrapolation skglm applies to its inner BCD, applied here to the alternation; zero
   blocks shared by the combined iterates stay exactly zero), cut that to 22.
2. Inside the V-step, FISTA needed ~125 iterations per step at d = 1000 because G is
   badly conditioned; Newton on the settled zero pattern (each Newton system by CG
   preconditioned with the factor of G held for the gaps) cut the FISTA iterations of a
   whole fit from 3400 to 190.
3. What remained was set-up repeated per call: the prox's block indices and ‖U‖₂ (now
   :class:`.fast_prox.RPlusAProx`), an eigvalsh of G per V-step (λ_max(G) is now
   computed once), the SVD-based start on the n × d data (:func:`_start` uses the
   normal equations), and F evaluated on the n × d data (now from the statistics).

Rejected: ADMM or Douglas–Rachford for the V-step in the eigenbasis of G (every prox
closed form, but the rate depends on the penalty parameter against the spread of G's
spectrum, and each iteration costs two d × d rotations); working sets and screening
(at the paper's λ nothing is zero, so they would not shorten anything there).

Everything works on G = XᵀX, XᵀZ, XᵀY, ‖Z‖², ‖Y‖² (:mod:`convexterrain.tral.datafit`):
after one pass over the data (or the chunked accumulation of
:mod:`convexterrain.tral.chunked`) nothing costs more with n. G is factorised once per fit.

Stopping. The outer loop ends when (V, U) is a certified partial optimum: the V-step gap
at (V, U) and the U-step gap at U are both ≤ ``tol · max(1, |F|)``. Far from it each
block step is solved only to a tenth of the gap just measured (inexact alternation).
The result's ``certificate`` holds both gaps; the verification suite's ``certify_*``
functions check them independently in the tests. A certified partial optimum is what a
descent method on a biconvex F can promise: two runs (say with and without the
extrapolation, or warm and cold along a λ path) may certify different ones.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable

import numpy as np

from ..errors import DataError, SolverError
from ..tral.datafit import UStepDatafit, VStepDatafit
from ..tral.norms import ANorm, RNorm
from ..tral.problem import TRALProblem
from ..tral.stats import LeastSquaresData
from .fast_gap import Gap, u_step_gap, v_step_gap
from .fast_ustep import solve_u_step
from .fast_vstep import StepResult, VStepState, _anderson, solve_v_step
from .init import resolve_start
from .result import SolverResult, check_options

DEFAULT_TOL = 1e-6
# Outer iterates combined by each Anderson extrapolation (every K alternations).
OUTER_ANDERSON_K = 3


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


def _v_gap(df: VStepDatafit, state: VStepState, V: np.ndarray, U: np.ndarray, sizes: tuple[int, ...],
           lam1: float, lam2: float, tol: float = 0.0) -> Gap:
    """The smaller of two sound V-step gaps: with the A-part of the dual built from V alone,
    and with the Γ that the last FISTA V-step's prox left in ``state``.

    Both are upper bounds on F_U(V) − min F_U, so the smaller one is. The first is loose
    when a modality has V^jU = 0 (its Γ_j is then a least-squares guess); the prox's Γ is
    the one FISTA stopped on, and without it the outer loop measured a gap 10× above the
    one the V-step had just certified and never stopped (λ = λ_max/20, n = 300, d = 30).
    """
    gap_s = None
    if lam2 > 0 and state.Gam is not None and state.Gam.shape == (V.shape[0], U.shape[1]):
        gap_s = v_step_gap(df, state.factor, V, U, sizes, lam1, lam2, Gam=state.Gam)
        if gap_s.relative <= tol:
            return gap_s  # already certified: the second gap (a Cholesky solve) is not needed
    gap = v_step_gap(df, state.factor, V, U, sizes, lam1, lam2)
    return gap_s if gap_s is not None and gap_s.gap < gap.gap else gap


def _start(problem: TRALProblem, state: VStepState) -> tuple[np.ndarray, np.ndarray]:
    """Algorithm 1 steps 1–2 (as :func:`.init.least_squares_init`) from the normal equations.

    V(1) = G⁺XᵀZ with the factor of G the fit holds anyway (XᵀZ lies in the range of G, so
    this is the minimum-norm least-squares solution), then U(1) = H⁺VᵀXᵀY, H = VᵀGV (c × c).
    The SVD-based ``lstsq`` on the data took 3.3 s of a 13 s fit at n = 4000, d = 1000 raw.
    """
    data = problem.data
    V = state.factor.solve(data.xtz)
    H = V.T @ (data.gram @ V)
    U = np.linalg.lstsq(H, V.T @ data.xty, rcond=1e-10)[0]
    return V, U


def solve(
    problem: TRALProblem,
    *,
    V0: np.ndarray | None = None,
    U0: np.ndarray | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = 500,
    time_limit: float | None = None,
    inner_max_iter: int = 10_000,
    keep_iterates: bool = False,
    callback: Callable | None = None,
    state: VStepState | None = None,
    anderson: bool = True,
) -> SolverResult:
    """Alternate certified V- and U-steps until (V, U) is a certified partial optimum.

    Parameters
    ----------
    problem : TRALProblem
    V0, U0 : optional start (warm start); default Algorithm 1 steps 1–2 (least squares).
    tol : relative duality gap of both block steps at which to stop (default 1e-6).
    max_iter : outer alternations.  time_limit : seconds.
    inner_max_iter : iteration limit of each block step.
    state : factorisations of G from an earlier fit on the same data (λ paths reuse it).
    anderson : extrapolate the outer alternation (default True; False gives plain alternation).

    Returns
    -------
    SolverResult
        ``converged`` is true iff both gaps met ``tol``; ``certificate`` holds them. When
        a block step hits ``inner_max_iter`` the loop stops with status
        ``"inner_max_iter: ..."`` and the last certified point.
    """
    check_options(tol, max_iter, time_limit)
    if tol <= 0:
        raise DataError(f"tol must be > 0 for the fast solver (it stops on a relative duality gap), got {tol!r}")
    data, sizes, lam1, lam2 = problem.data, problem.modality_sizes, problem.lam1, problem.lam2
    state = VStepState.build(data.gram, sizes) if state is None else state
    V, U = _start(problem, state) if V0 is None and U0 is None else resolve_start(problem, V0, U0)

    def objective(V: np.ndarray, U: np.ndarray) -> float:
        # Eq. (4) from the sufficient statistics: one product with G (d × d) instead of one
        # with the n × d data (25 such calls were 10 % of a fit at n = 4000, d = 1000). The
        # last entry of the history is recomputed by problem.objective (objective.py).
        p = lam1 * RNorm(sizes).value(V) + (lam2 * ANorm(sizes).value(V, U) if lam2 > 0 else 0.0)
        return VStepDatafit.from_data(data, U).value(V) + p

    history = [objective(V, U)]
    times: list[float] = []
    iterates: list[tuple[np.ndarray, np.ndarray]] = []
    start = time.perf_counter()
    status, converged = "max_iter", False
    vgap = ugap = Gap(float("inf"), history[0])
    n_inner = {"v": 0, "u": 0}
    outer: deque[np.ndarray] = deque(maxlen=OUTER_ANDERSON_K + 1)
    n_accepted = 0
    for t in range(1, int(max_iter) + 1):
        t0 = time.perf_counter()
        F = history[-1]
        rtol_abs = tol * max(1.0, abs(F))
        df_v = VStepDatafit.from_data(data, U)
        vgap = _v_gap(df_v, state, V, U, sizes, lam1, lam2, tol)
        if vgap.gap > rtol_abs:
            # Inexact alternation: far from a partial optimum, solving a block step to the
            # final tolerance is wasted; each step is solved to a tenth of the gap just
            # measured, and to tol/2 once that is below tol.
            inner = max(0.5 * tol, 0.1 * vgap.relative)
            try:
                res_v = solve_v_step(df_v, state, sizes, lam1, lam2, U, V, rtol=inner, max_iter=inner_max_iter)
            except SolverError as exc:
                status = f"inner_max_iter: {exc}"
                break
            V, n_inner["v"] = res_v.x, n_inner["v"] + res_v.n_iter
        df_u = UStepDatafit.from_data(data, V)
        ugap = u_step_gap(df_u, V, U, sizes, lam2)
        if ugap.gap > rtol_abs:
            inner = max(0.5 * tol, 0.1 * ugap.relative)
            try:
                res_u = solve_u_step(df_u, V, sizes, lam2, U, rtol=inner, max_iter=inner_max_iter)
            except SolverError as exc:
                status = f"inner_max_iter: {exc}"
                break
            U, ugap, n_inner["u"] = res_u.x, res_u.gap, n_inner["u"] + res_u.n_iter
        f = objective(V, U)
        # Anderson extrapolation of the outer alternation (module docstring), kept only when
        # it lowers F; the next iteration measures both gaps at the extrapolated point.
        outer.append(np.concatenate([V.ravel(), U.ravel()]))
        extrapolated = False
        if anderson and len(outer) == OUTER_ANDERSON_K + 1 and t % OUTER_ANDERSON_K == 0:
            x_acc = _anderson(list(outer))
            if x_acc is not None:
                V_acc, U_acc = x_acc[: V.size].reshape(V.shape), x_acc[V.size:].reshape(U.shape)
                f_acc = objective(V_acc, U_acc)
                if f_acc < f:
                    V, U, f, extrapolated = V_acc, U_acc, f_acc, True
                    outer.clear()
                    outer.append(x_acc)
                    n_accepted += 1
        times.append(time.perf_counter() - t0)
        history.append(f)
        if keep_iterates:
            iterates.append((V.copy(), U.copy()))
        if callback is not None:
            callback(t, V, U, f)
        if extrapolated:
            continue
        # Certified partial optimum: V optimal for this U and U optimal for this V.
        vgap = _v_gap(VStepDatafit.from_data(data, U), state, V, U, sizes, lam1, lam2, tol)
        if vgap.gap <= tol * max(1.0, abs(f)) and ugap.gap <= tol * max(1.0, abs(f)):
            status, converged = "converged", True
            break
        if time_limit is not None and time.perf_counter() - start >= time_limit:
            status = "time_limit"
            break
    if not converged and status.startswith("inner_max_iter"):
        history.append(problem.objective(V, U))
        times.append(0.0)
    history[-1] = problem.objective(V, U)
    F = history[-1]
    certificate = {
        "kind": "partial optimum (both block steps)",
        "v_step_gap": vgap.gap,
        "u_step_gap": ugap.gap,
        "relative_v_step_gap": vgap.gap / max(1.0, abs(F)),
        "relative_u_step_gap": ugap.gap / max(1.0, abs(F)),
        "rtol": tol,
    }
    return SolverResult(
        V=V, U=U, objective=F, history=history, times=times, n_iter=len(times), converged=converged,
        status=status, solver="fast",
        guards={"tol": tol, "inner_max_iter": inner_max_iter, "inner_iterations": n_inner,
                "gram": "eigh (singular)" if state.factor.singular else "cholesky",
                "anderson_accepted": n_accepted},
        iterates=iterates, certificate=certificate,
    )


__all__ = [
    "DEFAULT_TOL", "UStepDatafit", "VStepDatafit", "VStepState", "representation_step", "solve", "u_step",
    "u_step_gap", "v_step", "v_step_gap",
]
