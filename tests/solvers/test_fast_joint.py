"""The pieces the outer loop of ``fast`` gained for speed: the joint Newton step, the
line search on the Anderson extrapolation, and the secular equation's stopping rule."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import convexterrain as ct
from convexterrain.solvers import solve
from convexterrain.solvers.fast import Fast, _backtrack, _objective
from convexterrain.solvers.fast_gap import GramFactor, u_step_gap, v_step_gap
from convexterrain.solvers.fast_joint import joint_newton
from convexterrain.tral import TRALProblem
from convexterrain.tral.datafit import UStepDatafit, VStepDatafit
from convexterrain.tral.prox import secular_root
from convexterrain.tral.stats import LeastSquaresData
from convexterrain.tral.thresholds import modality_thresholds
from convexterrain.verification.partial import certify_partial_problem


def _instance(seed=1):
    ds = ct.data.synthetic.make_tral_instance(n=200, modality_sizes=(4, 5, 3, 6), n_classes=3, n_controls=2,
                                              n_informative=2, seed=seed)
    return ds.X, ds.Y, ds.Z, ds.modality_sizes


def _gaps(data, V, U, sizes, lam1, lam2):
    gv = v_step_gap(VStepDatafit.from_data(data, U), GramFactor(data.gram), V, U, sizes, lam1, lam2)
    gu = u_step_gap(UStepDatafit.from_data(data, V), V, U, sizes, lam2)
    return gv.relative, gu.relative


def test_joint_newton_reaches_a_certified_partial_optimum_on_the_pattern():
    """From a few plain alternations at a λ with a zero modality, the joint step must keep
    the zero blocks exactly zero, lower F, and land where both block gaps are below 1e-9
    (a wrong Hessian, or a step that ignored U, would need far more than its 10 steps)."""
    X, Y, Z, sizes = _instance()
    lam = float(np.median(modality_thresholds(X, Z, sizes)))
    data = LeastSquaresData.compressed(X, Y, Z)
    p = TRALProblem(data, sizes, lam, lam)
    rough = solve(p, Fast(tol=1e-3, max_iter=8, anderson=False))
    V0, U0 = rough.V, rough.U
    zero = V0 == 0
    assert zero.any() and not zero.all()
    out = joint_newton(data, GramFactor(data.gram), V0, U0, sizes, lam, lam, ftol=1e-12 * p.objective(V0, U0))
    assert out is not None
    V, U, F = out
    assert np.all(V[zero] == 0)
    assert F < p.objective(V0, U0) and abs(F - p.objective(V, U)) <= 1e-10 * F
    gv, gu = _gaps(data, V, U, sizes, lam, lam)
    assert gv <= 1e-9 and gu <= 1e-9
    assert certify_partial_problem(p, V, U, rtol=1e-8).ok  # the verification suite's own certificates


def test_backtracking_keeps_a_shortened_extrapolation_and_refuses_an_ascent():
    X, Y, Z, sizes = _instance()
    p = TRALProblem.from_arrays(X, Y, Z, sizes, 0.1, 0.1)
    res = solve(p, "fast", tol=1e-8)
    V, U = res.V, res.U
    assert np.all(V != 0)  # every block non-zero: F is differentiable here
    x = np.concatenate([V.ravel(), U.ravel()])
    F = lambda z: _objective(p, *_split(z, V, U))  # noqa: E731
    h = 1e-6
    grad = np.array([(F(x + h * e) - F(x - h * e)) / (2 * h) for e in np.eye(x.size)])
    # An extrapolation along +∇F is an ascent for every β: refused.
    assert _backtrack(p, x, x + 1e-4 * grad / np.linalg.norm(grad), V.shape, U.shape) is None
    # From x − 0.05 d, an extrapolation to x + 0.15 d overshoots; β = 1/4 lands on x.
    d = grad / np.linalg.norm(grad) + 0.1 * np.random.default_rng(0).standard_normal(x.size)
    start, target = x - 0.05 * d, x + 0.15 * d
    best = _backtrack(p, start, target, V.shape, U.shape)
    assert F(target) > F(start) and best is not None and F(best) < F(start)
    assert F(best) <= min(F(start + b * (target - start)) for b in (1.0, 0.5, 0.25)) + 1e-12 * F(start)


def _split(z, V, U):
    return z[: V.size].reshape(V.shape), z[V.size:].reshape(U.shape)


def test_fast_with_the_joint_step_is_certified_and_uses_it():
    """At a λ zeroing modalities the default ``fast`` (extrapolation and joint Newton) must
    stop certified by the verification suite, with the joint step accepted at least once,
    and at an F no worse than 1e-6 relative above the plain alternation's."""
    X, Y, Z, sizes = _instance(seed=3)
    lam = float(np.median(modality_thresholds(X, Z, sizes)))
    p = TRALProblem.from_arrays(X, Y, Z, sizes, lam, lam)
    res = solve(p, "fast", tol=1e-8, max_iter=500)
    plain = solve(p, "fast", tol=1e-8, max_iter=3000, anderson=False)
    assert res.converged and res.guards["joint_newton_accepted"] >= 1
    assert certify_partial_problem(p, res.V, res.U, rtol=1e-7).ok
    assert res.objective <= plain.objective * (1 + 1e-6)


@settings(deadline=None, max_examples=60)
@given(st.integers(1, 30), st.floats(-14, 3), st.floats(0.01, 10.0), st.integers(0, 2**31 - 1))
def test_secular_root_is_the_root_to_rounding(k, log_spread, lam, seed):
    """The block minimisation's secular equation 1/‖β/(e + t)‖ = 2t/λ, with eigenvalues
    spread over up to 17 decades: the root returned must satisfy it to rounding."""
    rng = np.random.default_rng(seed)
    e = 10.0 ** rng.uniform(log_spread, 3, size=(k, 2))
    beta = rng.standard_normal((k, 2)) + 0.5 * lam  # 2‖β‖ > λ for a non-zero root, mostly
    active = 2 * np.sqrt((beta**2).sum(axis=0)) > lam
    if not active.any():
        return
    e, beta = e[:, active], beta[:, active]
    t = secular_root(e, beta, np.full(e.shape[1], 2.0 / lam), np.zeros(e.shape[1]))
    lhs = 1.0 / np.sqrt(np.sum(beta**2 / (e + t) ** 2, axis=0))
    np.testing.assert_allclose(lhs, 2.0 * t / lam, rtol=1e-12)


def test_explicit_inverse_of_the_preconditioner():
    """The preconditioner's G⁻¹ (fast_joint._explicit_inverse, LAPACK potri on the Cholesky factor) is the
    inverse, symmetric, and refused (None) for a singular G, where the shifted eigen-solve is used."""
    from convexterrain.solvers.fast_joint import _explicit_inverse

    A = np.random.default_rng(3).standard_normal((40, 12))
    G = A.T @ A
    inv = _explicit_inverse(GramFactor(G))
    assert np.allclose(inv, inv.T, rtol=0, atol=0) and np.allclose(inv @ G, np.eye(12), atol=1e-10)
    assert _explicit_inverse(GramFactor(A[:5].T @ A[:5])) is None


def test_rate_stop_ends_early_and_close():
    """With ``rate_stop`` Newton ends before the full run (F higher by more than 0) and close to it.

    The skipped decrease is a prediction from the rate of the two steps before, not a bound: here at
    ftol = 1e-8 F the run ends 1.3e-8 above the full one (3e-11 of F), at ftol = 1e-6 F 4.2e-4 above,
    just over that ftol (3.8e-4), before the rate is quadratic. Hence only warm starts use it, where the
    gaps decide and a point they do not certify gets the Newton step continued (Fast._enter)."""
    X, Y, Z, sizes = _instance()
    lam = float(np.median(modality_thresholds(X, Z, sizes)))
    data = LeastSquaresData.compressed(X, Y, Z)
    p = TRALProblem(data, sizes, lam, lam)
    rough = solve(p, Fast(tol=1e-3, max_iter=8, anderson=False))
    F0 = p.objective(rough.V, rough.U)
    full = joint_newton(data, GramFactor(data.gram), rough.V, rough.U, sizes, lam, lam, ftol=1e-8 * F0)
    early = joint_newton(data, GramFactor(data.gram), rough.V, rough.U, sizes, lam, lam, ftol=1e-8 * F0,
                         rate_stop=True)
    assert np.array_equal(early[0] != 0, full[0] != 0)
    assert 0 < early[2] - full[2] <= 1e-9 * F0
