"""Prediction (issue 9): the fused read-out against the two-step formula, one frame, float32
frames read as they are, blocks, and the validation that the fused finite check replaces."""

import warnings

import numpy as np
import pytest

import convexterrain as ct
import convexterrain.estimators as est_module
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.estimators import ExistenceWarning


@pytest.fixture(scope="module")
def ds():
    return make_tral_instance(n=300, modality_sizes=(4, 3, 5, 2), n_classes=3, n_controls=2, n_informative=2, seed=2)


@pytest.fixture(scope="module", params=[True, "centre", False])
def fitted(request, ds):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExistenceWarning)  # "centre" always warns; not what is tested here
        return ct.TRAL(solver="fast", fit_intercept=request.param, modality_sizes=ds.modality_sizes).fit(
            ds.X, ds.Y, ds.terrain)


def _reference(est, X):
    """The two-step formula of Eq. (6) with the intercept (and the means of "centre")."""
    X = np.asarray(X, dtype=np.float64)
    scores = X @ est.V_ + est.intercept_
    if est._intercept_mode() == "centre":
        return (X - est.x_mean_) @ est.V_ @ est.U_ + est.y_mean_, scores
    return scores @ est.U_, scores


def test_batch_prediction_equals_the_two_step_formula(fitted, ds, monkeypatch):
    monkeypatch.setattr(est_module, "PREDICT_BLOCK_BYTES", 8 * 14 * 7)  # 7 rows: 43 blocks, the last one short
    Y_ref, S_ref = _reference(fitted, ds.X)
    np.testing.assert_allclose(fitted.predict(ds.X), Y_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fitted.decision_function(ds.X), S_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(fitted.predict_terrain(ds.X), fitted.classes_[S_ref.argmax(1)])
    assert fitted.predict(ds.X).flags.c_contiguous and fitted.predict(ds.X).shape == (300, 2)


def test_one_frame_is_a_1d_input(fitted, ds):
    x = ds.X[17]
    Y_ref, S_ref = _reference(fitted, ds.X[17:18])
    assert fitted.predict(x).shape == (2,) and fitted.decision_function(x).shape == (3,)
    np.testing.assert_allclose(fitted.predict(x), Y_ref[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fitted.decision_function(x), S_ref[0], rtol=1e-12, atol=1e-12)
    assert fitted.predict_terrain(x) == fitted.predict_terrain(ds.X[17:18])[0]
    with pytest.raises(ct.DataError, match=r"13 features but the model was fitted with 14 \(a 1-D X is one frame\)"):
        fitted.predict(x[:-1])


def test_float32_and_strided_frames_give_the_float64_answer(fitted, ds, monkeypatch):
    monkeypatch.setattr(est_module, "PREDICT_BLOCK_BYTES", 8 * 14 * 64)
    X32 = ds.X.astype(np.float32)
    Y_ref, _ = _reference(fitted, X32)  # the same float32 values, in float64 arithmetic
    np.testing.assert_allclose(fitted.predict(X32), Y_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fitted.predict(X32[0]), Y_ref[0], rtol=1e-12, atol=1e-12)
    Xf = np.asfortranarray(ds.X)
    np.testing.assert_allclose(fitted.predict(Xf[::3]), _reference(fitted, ds.X[::3])[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(fitted.predict(ds.X.astype(int)), fitted.predict(ds.X.astype(int).astype(float)))


def test_memmap_frames(fitted, ds, tmp_path):
    path = tmp_path / "frames.npy"
    np.save(path, ds.X.astype(np.float32))
    frames = np.load(path, mmap_mode="r")
    np.testing.assert_allclose(fitted.predict(frames), _reference(fitted, frames)[0], rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="module")
def sparse_model(ds):
    """A model with an exactly zero modality: its rows of V and VU are zeros."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExistenceWarning)
        est = ct.TRAL(solver="fast", lam1=60.0, lam2=60.0, modality_sizes=ds.modality_sizes).fit(ds.X, ds.Y,
                                                                                                 ds.terrain)
    zero = np.flatnonzero(ct.tral.RNorm(ds.modality_sizes).block_norms(est.V_).sum(axis=1) == 0)
    assert zero.size, "the fixture needs a zero modality"
    return est, int(np.cumsum((0,) + ds.modality_sizes)[zero[0]])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_frames_are_refused_even_in_a_zeroed_modality(sparse_model, ds, bad, monkeypatch):
    # The weights of a zero modality are exact zeros, which a BLAS may skip: the row of ones
    # of the fused read-out sees the value anyway.
    est, col = sparse_model
    monkeypatch.setattr(est_module, "PREDICT_BLOCK_BYTES", 8 * 14 * 50)
    X = ds.X.copy()
    X[123, col] = bad
    for method in (est.predict, est.decision_function, est.predict_terrain):
        with pytest.raises(ct.DataError, match=r"1 NaN or Inf value\(s\) \(first in row 123\)"):
            method(X)
        with pytest.raises(ct.DataError, match=r"1 NaN or Inf value\(s\)$"):
            method(X[123])
        with pytest.raises(ct.DataError, match="NaN or Inf"):
            method(X.astype(np.float32))


def test_overflowing_and_malformed_frames_are_refused(fitted, ds):
    with pytest.raises(ct.DataError, match="overflow"):
        fitted.predict(np.full(ds.X.shape[1], 1e308))
    for bad, match in [(ds.X[None], "one frame"), (ds.X[:0], "empty"), (ds.X.astype(str), "string"),
                       (ds.X + 1j, "complex"), (ds.X[:, :3], "3 features")]:
        with pytest.raises(ct.DataError, match=match):
            fitted.predict(bad)


def test_the_read_out_follows_reassigned_attributes(ds):
    est = ct.TRAL(solver="fast", modality_sizes=ds.modality_sizes).fit(ds.X, ds.Y, ds.terrain)
    before = est.predict(ds.X)
    est.U_ = 2.0 * est.U_  # a new array: the read-out is rebuilt
    np.testing.assert_allclose(est.predict(ds.X), 2.0 * before, rtol=1e-12, atol=1e-12)
    est.fit(ds.X[:150], ds.Y[:150], ds.terrain[:150])
    np.testing.assert_allclose(est.predict(ds.X), _reference(est, ds.X)[0], rtol=1e-12, atol=1e-12)
