"""The ten named modalities of one frame, their sizes, and the configuration checks."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain import DataError, TerrainDataset
from convexterrain.features import MODALITIES, FeatureConfig, concatenate, extract_frame_features, modality_sizes


def _extract(frame, **overrides):
    f = {**frame, **overrides}
    return extract_frame_features(f["rgb"], f["depth"], f["points"], f["imu"], f["odom"], config=f.get("config"))


def test_modalities_are_the_papers_ten():
    assert MODALITIES == ("hog_color", "hog_depth", "color", "lbp_color", "lbp_depth",
                          "elevation", "normal", "variance", "imu", "odometry")


def test_frame_features_order_sizes_and_total(frame):
    blocks = _extract(frame)
    assert [n for n, _ in blocks] == list(MODALITIES)
    sizes = modality_sizes()
    assert {n: v.size for n, v in blocks} == sizes
    assert all(v.dtype == np.float64 and v.ndim == 1 and np.all(np.isfinite(v)) for _, v in blocks)
    assert 400 <= sum(sizes.values()) <= 600  # TRAL closing note: d ≈ 500 over 10 modalities


def test_frame_features_deterministic_and_size_independent(frame):
    a, b = _extract(frame), _extract(frame)
    for (_, x), (_, y) in zip(a, b):
        np.testing.assert_array_equal(x, y)
    big = np.repeat(np.repeat(frame["rgb"], 5, axis=0), 5, axis=1)
    bigd = np.repeat(np.repeat(frame["depth"], 5, axis=0), 5, axis=1)
    assert [v.size for _, v in _extract(frame, rgb=big, depth=bigd)] == [v.size for _, v in a]


def test_sizes_follow_the_config(frame):
    cfg = FeatureConfig(hog_pool=(3, 1), hue_bins=8, lbp_points=4, lbp_radius=2.0, grid_pool=(2, 3),
                        imu_bands_hz=(0.0, 5.0, 20.0))
    blocks = _extract(frame, config=cfg)
    sizes = modality_sizes(cfg)
    assert {n: v.size for n, v in blocks} == sizes
    assert sizes["hog_color"] == 3 * 36 and sizes["lbp_color"] == 4 * 3 + 3 and sizes["imu"] == 6 * (4 + 2)


def test_concatenate_feeds_a_dataset(frame):
    x, mods = concatenate(_extract(frame))
    assert x.shape == (sum(modality_sizes().values()),)
    assert [m for m, _ in mods] == list(MODALITIES)
    X = np.vstack([x, x + 0.01])
    ds = TerrainDataset(X=X, Y=np.zeros((2, 1)), terrain=np.array([0, 1]), terrain_names=("grass", "gravel"),
                        modalities=mods)
    assert ds.X.shape[1] == x.size


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"depth": None}, "depth is required"),
        ({"imu": (np.arange(10),)}, "imu must be a tuple of 3 arrays"),
        ({"odom": np.zeros((3, 10))}, "odom must be a tuple of 3 or 4 arrays"),
        ({"rgb": np.zeros((32, 32, 3), np.uint8)}, "at least 64"),
        ({"points": np.zeros((10, 4))}, r"shape \(N, 3\)"),
        ({"config": {"hog_cell": 8}}, "config must be a FeatureConfig"),
    ],
)
def test_bad_frame_inputs_raise(frame, overrides, match):
    with pytest.raises(DataError, match=match):
        _extract(frame, **overrides)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"hog_cell": 7}, "multiple of hog_cell"),
        ({"work_size": (150, 120)}, "multiple of hog_stride"),
        ({"hog_bins": 0}, "hog_bins must be a positive integer"),
        ({"grid_x": (0.4, 2.9)}, "whole number of"),
        ({"imu_bands_hz": (0.0, 10.0, 60.0)}, r"imu_bands_hz must be .* in \[0, 50\]"),
        ({"slope_bins_deg": (0.0, 10.0, 5.0)}, "increasing"),
        ({"depth_range": (3.0, 1.0)}, "depth_range"),
        ({"lbp_points": 20}, "lbp_points must be in 2..16"),
        ({"grid_pool": (20, 2)}, "finer than"),
        ({"max_points": 3}, "max_points"),
    ],
)
def test_bad_config_raises(kwargs, match):
    with pytest.raises(DataError, match=match):
        FeatureConfig(**kwargs)


def test_config_normalises_numpy_ints_and_lists(frame):
    cfg = FeatureConfig(hog_bins=np.int64(6), work_size=[128, 96], imu_bands_hz=[0, 4, 16])
    assert cfg.hog_bins == 6 and isinstance(cfg.hog_bins, int) and cfg.work_size == (128, 96)
    assert {n: v.size for n, v in _extract(frame, config=cfg)} == modality_sizes(cfg)
    with pytest.raises(DataError, match="work_size must be a sequence of numbers"):
        FeatureConfig(work_size=5)
