"""One battery over every registered solver, and Eq. (3) against an external group lasso.

The battery is parametrised by :data:`convexterrain.solvers.SOLVERS` itself, so a solver
registered there is tested here without editing this file; ``test_a_registered_toy_solver_*``
shows it with a solver class written in a few lines on the penalty and datafit objects.
"""

from __future__ import annotations

import numpy as np
import pytest

import convexterrain as ct
from convexterrain import solvers
from convexterrain.solvers import SOLVERS, Solver, make_solver, representation_learning, solve
from convexterrain.solvers.conic_solve import conic_not_applicable
from convexterrain.solvers.steps import STEP_SOLVERS
from convexterrain.tral import TRALProblem
from convexterrain.tral.intercept import with_bias
from convexterrain.verification import certify_partial_problem
from convexterrain.verification.decrease import decrease_facts, objective_decrease

SIZES = (3, 4, 2)


def _instance(seed: int = 0, n: int = 60):
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, sum(SIZES)))
    labels = rng.integers(0, 3, n)
    Z = np.eye(3)[labels]
    Y = X[:, :3] @ rng.standard_normal((3, 2)) + 0.1 * rng.standard_normal((n, 2))
    return X, Y, Z, labels


def check_solver(solver: Solver, problem: TRALProblem) -> None:
    """What every solver promises, whatever its algorithm (the battery's assertions)."""
    res = solver.solve(problem)
    d, c, r = problem.shape
    assert res.V.shape == (d, c) and res.U.shape == (c, r)
    assert res.solver == solver.label
    assert len(res.history) == res.n_iter + 1 == len(res.times) + 1
    # The reported objective is F of Eq. (4) at the returned point, never a surrogate's value.
    assert res.objective == pytest.approx(problem.objective(res.V, res.U), rel=1e-12)
    assert res.history[-1] == res.objective
    if solver.monotone:
        assert objective_decrease(res, rtol=solver.decrease_rtol).ok, res.history
        # A monotone solver that says it converged stops at a certified partial optimum.
        if res.converged:
            assert certify_partial_problem(problem, res.V, res.U, rtol=1e-5).ok
    # The start point is the solver's own (Algorithm 1, steps 1-2), shared by all.
    assert res.history[0] == pytest.approx(problem.objective(*solvers.least_squares_init(problem)), rel=1e-12)


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_every_registered_solver_passes_the_battery(name):
    X, Y, Z, _ = _instance()
    problem = TRALProblem.from_arrays(X, Y, Z, SIZES, 0.5, 0.5)
    check_solver(make_solver(name, tol=1e-8, max_iter=200), problem)


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_every_registered_solver_accepts_shorthands_classes_and_instances(name):
    X, Y, Z, _ = _instance(1)
    problem = TRALProblem.from_arrays(X, Y, Z, SIZES, 0.2, 0.1)
    by_name = solve(problem, name, max_iter=3)
    by_class = solve(problem, SOLVERS[name], max_iter=3)
    by_instance = solve(problem, SOLVERS[name](max_iter=3))
    assert by_name.objective == by_class.objective == by_instance.objective
    # Its capabilities are what the verification suite reads.
    assert decrease_facts(name) == (SOLVERS[name].monotone, SOLVERS[name].decrease_rtol)


def test_a_solver_refuses_a_problem_it_does_not_apply_to():
    X, Y, Z, _ = _instance()
    osqp = make_solver("alternating[osqp]")
    assert osqp.label == "alternating[osqp]"
    assert osqp.applies_to(TRALProblem.from_arrays(X, Y, Z, SIZES, 0.0, 0.0)) is None
    cone = TRALProblem.from_arrays(X, Y, Z, SIZES, 0.1, 0.0)
    assert "quadratic programs only" in osqp.applies_to(cone)
    with pytest.raises(ValueError, match="quadratic programs only"):
        osqp.solve(cone)
    with pytest.raises(ValueError, match="unknown solver"):
        make_solver("mm[scs]")


def test_options_are_validated_once_at_construction_and_on_replace():
    with pytest.raises(ct.DataError, match="tol"):
        make_solver("mm", tol=-1.0)
    with pytest.raises(ct.DataError, match="eps"):
        solvers.MM().replace(eps=0.0)
    with pytest.raises(ValueError, match="unknown solver"):
        solvers.Alternating().replace(conic="cvxopt")
    with pytest.raises(ct.DataError, match="must be > 0 for the fast solver"):
        solvers.Fast().replace(tol=0.0)
    with pytest.raises(TypeError, match="no option"):
        solvers.Paper().replace(ridge=1.0)
    mm = solvers.MM(eps=1e-9)
    assert mm.replace(tol=1e-3).eps == 1e-9 and mm.tol == solvers.MM.default_tol  # a copy; the original kept


class ProximalGradientR(Solver):
    """A toy solver for λ2 = 0: one proximal-gradient V-step (step 1/L, the R-norm's prox),
    then the exact least-squares U-step. Monotone: both steps decrease F."""

    name = "toy"
    decrease_rtol = 1e-10

    def applies_to(self, problem):
        return None if problem.lam2 == 0 else "the toy solver has no prox for the A-norm"

    def step(self, problem, V, U, F):
        df_v = problem.datafit.v_step(U)
        V = problem.r_norm.prox(V - df_v.gradient(V) / df_v.lipschitz, 1.0 / df_v.lipschitz)
        df_u = problem.datafit.u_step(V)
        return V, np.linalg.lstsq(df_u.H, df_u.b, rcond=None)[0]


def test_a_registered_toy_solver_is_picked_up_by_the_registry_and_the_checks(monkeypatch):
    # Adding a solver: its class (above) and one registry line. Nothing else is edited.
    monkeypatch.setitem(SOLVERS, "toy", ProximalGradientR)
    rng = np.random.default_rng(2)
    labels = rng.integers(0, 3, 150)
    Z = np.eye(3)[labels]
    X = rng.standard_normal((150, sum(SIZES)))
    X[:, :3] += 2 * Z
    Y = Z @ rng.standard_normal((3, 2)) + 0.1 * rng.standard_normal((150, 2))
    # With the constant feature (the estimator's default) this F has a minimiser (docs/mathematics.md §10).
    Xb, sizes = with_bias(X, SIZES)
    problem = TRALProblem.from_arrays(Xb, Y, Z, sizes, 0.5, 0.0)
    for name in SOLVERS:  # the battery over the registry, the toy included
        check_solver(make_solver(name, tol=1e-10, max_iter=30), problem)
    res = solve(problem, "toy", tol=1e-10, max_iter=5000)
    best = solve(problem, "mm", tol=1e-12, max_iter=2000)
    assert res.converged and best.converged and res.solver == "toy"
    assert res.objective == pytest.approx(best.objective, rel=1e-7)
    assert certify_partial_problem(problem, res.V, res.U, rtol=1e-6).ok
    # The estimator and the verification suite take it by its shorthand; the suite reads its
    # monotonicity claim from the class (a check row, not a finding).
    est = ct.TRAL(lam1=0.5, lam2=0.0, solver="toy", tol=1e-10, max_iter=5000, modality_sizes=SIZES).fit(X, Y, labels)
    assert est.objective_ == pytest.approx(res.objective, rel=1e-12)
    report = ct.verification.run_suite(Xb, Y, labels, sizes, 0.5, 0.0, solvers=("toy",), progress=False,
                                       time_budget=5.0)
    verdicts = {r.check: (r.role, r.verdict) for r in report.rows}
    assert verdicts["decrease[toy]"] == ("check", "PASS")
    assert verdicts["partial_optimum[toy]"] == ("check", "PASS")
    assert make_solver("toy").applies_to(TRALProblem.from_arrays(X, Y, Z, SIZES, 0.5, 0.1)) is not None


# ----------------------------------------------------------- Eq. (3) against skglm's GroupLasso


@pytest.mark.parametrize("solver", STEP_SOLVERS)
def test_eq3_agrees_with_skglm_group_lasso(solver):
    skglm = pytest.importorskip("skglm")
    X, _, Z, _ = _instance(3, n=80)
    n = X.shape[0]
    lam1 = 0.3 * ct.lambda_max(X, Z, SIZES)
    if conic_not_applicable(solver, lam1, 0.0):  # OSQP: Eq. (3) with λ1 > 0 is a cone program
        with pytest.raises(ValueError, match="quadratic programs only"):
            representation_learning(X, Z, SIZES, lam1, solver)
        return
    V = representation_learning(X, Z, SIZES, lam1, solver)
    # SCS is a first-order conic solver stopped at 1e-7 (solvers/conic_solve.py); the others are exact.
    rel, atol = (1e-6, 1e-4) if solver == "scs" else (1e-8, 1e-5)
    # Eq. (3) separates over the columns of Z; per column, ‖Xv − z‖² + λ1 Σ_j ‖v_gj‖ is
    # 2n times skglm's (1/2n)‖z − Xv‖² + α Σ_j ‖v_gj‖ with α = λ1 / (2n) (docs/mathematics.md §2).
    V_ref = np.column_stack([
        skglm.GroupLasso(groups=list(SIZES), alpha=lam1 / (2 * n), fit_intercept=False, tol=1e-12,
                         max_iter=1000, max_epochs=100_000).fit(X, Z[:, i]).coef_
        for i in range(Z.shape[1])
    ])

    def eq3(W):
        return float(np.sum((X @ W - Z) ** 2)) + lam1 * ct.tral.RNorm(SIZES).norm(W)

    assert eq3(V) == pytest.approx(eq3(V_ref), rel=rel)
    np.testing.assert_allclose(V, V_ref, atol=atol)
    rn = ct.tral.RNorm(SIZES)
    assert np.array_equal(rn.block_norms(V_ref) == 0, rn.block_norms(V) < 1e2 * atol)


def test_lambda_max_is_the_smallest_lam1_that_zeros_every_block():
    skglm = pytest.importorskip("skglm")
    X, _, Z, _ = _instance(4, n=70)
    n = X.shape[0]
    lmax = ct.lambda_max(X, Z, SIZES)
    # The R-norm's dual norm of the gradient 2XᵀZ at V = 0 (docs/mathematics.md §7).
    assert lmax == pytest.approx(2 * ct.tral.RNorm(SIZES).dual_norm(X.T @ Z), rel=1e-14)
    for solver in STEP_SOLVERS:
        if conic_not_applicable(solver, lmax, 0.0):
            continue
        assert not np.any(representation_learning(X, Z, SIZES, lmax, solver))
        below = representation_learning(X, Z, SIZES, 0.99 * lmax, solver)
        assert np.max(ct.tral.RNorm(SIZES).block_norms(below)) > 1e-6
    # skglm agrees: at α = λ_max / (2n) every group is zero, just below it one is not.
    for alpha, zero in ((lmax / (2 * n), True), (0.99 * lmax / (2 * n), False)):
        coefs = [skglm.GroupLasso(groups=list(SIZES), alpha=alpha, fit_intercept=False, tol=1e-12,
                                  max_iter=1000).fit(X, Z[:, i]).coef_ for i in range(Z.shape[1])]
        assert (not np.any(coefs)) == zero
