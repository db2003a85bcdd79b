import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.baselines.lfd import LfD


def test_one_component_gmr_is_least_squares_on_the_components(runs_dataset):
    # A single Gaussian's conditional mean E[y|s] is the ordinary least-squares fit of y on s
    # (both use the maximum-likelihood covariance), so GMR with K = 1 must reproduce it.
    ds = runs_dataset
    est = LfD(n_components=1, n_pca=ds.X.shape[1], reg_covar=1e-12).fit(ds.X, ds.Y, ds.terrain)
    S = est.pca_.transform(ds.X)
    A = np.column_stack([S, np.ones(len(S))])
    coef, *_ = np.linalg.lstsq(A, ds.Y, rcond=None)
    np.testing.assert_allclose(est.predict(ds.X), A @ coef, atol=1e-8)


def test_mixture_captures_a_piecewise_relation():
    # y = +x on one cluster and −x on the other: one Gaussian cannot, two components can.
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.normal(-5, 1, 300), rng.normal(5, 1, 300)])
    y = np.where(x < 0, x + 5, -(x - 5)) + 0.01 * rng.standard_normal(600)
    X = np.column_stack([x, 0.1 * rng.standard_normal(600)])
    t = (x > 0).astype(int)
    one = LfD(n_components=1, n_pca=2).fit(X, y, t)
    two = LfD(n_components=2, n_pca=2).fit(X, y, t)
    err1 = np.sqrt(np.mean((one.predict(X)[:, 0] - y) ** 2))
    err2 = np.sqrt(np.mean((two.predict(X)[:, 0] - y) ** 2))
    assert err2 < 0.1 < err1


def test_bad_input_is_a_data_error(runs_dataset):
    ds = runs_dataset
    with pytest.raises(DataError, match="positive integer"):
        LfD(n_components=0).fit(ds.X, ds.Y, ds.terrain)
    with pytest.raises(DataError, match="exceeds"):
        LfD(n_components=10_000).fit(ds.X, ds.Y, ds.terrain)
    with pytest.raises(DataError, match="Inf"):
        LfD().fit(np.where(ds.X > 2, np.inf, ds.X), ds.Y, ds.terrain)
    with pytest.raises(DataError, match="not fitted"):
        LfD().predict(ds.X)


def test_two_fits_of_the_same_data_are_bit_identical_whatever_numpy_global_state():
    # 600 x 100 (fewer than ten rows per feature) with 10 components makes scikit-learn choose its
    # randomised SVD for the PCA; an unseeded one draws from numpy's global state (set below on purpose
    # to two values), so the two fits would differ in their last bits.
    rng = np.random.default_rng(3)
    X = rng.standard_normal((600, 100))
    Y = X[:, :2] @ np.array([[1.0, 0.5], [-0.5, 1.0]]) + 0.1 * rng.standard_normal((600, 2))
    t = (X[:, 0] > 0).astype(int)
    np.random.seed(1)  # noqa: NPY002 - the legacy global state is what an unseeded PCA reads
    one = LfD(n_components=2, n_pca=10).fit(X, Y, t).predict(X)
    np.random.seed(2)  # noqa: NPY002
    two = LfD(n_components=2, n_pca=10).fit(X, Y, t).predict(X)
    assert np.array_equal(one, two)
