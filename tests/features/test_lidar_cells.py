"""Lidar cell features, the vocabulary and local maps (PU paper Sec. III, IV-A)."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.features.lidar_cells import (
    ABLATIONS,
    PU_FEATURES,
    Vocabulary,
    build_local_map,
    lidar_cell_features,
)


def _cell_points(i, j, n, rng, slope_deg=0.0, noise=0.0, cell=0.5):
    x = (i + rng.uniform(0.05, 0.95, n)) * cell
    y = (j + rng.uniform(0.05, 0.95, n)) * cell
    z = np.tan(np.radians(slope_deg)) * x + noise * rng.standard_normal(n)
    return np.column_stack([x, y, z])


def test_features_of_a_hand_made_cell():
    rng = np.random.default_rng(0)
    pts = _cell_points(3, 4, 400, rng, slope_deg=20.0)
    rem = rng.uniform(0.2, 0.6, 400)
    ij, f = lidar_cell_features(pts, rem)
    assert ij.tolist() == [[3, 4]] and f.shape == (1, len(PU_FEATURES))
    max_dz, r_mean, r_var, rough, slope = f[0]
    assert max_dz == pytest.approx(np.ptp(pts[:, 2]))
    assert r_mean == pytest.approx(rem.mean()) and r_var == pytest.approx(rem.var())
    assert rough == pytest.approx(0.0, abs=1e-10)  # points on a plane
    assert slope == pytest.approx(np.radians(20.0))
    noisy = _cell_points(3, 4, 2000, rng, noise=0.03)
    rough = lidar_cell_features(noisy, np.full(2000, 0.5))[1][0, 3]
    assert rough == pytest.approx(0.03**2, rel=0.15)  # smallest eigenvalue = the normal's variance


def test_cells_with_fewer_than_five_points_are_skipped():
    rng = np.random.default_rng(1)
    pts = np.vstack([_cell_points(0, 0, 4, rng), _cell_points(2, 0, 5, rng), _cell_points(-3, 7, 30, rng)])
    ij, f = lidar_cell_features(pts, np.full(len(pts), 0.3))
    assert sorted(map(tuple, ij.tolist())) == [(-3, 7), (2, 0)]
    assert np.all(np.isfinite(f))
    ij6, _ = lidar_cell_features(pts, np.full(len(pts), 0.3), min_points=6)
    assert ij6.tolist() == [[-3, 7]]


def test_bad_input_is_a_clear_error():
    with pytest.raises(DataError, match="remission has 3 values for 4 points"):
        lidar_cell_features(np.zeros((4, 3)), np.zeros(3))
    with pytest.raises(DataError, match=r"shape \(N, 3\)"):
        lidar_cell_features(np.zeros((4, 2)), np.zeros(4))
    with pytest.raises(DataError, match="NaN"):
        lidar_cell_features(np.full((4, 3), np.nan), np.zeros(4))


def test_vocabulary_fixed_increments_and_clipping():
    v = Vocabulary()
    assert v.size == int(np.prod(v.n_bins))
    f = np.array([[0.0, 0.0, 0.0, 0.0, 0.0], [0.07, 0.25, 0.0, 0.0, 0.0], [9.0, 9.0, 9.0, 9.0, 9.0]])
    w = v.words(f)
    assert w[0] == 0
    assert np.unravel_index(w[1], v.n_bins) == (1, 2, 0, 0, 0)
    assert w[2] == v.size - 1  # beyond the last increment: the last bin
    nore = v.select(ABLATIONS["NoRe"])
    assert nore.names == ("max_dz", "roughness", "slope") and nore.size == 10 * 8 * 6
    assert np.unravel_index(nore.words(f)[1], nore.n_bins) == (1, 0, 0)
    with pytest.raises(DataError, match="not in the vocabulary"):
        v.select(("colour",))


def test_local_map_collects_one_word_per_window_and_labels_the_footprint():
    rng = np.random.default_rng(2)
    v = Vocabulary()
    w1 = lidar_cell_features(np.vstack([_cell_points(0, 0, 20, rng), _cell_points(1, 0, 20, rng)]), np.full(40, 0.1))
    w2 = lidar_cell_features(np.vstack([_cell_points(1, 0, 20, rng, slope_deg=30)]), np.full(20, 0.5))
    lm = build_local_map([w1, w2], np.array([[1, 0], [5, 5]]), v)
    assert lm.ij.tolist() == [[0, 0], [1, 0]]
    assert (lm.words >= 0).sum(axis=1).tolist() == [1, 2]
    assert lm.words[1, 1] == v.words(w2[1])[0] and lm.words[0, 1] == -1
    assert lm.labelled.tolist() == [False, True]


def test_a_local_map_of_100k_points_has_finite_features():
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(0, 40, 100_000), rng.uniform(0, 40, 100_000), rng.normal(0, 0.05, 100_000)])
    ij, f = lidar_cell_features(pts, rng.uniform(0, 1, 100_000))
    assert len(ij) > 0.99 * 80 * 80 and np.all(np.isfinite(f))  # ~16 points per cell: a few have < 5
