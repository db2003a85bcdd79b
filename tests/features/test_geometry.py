"""Grid elevation map: elevation, normal and variance features of point clouds."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.features import FeatureConfig, elevation_map, extract_geometry_features
from convexterrain.features.geometry import geometry_modality_sizes

from .conftest import plane_points

CFG = FeatureConfig()
POOL = CFG.grid_pool[0] * CFG.grid_pool[1]


def _blocks(points, config=None):
    return dict(extract_geometry_features(points, config))


def test_names_and_lengths():
    blocks = extract_geometry_features(plane_points())
    assert [n for n, _ in blocks] == ["elevation", "normal", "variance"]
    assert {n: v.size for n, v in blocks} == geometry_modality_sizes(CFG)
    assert all(np.all(np.isfinite(v)) for _, v in blocks)


def test_rougher_cloud_has_larger_variance_features():
    smooth = _blocks(plane_points(noise=0.005))["variance"]
    rough = _blocks(plane_points(noise=0.05))["variance"]
    assert rough[0] == pytest.approx(0.05, rel=0.15)  # mean per-cell height std ≈ the noise
    assert smooth[0] == pytest.approx(0.005, rel=0.15)
    assert np.all(rough > 3 * smooth)  # every statistic and every pooled region


def test_tilted_plane_normals_reflect_slope():
    flat = _blocks(plane_points(0.0))["normal"]
    assert flat[3] == pytest.approx(0.0, abs=1e-6) and flat[2] == pytest.approx(1.0)
    for slope in (12.0, 25.0):
        n = _blocks(plane_points(slope, noise=0.002))["normal"]
        s = np.radians(slope)
        # z = tan(s) x: the upward normal is (-sin s, 0, cos s); slope = angle from vertical.
        np.testing.assert_allclose(n[:3], [-np.sin(s), 0.0, np.cos(s)], atol=0.01)
        assert n[3] == pytest.approx(s, abs=np.radians(0.5))  # mean slope
        assert n[4] < np.radians(0.5)  # all cells agree
        hist = n[7:]
        edges = np.asarray(CFG.slope_bins_deg)
        assert hist[np.searchsorted(edges, slope, side="right") - 1] == pytest.approx(1.0)
    side = _blocks(plane_points(15.0, axis=1))["normal"]  # tilted about x: rises to the left
    np.testing.assert_allclose(side[:3], [0.0, -np.sin(np.radians(15)), np.cos(np.radians(15))], atol=0.01)


def test_elevation_of_a_raised_plane_and_a_step():
    e = _blocks(plane_points(z0=0.3))["elevation"]
    np.testing.assert_allclose(e[:POOL], 0.3)
    assert e[POOL] == pytest.approx(0.3) and e[POOL + 1] == pytest.approx(0.0, abs=1e-9)
    pts = plane_points()
    pts[pts[:, 0] > 1.6, 2] = 0.1  # a 10 cm step half-way (on a cell boundary)
    step = _blocks(pts)["elevation"]
    assert step[POOL + 5] == pytest.approx(0.1)  # largest adjacent-cell step
    assert step[POOL + 2] == pytest.approx(0.0) and step[POOL + 3] == pytest.approx(0.1)  # min, max


def test_min_points_marks_cells_empty():
    cfg = FeatureConfig()
    base = plane_points()
    # Cell (0, 0) spans x in [0.4, 0.6), y in [-1.2, -1.0): replace its points by 4, then 5.
    in00 = (base[:, 0] < 0.6) & (base[:, 1] < -1.0)
    rest = base[~in00]
    four = np.array([[0.45, -1.15, 0.0], [0.55, -1.15, 0.0], [0.45, -1.05, 0.0], [0.55, -1.05, 0.01]])
    m4 = elevation_map(np.vstack([rest, four]), cfg)
    m5 = elevation_map(np.vstack([rest, four, [[0.5, -1.1, 0.0]]]), cfg)
    assert m4.count[0, 0] == 4 and not m4.valid[0, 0] and np.isnan(m4.elevation[0, 0])
    assert m5.count[0, 0] == 5 and m5.valid[0, 0] and np.isfinite(m5.slope[0, 0])


def test_empty_cells_are_left_out_of_summaries():
    pts = plane_points(z0=0.2)
    half = pts[pts[:, 1] > 0.0]  # only the left half of the grid has points
    b = _blocks(half)
    e = b["elevation"]
    assert e[-1] == pytest.approx(0.5)  # fraction of non-empty cells
    np.testing.assert_allclose(e[:POOL], 0.2)  # empty regions take the mean, not 0 m
    assert all(np.all(np.isfinite(v)) for v in b.values())


def test_thinning_keeps_features_close():
    pts = plane_points(17.0, noise=0.01, n_side=300)  # 90 000 points > max_points
    thin = _blocks(pts)
    full = _blocks(pts, FeatureConfig(max_points=None))
    for key in thin:
        np.testing.assert_allclose(thin[key], full[key], atol=0.02, err_msg=key)


def test_too_few_points_raises():
    with pytest.raises(DataError, match="min_points = 5"):
        extract_geometry_features(np.array([[1.0, 0.0, 0.0], [1.01, 0.0, 0.0], [1.02, 0.0, 0.0]]))
    with pytest.raises(DataError, match="0 of 100 points fall in the grid"):
        extract_geometry_features(np.column_stack([np.full(100, 10.0), np.zeros(100), np.zeros(100)]))


@pytest.mark.parametrize(
    ("points", "match"),
    [
        (np.zeros((10, 2)), r"shape \(N, 3\)"),
        (np.zeros(30), "2-D"),
        (np.zeros((0, 3)), "empty"),
        (np.array([[1.0, 0.0, np.nan]] * 10), "NaN"),
        ("cloud.pcd", "numeric"),
    ],
)
def test_bad_points_raise(points, match):
    with pytest.raises(DataError, match=match):
        extract_geometry_features(points)
