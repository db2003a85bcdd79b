"""Numerical edge cases, each handled and tested (issue 14, deliverable 2).

Singular and ill-conditioned Gram matrices, zero groups in the reweighting, λ at and
above the value that zeros every modality, λ → 0, conic solvers that stop without an
optimal status, and dense systems above the memory budget.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

import convexterrain as ct
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.solvers import solve
from convexterrain.solvers.conic_solve import solve_conic
from convexterrain.solvers.linalg import solve_psd
from convexterrain.solvers.mm import mm_v_update
from convexterrain.solvers.screening import lam1_max, lam2_max
from convexterrain.tral.conic import ConicStep
from convexterrain.verification import certify_partial, certify_representation, certify_v_step

SIZES = (4, 4, 4)


def conditioned(cond_x: float, n: int = 200, seed: int = 0):
    """X (n × 12) with singular values spaced from 10 to 10/cond_x: cond(XᵀX) = cond_x²."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((n, 12)))
    W, _ = np.linalg.qr(rng.standard_normal((12, 12)))
    X = (Q * (10 * np.logspace(0, -np.log10(cond_x), 12))) @ W.T
    labels = np.concatenate([np.arange(3), rng.integers(0, 3, n - 3)])
    return X, rng.standard_normal((n, 2)), np.eye(3)[labels]


def v_step_exact(X, Y, Z, U):
    """λ = 0 V-step by QR least squares on X (never forms XᵀX): V = X⁺(Z + YUᵀ)(I + UUᵀ)⁻¹."""
    M = np.eye(U.shape[0]) + U @ U.T
    return np.linalg.lstsq(X, np.linalg.solve(M, (Z + Y @ U.T).T).T, rcond=None)[0]


def f_v(V, U, X, Y, Z):
    return float(np.sum((X @ V - Z) ** 2) + np.sum((X @ V @ U - Y) ** 2))


# ----------------------------------------------------------------- singular / ill-conditioned Gram


@pytest.mark.parametrize("linear_solver", ["dense", "pcg"])
def test_gram_with_condition_number_1e12_gives_the_true_v_step(linear_solver):
    X, Y, Z = conditioned(1e6)  # cond(G) = 1e12
    assert 1e11 < np.linalg.cond(X.T @ X) < 1e13
    U = np.random.default_rng(1).standard_normal((3, 2))
    prob = ct.TRALProblem.from_arrays(X, Y, Z, SIZES, 0.0, 0.0)
    V = mm_v_update(prob, np.zeros((12, 3)), U, 1e-8, linear_solver)
    V_ref = v_step_exact(X, Y, Z, U)
    # The objective is reached to rounding: the solve is backward stable, not garbage.
    assert f_v(V, U, X, Y, Z) == pytest.approx(f_v(V_ref, U, X, Y, Z), rel=1e-10)
    assert certify_v_step(V, U, X, Y, Z, SIZES, 0.0, 0.0).ok


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate")
def test_conic_solver_at_condition_number_1e12_names_its_inaccurate_status():
    # Clarabel's V-step at λ = 0 on this Gram (cond 1e12) stops at 'optimal_inaccurate' during an
    # alternating run: an error naming the status and the remedy, never a silently used value.
    X, Y, Z = conditioned(1e6)
    with pytest.raises(ct.SolverError) as err:
        solve(ct.TRALProblem.from_arrays(X, Y, Z, SIZES, 0.0, 0.0), "alternating", max_iter=300)
    assert err.value.solver == "clarabel" and err.value.status == "optimal_inaccurate"
    assert "optimal_inaccurate" in str(err.value) and "standardise" in str(err.value)
    # The same data through mm is solved, to a certified partial optimum.
    res = solve(ct.TRALProblem.from_arrays(X, Y, Z, SIZES, 0.0, 0.0), "mm", max_iter=3000, tol=1e-12)
    assert certify_partial(res.V, res.U, X, Y, Z, SIZES, 0.0, 0.0, rtol=1e-6).ok


@pytest.mark.parametrize("solver", ["mm", "paper"])
def test_exactly_singular_gram_duplicate_features_and_d_above_n(solver):
    ds = make_tral_instance(n=10, modality_sizes=(6, 6, 6), n_classes=3, seed=2)
    X = ds.X.copy()
    X[:, 6:12] = X[:, 0:6]  # a duplicated modality, and d = 18 > n = 10
    prob = ct.TRALProblem.from_arrays(X, ds.Y, ds.Z, (6, 6, 6), 0.0, 0.0)
    res = solve(prob, solver, max_iter=10)
    assert np.all(np.isfinite(res.V)) and np.all(np.isfinite(res.U)) and np.isfinite(res.objective)
    assert res.guards["psd_rcond"] == 1e-12
    # Each V-step of the singular system reaches the least-squares minimum (QR reference), not garbage.
    U = np.random.default_rng(3).standard_normal((3, 2))
    from convexterrain.solvers.paper import paper_v_update

    V = mm_v_update(prob, res.V, U, 1e-8) if solver == "mm" else paper_v_update(prob, res.V, U, 1e-8)
    if solver == "mm":
        assert f_v(V, U, X, ds.Y, ds.Z) == pytest.approx(f_v(v_step_exact(X, ds.Y, ds.Z, U), U, X, ds.Y, ds.Z),
                                                         abs=1e-9)
    else:  # Eq. (8) as printed ignores the behaviour loss: its V-step is least squares on Z alone
        assert np.sum((X @ V - ds.Z) ** 2) < 1e-12 * np.sum(ds.Z**2)


def test_solve_psd_keeps_data_curvature_next_to_huge_irls_weights():
    # The failure the unit-diagonal scaling fixes: weights ~1e7 beside Gram entries ~1e-6.
    rng = np.random.default_rng(0)
    A = 1e-3 * rng.standard_normal((2, 3))
    K = np.kron(np.eye(2), A.T @ A)
    K[np.diag_indices(6)] += [1e7, 0, 0, 0, 1e7, 0]
    b = K @ rng.standard_normal(6)  # consistent: b lies in the range of K
    x = solve_psd(K, b)
    assert np.linalg.norm(K @ x - b) <= 1e-8 * np.linalg.norm(b)


def test_ridge_is_a_proximal_guard_monotone_and_same_fixed_point():
    # d > n and no penalty: G is singular, so the pcg preconditioner is not positive definite.
    # pcg applies it as a pseudo-inverse (it no longer falls back to the dense system, which
    # a small memory budget refuses); ridge > 0 makes it positive definite. Both reach the
    # dense solver's objective, monotonically.
    ds = make_tral_instance(n=15, modality_sizes=(6, 6, 6), n_classes=3, seed=2)
    prob = ct.TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 0.0, 0.0)
    with pytest.raises(ct.DataError, match="ridge > 0"):
        solve(prob, "mm", linear_solver="dense", memory_budget=1000)
    plain = solve(prob, "mm", max_iter=3000, tol=1e-12)
    singular_pcg = solve(prob, "mm", max_iter=3000, tol=1e-12, linear_solver="pcg", memory_budget=1000)
    assert not singular_pcg.increases(rtol=1e-9)
    assert singular_pcg.objective == pytest.approx(plain.objective, rel=1e-9)
    ridged = solve(prob, "mm", max_iter=3000, tol=1e-12, ridge=1e-3, linear_solver="pcg", memory_budget=1000)
    assert ridged.guards["ridge"] == 1e-3
    assert not ridged.increases(rtol=1e-9)
    assert ridged.objective == pytest.approx(plain.objective, rel=1e-9)


# -------------------------------------------------------------------------- zero groups in the reweighting


def test_zero_modality_gets_a_zero_block_and_finite_weights():
    ds = make_tral_instance(n=100, modality_sizes=(4, 4, 4), n_classes=3, seed=4)
    X = ds.X.copy()
    X[:, 4:8] = 0.0  # a modality that never fires: its Gram block is zero
    res = solve(ct.TRALProblem.from_arrays(X, ds.Y, ds.Z, (4, 4, 4), 0.1, 0.1), "mm", max_iter=200)
    assert np.all(np.isfinite(res.V)) and np.all(np.isfinite(res.history))
    assert np.abs(res.V[4:8]).max() < 1e-6
    assert not res.increases(rtol=1e-9)


def test_mm_escapes_a_start_with_every_block_zero():
    # IRLS weights 1/(2 sqrt(0 + ε²)) at a zero start: a block that should be non-zero must still grow.
    ds = make_tral_instance(n=100, modality_sizes=(4, 4, 4), n_classes=3, seed=4)
    prob = ct.TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 0.1, 0.1)
    d, c, r = prob.shape
    from_zero = solve(prob, "mm", V0=np.zeros((d, c)), U0=np.zeros((c, r)), max_iter=2000, tol=1e-12)
    default = solve(prob, "mm", max_iter=2000, tol=1e-12)
    assert from_zero.objective < prob.objective(np.zeros((d, c)), np.zeros((c, r))) * 0.9
    assert np.abs(from_zero.V).max() > 1e-2
    assert from_zero.objective == pytest.approx(default.objective, rel=1e-3)


@pytest.mark.parametrize("eps", [0.0, -1e-8, float("nan")])
def test_smoothing_eps_must_be_positive(eps):
    ds = make_tral_instance(n=30, modality_sizes=(2, 2), n_classes=2, seed=0)
    prob = ct.TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 0.1, 0.1)
    for solver in ("mm", "paper"):
        with pytest.raises(ct.DataError, match="eps"):
            solve(prob, solver, eps=eps)
    with pytest.raises(ct.DataError, match="eps"):
        ct.solve_v_step(ds.X, ds.Y, ds.Z, np.ones((2, 2)), ds.modality_sizes, 0.1, 0.1, solver="mm", eps=eps)


# --------------------------------------------------------------- λ at or above the all-zero threshold


@pytest.mark.parametrize("factor", [1.0, 3.0])
@pytest.mark.parametrize("solver", ["mm", "clarabel", "scs"])
def test_representation_at_and_above_the_threshold_is_exactly_zero_and_certified(factor, solver):
    ds = make_tral_instance(n=80, modality_sizes=(3, 3, 3), n_classes=3, seed=6)
    lam = factor * 2 * max(np.linalg.norm((ds.X.T @ ds.Z)[g, i]) for g in (slice(0, 3), slice(3, 6), slice(6, 9))
                           for i in range(3))
    V = ct.representation_learning(ds.X, ds.Z, ds.modality_sizes, lam, solver)
    assert np.array_equal(V, np.zeros((9, 3)))
    rep = certify_representation(V, ds.X, ds.Z, ds.modality_sizes, lam)
    assert rep.ok and rep.objective == pytest.approx(np.sum(ds.Z**2))
    # Just below the threshold the solution is not zero: the threshold is the right one.
    V_below = ct.representation_learning(ds.X, ds.Z, ds.modality_sizes, 0.9 * lam / factor, "clarabel")
    assert np.abs(V_below).max() > 1e-6


@pytest.mark.parametrize("solver", ["mm", "alternating"])
def test_full_problem_above_both_thresholds_is_the_zero_solution(solver):
    ds = make_tral_instance(n=80, modality_sizes=(3, 3, 3), n_classes=3, seed=6)
    prob = ct.TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 0.0, 0.0)
    l1, l2 = lam1_max(prob.data.xtz, prob.modality_sizes), lam2_max(prob.data, prob.modality_sizes)
    prob = ct.TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, l1, l2)
    res = solve(prob, solver)
    assert np.array_equal(res.V, np.zeros_like(res.V)) and res.guards["zero_screening"]
    assert res.objective == pytest.approx(np.sum(ds.Z**2) + np.sum(ds.Y**2))
    assert certify_partial(res.V, res.U, ds.X, ds.Y, ds.Z, ds.modality_sizes, l1, l2).ok
    # And (0, 0) really is the global minimum: no random point beats it.
    rng = np.random.default_rng(0)
    for _ in range(200):
        V, U = 0.05 * rng.standard_normal(res.V.shape), 3 * rng.standard_normal(res.U.shape)
        assert prob.objective(V, U) >= res.objective
    # Below the λ2 threshold the behaviour bracket can use W = VU ≠ 0: no screening.
    below = solve(ct.TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, l1, 0.5 * l2), solver,
                  max_iter=20)
    assert "zero_screening" not in below.guards and below.objective < res.objective


# ----------------------------------------------------------------------------------------- λ → 0


def test_lambda_to_zero_tends_to_least_squares():
    ds = make_tral_instance(n=120, modality_sizes=(3, 3, 3), n_classes=3, seed=8)
    V_ls = np.linalg.lstsq(ds.X, ds.Z, rcond=None)[0]
    errs = []
    for lam in (1e-1, 1e-3, 1e-5, 1e-8):
        V = ct.representation_learning(ds.X, ds.Z, ds.modality_sizes, lam, "clarabel")
        errs.append(np.linalg.norm(V - V_ls))
    assert all(b < a for a, b in zip(errs, errs[1:]))  # monotone approach
    assert errs[-1] < 1e-6 * np.linalg.norm(V_ls)
    V0 = ct.representation_learning(ds.X, ds.Z, ds.modality_sizes, 0.0, "osqp")
    assert np.linalg.norm(V0 - V_ls) < 1e-6 * np.linalg.norm(V_ls)
    V_mm = ct.representation_learning(ds.X, ds.Z, ds.modality_sizes, 1e-12, "mm")
    assert np.linalg.norm(V_mm - V_ls) < 1e-8 * np.linalg.norm(V_ls)


# ------------------------------------------------------------------------ conic statuses that are not optimal


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate")
def test_conic_iteration_limit_is_an_error_naming_the_status():
    ds = make_tral_instance(n=80, modality_sizes=(3, 3, 3), n_classes=3, seed=8)
    U = np.ones((3, 2))
    with pytest.raises(ct.SolverError) as err:
        ct.solve_v_step(ds.X, ds.Y, ds.Z, U, ds.modality_sizes, 0.1, 0.1, solver="scs", max_iters=3)
    assert err.value.solver == "scs" and err.value.status in str(err.value)
    assert err.value.status != "optimal"


@pytest.mark.parametrize("constraint,status", [("infeasible", cp.INFEASIBLE), ("unbounded", cp.UNBOUNDED)])
def test_infeasible_and_unbounded_statuses_are_errors(constraint, status):
    x = cp.Variable(2)
    if constraint == "infeasible":
        prob = cp.Problem(cp.Minimize(cp.sum(x)), [x >= 1, x <= 0])
    else:
        prob = cp.Problem(cp.Minimize(cp.sum(x)))
    with pytest.raises(ct.SolverError, match=status) as err:
        solve_conic(ConicStep(prob, x), "clarabel")
    assert err.value.status == status


# ------------------------------------------------------------------------------------------- memory budget


def test_dense_system_above_the_memory_budget_is_refused_with_the_iterative_alternative():
    ds = make_tral_instance(n=60, modality_sizes=(10, 10), n_classes=3, seed=1)
    prob = ct.TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 0.1, 0.1)
    budget = 8 * 60**2 - 1  # one byte short of the 60 x 60 V-step system
    with pytest.raises(ct.DataError, match="linear_solver='pcg'") as err:
        solve(prob, "mm", linear_solver="dense", memory_budget=budget)
    assert "60 x 60 system (0.0275 MiB)" in str(err.value) and "memory budget" in str(err.value)
    res = solve(prob, "mm", linear_solver="pcg", memory_budget=budget, max_iter=50)
    assert res.guards["memory_budget"] == budget and np.isfinite(res.objective)
    with pytest.raises(ct.DataError, match="memory budget"):
        solve(prob, "paper", memory_budget=8 * 20**2 - 1)


def test_default_budget_refuses_a_huge_dense_system_before_allocating():
    # d·c = 20 000 unknowns would need a 3 GiB matrix; the refusal comes before np.kron allocates it.
    from convexterrain.solvers.mm import _v_step_dense

    d, c = 4000, 5
    with pytest.raises(ct.DataError, match="GiB"):
        _v_step_dense(np.empty((0, 0)), np.eye(c), np.zeros((d, c)), np.zeros(d), np.zeros((d, c)))


def test_thin_qr_above_its_memory_budget_is_refused_with_the_chunked_alternative():
    import tracemalloc

    from convexterrain.tral.chunked import SufficientStatistics
    from convexterrain.tral.stats import LeastSquaresData, qr_bytes

    ds = make_tral_instance(n=3000, modality_sizes=(30, 30), n_classes=3, seed=2)
    need = qr_bytes(3000, 60)
    with pytest.raises(ct.DataError, match="SufficientStatistics") as err:
        LeastSquaresData.compressed(ds.X, ds.Y, ds.Z, memory_budget=need - 1)
    assert "3000 x 60" in str(err.value) and "memory budget" in str(err.value)
    # The estimate is what the factorisation really holds (numpy's allocations are traced).
    tracemalloc.start()
    qr = LeastSquaresData.compressed(ds.X, ds.Y, ds.Z, memory_budget=need)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert 0.8 * need <= peak <= 1.25 * need
    # The alternative the message names gives the same objective.
    chunked = SufficientStatistics.from_arrays(ds.X, ds.Y, ds.Z, chunk_rows=500).least_squares_data()
    V, U = np.random.default_rng(0).standard_normal((60, 3)), np.random.default_rng(1).standard_normal((3, 2))
    f_qr = ct.TRALProblem(qr, ds.modality_sizes, 0.1, 0.1).objective(V, U)
    f_chunked = ct.TRALProblem(chunked, ds.modality_sizes, 0.1, 0.1).objective(V, U)
    assert f_chunked == pytest.approx(f_qr, rel=1e-10)
