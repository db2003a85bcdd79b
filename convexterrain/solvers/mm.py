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

Ridge (a named guard, default 0): ``ridge = ρ > 0`` adds the proximal term
``ρ ‖V − V_t‖²_F`` to the V-step majoriser and ``ρ ‖U − U_t‖²_F`` to the U-step one. It
makes every linear system positive definite however singular or ill-conditioned the
Gram matrix is (duplicate features, d > n, condition numbers of 1e12 and beyond), while
the surrogate still lies above F and touches it at the current iterate: F still
decreases at every step, and the fixed points (block-wise stationary points) are those
of F itself. It slows convergence when ρ is large against the curvature of F; it does not
change the problem solved. With ρ = 0 a numerically singular system is solved by the
minimum-norm fallback of :func:`~convexterrain.solvers.linalg.solve_psd`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..errors import DataError
from ..tral.datafit import UStepDatafit, VStepDatafit
from ..tral.problem import TRALProblem
from .base import Solver
from .fast_gap import Gap, GramFactor, u_step_gap, v_step_gap
from .linalg import (
    DENSE_MEMORY_BUDGET,
    PSD_RCOND,
    check_dense_budget,
    check_guards,
    cholesky_or_eigh,
    solve_psd,
)
from .result import SolverResult

# Above this many unknowns (d·c) the V-step uses preconditioned conjugate gradients instead
# of a dense dc × dc Cholesky: at d = 500, c = 5 the dense factorisation is ~5 Gflop per
# iteration, the c preconditioner factorisations below ~0.2 Gflop. Measured by
# benchmarks/bench_mm_switch.py: dense is faster at 500 unknowns near exact zeros, PCG 4x
# faster at 1500 and 7-17x at 4000, so the switch is at 1000.
DENSE_MAX_UNKNOWNS = 1000
PCG_RTOL = 1e-11
PCG_MAX_ITER = 500


def _v_step_weights(problem: TRALProblem, V: np.ndarray, U: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """λ1 D_i stacked as a (d, c) array and λ2 D̂ as a (d,) vector (zeros when the λ is 0)."""
    d, c, _ = problem.shape
    w = np.zeros((d, c))
    if problem.lam1 > 0:
        w = problem.lam1 * problem.r_norm.irls_weights(V, eps)
    w_hat = np.zeros(d)
    if problem.lam2 > 0:
        w_hat = problem.lam2 * problem.a_norm.irls_weights(V, U, eps)
    return w, w_hat


def _v_step_dense(G: np.ndarray, UUt: np.ndarray, w: np.ndarray, w_hat: np.ndarray, rhs: np.ndarray,
                  memory_budget: float = DENSE_MEMORY_BUDGET) -> np.ndarray:
    d, c = rhs.shape
    check_dense_budget(d * c, "the mm V-step", memory_budget,
                       "use linear_solver='pcg' (the iterative solver; with no penalty and a singular Gram matrix "
                       "also ridge > 0) or raise memory_budget")
    # (I + UUᵀ) ⊗ G, column-stacked vec: block (a, b) is (I + UUᵀ)[a, b] · G.
    K = np.kron(np.eye(c) + UUt, G)
    K[np.diag_indices_from(K)] += w.ravel(order="F")
    # λ2 (UUᵀ ⊗ D̂): D̂ is diagonal, so block (a, b) only adds λ2 UUᵀ[a, b] d̂ to its diagonal.
    idx = np.arange(d)
    for a in range(c):
        for b in range(c):
            K[a * d + idx, b * d + idx] += UUt[a, b] * w_hat
    return solve_psd(K, rhs.ravel(order="F")).reshape((d, c), order="F")


class _PreconditionerBlock:
    """(d × d) block of the PCG preconditioner: Cholesky, or the pseudo-inverse (eigh, cut at
    :data:`~convexterrain.solvers.linalg.PSD_RCOND`) when the block is singular.

    Singular includes a Cholesky that succeeds with a tiny pivot (as in
    :func:`~convexterrain.solvers.linalg.solve_psd`): its inverse would add huge components
    along the null space of G to every CG step, which leave F unchanged but grew V's norm
    by 10³ in 20 iterations (d > n, no penalty) until rounding moved F."""

    def __init__(self, P: np.ndarray) -> None:
        self.chol, eig = cholesky_or_eigh(P)
        if self.chol is not None:
            return
        w, Q = eig
        keep = w > max(float(w.max(initial=0.0)), 0.0) * PSD_RCOND
        self.Q, self.inv = Q[:, keep], 1.0 / w[keep]

    def solve(self, r: np.ndarray) -> np.ndarray:
        if self.chol is not None:
            return scipy.linalg.cho_solve(self.chol, r, check_finite=False)
        return self.Q @ (self.inv * (self.Q.T @ r))


def _v_step_pcg(
    G: np.ndarray, UUt: np.ndarray, w: np.ndarray, w_hat: np.ndarray, rhs: np.ndarray, V0: np.ndarray
) -> np.ndarray:
    """The V-step system by conjugate gradients, warm-started at the current V.

    With UUᵀ = Q diag(s) Qᵀ, the change of variables V ↦ VQ makes (I + UUᵀ) ⊗ G and
    UUᵀ ⊗ D̂ block-diagonal, with blocks (1 + s_a) G + s_a λ2 D̂; only the λ1 term couples the
    rotated columns. The preconditioner keeps its block-diagonal part,
    diag(Σ_i Q_ia² λ1 D_i), so it is exact when λ1 = 0. CG started at the current V decreases
    the quadratic surrogate at every step, so an early stop keeps the MM descent property.
    A preconditioner block that is not positive definite (λ1 = 0 with a singular G, where
    the system is singular too) is applied as its pseudo-inverse; the right-hand side lies in
    the range of K there (columns of XᵀZ, XᵀY are in range(G)), and since the preconditioner
    is then exact, one step reaches a minimiser of the surrogate. So no V-step above
    :data:`DENSE_MAX_UNKNOWNS` is ever assembled densely (this used to fall back to the dense
    dc × dc solve). A ridge enters through ``w`` (it is ρ on every diagonal entry) and
    ``rhs`` (ρ V_t), see :func:`mm_v_update`.
    """
    s, Q = np.linalg.eigh(UUt)
    s = np.maximum(s, 0.0)
    blocks = []
    for a in range(Q.shape[0]):
        Pa = (1.0 + s[a]) * G
        Pa[np.diag_indices_from(Pa)] += s[a] * w_hat + w @ (Q[:, a] ** 2)
        blocks.append(_PreconditionerBlock(Pa))

    def apply_k(X: np.ndarray) -> np.ndarray:
        return G @ X + (G @ X) @ UUt + w_hat[:, None] * (X @ UUt) + w * X

    def apply_pinv(R: np.ndarray) -> np.ndarray:
        Rt = R @ Q
        return np.column_stack([f.solve(Rt[:, a]) for a, f in enumerate(blocks)]) @ Q.T

    X = V0.copy()
    R = rhs - apply_k(X)
    Zp = apply_pinv(R)
    P = Zp.copy()
    rz = float(np.sum(R * Zp))
    stop = PCG_RTOL * float(np.linalg.norm(rhs))
    for _ in range(PCG_MAX_ITER):
        if float(np.linalg.norm(R)) <= stop or rz <= 0.0:
            break
        KP = apply_k(P)
        pkp = float(np.sum(P * KP))
        if pkp <= 0.0:  # P in the null space of a singular K (rounding): no further descent along it
            break
        alpha = rz / pkp
        X += alpha * P
        R -= alpha * KP
        Zp = apply_pinv(R)
        rz_new = float(np.sum(R * Zp))
        P = Zp + (rz_new / rz) * P
        rz = rz_new
    return X


def mm_v_update(
    problem: TRALProblem, V: np.ndarray, U: np.ndarray, eps: float, linear_solver: str = "auto", *,
    ridge: float = 0.0, memory_budget: float = DENSE_MEMORY_BUDGET,
) -> np.ndarray:
    """One majorise–minimise V-step (U fixed): the dc × dc system of docs/mathematics.md §5.

    ``linear_solver``: "dense" (Cholesky of the assembled system), "pcg" (see
    :func:`_v_step_pcg`) or "auto" (dense up to :data:`DENSE_MAX_UNKNOWNS` unknowns).
    ``ridge`` ρ adds ρ‖V − V_t‖² to the majoriser (module docstring); ``memory_budget``
    bounds the dense system (:func:`~convexterrain.solvers.linalg.check_dense_budget`).
    """
    d, c, _ = problem.shape
    w, w_hat = _v_step_weights(problem, V, U, eps)
    UUt = U @ U.T
    df = problem.datafit.v_step(U)  # ∇q(V) = 2(GVM − B): the system is G ⊗ M plus the weights, rhs B
    G, rhs = df.G, df.B
    if ridge > 0:
        w, rhs = w + ridge, rhs + ridge * V
    if linear_solver not in ("auto", "dense", "pcg"):
        raise ValueError(f"linear_solver must be 'auto', 'dense' or 'pcg', got {linear_solver!r}")
    if linear_solver == "pcg" or (linear_solver == "auto" and d * c > DENSE_MAX_UNKNOWNS):
        return _v_step_pcg(G, UUt, w, w_hat, rhs, V)
    return _v_step_dense(G, UUt, w, w_hat, rhs, memory_budget)


def mm_u_update(problem: TRALProblem, V: np.ndarray, U: np.ndarray, eps: float, *, ridge: float = 0.0) -> np.ndarray:
    """One majorise–minimise U-step (V fixed): ``(VᵀGV + λ2 VᵀD̂V + ρI) U = VᵀXᵀY + ρU_t``."""
    df = problem.datafit.u_step(V)  # ∇p(U) = 2(HU − b)
    K, rhs = df.H, df.b
    if problem.lam2 > 0:
        K = K + problem.lam2 * (V.T * problem.a_norm.irls_weights(V, U, eps)) @ V
    if ridge > 0:
        K, rhs = K + ridge * np.eye(K.shape[0]), rhs + ridge * U
    return solve_psd(K, rhs)


#: How ``mm`` decides that it has converged (:class:`MM`).
STOPPING_RULES = ("change", "certificate")


class MM(Solver):
    """Alternate one MM V-step and one MM U-step until the stopping rule holds.

    Parameters
    ----------
    eps : smoothing ε of the block weights (reported in ``guards``).
    linear_solver : how the V-step system is solved, see :func:`mm_v_update`.
    ridge : proximal ridge ρ ≥ 0 of both steps (module docstring; reported in ``guards``).
    memory_budget : bytes allowed for the dense V-step system; above it a ``DataError``
        points to ``linear_solver="pcg"``.
    stopping : ``"change"`` (default, as before): the relative change of F ≤ ``tol``.
        ``"certificate"``: (V, U) is a certified partial optimum, i.e. the duality gaps of
        both block steps at (V, U) (:mod:`.fast_gap`, the ones ``fast`` stops on) are
        ≤ ``rtol · max(1, |F|)``; the result then carries them in ``certificate``, as
        ``fast``'s does, also when it stops on ``max_iter`` or ``time_limit``.
    rtol : the relative gap of ``stopping="certificate"`` (default 1e-6, ``fast``'s default).
    check_every : with ``"certificate"``, measure the gaps after every k-th iteration (default
        5): each measurement costs about two products with G and one solve with its Cholesky
        factor (taken once per fit), against a V-step system per iteration.
    **options : the shared options of :class:`~convexterrain.solvers.base.Solver`.

    IRLS reaches exact zeros only through the screening of the start (``screens_zero``); a
    block that is zero at the optimum is approached but never reached (sublinearly, see the
    convergence study in verification/results), so there the certificate stop can take many
    iterations where ``fast`` certifies quickly.
    """

    name = "mm"
    monotone = True
    # MM steps decrease F_ε; F itself may rise by the smoothing, ≤ ε·(λ1 c m + λ2 m)
    # absolute (ε = 1e-8 by default): covered by 1e-10 relative on problems with F ≥ 1.
    decrease_rtol = 1e-10
    screens_zero = True  # exact zeros, which IRLS would only approach (screening.py)
    default_max_iter = 500

    def __init__(self, *, eps: float = 1e-8, linear_solver: str = "auto", ridge: float = 0.0,
                 memory_budget: float = DENSE_MEMORY_BUDGET, stopping: str = "change", rtol: float = 1e-6,
                 check_every: int = 5, **options: object) -> None:
        self.eps, self.linear_solver, self.ridge, self.memory_budget = eps, linear_solver, ridge, memory_budget
        self.stopping, self.rtol, self.check_every = stopping, rtol, check_every
        super().__init__(**options)

    def check(self) -> None:
        super().check()
        check_guards(self.eps, self.ridge)
        if self.linear_solver not in ("auto", "dense", "pcg"):
            raise ValueError(f"linear_solver must be 'auto', 'dense' or 'pcg', got {self.linear_solver!r}")
        if self.stopping not in STOPPING_RULES:
            raise ValueError(f"stopping must be one of {', '.join(map(repr, STOPPING_RULES))}, got {self.stopping!r}")
        if not (np.isscalar(self.rtol) and np.isfinite(self.rtol) and self.rtol > 0):
            raise DataError(f"rtol must be a finite number > 0 (a relative duality gap), got {self.rtol!r}")
        if isinstance(self.check_every, bool) or int(self.check_every) != self.check_every or self.check_every < 1:
            raise DataError(f"check_every must be an integer >= 1, got {self.check_every!r}")

    def guards(self, problem: TRALProblem) -> dict:
        d, c, _ = problem.shape
        guards = {"eps": self.eps, "linear_solver": self.linear_solver, "ridge": self.ridge, "psd_rcond": PSD_RCOND,
                  "memory_budget": self.memory_budget}
        if self.linear_solver == "pcg" or (self.linear_solver == "auto" and d * c > DENSE_MAX_UNKNOWNS):
            guards.update(pcg_rtol=PCG_RTOL, pcg_max_iter=PCG_MAX_ITER)
        if self.stopping == "certificate":
            guards.update(stopping="certificate", rtol=self.rtol, check_every=int(self.check_every))
        return guards

    def setup(self, problem: TRALProblem) -> None:
        # The factor of G the gaps use, once per fit; the gaps measured last and where.
        self._factor = GramFactor(problem.data.gram) if self.stopping == "certificate" else None
        self._gaps: tuple[Gap, Gap] | None = None
        self._gaps_at: tuple[np.ndarray, np.ndarray] | None = None

    def step(self, problem: TRALProblem, V: np.ndarray, U: np.ndarray, F: float) -> tuple[np.ndarray, np.ndarray]:
        V_new = mm_v_update(problem, V, U, self.eps, self.linear_solver, ridge=self.ridge,
                            memory_budget=self.memory_budget)
        return V_new, mm_u_update(problem, V_new, U, self.eps, ridge=self.ridge)

    def _measure_gaps(self, problem: TRALProblem, V: np.ndarray, U: np.ndarray) -> tuple[Gap, Gap]:
        """Both block gaps at (V, U): V optimal for this U, U optimal for this V."""
        data, sizes, lam1, lam2 = problem.data, problem.modality_sizes, problem.lam1, problem.lam2
        gv = v_step_gap(VStepDatafit.from_data(data, U), self._factor, V, U, sizes, lam1, lam2)
        gu = u_step_gap(UStepDatafit.from_data(data, V), V, U, sizes, lam2)
        self._gaps, self._gaps_at = (gv, gu), (V, U)
        return gv, gu

    def stop(self, problem: TRALProblem, V: np.ndarray, U: np.ndarray, history: list[float]) -> bool:
        if self.stopping == "change":
            return super().stop(problem, V, U, history)
        if (len(history) - 1) % int(self.check_every):
            return False
        gv, gu = self._measure_gaps(problem, V, U)
        limit = self.rtol * max(1.0, abs(history[-1]))
        return gv.gap <= limit and gu.gap <= limit

    def finish(self, problem: TRALProblem, result: SolverResult) -> SolverResult:
        if self.stopping != "certificate":
            return result
        at = self._gaps_at
        gv, gu = (self._gaps if at is not None and at[0] is result.V and at[1] is result.U
                  else self._measure_gaps(problem, result.V, result.U))
        F = result.objective
        result.certificate = {
            "kind": "partial optimum (both block steps)",
            "v_step_gap": gv.gap,
            "u_step_gap": gu.gap,
            "relative_v_step_gap": gv.gap / max(1.0, abs(F)),
            "relative_u_step_gap": gu.gap / max(1.0, abs(F)),
            "rtol": self.rtol,
        }
        return result

    def solve(self, problem: TRALProblem, V0: np.ndarray | None = None, U0: np.ndarray | None = None) -> SolverResult:
        """As :meth:`Solver.solve`; with ``stopping="certificate"`` the exact zero solution of
        the screening (returned without iterating) carries its certificate too."""
        result = super().solve(problem, V0, U0)
        if self.stopping == "certificate" and not result.certificate:
            result = self.finish(problem, result)
        return result


def solve(problem: TRALProblem, *, V0: np.ndarray | None = None, U0: np.ndarray | None = None,
          **options: object) -> SolverResult:
    """``MM(**options).solve(problem, V0, U0)`` (see :class:`MM`)."""
    return MM(**options).solve(problem, V0, U0)
