"""Certificates are valid upper bounds on the suboptimality, tight at optima (docs/mathematics.md §7)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from convexterrain import DataError, SolverError
from convexterrain import verification as cv
from convexterrain.solvers import representation_learning, solve_u_step, solve_v_step
from convexterrain.tral import tral_objective
from convexterrain.verification.exact import _frac, exact_objective, exact_objective_frac, exact_v_step_lstsq

STRICT = 1e-8  # the solvers' step solutions meet this; their 1e-3-perturbed points do not


def F(V, U, X, Y, Z, s, l1, l2):
    return tral_objective(V, U, X, Y, Z, s, l1, l2)


def perturb(A, rel, seed=0):
    rng = np.random.default_rng(seed)
    return A + rel * np.linalg.norm(A) / np.sqrt(A.size) * rng.standard_normal(A.shape)


def closed_form_v(X, Y, Z, U):
    """λ = 0: the V-step solves G V M = XᵀZ + XᵀYUᵀ exactly."""
    G = X.T @ X
    M = np.eye(U.shape[0]) + U @ U.T
    return np.linalg.solve(G, X.T @ Z + X.T @ Y @ U.T) @ np.linalg.inv(M)


def test_lambda_zero_bound_equals_true_gap(inst):
    X, Y, Z, s, U = inst
    Vs = closed_form_v(X, Y, Z, U)
    assert cv.certify_v_step(Vs, U, X, Y, Z, s, 0.0, 0.0).bound < 1e-9
    Ve = exact_v_step_lstsq(X, Y, Z, U)
    for seed, rel in enumerate([1e-4, 1e-2, 1.0]):
        Vp = perturb(Vs, rel, seed)
        # The true gap, exactly: float evaluations of F differ by more than the allowance here.
        true_gap = float(exact_objective(Vp, U, X, Y, Z, s, 0, 0)
                         - exact_objective_frac(Ve, _frac(U), X, Y, Z, s, 0, 0))
        rep = cv.certify_v_step(Vp, U, X, Y, Z, s, 0.0, 0.0)
        # With λ = 0 the dual gap at S = 0 is exactly the excess of the quadratic.
        assert rep.bound >= true_gap
        assert rep.bound == pytest.approx(true_gap, rel=1e-6, abs=1e-8)


def test_u_step_lambda_zero_closed_form(inst):
    X, Y, Z, s, U = inst
    V = solve_v_step(X, Y, Z, U, s, 0.5, 0.5)
    XV = X @ V
    Us = np.linalg.solve(XV.T @ XV, XV.T @ Y)
    assert cv.certify_u_step(V, Us, X, Y, s, 0.0).ok
    Up = perturb(Us, 1e-2)
    true_gap = np.sum((XV @ Up - Y) ** 2) - np.sum((XV @ Us - Y) ** 2)
    assert cv.certify_u_step(V, Up, X, Y, s, 0.0).bound == pytest.approx(true_gap, rel=1e-6)


@pytest.mark.parametrize("lam", [0.1, 5.0, 200.0])
@pytest.mark.parametrize("solver", ["clarabel", "scs", "mm"])
def test_v_step_solvers_certified_and_perturbation_rejected(inst, solver, lam):
    X, Y, Z, s, U = inst
    V = solve_v_step(X, Y, Z, U, s, lam, lam, solver=solver)
    rep = cv.certify_v_step(V, U, X, Y, Z, s, lam, lam)
    assert rep.ok, rep.summary
    assert rep.bound >= 0 and rep.lower_bound <= rep.objective
    if lam > 100:  # V is numerically zero: a relative perturbation of it is no perturbation
        return
    # At an optimum F changes to second order, so a 1e-3 relative perturbation moves F by
    # about 1e-6 relative: rejected at a tolerance the solvers' own points still meet.
    assert cv.certify_v_step(V, U, X, Y, Z, s, lam, lam, rtol=STRICT).ok
    Vp = perturb(V, 1e-3, seed=1)
    rp = cv.certify_v_step(Vp, U, X, Y, Z, s, lam, lam, rtol=STRICT)
    assert not rp.ok
    assert rp.bound >= F(Vp, U, X, Y, Z, s, lam, lam) - rep.objective - 1e-9 * rep.objective
    assert not cv.certify_v_step(perturb(V, 1e-2, seed=2), U, X, Y, Z, s, lam, lam).ok


@pytest.mark.parametrize("solver", ["clarabel", "scs", "mm"])
def test_u_step_and_eq3_solvers_certified(inst, solver):
    X, Y, Z, s, U = inst
    V = solve_v_step(X, Y, Z, U, s, 1.0, 1.0)
    Us = solve_u_step(X, Y, V, s, 1.0, solver=solver)
    assert cv.certify_u_step(V, Us, X, Y, s, 1.0, rtol=STRICT).ok
    assert not cv.certify_u_step(V, perturb(Us, 1e-3), X, Y, s, 1.0, rtol=STRICT).ok
    assert not cv.certify_u_step(V, perturb(Us, 1e-2), X, Y, s, 1.0).ok
    Vr = representation_learning(X, Z, s, 20.0, solver=solver)
    rep = cv.certify_representation(Vr, X, Z, s, 20.0, rtol=STRICT)
    assert rep.ok, rep.summary
    assert len(rep.per_column) == Z.shape[1]
    assert sum(rep.per_column) == pytest.approx(rep.bound, rel=1e-6, abs=1e-9)
    assert not cv.certify_representation(perturb(Vr, 1e-3), X, Z, s, 20.0, rtol=STRICT).ok


def test_sparse_regime_dual_gap_certifies_where_subgradient_bound_is_loose(inst):
    X, Y, Z, s, U = inst
    V = solve_v_step(X, Y, Z, U, s, 150.0, 150.0)  # some modality blocks are (numerically) zero
    rep = cv.certify_v_step(V, U, X, Y, Z, s, 150.0, 150.0)
    assert rep.ok
    assert rep.bound_subgradient > 1e3 * rep.bound_duality_gap


def test_rank_deficient_gram(wide):
    X, Y, Z, s, U = wide
    assert X.shape[0] < X.shape[1]
    for lam in (0.5, 20.0):
        V = solve_v_step(X, Y, Z, U, s, lam, lam, solver="scs")
        rep = cv.certify_v_step(V, U, X, Y, Z, s, lam, lam)
        assert rep.singular and rep.bound_subgradient == np.inf
        assert rep.ok, rep.summary
        F_star = min(F(solve_v_step(X, Y, Z, U, s, lam, lam, solver=k), U, X, Y, Z, s, lam, lam)
                     for k in ("clarabel", "scs"))
        for seed in range(3):
            Vp = perturb(V, 10.0 ** -(seed + 1), seed)
            rp = cv.certify_v_step(Vp, U, X, Y, Z, s, lam, lam)
            assert rp.bound >= F(Vp, U, X, Y, Z, s, lam, lam) - F_star - 1e-9 * F_star
        Vr = representation_learning(X, Z, s, lam, solver="scs")
        assert cv.certify_representation(Vr, X, Z, s, lam).ok


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(4, 30),
    sizes=st.lists(st.integers(1, 4), min_size=1, max_size=3),
    c=st.integers(2, 3),
    r=st.integers(1, 2),
    lam=st.sampled_from([0.0, 0.3, 3.0, 30.0]),
    rel=st.sampled_from([1e-6, 1e-3, 1e-1, 1.0]),
)
def test_bound_never_below_true_gap(seed, n, sizes, c, r, lam, rel):
    rng = np.random.default_rng(seed)
    d = sum(sizes)
    X = rng.standard_normal((n, d))
    labels = np.concatenate([np.arange(c), rng.integers(0, c, max(n - c, 0))])[:n]
    if len(set(labels)) < c:
        return
    Z = np.eye(c)[labels]
    Y = rng.standard_normal((n, r))
    U = rng.standard_normal((c, r))
    try:
        Vs = solve_v_step(X, Y, Z, U, sizes, lam, lam, solver="clarabel")
    except SolverError:
        return
    F_star = F(Vs, U, X, Y, Z, sizes, lam, lam)
    Vp = Vs + rel * rng.standard_normal(Vs.shape)
    rep = cv.certify_v_step(Vp, U, X, Y, Z, sizes, lam, lam)
    assert rep.bound >= F(Vp, U, X, Y, Z, sizes, lam, lam) - F_star - 1e-9 * max(1.0, F_star)
    Up = U + rel * rng.standard_normal(U.shape)
    try:
        Us = solve_u_step(X, Y, Vs, sizes, lam, solver="clarabel")
    except SolverError:
        return
    ru = cv.certify_u_step(Vs, Up, X, Y, sizes, lam)
    assert ru.bound >= F(Vs, Up, X, Y, Z, sizes, lam, lam) - F(Vs, Us, X, Y, Z, sizes, lam, lam) - 1e-9 * max(
        1.0, F_star)


def test_inputs_labels_1d_y_and_errors(inst):
    X, Y, Z, s, U = inst
    V = solve_v_step(X, Y[:, 0], Z, U[:, :1], s, 1.0, 1.0)
    a = cv.certify_v_step(V, U[:, :1], X, Y[:, 0], Z.argmax(1), s, 1.0, 1.0)
    b = cv.certify_v_step(V, U[:, :1], X, Y[:, :1], Z, s, 1.0, 1.0)
    assert a.ok and a.bound == pytest.approx(b.bound)
    with pytest.raises(DataError):
        cv.certify_v_step(V[:-1], U[:, :1], X, Y[:, 0], Z, s, 1.0, 1.0)
    with pytest.raises(DataError):
        cv.certify_v_step(V, U[:, :1], X, Y[:, 0], Z, (4, 3), 1.0, 1.0)
    with pytest.raises(DataError):
        cv.certify_v_step(V, U[:, :1], X, Y[:, 0], Z, s, -1.0, 1.0)
    rep = cv.certify_v_step(V, U[:, :1], X, Y[:, 0], Z, s, 1.0, 1.0)
    import json

    json.dumps(rep.to_dict())
    assert "tolerance" in rep.summary


def test_rank_deficient_null_space_perturbations(wide):
    """Moving V along null(X) changes only the penalties: the part of the bound that pays
    for the dual candidate's null-space component (κ) is what keeps it valid there."""
    X, Y, Z, s, U = wide
    n, d = X.shape
    null = np.linalg.svd(X)[2][n:].T  # (d, d - n) basis of null(X)
    rng = np.random.default_rng(0)
    for lam in (0.5, 5.0, 50.0):
        Vs = solve_v_step(X, Y, Z, U, s, lam, lam, solver="scs")
        F_star = min(F(solve_v_step(X, Y, Z, U, s, lam, lam, solver=k), U, X, Y, Z, s, lam, lam)
                     for k in ("clarabel", "scs"))
        for scale in (1e-3, 1e-2, 1e-1, 1.0, 10.0):
            Vp = Vs + scale * null @ rng.standard_normal((d - n, Z.shape[1]))
            rep = cv.certify_v_step(Vp, U, X, Y, Z, s, lam, lam)
            assert rep.bound >= F(Vp, U, X, Y, Z, s, lam, lam) - F_star - 1e-9 * F_star
