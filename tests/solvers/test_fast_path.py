"""λ paths, the exact all-zero thresholds of Eq. (3), and the chunked sufficient statistics."""

import numpy as np
import pytest

import convexterrain as ct
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.solvers import fast, solve
from convexterrain.tral import TRALProblem
from convexterrain.tral.chunked import SufficientStatistics
from convexterrain.tral.stats import LeastSquaresData


@pytest.fixture
def inst():
    ds = make_tral_instance(n=150, modality_sizes=(4, 3, 5, 2), n_classes=3, n_informative=2, seed=4)
    return ds.X, ds.Y, ds.Z, ds.modality_sizes


def test_lambda_max_is_the_exact_all_zero_threshold(inst):
    X, _, Z, sizes = inst
    lmax = ct.lambda_max(X, Z, sizes)
    data = LeastSquaresData.compressed(X, np.zeros((X.shape[0], 1)), Z)
    above = fast.representation_step(data, sizes, lmax * (1 + 1e-9), rtol=1e-12).x
    below = fast.representation_step(data, sizes, lmax * (1 - 1e-6), rtol=1e-12).x
    assert not np.any(above)
    nz = TRALProblem.from_arrays(X, X[:, :1], Z, sizes, 1.0, 0.0).r_norm.block_norms(below) > 0
    # Just below λ_max exactly the block attaining the maximum leaves zero.
    thresholds = ct.modality_thresholds(X, Z, sizes)
    assert nz.sum() == 1 and np.argmax(nz.any(axis=1)) == int(np.argmax(thresholds))


def test_modality_threshold_with_the_others_zero(inst):
    X, _, Z, sizes = inst
    lam_j = ct.modality_thresholds(X, Z, sizes)
    for j, g in enumerate(ct.tral.modality_slices(sizes)):
        Xj = X[:, g]
        data = LeastSquaresData.compressed(Xj, np.zeros((X.shape[0], 1)), Z)
        assert not np.any(fast.representation_step(data, (Xj.shape[1],), lam_j[j] * (1 + 1e-9), rtol=1e-12).x)
        assert np.any(fast.representation_step(data, (Xj.shape[1],), lam_j[j] * (1 - 1e-6), rtol=1e-12).x)


def test_path_is_certified_and_exactly_zero_above_the_threshold(inst):
    """Above λ_max, (V, U) = (0, 0) is a partial optimum (V-step zero condition at U = 0,
    U-step objective constant at V = 0); the warm-started path must stay exactly there and
    certify it, and the first λ below λ_max must leave zero."""
    X, Y, Z, sizes = inst
    terrain = Z.argmax(axis=1)
    lmax = ct.lambda_max(X, Z, sizes)
    lams = [(2.0 * lmax, 2.0 * lmax), (1.01 * lmax, 1.01 * lmax)]
    model = ct.TRAL(solver="fast", tol=1e-8, max_iter=50, fit_intercept=False,
                    solver_options={"V0": np.zeros((X.shape[1], 3)), "U0": np.zeros((3, Y.shape[1]))})
    path = model.path(X, Y, terrain, sizes, lams)
    assert [r.converged for r in path] == [True, True]
    assert all(not np.any(r.V) and r.certificate["v_step_gap"] == 0.0 for r in path)
    below = ct.TRAL(solver="fast", tol=1e-8, max_iter=5, fit_intercept=False).path(
        X, Y, terrain, sizes, [(0.9 * lmax, 0.9 * lmax)])
    assert np.any(below[0].V)
    assert model.lam1 == lams[-1][0] and np.array_equal(model.V_, path[-1].V)


def test_path_refuses_empty_grid(inst):
    X, Y, Z, sizes = inst
    with pytest.raises(ct.DataError):
        ct.TRAL(solver="fast").path(X, Y, Z.argmax(1), sizes, [])


def test_chunked_statistics_give_the_same_fit(inst, tmp_path):
    X, Y, Z, sizes = inst
    path = tmp_path / "X.f8"
    mm = np.memmap(path, dtype=np.float64, mode="w+", shape=X.shape)
    mm[:] = X
    mm.flush()
    Xm = np.memmap(path, dtype=np.float64, mode="r", shape=X.shape)
    stats = SufficientStatistics.from_arrays(Xm, Y, Z, chunk_rows=37)
    assert stats.n == X.shape[0]
    np.testing.assert_allclose(stats.gram, X.T @ X, rtol=1e-12, atol=1e-9)
    data = stats.least_squares_data()
    p_stats = TRALProblem(data, sizes, 2.0, 2.0)
    p_raw = TRALProblem.from_arrays(X, Y, Z, sizes, 2.0, 2.0)
    V0, U0 = np.ones((X.shape[1], Z.shape[1])), np.ones((Z.shape[1], Y.shape[1]))
    assert p_stats.objective(V0, U0) == pytest.approx(p_raw.objective(V0, U0), rel=1e-10)
    r_stats = solve(p_stats, "fast", tol=1e-10, max_iter=2000)
    r_raw = solve(p_raw, "fast", tol=1e-10, max_iter=2000)
    assert r_stats.objective == pytest.approx(r_raw.objective, rel=1e-8)
    np.testing.assert_array_equal(p_stats.r_norm.block_norms(r_stats.V) == 0, p_raw.r_norm.block_norms(r_raw.V) == 0)


def test_centred_statistics_and_d_greater_than_n(rng):
    X = rng.standard_normal((6, 9))
    Y = rng.standard_normal((6, 2))
    Z = np.eye(3)[[0, 1, 2, 0, 1, 2]]
    stats = SufficientStatistics.from_batches([(X[:4], Y[:4], Z[:4]), (X[4:], Y[4:], Z[4:])]).centred()
    Xc = X - X.mean(0)
    np.testing.assert_allclose(stats.gram, Xc.T @ Xc, atol=1e-12)
    data = stats.least_squares_data()  # singular G: the eigen-factor branch
    V, U = rng.standard_normal((9, 3)), rng.standard_normal((3, 2))
    ref = ct.tral_objective(V, U, Xc, Y - Y.mean(0), Z - Z.mean(0), (4, 5), 1.0, 1.0)
    assert TRALProblem(data, (4, 5), 1.0, 1.0).objective(V, U) == pytest.approx(ref, rel=1e-9)


def test_chunked_statistics_refuse_bad_batches():
    with pytest.raises(ct.DataError):
        SufficientStatistics.from_batches([])
    stats = SufficientStatistics(3, 2, 1)
    with pytest.raises(ct.DataError):
        stats.update(np.ones((4, 2)), np.ones(4), np.ones((4, 2)))


@pytest.mark.filterwarnings("ignore::convexterrain.estimators.ExistenceWarning")
def test_path_entry_is_the_exact_eq3_step_from_zero(inst):
    """fast.path_entry: (0, 0) above λ_max; below, the zeros of Eq. (3) at λ1 and the
    least-squares U of Algorithm 1 step 2 for that V; the path's first point entered there
    is certified at the F of a cold fit."""
    X, Y, Z, sizes = inst
    lmax = ct.lambda_max(X, Z, sizes)
    p_above = TRALProblem.from_arrays(X, Y, Z, sizes, 1.01 * lmax, 0.5 * lmax)
    state = fast.VStepState.build(p_above.data.gram, sizes)
    V, U = fast.path_entry(p_above, state)
    assert not np.any(V) and not np.any(U)
    lam = 0.3 * lmax
    p = TRALProblem.from_arrays(X, Y, Z, sizes, lam, lam)
    V, U = fast.path_entry(p, state)
    V_eq3 = fast.representation_step(p.data, sizes, lam, rtol=1e-12).x
    assert np.array_equal(p.r_norm.block_norms(V) == 0, p.r_norm.block_norms(V_eq3) == 0)
    assert np.any(V) and not np.all(V)
    np.testing.assert_allclose(V.T @ p.data.gram @ V @ U, V.T @ p.data.xty, rtol=1e-8, atol=1e-8)
    first = ct.TRAL(solver="fast", tol=1e-9, fit_intercept=False).path(X, Y, Z.argmax(1), sizes, [(lam, lam)])[0]
    cold = solve(p, "fast", tol=1e-9)
    assert first.converged and first.certificate["relative_v_step_gap"] <= 1e-9
    assert first.objective == pytest.approx(cold.objective, rel=1e-8)


def test_bcd_polish_rounds_let_a_missing_block_enter(monkeypatch):
    """The working-set rounds of the Eq. (3) BCD (fast_vstep._polish_rounds): from the exact
    solution with one non-zero block set to zero, Newton alone keeps it zero and cannot
    certify; the rounds let it enter and reach the optimum."""
    from convexterrain.solvers import fast_vstep
    from convexterrain.tral.datafit import VStepDatafit

    ds = make_tral_instance(n=200, modality_sizes=(6, 5, 4, 3), n_classes=3, n_informative=3, seed=1)
    sizes = ds.modality_sizes
    data = LeastSquaresData.raw(ds.X, np.zeros((200, 1)), ds.Z)
    lam = 0.05 * ct.lambda_max(ds.X, ds.Z, sizes)
    V_opt = fast.representation_step(data, sizes, lam, rtol=1e-13).x
    df = VStepDatafit.from_data(data, None)
    state = fast.VStepState.build(df.G, sizes)
    V = V_opt.copy()
    V[:6, 0] = 0.0  # block (modality 0, class 0): non-zero at the optimum
    assert np.any(V_opt[:6, 0])
    GV = df.G @ V
    gap = fast.v_step_gap(df, state.factor, V, None, sizes, lam, 0.0, GV=GV)
    mdiag = np.ones(V.shape[1])
    Vr, _, gap_r = fast_vstep._polish_rounds(df, state, V, GV, gap, sizes, lam, 0.0, None, mdiag, 1e-10)
    assert gap_r.relative <= 1e-10 and np.any(Vr[:6, 0])
    np.testing.assert_allclose(Vr, V_opt, rtol=1e-6, atol=1e-8)
    monkeypatch.setattr(fast_vstep, "POLISH_ROUNDS", 1)
    V1, _, gap_1 = fast_vstep._polish_rounds(df, state, V, GV, gap, sizes, lam, 0.0, None, mdiag, 1e-10)
    assert gap_1.relative > 1e-10 and not np.any(V1[:6, 0])
