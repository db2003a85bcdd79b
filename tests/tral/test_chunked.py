"""The one pass of the sufficient statistics (issue 9, deliverable 4): float32 batches, the
finite check fused into the products, and refused batches that leave the sums unchanged."""

import numpy as np
import pytest

import convexterrain as ct
from convexterrain.tral.chunked import SufficientStatistics


@pytest.fixture
def arrays(rng):
    X = rng.standard_normal((203, 7))
    Y = rng.standard_normal((203, 2))
    Z = np.eye(3)[rng.integers(0, 3, 203)]
    return X, Y, Z


def _sums(s: SufficientStatistics) -> tuple:
    return s.n, s.gram.copy(), s.xtz.copy(), s.xty.copy(), s.zz, s.yy, s.x_sum.copy(), s.y_sum.copy(), s.z_sum.copy()


def test_one_pass_equals_the_full_products(arrays):
    X, Y, Z = arrays
    s = SufficientStatistics.from_arrays(X, Y, Z, chunk_rows=50)  # 5 chunks, the last of 3 rows
    np.testing.assert_allclose(s.gram, X.T @ X, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(s.xtz, X.T @ Z, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(s.xty, X.T @ Y, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(s.x_sum, X.sum(0), rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose([s.zz, s.yy], [np.sum(Z * Z), np.sum(Y * Y)], rtol=1e-13)
    np.testing.assert_allclose(s.y_sum, Y.sum(0), rtol=1e-13, atol=1e-12)
    assert s.n == 203 and np.array_equal(s.z_sum, Z.sum(0))


def test_float32_memmap_is_summed_in_float64(arrays, tmp_path):
    X, Y, Z = arrays
    X32, Y32, Z32 = (a.astype(np.float32) for a in (X, Y, Z))
    for name, a in (("X", X32), ("Y", Y32), ("Z", Z32)):
        np.save(tmp_path / f"{name}.npy", a)
    Xm, Ym, Zm = (np.load(tmp_path / f"{k}.npy", mmap_mode="r") for k in ("X", "Y", "Z"))
    s = SufficientStatistics.from_arrays(Xm, Ym, Zm, chunk_rows=64)
    ref = SufficientStatistics.from_arrays(*(a.astype(np.float64) for a in (X32, Y32, Z32)), chunk_rows=64)
    for a, b in zip(_sums(s), _sums(ref)):
        np.testing.assert_array_equal(a, b)  # the same float32 values, the same float64 arithmetic
    # ... and not float32 arithmetic, which would lose about half the digits of G:
    assert np.abs(s.gram - (X32.T @ X32).astype(np.float64)).max() > 0


@pytest.mark.parametrize(("which", "bad", "match"), [
    ("X", np.nan, "X batch contains 1 NaN"), ("X", np.inf, "X batch contains 1 NaN or Inf"),
    ("Y", np.nan, "Y batch contains 1 NaN"), ("Z", -np.inf, "Z batch contains 1 NaN or Inf"),
    ("X", 1e200, "overflow"),
])
def test_a_refused_batch_leaves_the_sums_unchanged(arrays, which, bad, match):
    X, Y, Z = (a.copy() for a in arrays)
    s = SufficientStatistics(7, 3, 2).update(X[:100], Y[:100], Z[:100])
    before = _sums(s)
    batch = {"X": X[100:], "Y": Y[100:], "Z": Z[100:]}
    batch[which][5, 1] = bad
    with pytest.raises(ct.DataError, match=match):
        s.update(batch["X"], batch["Y"], batch["Z"])
    for a, b in zip(_sums(s), before):
        np.testing.assert_array_equal(a, b)


def test_batches_of_other_kinds(arrays):
    X, Y, Z = arrays
    s = SufficientStatistics.from_batches([(X[:10].tolist(), Y[:10, 0], Z[:10].astype(int)),
                                           (X[10:20], Y[10:20, 0].astype(np.float32), Z[10:20])])
    np.testing.assert_allclose(s.gram, X[:20].T @ X[:20], rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(s.xty[:, 0], X[:20].T @ Y[:20, 0], rtol=1e-6)
    with pytest.raises(ct.DataError, match="string"):
        s.update(X[:3].astype(str), Y[:3, :1], Z[:3])
    with pytest.raises(ct.DataError, match="columns"):
        s.update(X[:3, :5], Y[:3, :1], Z[:3])
    with pytest.raises(ct.DataError, match="rows"):
        s.update(X[:3], Y[:4, :1], Z[:3])
    with pytest.raises(ct.DataError, match="empty"):
        s.update(X[:0], Y[:0, :1], Z[:0])
