"""The ``fast`` solver: exact zero blocks, certified stopping, sufficient statistics only.

Method. Eq. (4) is biconvex (docs/mathematics.md §3), so the solver alternates the two
convex block steps, as ``mm`` and ``alternating`` do, but solves each one with a
first-order method that produces exact zeros and stops on a duality gap:

* V-step (and Eq. 3): exact block coordinate descent with Anderson extrapolation when
  λ2 = 0; when λ2 > 0, accelerated proximal gradient with the exact prox of λ1 R + λ2 A
  until the zero pattern settles, then Newton's method on that pattern
  (:mod:`.fast_vstep`, :mod:`.fast_newton`, which say why); on a singular G, ADMM in
  the eigenbasis of G, exact along its flat directions (:mod:`.fast_admm`);
* U-step: ADMM on W_j = V^jU (:mod:`.fast_ustep`);
* between them, a line-searched Anderson extrapolation of (V, U) and, once the zero
  pattern has settled, Newton steps on the joint problem in (V, U) (:mod:`.fast_joint`).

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
   normal equations), and the extrapolation's F test on the n × d data (now from the
   statistics, :func:`_objective`).

4. What the extrapolation could not fix: at the bench's λ that zeros half the modalities
   (n = 4000, d = 1000, 6 of 10 modalities zero) the alternation still took 136 outer
   iterations and accepted 2 extrapolations in 45 tries. Traced: the landscape, not the
   inner steps. F(V, U) falls along a long, nearly flat valley in which V and U must move
   together (‖U‖ went from 7 to 19 while each block step sat near its own optimum), the
   "swamp" of alternating least squares; every full Anderson point overshot the curved
   valley (F up by 10²–10⁵) while the same point at β = 1/2 or 1/4 of the step lowered F by
   as much as 5–10 alternations. Two changes, each measured on that instance and on the
   paper's λ:

   * the extrapolation is line-searched: x + β(x_acc − x), β = 1, 1/2, 1/4, ..., the best
     of the halvings that lowers F is kept (:func:`_backtrack`): 136 → 49 alternations;
   * once the zero pattern of V is the same at two outer iterations, Newton's method on
     the joint smooth problem in (V, U) restricted to that pattern (:mod:`.fast_joint`:
     truncated preconditioned CG, a line search on F, the zero blocks held at zero), which
     follows the valley: 136 → 4 outer iterations at the half-zero λ, 19 → 3 at the paper's
     λ, each ending certified at a lower F than before (5068.758 against 5069.157;
     915.5508 against 915.5713). Whether the pattern was right is not assumed: the next
     step measures both block gaps, and a V-step that changes the pattern starts the test
     of "two equal patterns" again. A warm start (a λ path) tries it first, before any
     V-step: a λ path's neighbouring solutions mostly share their pattern.

   FISTA's own Newton polish of the V-step alone is skipped while the joint step applies and
   the V-step target is loose (it cost as much as a joint step and only served that target).

5. Along a λ path (the bench's 20 λ, n = 4000, d = 200) half the time went to the six points where
   modalities enter: the warm joint step certified nothing there (the support had to grow), and a
   FISTA V-step and its polish found the new support. Now the joint step's point, the optimum on
   the old support at the new λ, names the support (:meth:`Fast._enter`,
   :func:`.fast_joint.predict_support`): the zero blocks that violate their zero condition there
   enter, the blocks whose own block step would zero them leave, and the joint step runs again on
   that support; the gaps decide as before, FISTA only if they do not certify. Two changes to the
   joint step made those points certify: blocks that have just entered (‖V_b‖ ~ 1e-6) are stiff
   with their norm's curvature and get their own Hessian block in the preconditioner, and on a
   predicted support a step the line search cuts to 1/16 ends it (a block running into its kink).
   With the step skipped that the quadratic rate already puts below ``ftol`` (warm starts only: in
   a cold fit an early stop costs an outer iteration), and an explicit G⁻¹ in its preconditioner,
   the path went from 5.4–5.9× to 3.0–3.1× one cold fit at its smallest λ (``BENCHMARKS.md``, same
   process), with no FISTA V-step after its first point, the same zero patterns, every point certified.

Not used where G is positive definite: ADMM for the V-step in the eigenbasis of G (every prox
closed form, but the rate depends on the penalty parameter against the spread of G's
spectrum, and each iteration costs two d × d rotations; on the small histogram designs of
tests/solvers/test_fast_rank_deficient.py with λ1 > 0 it took 425–1225 iterations where FISTA
with its polish took 10). On a singular G it is the V-step (:mod:`.fast_admm` says why).
Rejected: screening (a sequential strong rule; at the paper's λ nothing is zero, so it would not
shorten anything there; measured neutral on the λ path, where the support prediction of 5. is what
replaced the V-steps).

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

from collections import deque

import numpy as np

from ..errors import DataError, SolverError
from ..tral.datafit import UStepDatafit, VStepDatafit
from ..tral.norms import ANorm, RNorm
from ..tral.problem import TRALProblem
from ..tral.stats import LeastSquaresData
from .base import Solver, StepInterrupted
from .fast_gap import Gap, u_step_gap, v_step_gap
from .fast_joint import joint_newton, predict_support
from .fast_ustep import solve_u_step
from .fast_vstep import StepResult, VStepState, _anderson, solve_v_step
from .result import SolverResult

DEFAULT_TOL = 1e-6
# Outer iterates combined by each Anderson extrapolation (every K alternations).
OUTER_ANDERSON_K = 3
# Halvings of the extrapolation step tried before it is given up (:func:`_backtrack`).
BACKTRACK_STEPS = 6
# Joint Newton steps on a predicted support, or continued on the same one, after a joint step that
# did not certify (:meth:`Fast._enter`): at most this many per fit before the V-step decides alone
# (the guards' "support_rounds").
ENTRY_ROUNDS = 2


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
           lam1: float, lam2: float, tol: float = 0.0, own_first: bool = False) -> Gap:
    """The smaller of two sound V-step gaps: with the A-part of the dual built from V alone,
    and with the Γ that the last FISTA V-step's prox left in ``state``.

    Both are upper bounds on F_U(V) − min F_U, so the smaller one is. The first is loose
    when a modality has V^jU = 0 (its Γ_j is then a least-squares guess); the prox's Γ is
    the one FISTA stopped on, and without it the outer loop measured a gap 10× above the
    one the V-step had just certified and never stopped (λ = λ_max/20, n = 300, d = 30).
    The first that certifies (≤ ``tol``) is returned without the other: the prox's Γ first,
    V's own first (``own_first``) at a point of the joint Newton step, where V's directions are
    the exact subgradient and the prox's Γ belongs to an earlier V (on the bench's λ path it
    never certified there: a Cholesky solve per point for nothing).
    """
    duals: list[np.ndarray | None] = [None]  # None: Γ from V's own directions (fast_gap.zero_block_gammas)
    if lam2 > 0 and state.Gam is not None and state.Gam.shape == (V.shape[0], U.shape[1]):
        duals = [None, state.Gam] if own_first else [state.Gam, None]
    best = None
    for Gam in duals:
        gap = v_step_gap(df, state.factor, V, U, sizes, lam1, lam2, Gam=Gam)
        if gap.relative <= tol:
            return gap  # already certified: the other gap (a Cholesky solve) is not needed
        best = gap if best is None or gap.gap < best.gap else best
    return best


def _objective(problem: TRALProblem, V: np.ndarray, U: np.ndarray) -> float:
    """Eq. (4) from the sufficient statistics: one product with G (d × d) instead of one with
    the n × d data, for the extrapolation's accept test (the loop's F is problem.objective)."""
    sizes = problem.modality_sizes
    pen = problem.lam1 * RNorm(sizes).value(V) + (problem.lam2 * ANorm(sizes).value(V, U) if problem.lam2 > 0 else 0.0)
    return VStepDatafit.from_data(problem.data, U).value(V) + pen


def _backtrack(problem: TRALProblem, x: np.ndarray, x_acc: np.ndarray, v_shape: tuple[int, int],
               u_shape: tuple[int, int]) -> np.ndarray | None:
    """The best of x + β(x_acc − x), β = 1, 1/2, 1/4, ..., that lowers F below F(x), or None.

    Why a line search: on the bench's instance at the λ zeroing half the modalities the
    alternation drifts for 130 iterations along a nearly flat valley (‖U‖ from 7 to 19),
    the full Anderson point overshoots it (F up by 10² to 10⁵) and was rejected 43 times in
    45, while β = 1/2 or 1/4 lowered F by as much as 5 to 10 alternations. Halving stops
    at the first β after a decrease that no longer improves on the one before.
    """
    nv = v_shape[0] * v_shape[1]

    def F(z: np.ndarray) -> float:
        return _objective(problem, z[:nv].reshape(v_shape), z[nv:].reshape(u_shape))

    f0 = F(x)
    best, f_best, beta = None, f0, 1.0
    for _ in range(BACKTRACK_STEPS):
        z = x + beta * (x_acc - x)
        fz = F(z)
        if fz < f_best:
            best, f_best = z, fz
        elif best is not None:
            break
        beta *= 0.5
    return best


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


def path_entry(problem: TRALProblem, state: VStepState) -> tuple[np.ndarray, np.ndarray]:
    """Where a λ path enters its first point: one exact V-step from (0, 0), then Algorithm 1 step 2.

    (0, 0) is the exact partial optimum of Eq. (4) for λ1 ≥ λ_max of :mod:`convexterrain.tral.thresholds`
    (the V-step's zero condition at U = 0; F does not depend on U at V = 0), so the path starts
    there, above its grid. At U = 0 the A-norm term vanishes and the V-step is Eq. (3) at the
    first λ1, solved by exact BCD (relative gap 1e-3: a start, not a result); U then solves
    the least-squares U-step of Algorithm 1 step 2, H⁺VᵀXᵀY with H = VᵀGV (as :func:`_start`).

    Why: from Algorithm 1's unpenalised start (:func:`_start`) nothing is zero, and the first point
    of the bench's path (λ_max/20, 6 of 10 modalities zero) took 7 alternations and 0.22–0.34 s to
    find its zeros; from here 6 alternations and 0.13–0.18 s (repeated runs in one process), at the
    same certified F to 10 digits.
    """
    data = problem.data
    V = representation_step(data, problem.modality_sizes, problem.lam1, rtol=1e-3, state=state).x
    H = V.T @ (data.gram @ V)
    U = np.linalg.lstsq(H, V.T @ data.xty, rcond=1e-10)[0]
    return V, U


class Fast(Solver):
    """Alternate certified V- and U-steps until (V, U) is a certified partial optimum.

    Parameters
    ----------
    tol : relative duality gap of both block steps at which to stop (default 1e-6).
    inner_max_iter : iteration limit of each block step.
    state : factorisations of G from an earlier fit on the same data (λ paths reuse it).
    anderson : extrapolate the outer alternation (default True). False gives the plain alternation:
        no extrapolation and no joint Newton step.
    joint : Newton on (V, U) jointly once the zero pattern has settled (default True; :mod:`.fast_joint`).
    **options : the other shared options of :class:`~convexterrain.solvers.base.Solver`.

    The result's ``converged`` is true iff both gaps met ``tol``; ``certificate`` holds
    them. When a block step hits ``inner_max_iter`` the loop stops with status
    ``"inner_max_iter: ..."`` at the last point (the V-step's own last point when it is lower).
    """

    name = "fast"
    monotone = True
    decrease_rtol = 1e-9
    default_tol = DEFAULT_TOL
    default_max_iter = 500

    def __init__(self, *, inner_max_iter: int = 10_000, state: VStepState | None = None, anderson: bool = True,
                 joint: bool = True, **options: object) -> None:
        self.inner_max_iter, self.state, self.anderson, self.joint = inner_max_iter, state, anderson, joint
        self._pending_state: VStepState | None = None
        self._warm = False
        super().__init__(**options)

    def solve(self, problem: TRALProblem, V0: np.ndarray | None = None, U0: np.ndarray | None = None) -> SolverResult:
        """As :meth:`Solver.solve`; the default start comes from the normal equations (:func:`_start`)."""
        # A start given by the caller (a λ path's previous solution) usually has the right zero
        # pattern already: the first step then tries the joint Newton step before any V-step.
        self._warm = V0 is not None
        if V0 is None and U0 is None and self.applies_to(problem) is None:
            self._pending_state = self.state or VStepState.build(problem.data.gram, problem.modality_sizes)
            V0, U0 = _start(problem, self._pending_state)
        return super().solve(problem, V0, U0)

    def check(self) -> None:
        super().check()
        if self.tol <= 0:
            raise DataError(f"tol must be > 0 for the fast solver (it stops on a relative duality gap), "
                            f"got {self.tol!r}")

    def setup(self, problem: TRALProblem) -> None:
        self._state = self._pending_state or self.state or VStepState.build(problem.data.gram, problem.modality_sizes)
        self._pending_state = None
        self._outer: deque[np.ndarray] = deque(maxlen=OUTER_ANDERSON_K + 1)
        self._n_accepted, self._t, self._extrapolated = 0, 0, False
        self._pattern: np.ndarray | None = None
        self._joint_tried, self._n_joint = False, 0
        self._after_joint, self._n_entry = False, 0  # _after_joint: the last step was a joint Newton step
        self._gap_at: tuple[np.ndarray, np.ndarray] | None = None  # the (V, U) self._vgap was measured at
        # No gap is measured before the first step (a run with max_iter = 0 certifies nothing).
        self._vgap = self._ugap = Gap(float("inf"), float("nan"))
        self._n_inner = {"v": 0, "u": 0}
        self._u_rel = float("inf")

    def step(self, problem: TRALProblem, V: np.ndarray, U: np.ndarray, F: float) -> tuple[np.ndarray, np.ndarray]:
        data, sizes, lam1, lam2, tol = problem.data, problem.modality_sizes, problem.lam1, problem.lam2, self.tol
        rtol_abs = tol * max(1.0, abs(F))
        if self._t == 0:
            # The start's zero pattern counts as the first of the two equal patterns; a warm
            # start's is taken as settled (see solve) and the joint step tried at once.
            self._pattern = V != 0
            if self._warm:
                joint = self._joint(problem, V, U)
                if joint is not None:
                    return joint
        df_v = VStepDatafit.from_data(data, U)
        after_joint, self._after_joint = self._after_joint, False
        if not self._measured(V, U):
            self._vgap = _v_gap(df_v, self._state, V, U, sizes, lam1, lam2, tol, own_first=after_joint)
        self._gap_at = None
        if self._vgap.gap > rtol_abs and after_joint:
            entered = self._enter(problem, df_v, V, U)
            if entered is not None:
                return entered
        if self._vgap.gap > rtol_abs:
            # Inexact alternation: far from a partial optimum, solving a block step to the
            # final tolerance is wasted; each step is solved to a tenth of the gap just
            # measured, and to tol/2 once that is below tol.
            # A relative gap above 1 says little (the bound is loose there), and a tenth of it
            # let a V-step return F = 10644 from a start at F = 163 (λ1 = 0 on the simulated data):
            # the target is at most 0.1.
            inner = max(0.5 * tol, 0.1 * min(self._vgap.relative, 1.0))
            # FISTA's own Newton polish (V alone) costs about a joint Newton step: it is kept for
            # V-steps near the final tolerance (a λ path's new zero pattern, say) and where the
            # joint step does not apply, and skipped while the alternation is still far off.
            try:
                polish = inner <= 10 * tol or not self._joint_applies()
                # On a singular G the joint step's CG stops short where a norm's curvature is far above
                # the preconditioner's τ (simulated data, λ = (10, 10): V-step gap 9e-5 at its point),
                # and ADMM from there, unpolished, went up in F; the V-step then polishes on its pattern.
                polish = polish or (after_joint and self._state.factor.singular)
                res_v = solve_v_step(df_v, self._state, sizes, lam1, lam2, U, V, rtol=inner,
                                     max_iter=self.inner_max_iter, polish=polish)
            except SolverError as exc:
                # The V-step's last point, uncertified, when it is lower than where it started.
                last = getattr(exc, "x", None)
                if last is not None and _objective(problem, last, U) < _objective(problem, V, U):
                    V = last
                raise StepInterrupted(f"inner_max_iter: {exc}", V, U) from exc
            V, self._n_inner["v"] = res_v.x, self._n_inner["v"] + res_v.n_iter
        df_u = UStepDatafit.from_data(data, V)
        self._ugap = u_step_gap(df_u, V, U, sizes, lam2)
        if self._ugap.gap > rtol_abs:
            # The gap measured here (Γ from the directions of V^jU) can be 100× above the one the
            # last U-step certified with its ADMM Γ; a tenth of it alone was a fixed point that
            # never reached tol (issue 9, n = 5, d = 4). The smaller of the two sets the target.
            inner = max(0.5 * tol, 0.1 * min(self._ugap.relative, self._u_rel, 1.0))
            try:
                res_u = solve_u_step(df_u, V, sizes, lam2, U, rtol=inner, max_iter=self.inner_max_iter)
            except SolverError as exc:
                raise StepInterrupted(f"inner_max_iter: {exc}", V, U) from exc
            U, self._ugap, self._n_inner["u"] = res_u.x, res_u.gap, self._n_inner["u"] + res_u.n_iter
            self._u_rel = res_u.gap.relative
        elif self._vgap.gap <= rtol_abs:
            # Both gaps were met at the start of this step and nothing moved: extrapolating
            # now would only postpone the stop, and stop() need not measure again.
            self._t += 1
            self._extrapolated = False
            self._gap_at = (V, U)
            return V, U
        joint = self._joint(problem, V, U)
        return joint if joint is not None else self._extrapolate(problem, V, U)

    def _joint_applies(self) -> bool:
        """Whether the joint Newton step may still run on the current zero pattern.

        On a singular G too: it was disabled there while its preconditioner was G⁺, blind to the
        flat directions, and FISTA was the V-step (on a histogram design the pair led to a point
        where FISTA could not reach its target). With (G + τI)⁻¹ and the ADMM V-step it runs:
        on the simulated data at λ = (0.1, 1) the alternation alone took 500 outer iterations
        (388 s) without certifying; with it, 33 (14 s)."""
        return self.joint and self.anderson and not self._joint_tried

    def _joint(self, problem: TRALProblem, V: np.ndarray, U: np.ndarray,
               damped: bool = False) -> tuple[np.ndarray, np.ndarray] | None:
        """Newton on the joint problem (:mod:`.fast_joint`) once the zero pattern of V is the
        same at two consecutive outer iterations, kept when F drops; tried again after every
        alternation that keeps the pattern, until an attempt makes no progress.
        :meth:`stop` then measures nothing and the next step measures both gaps."""
        pattern = V != 0
        same = self._pattern is not None and np.array_equal(pattern, self._pattern)
        self._pattern = pattern
        if not same or not self._joint_applies():
            if not same:
                self._joint_tried = False
            return None
        F = _objective(problem, V, U)
        out = joint_newton(problem.data, self._state.factor, V, U, problem.modality_sizes, problem.lam1,
                           problem.lam2, 0.01 * self.tol * max(1.0, abs(F)), damped=damped, rate_stop=self._warm)
        if out is None or not out[2] < F:
            self._joint_tried = True  # no progress on this pattern: not again until it changes
            return None
        self._t += 1
        self._n_joint += 1
        self._extrapolated = self._after_joint = True
        self._outer.clear()
        return out[0], out[1]

    def _enter(self, problem: TRALProblem, df_v: VStepDatafit, V: np.ndarray,
               U: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """After a joint Newton step from a warm start that did not certify: the joint step again, on
        the support changed by the zero blocks that violate their zero condition there and the non-zero
        blocks whose block step would zero them (:func:`.fast_joint.predict_support`), or on the same
        support when there are none; None when it made no progress or ``ENTRY_ROUNDS`` are used. Whether
        the support was right is again decided by the next step's gaps; if not, the V-step takes over.

        Why: along a λ path a warm point whose support must grow (a modality entering) went to a FISTA V-step
        and its Newton polish, about half the bench's path. The joint step's point is the optimum on the old
        support at the new λ, and the violations measured there named the entering blocks exactly at 8 of the
        bench path's 10 such points; at one a block too many, which the leaving test named after the joint
        step on the enlarged support. With this no FISTA V-step is left on that path after its first point.
        """
        # Warm starts only (a λ path's points): in a cold fit the joint step's first points are far from a
        # solution, and on the simulated data (singular G, λ = 0.3) the two rounds cost 14 outer iterations
        # and 4.1 s against 11 and 2.8 s without them.
        if not self._warm or self._n_entry >= ENTRY_ROUNDS or not self.joint or not self.anderson:
            return None
        sizes = problem.modality_sizes
        V_e = predict_support(df_v.G, df_v.M, df_v.B, self._state.gram_lmax, self._state.block_lmax, V, U, sizes,
                              problem.lam1, problem.lam2)
        if V_e is None:
            # No block enters: the support is kept and Newton continues on it (the joint step may have
            # stopped one step early on its predicted rate, fast_joint.joint_newton).
            V_e = V
        self._n_entry += 1
        self._pattern, self._joint_tried = V_e != 0, False
        out = self._joint(problem, V_e, U, damped=True)
        # F(V_e) < F(V) is not guaranteed (the slope of a non-zero modality's A-norm is linearised): kept only
        # below F(V), so that every outer iterate still lowers F.
        return out if out is not None and _objective(problem, *out) < _objective(problem, V, U) else None

    def _extrapolate(self, problem: TRALProblem, V: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Anderson extrapolation of the outer alternation (module docstring), kept only when
        it lowers F; :meth:`stop` then measures nothing and the next step both gaps."""
        self._t += 1
        self._extrapolated = False
        if not self.anderson:
            return V, U
        self._outer.append(np.concatenate([V.ravel(), U.ravel()]))
        if len(self._outer) == OUTER_ANDERSON_K + 1 and self._t % OUTER_ANDERSON_K == 0:
            x_acc = _anderson(list(self._outer))
            if x_acc is not None:
                x_acc = _backtrack(problem, self._outer[-1], x_acc, V.shape, U.shape)
            if x_acc is not None:
                self._outer.clear()
                self._outer.append(x_acc)
                self._n_accepted += 1
                self._extrapolated = True
                return x_acc[: V.size].reshape(V.shape), x_acc[V.size:].reshape(U.shape)
        return V, U

    def _measured(self, V: np.ndarray, U: np.ndarray) -> bool:
        """Whether ``self._vgap`` was measured at this very (V, U) (the same arrays: stop() after a step
        that moved nothing, step() after a stop() that did not certify)."""
        return self._gap_at is not None and self._gap_at[0] is V and self._gap_at[1] is U

    def stop(self, problem: TRALProblem, V: np.ndarray, U: np.ndarray, history: list[float]) -> bool:
        # Certified partial optimum: V optimal for this U and U optimal for this V.
        if self._extrapolated:
            return False
        f = history[-1]
        if not self._measured(V, U):
            self._vgap = _v_gap(VStepDatafit.from_data(problem.data, U), self._state, V, U, problem.modality_sizes,
                                problem.lam1, problem.lam2, self.tol)
            self._gap_at = (V, U)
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
                         "gram": "eigh (singular)" if self._state.factor.singular else "cholesky",
                         "anderson_accepted": self._n_accepted, "joint_newton_accepted": self._n_joint,
                         "support_rounds": self._n_entry}
        return result


def solve(problem: TRALProblem, *, V0: np.ndarray | None = None, U0: np.ndarray | None = None,
          **options: object) -> SolverResult:
    """``Fast(**options).solve(problem, V0, U0)`` (see :class:`Fast`)."""
    return Fast(**options).solve(problem, V0, U0)


__all__ = [
    "DEFAULT_TOL", "Fast", "UStepDatafit", "VStepDatafit", "VStepState", "path_entry", "representation_step", "solve",
    "u_step", "u_step_gap", "v_step", "v_step_gap",
]
