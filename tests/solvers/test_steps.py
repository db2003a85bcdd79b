import numpy as np
import pytest

import convexterrain as ct
from convexterrain.tral import TRALProblem


@pytest.mark.parametrize("lams", [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (3.0, 5.0), (40.0, 40.0)])
def test_v_step_solvers_agree(small, rng, lams):
    X, Y, Z, sizes = small
    U = rng.standard_normal((Z.shape[1], Y.shape[1]))
    p = TRALProblem.from_arrays(X, Y, Z, sizes, *lams)
    solvers = ["clarabel", "scs", "mm"] + (["osqp"] if lams == (0.0, 0.0) else [])
    vals = {s: p.objective(ct.solve_v_step(X, Y, Z, U, sizes, *lams, solver=s), U) for s in solvers}
    ref = vals["clarabel"]
    for s, v in vals.items():
        assert v == pytest.approx(ref, rel=1e-6), (s, vals)


def test_v_step_is_the_minimiser(small, rng):
    X, Y, Z, sizes = small
    U = rng.standard_normal((Z.shape[1], Y.shape[1]))
    p = TRALProblem.from_arrays(X, Y, Z, sizes, 2.0, 2.0)
    V = ct.solve_v_step(X, Y, Z, U, sizes, 2.0, 2.0)
    f = p.objective(V, U)
    for _ in range(50):
        assert f <= p.objective(V + 1e-3 * rng.standard_normal(V.shape), U) + 1e-9


@pytest.mark.parametrize("lam2", [0.0, 2.0, 30.0])
def test_u_step_solvers_agree(small, rng, lam2):
    X, Y, Z, sizes = small
    V = rng.standard_normal((X.shape[1], Z.shape[1]))
    p = TRALProblem.from_arrays(X, Y, Z, sizes, 0.0, lam2)
    solvers = ["clarabel", "scs", "mm"] + (["osqp"] if lam2 == 0 else [])
    vals = {s: p.objective(V, ct.solve_u_step(X, Y, V, sizes, lam2, solver=s)) for s in solvers}
    for s, v in vals.items():
        assert v == pytest.approx(vals["clarabel"], rel=1e-6), (s, vals)


def test_representation_learning_eq1_is_least_squares(small):
    X, _, Z, sizes = small
    V = ct.representation_learning(X, Z, sizes, 0.0)
    np.testing.assert_allclose(V, np.linalg.lstsq(X, Z, rcond=None)[0], atol=1e-6)


def test_representation_learning_eq3_satisfies_group_lasso_conditions(small):
    X, _, Z, sizes = small
    lam1 = 30.0
    for solver in ("clarabel", "mm"):
        V = ct.representation_learning(X, Z, sizes, lam1, solver=solver)
        grad = 2 * X.T @ (X @ V - Z)
        start = 0
        zero_blocks = 0
        for s in sizes:
            g = slice(start, start + s)
            start += s
            for i in range(Z.shape[1]):
                v = V[g, i]
                if np.linalg.norm(v) > 1e-6:
                    # Interior-point accuracy: the residual is ~2e-4 λ1 on the smallest non-zero block.
                    np.testing.assert_allclose(grad[g, i] + lam1 * v / np.linalg.norm(v), 0, atol=1e-3 * lam1)
                else:
                    zero_blocks += 1
                    assert np.linalg.norm(grad[g, i]) <= lam1 * (1 + 1e-4)
        assert zero_blocks > 0  # λ1 = 30 is large enough to zero some (class, modality) blocks


def test_labels_accepted_for_z(small):
    X, Y, Z, sizes = small
    U = np.ones((Z.shape[1], Y.shape[1]))
    a = ct.solve_v_step(X, Y, Z, U, sizes, 1.0, 1.0)
    b = ct.solve_v_step(X, Y, Z.argmax(1), U, sizes, 1.0, 1.0)
    np.testing.assert_allclose(a, b, atol=1e-7)


def test_osqp_refuses_a_cone_program(small):
    X, Y, Z, sizes = small
    with pytest.raises(ValueError, match="quadratic programs only"):
        ct.solve_v_step(X, Y, Z, np.ones((3, 2)), sizes, 1.0, 0.0, solver="osqp")


def test_non_optimal_status_raises_solver_error(small):
    X, Y, Z, sizes = small
    with pytest.raises(ct.SolverError, match="scs returned status") as info:
        ct.solve_v_step(X, Y, Z, np.ones((3, 2)), sizes, 1.0, 1.0, solver="scs", max_iters=3)
    assert info.value.solver == "scs" and info.value.status != "optimal"


def test_unknown_solver_named():
    with pytest.raises(ValueError, match="unknown solver 'gurobi'"):
        ct.solve_v_step(np.ones((3, 2)), np.ones(3), np.eye(2)[[0, 1, 0]], np.ones((2, 1)), (2,), 0, 0, "gurobi")
