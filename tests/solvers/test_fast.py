"""Acceptance tests of the ``fast`` solver: agreement with Clarabel and mm, exact zeros,
and duality gaps checked against the verification suite's independent certificates."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import convexterrain as ct
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.solvers import fast, solve
from convexterrain.tral import TRALProblem
from convexterrain.tral.stats import LeastSquaresData
from convexterrain.verification import certify_representation, certify_u_step, certify_v_step

# Clarabel tightened so that the comparison at 1e-8 measures fast, not Clarabel's default 1e-8 stop.
TIGHT = {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10}
RTOL = 1e-8


@st.composite
def instances(draw):
    """Random shapes, d > n included, with a λ scale relative to the all-zero threshold."""
    sizes = tuple(draw(st.lists(st.integers(1, 6), min_size=1, max_size=4)))
    d = sum(sizes)
    n = draw(st.integers(max(4, d // 2), 40))  # d > n for about a third of the draws
    c = draw(st.integers(2, 4))
    r = draw(st.integers(1, 3))
    seed = draw(st.integers(0, 2**31 - 1))
    scale = draw(st.sampled_from([0.02, 0.2, 0.6, 1.5]))  # 1.5: above the all-zero threshold
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, d)) * rng.uniform(0.3, 2.0, d)
    labels = np.concatenate([np.arange(c), rng.integers(0, c, n - c)])
    Z = np.eye(c)[labels]
    Y = rng.standard_normal((n, r))
    return X, Y, Z, sizes, scale, rng


def _zero_pattern_agrees(norms_fast: np.ndarray, norms_ref: np.ndarray) -> None:
    """Fast's exact zeros are (numerically) zero in the reference, and the reference's
    clearly non-zero blocks are non-zero in fast."""
    # An interior-point "zero" is ~1e-10, so the tolerance has an absolute floor.
    scale = max(float(norms_ref.max(initial=0.0)), float(norms_fast.max(initial=0.0)), 1e-3)
    assert np.all(norms_ref[norms_fast == 0] <= 1e-4 * scale), (norms_fast, norms_ref)
    assert np.all(norms_fast[norms_ref > 1e-3 * scale] > 0), (norms_fast, norms_ref)


def _close(a: float, b: float, two_sided: bool = True) -> None:
    """|a − b| ≤ 1e-8 relative; one-sided (a not above b) when b is a less accurate reference."""
    diff = a - b if not two_sided else abs(a - b)
    assert diff <= RTOL * max(1.0, abs(b)), (a, b, (a - b) / max(1.0, abs(b)))


def _clarabel(fn, *args):
    """Clarabel tightened; where it reports the tight solve inaccurate, its defaults
    (then the comparison is one-sided: fast may be the more accurate of the two)."""
    try:
        return fn(*args, solver="clarabel", **TIGHT), True
    except ct.SolverError:
        return fn(*args, solver="clarabel"), False


@settings(deadline=None, max_examples=12, suppress_health_check=[HealthCheck.too_slow])
@given(instances())
def test_representation_agrees_with_clarabel(inst):
    X, Y, Z, sizes, scale, _ = inst
    lam1 = scale * ct.lambda_max(X, Z, sizes)
    V = ct.representation_learning(X, Z, sizes, lam1, solver="fast")
    Vc, tight = _clarabel(ct.representation_learning, X, Z, sizes, lam1)
    p = TRALProblem.from_arrays(X, np.zeros((X.shape[0], 1)), Z, sizes, lam1, 0.0)
    U0 = np.zeros((Z.shape[1], 1))
    _close(p.objective(V, U0), p.objective(Vc, U0), tight)
    _zero_pattern_agrees(p.r_norm.block_norms(V), p.r_norm.block_norms(Vc))
    if scale > 1:
        assert not np.any(V), "above the all-zero threshold every block must be exactly zero"
    assert certify_representation(V, X, Z, sizes, lam1, rtol=1e-8).ok


@settings(deadline=None, max_examples=12, suppress_health_check=[HealthCheck.too_slow])
@given(instances(), st.sampled_from([(1, 0), (0, 1), (1, 1), (0.3, 2.0)]))
def test_v_step_agrees_with_clarabel(inst, mix):
    X, Y, Z, sizes, scale, rng = inst
    U = rng.standard_normal((Z.shape[1], Y.shape[1]))
    lmax = ct.lambda_max(X, Z, sizes)
    lam1, lam2 = scale * lmax * mix[0], scale * lmax * mix[1]
    # Through the module, not ct.solve_v_step, for its iteration limit: with λ2 > 0 and a
    # singular G (d > n) the accelerated proximal gradient is only sublinear and some
    # draws need more than the default 10⁴ iterations for a 1e-8 gap.
    own = fast.v_step(LeastSquaresData.compressed(X, Y, Z), sizes, lam1, lam2, U, rtol=1e-8, max_iter=100_000)
    V = own.x
    Vc, tight = _clarabel(ct.solve_v_step, X, Y, Z, U, sizes, lam1, lam2)
    p = TRALProblem.from_arrays(X, Y, Z, sizes, lam1, lam2)
    _close(p.objective(V, U), p.objective(Vc, U), tight)
    if lam1 > 0:
        _zero_pattern_agrees(p.r_norm.block_norms(V), p.r_norm.block_norms(Vc))
    if lam2 > 0:
        _zero_pattern_agrees(p.a_norm.block_norms(V, U), p.a_norm.block_norms(Vc, U))
    # Two independent lower bounds on min F: fast's own (F − gap) and the verification
    # suite's. Neither may exceed a value actually attained (Clarabel's or fast's F).
    attained = min(p.objective(V, U), p.objective(Vc, U))
    slack = 1e-12 * max(1.0, attained)
    assert own.gap.objective - own.gap.gap <= attained + slack
    assert certify_v_step(V, U, X, Y, Z, sizes, lam1, lam2).lower_bound <= attained + slack


@settings(deadline=None, max_examples=12, suppress_health_check=[HealthCheck.too_slow])
@given(instances())
def test_u_step_agrees_with_clarabel_and_mm(inst):
    X, Y, Z, sizes, scale, rng = inst
    V = rng.standard_normal((X.shape[1], Z.shape[1]))
    V[: sizes[0]] = 0.0  # a modality zeroed by a V-step drops out of the U-step
    lam2 = scale * 2.0 * float(np.linalg.norm(X @ V, 2) * np.linalg.norm(Y))
    U = ct.solve_u_step(X, Y, V, sizes, lam2, solver="fast")
    Uc, tight = _clarabel(ct.solve_u_step, X, Y, V, sizes, lam2)
    Um = ct.solve_u_step(X, Y, V, sizes, lam2, solver="mm")
    p = TRALProblem.from_arrays(X, Y, Z, sizes, 0.0, lam2)
    _close(p.objective(V, U), p.objective(V, Uc), tight)
    assert p.objective(V, U) <= p.objective(V, Um) + RTOL * max(1.0, p.objective(V, Um))
    # The verification suite's independent certificate: its lower bound is below the attained
    # values, and fast's point certifies (before the U-step radius of docs/mathematics.md §7 the
    # zeroed modality left only the all-flat split finite: 22 of 300 such draws failed, bound up
    # to 2.0 relative; the test below is one of them).
    attained = min(p.objective(V, U), p.objective(V, Uc))
    cert = certify_u_step(V, U, X, Y, sizes, lam2)
    assert cert.lower_bound <= attained + 1e-12 * max(1.0, attained)
    assert cert.ok, cert.summary


def test_u_step_certificate_is_tight_when_a_modality_of_v_is_zero():
    # Found by the hypothesis test above: fast, Clarabel and mm all reach F = 4.93316 (a 1-D
    # lasso in w = V^2 U), yet the certified bound is 3.35.
    V = np.array([[0.0, 0.0], [-0.31630016, 0.41163054]])
    X = np.array([[0.15391422, -0.2496284], [0.78398138, 0.19822169], [-0.65574635, 0.68327838],
                  [1.59630794, 1.78962608]])
    Y = np.array([[0.04132598], [-2.32503077], [-0.21879166], [-1.24591095]])
    lam2 = 0.10674695209313681
    U = ct.solve_u_step(X, Y, V, (1, 1), lam2, solver="fast")
    assert certify_u_step(V, U, X, Y, (1, 1), lam2, rtol=1e-8).ok


def test_fast_gap_bounds_the_true_suboptimality(rng):
    """The gap the solver stops on is an upper bound on F − min F at every point tried."""
    ds = make_tral_instance(n=60, modality_sizes=(3, 4, 2, 5), n_classes=3, seed=3)
    X, Y, Z, sizes = ds.X, ds.Y, ds.Z, ds.modality_sizes
    U = rng.standard_normal((3, 2))
    data = LeastSquaresData.compressed(X, Y, Z)
    for lam1, lam2 in [(5.0, 0.0), (0.0, 5.0), (5.0, 5.0)]:
        opt = fast.v_step(data, sizes, lam1, lam2, U, rtol=1e-12)
        p = TRALProblem.from_arrays(X, Y, Z, sizes, lam1, lam2)
        f_star = p.objective(opt.x, U) - opt.gap.gap
        df = fast.VStepDatafit.from_data(data, U)
        state = fast.VStepState.build(df.G, sizes)
        for t in (1e-4, 1e-2, 1.0):
            V = opt.x + t * rng.standard_normal(opt.x.shape)
            gap = fast.v_step_gap(df, state.factor, V, U, sizes, lam1, lam2)
            assert gap.gap >= p.objective(V, U) - f_star - 1e-9 * max(1.0, f_star)
            cert = certify_v_step(V, U, X, Y, Z, sizes, lam1, lam2)
            # Both are upper bounds on the same suboptimality: neither may be below it.
            assert cert.bound >= p.objective(V, U) - f_star - 1e-9 * max(1.0, f_star)


# What is compared, and why only this λ. Eq. (4) is not convex (docs/mathematics.md §3):
# different descent paths may stop at different partial optima, so agreement at 1e-8 is
# only meaningful between solvers that take the same steps from the same start. Here
# that is fast with plain alternation (anderson=False: each block minimised exactly, as
# `alternating` does) against `alternating`, both from Algorithm 1's least-squares start;
# mm's smoothed steps follow nearly the same path. At (20, 20), (20, 0), (0, 20) on this
# instance the alternations stop at partial optima that differ by 1e-8 to 1e-6 relative,
# or Clarabel reports "optimal_inaccurate" (measured; see the closing note of issue 9).
# The default (Anderson-extrapolated) fast is checked for what it promises instead: a
# certified partial optimum, no worse than the plain alternation's beyond the tolerance.
@pytest.mark.parametrize("lams", [(0.5, 0.5)])
def test_full_problem_agrees_with_alternating_and_mm(lams):
    ds = make_tral_instance(n=80, modality_sizes=(3, 4, 2, 5), n_classes=3, n_controls=2, seed=5)
    p = TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, *lams)
    res = solve(p, "fast", tol=1e-10, max_iter=3000, anderson=False)
    assert res.converged and res.certificate["relative_v_step_gap"] <= 1e-10
    acc = solve(p, "fast", tol=1e-10, max_iter=3000)
    assert acc.converged and acc.objective <= res.objective + 1e-8 * res.objective
    alt = solve(p, "alternating", tol=1e-13, max_iter=3000, solver_options=TIGHT)
    mm = solve(p, "mm", tol=1e-14, max_iter=20_000, eps=1e-12)
    _close(res.objective, alt.objective)
    assert abs(res.objective - mm.objective) <= 1e-7 * mm.objective  # mm's smoothing ε: §5
    _zero_pattern_agrees(p.r_norm.block_norms(res.V), p.r_norm.block_norms(alt.V))
    cv = certify_v_step(res.V, res.U, ds.X, ds.Y, ds.Z, ds.modality_sizes, *lams, rtol=1e-8)
    cu = certify_u_step(res.V, res.U, ds.X, ds.Y, ds.modality_sizes, lams[1], rtol=1e-8)
    assert cv.ok and cu.ok


def test_tral_estimator_fast_has_exact_zero_modalities():
    ds = make_tral_instance(n=200, modality_sizes=(4, 4, 4, 4), n_classes=3, n_informative=1, seed=2)
    # 0.2 λ_max: under the default intercept (a penalised constant feature) this instance's
    # alternation stops by itself at 0.1–0.3 λ_max; at 0.5 and 0.05 λ_max both fast and mm
    # were still creeping after 2000 iterations (existence is not established there, §10).
    lam = 0.2 * ct.lambda_max(ds.X - ds.X.mean(0), ds.Z - ds.Z.mean(0), ds.modality_sizes)
    model = ct.TRAL(lam1=lam, lam2=lam, solver="fast", tol=1e-7).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)
    assert model.converged_
    terrain = model.modality_importance_["terrain"]
    assert np.any(terrain == 0.0) and terrain[0] > 0  # exact zeros, the informative modality kept


def test_fast_refuses_bad_tolerance(small):
    X, Y, Z, sizes = small
    p = TRALProblem.from_arrays(X, Y, Z, sizes, 1.0, 1.0)
    with pytest.raises(ct.DataError):
        solve(p, "fast", tol=-1.0)
