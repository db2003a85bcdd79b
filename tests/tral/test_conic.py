import cvxpy as cp
import numpy as np
import pytest

from convexterrain.solvers import solve_conic
from convexterrain.tral import LeastSquaresData, TRALProblem, representation_problem, u_step_problem, v_step_problem


@pytest.mark.parametrize("lams", [(0.0, 0.0), (0.5, 0.0), (0.0, 0.5), (2.0, 3.0)])
def test_compressed_and_naive_v_step_agree(small, rng, lams):
    X, Y, Z, sizes = small
    U = rng.standard_normal((Z.shape[1], Y.shape[1]))
    vals = []
    for data in (LeastSquaresData.raw(X, Y, Z), LeastSquaresData.compressed(X, Y, Z)):
        step = v_step_problem(data, sizes, *lams, U)
        V = solve_conic(step, "clarabel")
        vals.append(step.problem.value)
        # The reported optimal value is F(V, U) on the scale of Eq. (4).
        assert TRALProblem(data, sizes, *lams).objective(V, U) == pytest.approx(step.problem.value, rel=1e-7)
    assert vals[0] == pytest.approx(vals[1], rel=1e-7)


def test_compressed_problem_size_does_not_grow_with_n(rng):
    sizes = (3, 3)
    sizes_of = []
    for n in (50, 5000):
        X = rng.standard_normal((n, 6))
        Z = np.eye(2)[rng.integers(0, 2, n)]
        Y = rng.standard_normal((n, 1))
        step = v_step_problem(LeastSquaresData.compressed(X, Y, Z), sizes, 0.1, 0.1, np.ones((2, 1)))
        data, _, _ = step.problem.get_problem_data(cp.CLARABEL)
        sizes_of.append(data["A"].shape)
    assert sizes_of[0] == sizes_of[1]


def test_u_step_and_representation_naive_vs_compressed(small, rng):
    X, Y, Z, sizes = small
    V = rng.standard_normal((X.shape[1], Z.shape[1]))
    vals_u, vals_r = [], []
    for data in (LeastSquaresData.raw(X, Y, Z), LeastSquaresData.compressed(X, Y, Z)):
        su = u_step_problem(data, sizes, 1.5, V)
        solve_conic(su, "clarabel")
        vals_u.append(su.problem.value)
        sr = representation_problem(data, sizes, 1.5)
        solve_conic(sr, "clarabel")
        vals_r.append(sr.problem.value)
    assert vals_u[0] == pytest.approx(vals_u[1], rel=1e-7)
    assert vals_r[0] == pytest.approx(vals_r[1], rel=1e-7)
