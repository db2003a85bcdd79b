"""Linear resampling on timestamps (TRAL paper Sec. V-A: proprioceptive streams to 30 Hz)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from convexterrain import DataError
from convexterrain.timeseries import resample_linear, uniform_grid


def test_matches_np_interp_1d_and_2d():
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.005, 0.2, 60))  # irregular, 5-200 Hz
    v = rng.standard_normal((60, 3))
    tt = np.r_[t[0], np.sort(rng.uniform(t[0], t[-1], 100)), t[-1], t[7]]  # endpoints and a source time
    got = resample_linear(t, v, tt)
    assert got.shape == (tt.size, 3)
    for k in range(3):
        np.testing.assert_allclose(got[:, k], np.interp(tt, t, v[:, k]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(resample_linear(t, v[:, 0], tt), np.interp(tt, t, v[:, 0]), atol=1e-12)


def test_to_30hz_grid():
    t = np.arange(0, 2.0001, 0.01)  # 100 Hz
    grid = uniform_grid(t, 30.0)
    assert grid.size == 61 and np.allclose(np.diff(grid), 1 / 30) and grid[-1] <= t[-1]
    np.testing.assert_allclose(resample_linear(t, 3 * t + 1, grid), 3 * grid + 1, atol=1e-12)  # exact on lines


@pytest.mark.parametrize(
    ("t_src", "values", "t_target", "match"),
    [
        ([0.0, 0.2, 0.1, 0.3], [0, 1, 2, 3], [0.1], "decreasing timestamps at index 1, 2"),
        ([0.0, 0.1, 0.1, 0.3], [0, 1, 2, 3], [0.1], "duplicate timestamps at index 1, 2"),
        ([0.0, 0.1, 0.2], [0, 1, 2], [0.25], r"t_target\[0\] = 0.25 is outside"),
        ([0.0, 0.1, 0.2], [0, 1, 2], [-0.01, 0.1], "does not extrapolate"),
        ([0.0, 0.1, 0.2], [0, 1], [0.1], "values has 2 samples"),
        ([0.0], [0], [0.0], "at least 2"),
        ([0.0, np.nan, 0.2], [0, 1, 2], [0.1], "NaN"),
        ([0.0, 0.1, 0.2], [0, 1, 2], ["x"], "t_target must be numeric"),
    ],
)
def test_bad_timestamps_raise(t_src, values, t_target, match):
    with pytest.raises(DataError, match=match):
        resample_linear(np.asarray(t_src, dtype=float), values, t_target)


def test_grid_never_overshoots_the_last_timestamp():
    t = np.array([0.0, 1.0, 2.0 - 1e-12])  # 60 periods at 30 Hz, minus round-off
    grid = uniform_grid(t, 30.0)
    assert grid.size == 61 and grid[-1] <= t[-1]
    assert resample_linear(t, [0.0, 1.0, 2.0], grid)[-1] == pytest.approx(2.0)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(1e-3, 10.0), min_size=1, max_size=30), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=20),
       st.integers(0, 2**16))
def test_property_matches_np_interp(gaps, where, seed):
    t = np.r_[0.0, np.cumsum(gaps)]
    v = np.random.default_rng(seed).standard_normal(t.size)
    tt = t[0] + np.asarray(where) * (t[-1] - t[0])
    np.testing.assert_allclose(resample_linear(t, v, tt), np.interp(tt, t, v), rtol=1e-9, atol=1e-9)
