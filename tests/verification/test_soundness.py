"""Adversarial soundness of the certificates against an exact referee (issue 7).

Every test builds a point and a witness (a tightly solved or exactly solved optimum of the
same step) and checks ``bound ≥ F(point) − F(witness)`` with both objectives evaluated in
exact rational arithmetic on the float data (:mod:`convexterrain.verification.exact`).
"""

from __future__ import annotations

import os
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from convexterrain import DataError, SolverError
from convexterrain import verification as cv
from convexterrain.solvers import representation_learning, solve_u_step, solve_v_step
from convexterrain.tral.norms import ball_constrained_lstsq
from convexterrain.verification.exact import (
    _frac,
    exact_lstsq,
    exact_objective,
    exact_objective_frac,
    exact_u_step_lstsq,
    exact_v_step_lstsq,
)

# CONVEXTERRAIN_SOUNDNESS_EXAMPLES raises the number of hypothesis examples per property for a
# thorough run (e.g. 2000); the suite's default keeps the file within its time budget.
EXAMPLES = int(os.environ.get("CONVEXTERRAIN_SOUNDNESS_EXAMPLES", "50"))
SLOW = settings(deadline=None, max_examples=EXAMPLES, suppress_health_check=[HealthCheck.too_slow])


def _design(rng, n, sizes, kind, scale_exp):
    """X of the requested pathology; returns X and the indices of a maximal exactly independent column set."""
    d = sum(sizes)
    X = rng.standard_normal((n, d))
    base = list(range(d))
    if kind == "graded":
        X = X * np.logspace(-scale_exp, scale_exp, d)
    elif kind == "tiny_direction":  # a singular value at 1e-16 relative (exactly non-singular)
        X[:, -1] = X[:, 0] + 1e-16 * rng.standard_normal(n)
    elif kind == "duplicated":
        X[:, -1] = X[:, 0]
        base = base[:-1]
    elif kind == "zero_modality":
        X[:, d - sizes[-1]:] = 0.0
        base = base[: d - sizes[-1]]
    elif kind == "low_rank" and n > 2:
        X = rng.standard_normal((n, 2)) @ rng.standard_normal((2, d))
        base = None  # exact rank unknown to the referee: only λ > 0 witnesses are used
    return X * 10.0 ** (scale_exp if kind != "graded" else 0), base


def _exact_witness_v(X, Y, Z, U, base, d):
    """The λ = 0 V-step minimiser on an exactly independent column subset, zero elsewhere."""
    sub = exact_v_step_lstsq(X[:, base], Y, Z, U) if U is not None else exact_lstsq(X[:, base], Z)
    c = Z.shape[1]
    V = [[Fraction(0)] * c for _ in range(d)]
    for k, j in enumerate(base):
        V[j] = sub[k]
    return V


kinds = st.sampled_from(["plain", "graded", "tiny_direction", "duplicated", "zero_modality", "low_rank"])


@SLOW
@given(seed=st.integers(0, 2**31), n=st.integers(6, 12), sizes=st.lists(st.integers(1, 3), min_size=2, max_size=3),
       kind=kinds, e=st.sampled_from([-8, -4, 0, 4, 8]), where=st.sampled_from([0.0, 1e-8, 1e-3, 1.0]))
def test_lambda_zero_steps_never_below_exact_gap(seed, n, sizes, kind, e, where):
    """λ = 0: the witness is the exact rational minimiser, so the gap is the true suboptimality."""
    rng = np.random.default_rng(seed)
    c, r, d = 2, 2, sum(sizes)
    X, base = _design(rng, n, sizes, kind, abs(e) if kind == "graded" else e)
    if base is None or len(base) > n:
        return
    Z = np.eye(c)[np.arange(n) % c]
    Y = rng.standard_normal((n, r)) * 10.0 ** (e / 2)
    U = rng.standard_normal((c, r))
    try:
        Vw = _exact_witness_v(X, Y, Z, U, base, d)
        Vr = _exact_witness_v(X, None, Z, None, base, d)
    except ZeroDivisionError:
        return
    Vf = np.array([[float(x) for x in row] for row in Vw])
    Vp = Vf + where * (np.abs(Vf).max() + 1e-300) * rng.standard_normal(Vf.shape)
    gap = exact_objective(Vp, U, X, Y, Z, sizes, 0, 0) - exact_objective_frac(Vw, _frac(U), X, Y, Z, sizes, 0, 0)
    for measured in (False, True):  # the modelled and the measured backward error
        rep = cv.certify_v_step(Vp, U, X, Y, Z, sizes, 0.0, 0.0, measured=measured)
        assert rep.bound >= float(gap), (measured, rep.summary, float(gap))
        assert not (rep.ok and float(gap) > rep.tolerance)
    Vrf = np.array([[float(x) for x in row] for row in Vr])
    Vq = Vrf + where * (np.abs(Vrf).max() + 1e-300) * rng.standard_normal(Vrf.shape)
    gap = exact_objective(Vq, None, X, None, Z, sizes, 0, 0) - exact_objective_frac(Vr, None, X, None, Z, sizes, 0, 0)
    for measured in (False, True):
        rr = cv.certify_representation(Vq, X, Z, sizes, 0.0, measured=measured)
        assert rr.bound >= float(gap), (measured, rr.summary, float(gap))
    # U-step at the witness V (its XV has full column rank exactly unless a column of V is 0).
    try:
        Uw = exact_u_step_lstsq(X, Vf, Y)
    except ZeroDivisionError:
        return
    Uf = np.array([[float(x) for x in row] for row in Uw])
    Up = Uf + where * (np.abs(Uf).max() + 1e-300) * rng.standard_normal(Uf.shape)
    ru = cv.certify_u_step(Vf, Up, X, Y, sizes, 0.0)
    gap = exact_objective(Vf, Up, X, Y, None, sizes, 0, 0) - exact_objective_frac(_frac(Vf), Uw, X, Y, None, sizes,
                                                                                  0, 0)
    assert ru.bound >= float(gap), (ru.summary, float(gap))


def _best_witness(candidates, f):
    vals = [(f(c), c) for c in candidates if c is not None]
    return min(vals, key=lambda t: t[0])


@SLOW
@given(seed=st.integers(0, 2**31), n=st.integers(5, 10), sizes=st.lists(st.integers(1, 3), min_size=2, max_size=3),
       kind=kinds, lam=st.sampled_from([0.05, 1.0, 30.0, 1e4]), where=st.sampled_from([0.0, 1e-6, 1e-2, 1.0]),
       e=st.sampled_from([-4, 0, 4]))
def test_penalised_steps_never_below_exact_gap_to_a_solved_witness(seed, n, sizes, kind, lam, where, e):
    """λ > 0 (1e4 is above the all-zero threshold): witnesses are Clarabel/SCS solutions, gaps exact."""
    rng = np.random.default_rng(seed)
    c, r, d = 2, 2, sum(sizes)
    X, _ = _design(rng, n, sizes, kind, abs(e) if kind == "graded" else e)
    Z = np.eye(c)[np.arange(n) % c]
    Y = rng.standard_normal((n, r))
    U = rng.standard_normal((c, r))
    sols = []
    for k in ("clarabel", "scs"):
        try:
            sols.append(solve_v_step(X, Y, Z, U, sizes, lam, lam, solver=k))
        except SolverError:
            pass
    if not sols:
        return
    f = lambda V: exact_objective(V, U, X, Y, Z, sizes, lam, lam)  # noqa: E731
    fw, Vw = _best_witness(sols + [np.zeros((d, c))], f)
    Vp = sols[0] + where * (np.abs(sols[0]).max() + 1e-3) * rng.standard_normal((d, c))
    gap = float(f(Vp) - fw)
    for measured in (False, True):
        rep = cv.certify_v_step(Vp, U, X, Y, Z, sizes, lam, lam, measured=measured)
        assert rep.bound >= gap, (measured, rep.summary, gap)
        assert not (rep.ok and gap > rep.tolerance)
    # U-step at the witness V.
    try:
        us = [solve_u_step(X, Y, Vw, sizes, lam, solver=k) for k in ("clarabel",)]
    except SolverError:
        return
    fu = lambda Uc: exact_objective(Vw, Uc, X, Y, None, sizes, 0.0, lam)  # noqa: E731
    fwu, _ = _best_witness(us + [np.zeros((c, r))], fu)
    Up = us[0] + where * (np.abs(us[0]).max() + 1e-3) * rng.standard_normal((c, r))
    ru = cv.certify_u_step(Vw, Up, X, Y, sizes, lam)
    gap = float(fu(Up) - fwu)
    assert ru.bound >= gap, (ru.summary, gap)
    # Eq. (3).
    try:
        vr = [representation_learning(X, Z, sizes, lam, solver="clarabel")]
    except SolverError:
        return
    fr = lambda V: exact_objective(V, None, X, None, Z, sizes, lam, 0.0)  # noqa: E731
    fwr, _ = _best_witness(vr + [np.zeros((d, c))], fr)
    Vq = vr[0] + where * (np.abs(vr[0]).max() + 1e-3) * rng.standard_normal((d, c))
    for measured in (False, True):
        rr = cv.certify_representation(Vq, X, Z, sizes, lam, measured=measured)
        assert rr.bound >= float(fr(Vq) - fwr), (measured, rr.summary)


def _rank_deficient_v(rng, d, c, sizes, kind):
    """V (d × c) whose exact rank is below c in the ways a V-step produces, or nearly so."""
    V = rng.standard_normal((d, c))
    if kind == "zero_modalities":  # every modality but the last zeroed: rank ≤ its size
        V[: d - sizes[-1]] = 0.0
    elif kind == "zero_column":  # a class that no modality predicts
        V[:, -1] = 0.0
    elif kind == "zero":
        V[:] = 0.0
    elif kind == "tiny_column":  # exactly of full rank, numerically not (issue 7, failure 1)
        V[:, -1] *= 1e-16
    elif kind == "dependent_columns":  # exactly rank-deficient but with no zero row or column
        V[:, -1] = 2.0 * V[:, 0]
    return V


@SLOW
@given(seed=st.integers(0, 2**31), n=st.integers(4, 10), sizes=st.lists(st.integers(1, 3), min_size=2, max_size=3),
       c=st.integers(2, 3), kind=st.sampled_from(["zero_modalities", "zero_column", "zero", "tiny_column",
                                                   "dependent_columns"]),
       lam=st.sampled_from([1e-3, 0.1, 3.0, 1e3]), where=st.sampled_from([0.0, 1e-8, 1e-3, 1.0]),
       along_kernel=st.sampled_from([0.0, 1.0, 1e4]))
def test_u_step_with_rank_deficient_v_never_below_exact_gap(seed, n, sizes, c, kind, lam, where, along_kernel):
    """The U-step radius (docs/mathematics.md §7) restricts U' − U to range(Vᵀ): a move along ker V
    changes nothing, and a V whose rank is only numerically low must not be treated as rank-deficient."""
    rng = np.random.default_rng(seed)
    d, r = sum(sizes), 2
    X = rng.standard_normal((n, d))
    Y = rng.standard_normal((n, r))
    V = _rank_deficient_v(rng, d, c, sizes, kind)
    sols = []
    for solver, opts in (("clarabel", {}), ("fast", {"rtol": 1e-12})):
        try:
            sols.append(solve_u_step(X, Y, V, sizes, lam, solver=solver, **opts))
        except SolverError:
            pass
    if not sols:
        return
    f = lambda Uc: exact_objective(V, Uc, X, Y, None, sizes, 0.0, lam)  # noqa: E731
    fw, Uw = _best_witness(sols + [np.zeros((c, r))], f)
    Up = Uw + where * (np.abs(Uw).max() + 1e-3) * rng.standard_normal((c, r))
    # A move along the exact kernel of V (zero columns; a dependent column) leaves F unchanged.
    kern = np.zeros(c)
    if kind in ("zero_column", "zero"):
        kern[-1] = 1.0
    elif kind == "dependent_columns":
        kern[0], kern[-1] = 2.0, -1.0
    Up = Up + along_kernel * np.outer(kern, rng.standard_normal(r))
    ru = cv.certify_u_step(V, Up, X, Y, sizes, lam)
    gap = float(f(Up) - fw)
    assert ru.bound >= gap, (ru.summary, gap)
    assert not (ru.ok and gap > ru.tolerance)


@pytest.mark.parametrize("kind", ["zero_modalities", "zero_column", "zero"])
def test_u_step_certificate_is_tight_when_v_is_structurally_rank_deficient(kind):
    """Where the exact rank of V is known from its zeros, a tightly solved U-step certifies at 1e-8."""
    rng = np.random.default_rng(21)
    sizes, c, r = (3, 1), 3, 2
    X, Y = rng.standard_normal((30, 4)), rng.standard_normal((30, r))
    V = _rank_deficient_v(rng, 4, c, sizes, kind)
    for lam in (0.05, 2.0):
        U = solve_u_step(X, Y, V, sizes, lam, solver="fast", rtol=1e-12)
        rep = cv.certify_u_step(V, U, X, Y, sizes, lam, rtol=1e-8)
        assert rep.ok, rep.summary


def test_issue_reproduction_small_directions_regression():
    """Issue 7, failure 1, as given: at scale 1e-16 the old bound was 3.9e-11 (ok) with a true gap of 2.02."""
    rng = np.random.default_rng(0)
    n, d, c, r = 20, 6, 3, 2
    sizes = (3, 3)
    X = rng.standard_normal((n, d))
    Y = rng.standard_normal((n, r))
    for scale in (1e-8, 1e-12, 1e-14, 1e-15, 1e-16):
        V = rng.standard_normal((d, c))
        V[:, 2] *= scale
        U = np.zeros((c, r))
        U[:2] = np.linalg.lstsq(X @ V[:, :2], Y, rcond=None)[0]
        rep = cv.certify_u_step(V, U, X, Y, sizes, 0.0)
        Us = exact_u_step_lstsq(X, V, Y)
        gap = float(exact_objective(V, U, X, Y, None, sizes, 0, 0)
                    - exact_objective_frac(_frac(V), Us, X, Y, None, sizes, 0, 0))
        assert gap > 0.5  # the point really is far from optimal
        assert rep.bound >= gap and not rep.ok, (scale, rep.summary, gap)


def test_issue_reproduction_conditioning_and_units():
    """Failures 2 and 4: cond(X) ≈ 1e14 at a perturbed point; Y of order 1e-5 with U = 0."""
    rng = np.random.default_rng(2)
    n, d, c, sizes = 30, 6, 3, (3, 3)
    Z = np.eye(c)[np.arange(n) % c]
    X = rng.standard_normal((n, d)) * np.logspace(-7, 7, d)
    Vs = exact_lstsq(X, Z)
    Vf = np.array([[float(x) for x in row] for row in Vs])
    for rel in (0.0, 1e-9, 1e-6):
        Vp = Vf * (1 + rel * rng.standard_normal(Vf.shape))
        rep = cv.certify_representation(Vp, X, Z, sizes, 0.0)
        gap = float(exact_objective(Vp, None, X, None, Z, sizes, 0, 0)
                    - exact_objective_frac(Vs, None, X, None, Z, sizes, 0, 0))
        assert rep.bound >= gap, (rel, rep.summary, gap)
    V = rng.standard_normal((4, 2))
    X = rng.standard_normal((50, 4))
    Y = 3e-5 * (X @ V @ rng.standard_normal((2, 1)) + 3.0 * rng.standard_normal((50, 1)))
    rep = cv.certify_u_step(V, np.zeros((2, 1)), X, Y, (2, 2), 0.0)
    assert not rep.ok  # 14% above the optimum; the old absolute floor max(1, |F|) certified it


def test_issue_reproduction_overflow():
    """Failure 3: the secular equation in rescaled form, σ_max(X) = 1e155, F overflowing."""
    gam, val = ball_constrained_lstsq(np.array([[3e100, 4e100]]), np.eye(2), 1e100)
    assert np.linalg.norm(gam) <= 1.0
    np.testing.assert_allclose(gam, [[-0.6, -0.8]], rtol=1e-12)
    assert val == pytest.approx(4e100, rel=1e-12)  # ‖A‖ − λ = 5e100 − 1e100
    rng = np.random.default_rng(3)
    X, Y = rng.standard_normal((12, 4)), rng.standard_normal((12, 2))
    Z, U = np.eye(2)[np.arange(12) % 2], rng.standard_normal((2, 2))
    V = solve_v_step(X, Y, Z, U, (2, 2), 0.1, 0.1)
    small = cv.certify_v_step(V, U, X, Y, Z, (2, 2), 0.1, 0.1)
    # The same problem with X scaled by 1e155: either the same verdict, or a DataError at the
    # entry point (data whose squares overflow may be refused), never an OverflowError.
    try:
        big = cv.certify_v_step(V / 1e155, U, 1e155 * X, Y, Z, (2, 2), 0.1e155, 0.1e155)
    except DataError:
        big = None
    if big is not None:
        assert big.ok == small.ok and big.bound == pytest.approx(small.bound, rel=1e-6, abs=1e-12)
    try:
        rep = cv.certify_v_step(np.full((4, 2), 1e160), U, X, Y, Z, (2, 2), 0.0, 0.0)
    except DataError:
        rep = None
    if rep is not None:
        assert not rep.ok and rep.bound == np.inf and "not finite" in rep.reason


@pytest.mark.parametrize("alpha", [2.0**-40, 3.7e-9, 1.0, 5.3e7, 2.0**50])
@pytest.mark.parametrize("beta", [2.0**-30, 1e-6, 1.0, 7.1e8])
def test_ok_is_invariant_under_the_joint_rescalings(alpha, beta):
    """(X, Y, Z, λ) → (βX, αY, αZ, αβλ) with V → αV/β, U fixed is the same problem with F → α²F."""
    rng = np.random.default_rng(11)
    n, sizes, c, r = 40, (3, 2, 3), 3, 2
    X = rng.standard_normal((n, 8))
    Z = np.eye(c)[np.arange(n) % c]
    Y = rng.standard_normal((n, r))
    U = rng.standard_normal((c, r))
    lam = 2.0
    V = solve_v_step(X, Y, Z, U, sizes, lam, lam)
    for Vpt in (V, V + 1e-2 * rng.standard_normal(V.shape)):
        ref = cv.certify_v_step(Vpt, U, X, Y, Z, sizes, lam, lam)
        rep = cv.certify_v_step(alpha / beta * Vpt, U, beta * X, alpha * Y, alpha * Z, sizes, alpha * beta * lam,
                                alpha * beta * lam)
        assert rep.ok == ref.ok
        assert rep.bound / alpha**2 == pytest.approx(ref.bound, rel=1e-6)
        ru_ref = cv.certify_u_step(Vpt, U, X, Y, sizes, lam)
        ru = cv.certify_u_step(alpha / beta * Vpt, U, beta * X, alpha * Y, sizes, alpha * beta * lam)
        assert ru.ok == ru_ref.ok and ru.bound / alpha**2 == pytest.approx(ru_ref.bound, rel=1e-6)
    assert ref.ok is False and cv.certify_v_step(V, U, X, Y, Z, sizes, lam, lam).ok


def test_explicit_absolute_floor():
    rng = np.random.default_rng(4)
    X, V = rng.standard_normal((50, 4)), rng.standard_normal((4, 2))
    Y = 3e-5 * (X @ V @ rng.standard_normal((2, 1)) + 3.0 * rng.standard_normal((50, 1)))
    rep = cv.certify_u_step(V, np.zeros((2, 1)), X, Y, (2, 2), 0.0, atol=1.0)
    assert rep.ok and rep.tolerance >= 1.0  # only because the caller asked for a floor


def test_uncontrolled_direction_gives_infinite_bound_with_a_reason():
    """λ1 = 0, λ2 > 0 and a column of X of rounding size: the dual weight on it has no curvature and no penalty."""
    rng = np.random.default_rng(5)
    n, sizes, c, r = 15, (2, 2), 2, 1
    X = rng.standard_normal((n, 4))
    X[:, 3] *= 1e-17
    Z, Y = np.eye(c)[np.arange(n) % c], rng.standard_normal((n, r))
    U = np.zeros((c, r))
    V = rng.standard_normal((4, c))
    V[2:] = 0.0  # modality 1 is a zero block of VU = 0 ...
    rep = cv.certify_v_step(V, U, X, Y, Z, sizes, 0.0, 1.0)
    if np.isfinite(rep.bound):  # ... finite only if the dual candidate put no weight on the flat direction
        assert rep.reason == ""
    else:
        assert not rep.ok and "modality" in rep.reason and "curvature" in rep.reason
