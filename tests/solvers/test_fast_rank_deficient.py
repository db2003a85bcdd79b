"""The ``fast`` solver on rank-deficient X (issue 9): histogram modalities whose columns sum
to the constant feature, a duplicated column, d > n; and the full problem over a range of λ.

On such X, G = XᵀX is singular. The V-step gap used to pay for the part of its dual point
off range(G) (κ), and with weakly curved directions cut as null that part did not vanish
at the optimum: a fit stopped with "fast V-step (fista) stopped after 10000 iterations".
The gap is now taken at the scaled dual point S = −θ∇q, which is sound for every G
(docs/mathematics.md §11); these tests fail on the earlier code.
"""

import os
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import convexterrain as ct
from convexterrain.estimators import ExistenceWarning
from convexterrain.solvers import fast, solve
from convexterrain.solvers.fast import _start
from convexterrain.solvers.fast_vstep import VStepState
from convexterrain.tral import TRALProblem
from convexterrain.tral.stats import LeastSquaresData
from convexterrain.verification import certify_u_step, certify_v_step

# Examples of the full-problem test (about 1 s each); more with CONVEXTERRAIN_FULL_EXAMPLES=40.
FULL_EXAMPLES = int(os.environ.get("CONVEXTERRAIN_FULL_EXAMPLES", "8"))
TIGHT = {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10}


@pytest.fixture(scope="module")
def small_sim():
    """One simulated run per terrain, 40 instances of 96 × 72 frames, through the feature pipeline."""
    from convexterrain import repro

    return repro.simulate_dataset(runs_per_terrain=1, seed=5, n_instances=40, progress=False, width=96, height=72)


def histogram_instance(seed: int, n: int = 12, hist: tuple[int, ...] = (6, 5), d_f: int = 4, c: int = 3, r: int = 2):
    """X = [two histograms (rows sum to 1), 4 features and a copy of the first]: rank ≤ d − 2,
    and TRAL's constant feature adds a third exactly flat direction."""
    rng = np.random.default_rng(seed)
    H = [rng.dirichlet(np.ones(k), size=n) for k in hist]
    F = rng.standard_normal((n, d_f))
    X = np.hstack(H + [F, F[:, :1]])
    labels = np.concatenate([np.arange(c), rng.integers(0, c, n - c)])
    Y = rng.standard_normal((n, r)) + 0.5 * labels[:, None]
    return X, Y, labels, (*hist, d_f + 1)


def test_tral_fast_certifies_on_rank_deficient_x():
    """d = 16 > n = 12, three flat directions: fast reaches mm's F (or lower), certified.

    On the earlier code the same fit stopped at 'inner_max_iter' (FISTA's V-step at relative
    gap 1.1e-6 against the 1.8e-7 asked for), uncertified. Measured on this instance: the
    alternation creeps along a flat valley (mm stops at F = 4.9519986 at its default tol 1e-8
    and at 4.9519971 at 1e-12; fast certifies 4.9519989 at 1e-8 and 4.9519971 at 1e-10), so
    fast is asked for 1e-10 and compared with mm as a user runs it."""
    X, Y, labels, sizes = histogram_instance(2)
    assert np.linalg.matrix_rank(X) <= X.shape[1] - 2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExistenceWarning)
        mm = ct.TRAL(lam1=0.1, lam2=0.1, solver="mm", max_iter=3000, tol=1e-8).fit(X, Y, labels, sizes)
        fa = ct.TRAL(lam1=0.1, lam2=0.1, solver="fast", max_iter=3000, tol=1e-10).fit(X, Y, labels, sizes)
    assert mm.result_.converged
    assert fa.result_.converged, fa.result_.status
    assert fa.result_.objective <= mm.result_.objective
    cert = fa.result_.certificate
    assert max(cert["relative_v_step_gap"], cert["relative_u_step_gap"]) <= 1e-10


def test_u_step_admm_reaches_tight_tolerances_on_a_creeping_fit():
    """Histogram draw 7: the fit creeps along a valley with ‖U‖ growing (≈ 30 at the end). With ρ
    fixed, the U-step's ADMM stalled at relative gap 2.2e-7 against the 5e-8 asked for at tol 1e-7
    (status inner_max_iter, F = 5.6414); with residual balancing the fit certifies (measured
    F = 5.5670, 106 outer iterations; mm at tol 1e-8 stops at 5.5666, further along the valley)."""
    X, Y, labels, sizes = histogram_instance(7)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExistenceWarning)
        fa = ct.TRAL(lam1=0.1, lam2=0.1, solver="fast", max_iter=3000, tol=1e-7).fit(X, Y, labels, sizes)
    assert fa.result_.converged, fa.result_.status
    assert fa.result_.certificate["relative_u_step_gap"] <= 1e-7


@st.composite
def rank_deficient(draw):
    seed = draw(st.integers(0, 2**31 - 1))
    n = draw(st.integers(6, 20))
    hist = tuple(draw(st.lists(st.integers(2, 5), min_size=1, max_size=2)))
    X, Y, labels, sizes = histogram_instance(seed, n=n, hist=hist, d_f=draw(st.integers(1, 3)))
    X = np.hstack([X, np.ones((n, 1))])  # the constant feature: flat with every histogram
    sizes = (*sizes, 1)
    Z = np.eye(3)[labels]
    rng = np.random.default_rng(seed + 1)
    return X, Y, Z, sizes, rng


@settings(deadline=None, max_examples=10, suppress_health_check=[HealthCheck.too_slow])
@given(rank_deficient(), st.sampled_from([(1.0, 0.0), (1.0, 1.0), (0.3, 2.0), (0.0, 1.0)]),
       st.sampled_from([0.05, 0.3]))
def test_v_step_gap_is_sound_and_vanishes_on_singular_g(inst, mix, scale):
    """On singular G: the fast V-step certifies 1e-8 at Clarabel's objective, and its gap at
    perturbed points is never below their true suboptimality (measured against the best of
    fast's and Clarabel's objectives, which is ≥ the minimum)."""
    X, Y, Z, sizes, rng = inst
    U = rng.standard_normal((Z.shape[1], Y.shape[1]))
    lmax = ct.lambda_max(X, Z, sizes)
    lam1, lam2 = scale * lmax * mix[0], scale * lmax * mix[1]
    data = LeastSquaresData.compressed(X, Y, Z)
    own = fast.v_step(data, sizes, lam1, lam2, U, rtol=1e-8, max_iter=100_000)
    p = TRALProblem.from_arrays(X, Y, Z, sizes, lam1, lam2)
    try:
        Vc = ct.solve_v_step(X, Y, Z, U, sizes, lam1, lam2, solver="clarabel", **TIGHT)
    except ct.SolverError:
        Vc = ct.solve_v_step(X, Y, Z, U, sizes, lam1, lam2, solver="clarabel")
    f_ref = min(p.objective(own.x, U), p.objective(Vc, U))
    assert p.objective(own.x, U) <= f_ref + 1e-8 * max(1.0, f_ref)
    df = fast.VStepDatafit.from_data(data, U)
    state = VStepState.build(df.G, sizes)
    assert state.factor.singular
    for t in (1e-6, 1e-3, 1e-1):
        V = own.x + t * rng.standard_normal(own.x.shape)
        gap = fast.v_step_gap(df, state.factor, V, U, sizes, lam1, lam2)
        assert gap.gap >= p.objective(V, U) - f_ref - 1e-9 * max(1.0, f_ref)


def loud_histogram_instance(seed: int):
    """The histogram design with the constant feature and one feature 300× louder than the
    rest: λ_max(G) is large while the histograms' flat directions stay flat, the shape of the
    simulated dataset's G (docs/mathematics.md §11), at n = 60, d = 20."""
    X, Y, labels, sizes = histogram_instance(seed, n=60, hist=(8, 6), d_f=4)
    X = np.hstack([X, np.ones((X.shape[0], 1))])
    X[:, -2] *= 300.0
    return X, Y, np.eye(3)[labels], (*sizes, 1)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("mix", [(0.1, 0.1), (0.0, 0.2), (0.1, 0.0)])
def test_v_step_on_singular_g_is_admm_and_reaches_clarabel(seed, mix):
    """On a singular, badly scaled G the V-step (U ≠ 0) is ADMM in G's eigenbasis (solvers/fast_admm.py)
    and certifies 1e-8 at Clarabel's objective. FISTA, which ran here before, stopped at its
    10 000 iterations for λ1 = 0 (relative gaps 6.7e-4, 4.8e-3, 1.3e-2 on the three seeds, F up
    to 1.3 % above Clarabel's), because a step of 1/L cannot move along a near-flat direction."""
    X, Y, Z, sizes = loud_histogram_instance(seed)
    U = np.random.default_rng(seed).standard_normal((3, 2))
    lmax = ct.lambda_max(X, Z, sizes)
    lam1, lam2 = mix[0] * lmax, mix[1] * lmax
    data = LeastSquaresData.compressed(X, Y, Z)
    own = fast.v_step(data, sizes, lam1, lam2, U, rtol=1e-8)
    assert own.method == "admm" and own.gap.relative <= 1e-8
    p = TRALProblem.from_arrays(X, Y, Z, sizes, lam1, lam2)
    Vc = ct.solve_v_step(X, Y, Z, U, sizes, lam1, lam2, solver="clarabel")
    F, Fc = p.objective(own.x, U), p.objective(Vc, U)
    assert F <= Fc + 1e-8 * Fc
    assert Fc - F <= 1e-8 * Fc + own.gap.gap  # Clarabel's point is no better than the certificate allows
    if lam1 == 0:
        # A modality that Clarabel's V^jU leaves at zero is zero in fast's V^jU to the rounding of
        # the product (V is large here: with λ1 = 0 nothing penalises V^j off range(U)).
        an, anc = p.a_norm.block_norms(own.x, U), p.a_norm.block_norms(Vc, U)
        assert np.all(an[anc <= 1e-7 * anc.max()] <= 1e-12 * np.linalg.norm(own.x) * np.linalg.norm(U, 2))


def _perturbed_loud_instance(seed: int, eps: float):
    """loud_histogram_instance with each row of the first histogram scaled by 1 + eps·noise: its bins
    then sum to 1 + O(eps), and the flat direction (bins against the constant feature) becomes a
    direction of real curvature far below G's resolution (the shape of the simulated features)."""
    X, Y, Z, sizes = loud_histogram_instance(seed)
    X = X.copy()
    X[:, :8] *= 1.0 + eps * np.random.default_rng(seed).standard_normal((X.shape[0], 1))
    return X, Y, Z, sizes


@pytest.mark.parametrize(("seed", "eps", "mix"), [
    (0, 0.0, 0.2), (3, 0.0, 0.2), (1, 0.0, 0.05),  # exact histograms: did not certify before (inner_max_iter)
    (2, 1e-6, 0.2), (3, 1e-7, 0.05),  # perturbed: certified before at gaps 6e-11 and 2e-13, F 0.69 and 2.6 too high
])
def test_v_step_certificate_at_lam1_zero_is_sound_or_refused(seed, eps, mix):
    """λ1 = 0 on a singular G: a TRAL fit with ``fast`` and then its V-step at the fit's U either certify
    a gap that Clarabel (on X, which resolves the perturbed direction) confirms, or say that G cannot
    resolve the V-step (fast_gap.unresolved_gradient). Exact histograms certify."""
    X, Y, Z, sizes = _perturbed_loud_instance(seed, eps)
    lam2 = mix * ct.lambda_max(X, Z, sizes)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = ct.TRAL(lam1=0.0, lam2=lam2, solver="fast", max_iter=100, fit_intercept=False).fit(X, Y, Z.argmax(1),
                                                                                                 sizes)
    U = fit.U_
    p = TRALProblem.from_arrays(X, Y, Z, sizes, 0.0, lam2)
    Fc = p.objective(ct.solve_v_step(X, Y, Z, U, sizes, 0.0, lam2, solver="clarabel"), U)
    try:
        own = fast.v_step(LeastSquaresData.compressed(X, Y, Z), sizes, 0.0, lam2, U, rtol=1e-9)
    except ct.SolverError as exc:
        assert eps > 0 and "not determined from G" in str(exc)
        assert not fit.converged_
        return
    assert eps == 0 and fit.converged_
    assert p.objective(own.x, U) - own.gap.gap <= Fc + 1e-9 * Fc  # the certified lower bound holds
    assert p.objective(own.x, U) <= Fc + 1e-7 * Fc


def test_a_failed_v_step_keeps_its_last_point_when_lower():
    """A V-step that cannot certify (λ1 = 0, perturbed histograms, 25 ADMM iterations allowed) ends the
    fit with ``inner_max_iter`` at the V-step's last point, not at the start it was given."""
    X, Y, Z, sizes = _perturbed_loud_instance(2, 1e-6)
    lam2 = 0.2 * ct.lambda_max(X, Z, sizes)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = ct.TRAL(lam1=0.0, lam2=lam2, solver="fast", fit_intercept=False,
                      solver_options={"inner_max_iter": 25}).fit(X, Y, Z.argmax(1), sizes)
    res = fit.result_
    assert res.status.startswith("inner_max_iter") and res.n_iter == 1
    assert res.objective < 0.2 * res.history[0]  # 181.9 from 1709.5; before, the start was returned


def test_tral_fast_on_a_small_simulated_dataset(small_sim):
    """The simulated features (d = 561 > n = 40, histograms, the bias column): fast certifies the
    paper's λ and its point is a partial optimum by Clarabel's block steps too. Measured: 1.4 s and
    F = 2.75528236; mm took 116.5 s to 2.755282654, the earlier fast (FISTA V-step) 37.4 s."""
    ds = small_sim
    model = ct.TRAL(lam1=0.1, lam2=0.1, solver="fast").fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)
    res = model.result_
    assert res.converged, res.status
    assert max(res.certificate["relative_v_step_gap"], res.certificate["relative_u_step_gap"]) <= 1e-6
    X, Y, Z = model.problem_arrays(ds.X, ds.Y, ds.terrain)
    V, U, sizes = model.problem_solution()
    p = TRALProblem.from_arrays(X, Y, Z, sizes, 0.1, 0.1)
    F = p.objective(V, U)
    assert abs(F - res.objective) <= 1e-9 * F
    Vc = ct.solve_v_step(X, Y, Z, U, sizes, 0.1, 0.1, solver="clarabel")
    Uc = ct.solve_u_step(X, Y, V, sizes, 0.1, solver="clarabel")
    assert F <= p.objective(Vc, U) + 1e-6 * F and F <= p.objective(V, Uc) + 1e-6 * F


# ------------------------------------------------------------------ the full problem, Eq. (4)
#
# What is compared, and why. Eq. (4) is biconvex, not convex (docs/mathematics.md §3), so two
# sound alternations from the same start may stop at different partial optima: fast's plain
# alternation (anderson=False) solves each block step only to a tenth of the gap just measured
# (inexact alternation), `alternating` solves each with Clarabel, and their paths separate by
# the inner tolerances. Where no minimiser is proven (F above the existence level L_∞ of
# docs/mathematics.md §10) V → 0 while ‖U‖ grows and every solver creeps (measured: mm too after
# 20 000 iterations), and the plain alternation can creep where one exists: a draw where fast
# has not converged after 500 alternations must still be decreasing F, and is not counted.
# For every draw where it converged:
#   1. fast certifies a partial optimum at 1e-10 (its own gaps), and the lower bounds of the
#      verification suite's independent certify_v_step / certify_u_step are below its F;
#   2. at fast's point, the convex V-step at its U and the U-step at its V solved by Clarabel
#      are no lower than fast's F beyond 1e-8 relative: (V, U) is a partial optimum by a second
#      solver, not only by fast's own test (not `mm` started there: a partial optimum need not be
#      a local minimum, and on a draw without a minimiser mm walked from fast's F = 5.118 to 4.714
#      with V → 1e-5, ‖U‖ → 1e4); where the V-step is strictly convex (X of full
#      column rank: the partial optimum in V is unique) Clarabel's zero pattern is fast's;
#   3. when `alternating` from the same start stops at the same partial optimum (F within
#      1e-6 and (V, U) within 1e-3), fast's F is not above it beyond 1e-8 relative and the
#      zero patterns agree. Draws where Clarabel fails inside `alternating` compare 1–2 only.
@st.composite
def full_instances(draw):
    sizes = tuple(draw(st.lists(st.integers(1, 4), min_size=1, max_size=3)))
    d = sum(sizes)
    n = draw(st.integers(max(4, d // 2), 24))  # d > n in some draws
    c, r = draw(st.integers(2, 3)), draw(st.integers(1, 2))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, d)) * rng.uniform(0.5, 2.0, d)
    Z = np.eye(c)[np.concatenate([np.arange(c), rng.integers(0, c, n - c)])]
    Y = Z @ rng.standard_normal((c, r)) + 0.3 * rng.standard_normal((n, r))
    s1, s2 = draw(st.sampled_from([0.05, 0.3, 1.5])), draw(st.sampled_from([0.0, 0.05, 0.3]))
    return X, Y, Z, sizes, s1, s2


def _zero_blocks(norms: np.ndarray, scale: float) -> np.ndarray:
    # Zero to an interior-point solver's accuracy: Clarabel's zeros at its default tolerances are
    # ~1e-9 (one draw: 1.4e-9 where fast's V is exactly 0), so the scale is floored at 1.
    return norms <= 1e-6 * max(scale, 1.0)


@settings(deadline=None, max_examples=FULL_EXAMPLES,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(full_instances())
def test_full_problem_fast_against_alternating(inst):
    X, Y, Z, sizes, s1, s2 = inst
    lmax = ct.lambda_max(X, Z, sizes)  # 1.5 λ_max: Eq. (3)'s all-zero threshold is passed
    lam1, lam2 = s1 * lmax, s2 * lmax
    p = TRALProblem.from_arrays(X, Y, Z, sizes, lam1, lam2)
    V0, U0 = _start(p, VStepState.build(p.data.gram, p.modality_sizes))
    res = solve(p, "fast", V0=V0, U0=U0, tol=1e-10, max_iter=500, anderson=False)
    if not res.converged:
        # Creeping, not stalling: F still falls over the last 100 alternations (where no minimiser
        # is proven, and where one is but the plain alternation is slow); the draw is not counted.
        h = res.history
        assert len(h) > 100 and h[-1] < h[-100], (res.status, len(h), h[-1])
        assume(False)
    c = res.certificate
    assert max(c["relative_v_step_gap"], c["relative_u_step_gap"]) <= 1e-10
    # 1. the independent certificates: their lower bounds on min_V F(·, U) and min_U F(V, ·) must
    # not exceed the F fast attained. (Their bounds carry modelled rounding allowances and are
    # looser than fast's own gaps: certify_v_step gave 1.1e-4 relative on a draw where Clarabel's
    # V-step at the same U confirms fast's point to 6e-9, so "ok" at fast's 1e-10 is not asked.)
    F = res.objective
    cv = certify_v_step(res.V, res.U, X, Y, Z, sizes, lam1, lam2)
    cu = certify_u_step(res.V, res.U, X, Y, sizes, lam2)
    assert cv.lower_bound <= F + 1e-12 * max(1.0, F) and cu.lower_bound <= F + 1e-12 * max(1.0, F)
    # 2. a partial optimum by Clarabel's block steps (its default tolerances, ~1e-8: fast may be
    # the more accurate of the two, so the comparison is one-sided)
    Vc = ct.solve_v_step(X, Y, Z, res.U, sizes, lam1, lam2, solver="clarabel")
    Uc = ct.solve_u_step(X, Y, res.V, sizes, lam2, solver="clarabel")
    assert F <= p.objective(Vc, res.U) + 1e-8 * max(1.0, F)
    assert F <= p.objective(res.V, Uc) + 1e-8 * max(1.0, F)
    scale = float(np.abs(res.V).max(initial=0.0))
    if np.linalg.matrix_rank(X) == X.shape[1]:
        assert np.array_equal(_zero_blocks(p.r_norm.block_norms(res.V), scale),
                              _zero_blocks(p.r_norm.block_norms(Vc), scale))
    # 3. the exact alternation from the same start
    try:
        alt = solve(p, "alternating", V0=V0, U0=U0, tol=1e-12, max_iter=200)
    except ct.SolverError:
        return
    dv = np.linalg.norm(res.V - alt.V) / max(np.linalg.norm(res.V), 1e-300)
    du = np.linalg.norm(res.U - alt.U) / max(np.linalg.norm(res.U), 1e-300)
    if abs(alt.objective - F) <= 1e-6 * max(1.0, F) and max(dv, du) <= 1e-3:
        # The same partial optimum: F within 1e-6 AND the points within 1e-3 of each other. F alone
        # was not enough: on one draw alternating stopped 5.6e-7 below fast's F = 27.65335 (fast
        # certified at 1e-10 and confirmed by Clarabel's block steps, 2. above); on others F agreed
        # to 3e-7 or better while U differed by 0.9 to 9.7 relative (U is not unique where columns
        # of V vanish). One-sided: `alternating` stops on a relative change of F, so it may stop
        # short of the partial optimum (2e-6 above fast's certified F on one draw).
        assert F <= alt.objective + 1e-8 * max(1.0, F), (alt.objective, F, dv, du)
        sa = max(scale, float(np.abs(alt.V).max(initial=0.0)))
        assert np.array_equal(_zero_blocks(p.r_norm.block_norms(res.V), sa),
                              _zero_blocks(p.r_norm.block_norms(alt.V), sa))
    # Otherwise the two stopped at different points, and nothing relates their F: `alternating`
    # stops on a relative change of F, not a certificate (one draw: it stopped "converged" at
    # F = 5.0602 where certify_v_step does not certify 1e-6, while fast certified 5.0728).


@pytest.mark.parametrize("seed", [0, 1])
def test_fast_start_is_the_alternating_start(seed):
    """Both alternations start from Algorithm 1's least-squares point (so comparison 3 above
    is from the same start): fast's normal equations give the same F as the SVD route."""
    from convexterrain.solvers.init import least_squares_init

    X, Y, labels, sizes = histogram_instance(seed, n=20)
    p = TRALProblem.from_arrays(X, Y, np.eye(3)[labels], sizes, 0.1, 0.1)
    V0, U0 = _start(p, VStepState.build(p.data.gram, p.modality_sizes))
    V1, U1 = least_squares_init(p)
    assert abs(p.objective(V0, U0) - p.objective(V1, U1)) <= 1e-8 * p.objective(V1, U1)


# ------------------------------------------------------- zero modalities whose blocks are near-active
#
# On the simulated data at λ = (10, 10) the fit crept for 500 outer iterations (issue 9): a zero
# modality's R-blocks needed a Γ_j that brings them into their λ1-balls, which the least-squares Γ_j
# of fit_gamma did not (so the gap at the exact V-step minimiser stayed at 7.9e-3 relative), and a
# block that ADMM left at 1e-8 held Newton on the wrong pattern. These instances have the same
# structure at n = 20: two histograms, four features and the bias column, c = 5, r = 2.
def biased_histogram_instance(seed: int, n: int = 20, hist: tuple[int, ...] = (6, 5), d_f: int = 4, c: int = 5,
                              r: int = 2):
    rng = np.random.default_rng(seed)
    H = [rng.dirichlet(np.ones(k), size=n) for k in hist]
    X = np.hstack(H + [rng.standard_normal((n, d_f)), np.ones((n, 1))])
    labels = np.concatenate([np.arange(c), rng.integers(0, c, n - c)])
    Y = rng.standard_normal((n, r)) + 0.5 * labels[:, None]
    return X, Y, np.eye(c)[labels], (*hist, d_f, 1)


def test_zero_modality_gap_needs_the_minimax_gamma():
    """At the exact V-step minimiser the gap certifies only with the minimax Γ of the zero modality.

    Measured (seed 20, λ = 0.5): the bias is zero; with the least-squares Γ_j the scaled dual point's
    gap is 2.0e-2 relative, with the minimax Γ_j 1e-15."""
    from convexterrain.solvers.fast_gap import fit_gamma, scaled_dual_gap, v_step_gap
    from convexterrain.solvers.fast_newton import dense_newton_polish
    from convexterrain.tral.datafit import VStepDatafit
    from convexterrain.tral.norms import ANorm, RNorm

    X, Y, Z, sizes = biased_histogram_instance(20)
    lam = 0.5
    U = np.random.default_rng(1020).standard_normal((5, 2))
    p = TRALProblem.from_arrays(X, Y, Z, sizes, lam, lam)
    Vc = ct.solve_v_step(X, Y, Z, U, sizes, lam, lam, solver="clarabel")
    df = VStepDatafit.from_data(p.data, U)
    state = VStepState.build(p.data.gram, sizes)
    # Newton on Clarabel's pattern (its 1e-10 blocks pruned): the minimiser to rounding.
    V, gap = dense_newton_polish(df, state.factor, Vc, U, sizes, lam, lam, 1e-14)
    assert not V[-1].any() and V[:-1].any()  # the bias modality is zero, the others are not
    assert p.objective(V, U) <= p.objective(Vc, U) + 1e-12 * p.objective(Vc, U)
    assert gap.relative <= 1e-9
    assert v_step_gap(df, state.factor, V, U, sizes, lam, lam).relative <= 1e-9
    # The least-squares Γ of the zero modality leaves one of its blocks outside the λ1-ball.
    grad = df.gradient(V)
    Gam = ANorm(sizes).gammas(V, U) * lam
    Gam[-1:] = fit_gamma(-grad[-1:], U, lam)
    assert np.abs(-grad[-1] - (Gam[-1:] @ U.T)[0]).max() > lam
    q, pen = df.value(V), lam * (RNorm(sizes).value(V) + ANorm(sizes).value(V, U))
    assert scaled_dual_gap(q, grad, V, pen, Gam @ U.T, sizes, lam) > 1e-4 * (q + pen)


def test_tral_fast_certifies_where_a_zero_modality_is_near_active():
    """Seed 2, λ = 0.3: before the minimax Γ and the pruning, 500 outer iterations (34 s) without a
    certificate at F = 32.2492365; now certified in 8 (0.8 s) at F = 32.2489694, a partial optimum by
    Clarabel's block steps too."""
    X, Y, Z, sizes = biased_histogram_instance(2)
    lam = 0.3
    p = TRALProblem.from_arrays(X, Y, Z, sizes, lam, lam)
    res = solve(p, "fast", tol=1e-8, max_iter=100)
    assert res.converged, res.status
    assert max(res.certificate["relative_v_step_gap"], res.certificate["relative_u_step_gap"]) <= 1e-8
    F = p.objective(res.V, res.U)
    Vc = ct.solve_v_step(X, Y, Z, res.U, sizes, lam, lam, solver="clarabel")
    Uc = ct.solve_u_step(X, Y, res.V, sizes, lam, solver="clarabel")
    assert F <= p.objective(Vc, res.U) + 1e-8 * F and F <= p.objective(res.V, Uc) + 1e-8 * F
