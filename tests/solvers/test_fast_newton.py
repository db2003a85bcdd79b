"""The pieces the fast V-step added for speed: the hoisted prox and the Newton polish."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import convexterrain as ct
from convexterrain.solvers.fast_gap import GramFactor, v_step_gap
from convexterrain.solvers.fast_joint import joint_newton
from convexterrain.solvers.fast_newton import newton_polish
from convexterrain.solvers.fast_prox import RPlusAProx
from convexterrain.tral import TRALProblem
from convexterrain.tral.datafit import VStepDatafit
from convexterrain.tral.prox import prox_r_plus_a
from convexterrain.tral.stats import LeastSquaresData


@settings(deadline=None, max_examples=25)
@given(st.lists(st.integers(1, 5), min_size=1, max_size=4), st.integers(2, 4), st.integers(1, 3),
       st.floats(0.0, 2.0), st.floats(0.0, 2.0), st.integers(0, 2**31 - 1))
def test_hoisted_prox_equals_the_reference(sizes, c, r, alpha, beta, seed):
    rng = np.random.default_rng(seed)
    sizes = tuple(sizes)
    Y, U = rng.standard_normal((sum(sizes), c)), rng.standard_normal((c, r))
    X_ref, G_ref = prox_r_plus_a(Y, U, sizes, alpha, beta)
    X, G = RPlusAProx(U, sizes)(Y, alpha, beta)
    np.testing.assert_allclose(X, X_ref, rtol=0, atol=1e-10 * max(1.0, float(np.abs(Y).max())))
    assert np.array_equal(X == 0, X_ref == 0)  # the same exact zeros


def test_newton_polish_reaches_the_v_step_minimum():
    """From a rough point with the right (empty) zero pattern, Newton must certify the
    V-step to 1e-10 and reach Clarabel's objective; F never increases on the way."""
    ds = ct.data.synthetic.make_tral_instance(n=120, modality_sizes=(4, 5, 3), n_classes=3, n_controls=2, seed=1)
    X, Y, Z, sizes = ds.X, ds.Y, ds.Z, ds.modality_sizes
    U = np.random.default_rng(0).standard_normal((3, 2))
    lam1 = lam2 = 0.5
    data = LeastSquaresData.compressed(X, Y, Z)
    df, factor = VStepDatafit.from_data(data, U), GramFactor(data.gram)
    V0 = ct.solve_v_step(X, Y, Z, U, sizes, 0.0, 0.0, solver="fast") * 0.9  # least squares, shrunk
    p = TRALProblem.from_arrays(X, Y, Z, sizes, lam1, lam2)
    out = newton_polish(df, factor, V0, U, sizes, lam1, lam2, rtol=1e-10)
    assert out is not None
    V, gap = out
    assert gap.relative <= 1e-10 and p.objective(V, U) <= p.objective(V0, U)
    assert v_step_gap(df, factor, V, U, sizes, lam1, lam2).relative <= 1e-10  # recomputed from scratch
    Vc = ct.solve_v_step(X, Y, Z, U, sizes, lam1, lam2, solver="clarabel")
    assert p.objective(V, U) <= p.objective(Vc, U) + 1e-8 * p.objective(Vc, U)


@pytest.mark.parametrize("method", ["v-step polish", "joint"])
def test_newton_declines_a_non_smooth_a_block(method):
    """V^jU = 0 with V^j ≠ 0 is a kink of the A-norm: both Newton methods must refuse, not guess."""
    rng = np.random.default_rng(2)
    X, Y = rng.standard_normal((30, 4)), rng.standard_normal((30, 1))
    Z = np.eye(2)[np.arange(30) % 2]
    U = np.array([[1.0], [0.0]])
    V = rng.standard_normal((4, 2))
    V[:2, 0] = 0.0  # modality 0: V^0 ≠ 0 but V^0 U = 0
    data = LeastSquaresData.compressed(X, Y, Z)
    first = VStepDatafit.from_data(data, U) if method == "v-step polish" else data
    newton = newton_polish if method == "v-step polish" else joint_newton
    assert newton(first, GramFactor(data.gram), V, U, (2, 2), 0.1, 0.1, 1e-8) is None
