"""Prediction (issue 9): the fused read-out against the two-step formula, one frame, float32
frames read as they are, blocks and chunks, the validation that the fused finite check
replaces, and the opt-in float32 arithmetic against its error bound."""

import threading
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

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
    monkeypatch.setattr(est_module, "PREDICT_CHUNK_ROWS", 20)  # chunks of 2 blocks (14 rows), the last one 6 rows
    Y_ref, S_ref = _reference(fitted, ds.X)
    np.testing.assert_allclose(fitted.predict(ds.X), Y_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fitted.decision_function(ds.X), S_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(fitted.predict_terrain(ds.X), fitted.classes_[S_ref.argmax(1)])
    assert fitted.predict(ds.X).flags.c_contiguous and fitted.predict(ds.X).shape == (300, 2)


@pytest.mark.parametrize("c", [1, 2, 5, 9])
def test_terrain_argmax_takes_the_first_of_tied_classes_as_numpy(c):
    S = np.random.default_rng(c).integers(-2, 3, (c, 500)).astype(np.float32)  # many exact ties
    S[:, 0] = 0.0
    S[0, 1], S[-1, 1] = -0.0, 0.0  # -0 and +0 tie
    out = np.empty(500, dtype=np.intp)
    est_module._first_argmax(S, out)
    np.testing.assert_array_equal(out, np.argmax(S, axis=0))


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
    monkeypatch.setattr(est_module, "PREDICT_CHUNK_ROWS", 100)  # row 123 is in the second chunk
    X = ds.X.copy()
    X[123, col] = bad
    for method in (est.predict, est.decision_function, est.predict_terrain):
        with pytest.raises(ct.DataError, match=r"1 NaN or Inf value\(s\) \(first in row 123\)"):
            method(X)
        with pytest.raises(ct.DataError, match=r"1 NaN or Inf value\(s\)$"):
            method(X[123])
        with pytest.raises(ct.DataError, match="NaN or Inf"):
            method(X.astype(np.float32))
        for frames in (X, X.astype(np.float32)):  # single precision, from float64 and float32 frames
            with pytest.raises(ct.DataError, match=r"1 NaN or Inf value\(s\) \(first in row 123\)"):
                method(frames, dtype=np.float32)
            with pytest.raises(ct.DataError, match=r"1 NaN or Inf value\(s\)$"):
                method(frames[123], dtype=np.float32)


def test_threads_give_the_same_bytes_and_do_every_chunk_once(fitted, ds, monkeypatch):
    monkeypatch.setattr(est_module, "PREDICT_BLOCK_BYTES", 8 * 14 * 7)  # 7-row blocks
    monkeypatch.setattr(est_module, "PREDICT_CHUNK_ROWS", 14)  # 22 chunks of 14 rows, the last 6
    calls = []
    real = est_module._apply_chunk

    def spy(X, W, b, keep, result, a, *rest):
        calls.append((a, threading.get_ident()))
        real(X, W, b, keep, result, a, *rest)

    monkeypatch.setattr(est_module, "_apply_chunk", spy)
    X32 = ds.X.astype(np.float32)
    main = threading.get_ident()
    try:
        for name in ("predict", "decision_function", "predict_terrain"):
            for frames, dtype in ((ds.X, np.float64), (X32, np.float32), (ds.X, np.float32)):
                calls.clear()
                one = getattr(fitted.set_params(n_jobs=None), name)(frames, dtype=dtype)
                assert {t for _, t in calls} == {main}
                calls.clear()
                three = getattr(fitted.set_params(n_jobs=3), name)(frames, dtype=dtype)
                assert sorted(a for a, _ in calls) == list(range(0, 300, 14))  # each chunk once
                # float32 by the workers; float64 stays on the calling thread (_apply_blocks says why)
                assert (main not in {t for _, t in calls}) if dtype == np.float32 else ({t for _, t in calls} == {main})
                assert three.dtype == one.dtype and three.tobytes() == one.tobytes()
    finally:
        fitted.set_params(n_jobs=None)


def test_threads_name_the_first_bad_row(sparse_model, ds, monkeypatch):
    est, col = sparse_model
    monkeypatch.setattr(est_module, "PREDICT_BLOCK_BYTES", 8 * 14 * 7)
    monkeypatch.setattr(est_module, "PREDICT_CHUNK_ROWS", 14)
    try:
        for n_jobs in (-1, 2):  # -1: every CPU, which may be one
            est.set_params(n_jobs=n_jobs)
            X = ds.X.copy()
            X[250, col] = np.nan
            with pytest.raises(ct.DataError, match=r"\(first in row 250\)"):
                est.predict(X, dtype=np.float32)
            X[100, col] = np.inf  # an earlier chunk: its error is the one raised, whichever thread sees it first
            with pytest.raises(ct.DataError, match=r"1 NaN or Inf value\(s\) \(first in row 100\)"):
                est.predict(X, dtype=np.float32)
    finally:
        est.set_params(n_jobs=None)


@pytest.mark.parametrize("bad", [0, 1.5, True, "2"])
def test_n_jobs_must_be_a_non_zero_integer(fitted, ds, bad):
    with pytest.raises(ValueError, match="n_jobs must be None or a non-zero integer"):
        fitted.set_params(n_jobs=bad).predict(ds.X)
    fitted.set_params(n_jobs=None)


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


# ------------------------------------------------------------------ float32 arithmetic
U32 = 2.0**-24
TINY32 = 2.0**-149  # float32's smallest subnormal


def _gamma(k, u):
    return k * u / (1 - k * u)


def _read_out(est):
    """(W (d, r + c), b): the controls' and the scores' weights of the float64 read-out, from the
    fitted attributes (not from the estimator's own read-out)."""
    W_y = est.V_ @ est.U_
    b_y = est.y_mean_ - est.x_mean_ @ W_y if est._intercept_mode() == "centre" else est.intercept_ @ est.U_
    return np.hstack([W_y, est.V_]), np.concatenate([b_y, est.intercept_])


def _bound(W, b, X):
    """The documented bound of |float32 − exact| per output, plus float64's own (|float64 − exact|),
    so that it bounds |float32 − float64|."""
    X = np.asarray(X, dtype=np.float64)
    d, absW = W.shape[0], np.abs(W)
    mag = np.abs(X) @ absW + np.abs(b)
    underflow = TINY32 * (np.abs(X).sum(axis=-1, keepdims=X.ndim == 2) + absW.sum(axis=0) + d + 1)
    return (_gamma(d + 3, U32) + _gamma(d + 3, 2.0**-53)) * mag + underflow


def _near_ties(est, X, rng):
    """Frames moved so that the two best float64 scores are equal up to rounding (the labels
    that float32 may legitimately flip)."""
    S = X @ est.V_ + est.intercept_
    top = np.argsort(S, axis=1)[:, -2:]
    Xt = X.copy()
    for i in rng.choice(len(X), size=len(X) // 3, replace=False):
        k1, k2 = top[i]
        g = est.V_[:, k1] - est.V_[:, k2]
        Xt[i] -= (S[i, k1] - S[i, k2]) / (g @ g) * g
    return Xt


def test_float32_arithmetic_is_within_its_bound_and_labels_differ_only_below_it(fitted, ds, monkeypatch):
    monkeypatch.setattr(est_module, "PREDICT_BLOCK_BYTES", 4 * 14 * 9)  # float32 blocks of 9 rows
    monkeypatch.setattr(est_module, "PREDICT_CHUNK_ROWS", 40)
    rng = np.random.default_rng(5)
    X = np.vstack([ds.X, _near_ties(fitted, ds.X, rng), 1e3 * rng.standard_normal((100, ds.X.shape[1]))])
    W, b = _read_out(fitted)
    r = fitted.U_.shape[1]
    for frames in (X.astype(np.float32), X):  # float32 frames; float64 frames rounded per block
        exact = frames.astype(np.float64)  # the float32 frames' values (for float64 frames: X itself)
        y64, s64 = fitted.predict(frames), fitted.decision_function(frames)
        y32, s32 = fitted.predict(frames, dtype=np.float32), fitted.decision_function(frames, dtype="float32")
        assert y32.dtype == s32.dtype == np.float32 and y64.dtype == np.float64 and y32.flags.c_contiguous
        bound = _bound(W, b, exact)
        err = np.abs(np.hstack([y32, s32]).astype(np.float64) - np.hstack([y64, s64]))
        assert np.all(err <= bound), float(np.max(err / bound))
        assert 0 < err.max() and np.max(err / bound) > 1e-3  # float32 arithmetic really ran; the bound is not vacuous
        labels32, labels64 = fitted.predict_terrain(frames, dtype=np.float32), fitted.predict_terrain(frames)
        s_sorted = np.sort(s64, axis=1)
        margin = s_sorted[:, -1] - s_sorted[:, -2]
        flippable = margin <= 2 * bound[:, r:].max(axis=1)  # the two best classes' errors together
        assert flippable.sum() >= 50 and (~flippable).sum() >= 300  # both cases occur
        np.testing.assert_array_equal(labels32[~flippable], labels64[~flippable])
        # one frame, (d,) and (1, d): the same float32 gemv answer within the same bound
        for i in (0, 350, 650):
            e1 = np.abs(fitted.predict(frames[i], dtype=np.float32).astype(float) - y64[i])
            assert np.all(e1 <= bound[i, :r]) and fitted.predict(frames[i : i + 1], dtype=np.float32).shape == (1, r)
            if not flippable[i]:
                assert fitted.predict_terrain(frames[i], dtype=np.float32) == labels64[i]


@settings(deadline=None, max_examples=40)
@given(seed=st.integers(0, 2**32 - 1), d=st.integers(1, 700), n=st.integers(1, 40),
       w_exp=st.integers(-44, 14), x_exp=st.integers(-8, 14), cancel=st.booleans())
def test_float32_bound_holds_over_scales_sizes_and_cancellation(seed, d, n, w_exp, x_exp, cancel):
    # The read-out alone, on random weights spanning float32's range down to its subnormals
    # (w_exp ≤ -38) and on frames whose products cancel (sums near 0, where only the bound's
    # absolute scale |x|·|w| is meaningful).
    rng = np.random.default_rng(seed)
    c, r = 3, 2
    V = rng.standard_normal((d, c)) * 10.0 ** rng.uniform(w_exp - 1, w_exp + 1, (d, 1))
    U = rng.standard_normal((c, r))
    intercept = rng.standard_normal(c) * 10.0**w_exp
    X = rng.standard_normal((n, d)) * 10.0 ** rng.uniform(x_exp - 1, x_exp + 1, (1, d))
    if cancel and d > 1:
        X[:, -1] = -(X[:, :-1] @ V[:-1, 0]) / V[-1, 0]  # score 0 is Σ w x = 0 up to rounding
    X = X.astype(np.float32).astype(np.float64)
    ro = est_module._Readout(V, U, intercept, np.zeros(d), np.zeros(r), "bias")
    W = np.hstack([V @ U, V])
    b = np.concatenate([intercept @ U, intercept])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no floating-point warning escapes either path
        got = np.hstack([ro.apply(X, "controls", d, np.float32), ro.apply(X, "scores", d, np.float32)])
        ref = np.hstack([ro.apply(X, "controls", d), ro.apply(X, "scores", d)])
    assert np.all(np.abs(got.astype(np.float64) - ref) <= _bound(W, b, X))


def test_float32_refusals(fitted, ds):
    x = ds.X[0].copy()
    for bad in (np.int64, "float16", np.complex64, "f8x"):
        with pytest.raises(ValueError, match="dtype must be np.float64 or np.float32"):
            fitted.predict(ds.X, dtype=bad)
    big = np.full_like(ds.X[:5], 1e39)  # finite in float64, beyond float32's range
    for frames in (big, big[0]):
        with pytest.raises(ct.DataError, match="overflow float32.*dtype=np.float64"):
            fitted.predict(frames, dtype=np.float32)
    assert np.isfinite(fitted.predict(big)).all()  # float64 arithmetic is unaffected
    x[:] = 3e38  # float32 frames whose products overflow float32
    with pytest.raises(ct.DataError, match="overflow float32"):
        fitted.predict(np.vstack([x, x]).astype(np.float32), dtype=np.float32)
    est = ct.TRAL(solver="fast", modality_sizes=ds.modality_sizes).fit(ds.X, ds.Y, ds.terrain)
    est.U_ = est.U_ * 1e300  # weights beyond float32's range: refused, not turned into inf
    with pytest.raises(ct.DataError, match="weights exceed float32's range"):
        est.predict(ds.X, dtype=np.float32)


def test_float32_frames_from_a_memmap(fitted, ds, tmp_path):
    path = tmp_path / "frames.npy"
    np.save(path, ds.X.astype(np.float32))
    frames = np.load(path, mmap_mode="r")
    got = fitted.predict(frames, dtype=np.float32)
    ref = fitted.predict(np.asarray(frames))
    assert np.all(np.abs(got - ref) <= _bound(*_read_out(fitted), frames)[:, : ref.shape[1]])
