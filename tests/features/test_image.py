"""HOG, colour and LBP features of colour and depth images (TRAL paper Sec. V-B)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.features import FeatureConfig, colour_layout, extract_image_features
from convexterrain.features.image import depth_to_working_uint8, image_modality_sizes

from .conftest import ramp_depth, smooth_rgb

CFG = FeatureConfig()


def _blocks(rgb, depth=None):
    return dict(extract_image_features(rgb, depth))


def test_hog_descriptor_available():
    # Guards the opencv-python-headless < 5 pin: OpenCV 5 dropped HOGDescriptor from the main wheel.
    assert hasattr(cv2, "HOGDescriptor")
    hog = cv2.HOGDescriptor()  # Dalal-Triggs default: 64 x 128 window, 3780 values
    img = np.random.default_rng(0).integers(0, 256, (128, 64), dtype=np.uint8)
    desc = hog.compute(img)
    assert desc.size == 3780
    assert np.all(np.isfinite(desc)) and desc.max() > 0


def test_same_names_and_lengths_and_deterministic():
    rng = np.random.default_rng(0)
    a = rng.integers(0, 256, (100, 130, 3), dtype=np.uint8)
    b = rng.integers(0, 256, (100, 130, 3), dtype=np.uint8)
    d = ramp_depth(100, 130)
    fa, fb, fa2 = extract_image_features(a, d), extract_image_features(b, d), extract_image_features(a, d)
    assert [n for n, _ in fa] == ["hog_color", "hog_depth", "color", "lbp_color", "lbp_depth"]
    assert [(n, v.shape) for n, v in fa] == [(n, v.shape) for n, v in fb]
    assert not np.array_equal(fa[0][1], fb[0][1])
    for (_, x), (_, y) in zip(fa, fa2):
        assert x.dtype == np.float64 and x.ndim == 1
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("shape", [(64, 64), (97, 131), (480, 640), (720, 1280)])
def test_lengths_fixed_across_image_sizes(shape):
    rgb = np.random.default_rng(1).integers(0, 256, (*shape, 3), dtype=np.uint8)
    blocks = extract_image_features(rgb, ramp_depth(*shape))
    assert {n: v.size for n, v in blocks} == image_modality_sizes(CFG)
    assert all(np.all(np.isfinite(v)) for _, v in blocks)


def test_without_depth_only_colour_blocks():
    assert [n for n, _ in extract_image_features(smooth_rgb())] == ["hog_color", "color", "lbp_color"]


def _l1(a, b):
    return float(np.abs(a - b).sum())


def test_texture_changes_hog_and_lbp():
    h, w = 192, 256
    yy, xx = np.mgrid[0:h, 0:w]

    def grey3(a):
        return np.repeat(np.clip(a, 0, 255).astype(np.uint8)[..., None], 3, axis=-1)

    # Two smooth ramps with the same gradient direction: HOG is contrast normalised and
    # LBP grey-scale invariant, so both should barely tell them apart.
    smooth, smooth2 = grey3(250 * xx / w), grey3(20 + 220 * xx / w)
    stripes = grey3(128 + 100 * np.sign(np.sin(2 * np.pi * yy / 12)))  # high frequency, other orientation
    noise = np.random.default_rng(0).integers(0, 256, (h, w, 3), dtype=np.uint8)
    fs, fs2, fst, fn = (_blocks(im) for im in (smooth, smooth2, stripes, noise))
    for key in ("hog_color", "lbp_color"):
        base = _l1(fs[key], fs2[key])
        assert _l1(fs[key], fst[key]) > 3 * base + 0.5, key
        assert _l1(fs[key], fn[key]) > 3 * base + 0.5, key
        assert _l1(fst[key], fn[key]) > 0.5, key  # and the two textures differ from each other


def test_texture_changes_depth_hog_and_lbp():
    h, w = 192, 256
    rgb = smooth_rgb(h, w)
    flat = ramp_depth(h, w)
    bumpy = flat + 0.08 * np.random.default_rng(0).standard_normal(flat.shape).astype(np.float32)
    f0, f0b, f1 = _blocks(rgb, flat), _blocks(rgb, flat + 0.003), _blocks(rgb, bumpy)
    for key in ("hog_depth", "lbp_depth"):
        assert _l1(f0[key], f1[key]) > 3 * _l1(f0[key], f0b[key]) + 0.5, key
    np.testing.assert_array_equal(f0["hog_color"], f1["hog_color"])  # depth does not leak into colour


def _hue_shift(rgb, degrees):
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    hsv[..., 0] = ((hsv[..., 0].astype(int) + degrees // 2) % 180).astype(np.uint8)
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)


def test_colour_brightness_invariant_but_hue_sensitive():
    rgb = smooth_rgb(128, 160)
    dark = np.round(rgb * 0.6).astype(np.uint8)
    lay = colour_layout(CFG)
    c0, cd, ch = (_blocks(im)["color"] for im in (rgb, dark, _hue_shift(rgb, 90)))
    for part in ("hue", "saturation"):
        assert _l1(c0[lay[part]], cd[lay[part]]) < 0.1, part
    np.testing.assert_allclose(c0[lay["chroma"]], cd[lay["chroma"]], atol=5e-3)
    # The value moments are deliberately not invariant: they see the brightness change.
    assert cd[lay["value"]][0] == pytest.approx(0.6 * c0[lay["value"]][0], rel=0.02)
    # A hue rotation moves the hue histogram and the chromaticities.
    assert _l1(c0[lay["hue"]], ch[lay["hue"]]) > max(0.5, 5 * _l1(c0[lay["hue"]], cd[lay["hue"]]))
    assert np.abs(c0[lay["chroma"]] - ch[lay["chroma"]]).max() > 0.02


def test_colour_histograms_normalised_and_grey_image():
    lay = colour_layout(CFG)
    c = _blocks(smooth_rgb())["color"]
    assert c[lay["hue"]].sum() == pytest.approx(1.0)
    assert c[lay["saturation"]].sum() == pytest.approx(1.0)
    grey = _blocks(np.full((64, 64, 3), 100, np.uint8))["color"]
    assert np.all(grey[lay["hue"]] == 0)  # no saturated pixel votes for a hue
    assert grey[lay["chroma"]][0] == pytest.approx(1 / 3)


def test_depth_scaling_fixed_range():
    lo, hi = CFG.depth_range
    d = np.full((120, 160), lo, np.float32)
    d[:, 80:] = hi + 3.0  # beyond the range: clipped to 255
    d[:60, :80] = (lo + hi) / 2
    g = depth_to_working_uint8(d, CFG)
    assert g.shape == (CFG.work_size[1], CFG.work_size[0]) and g.dtype == np.uint8
    assert g[-1, 0] == 0 and g[-1, -1] == 255 and g[0, 0] in (127, 128)


def test_depth_holes_ignored_then_median_filled():
    d = ramp_depth(240, 320)
    ref = depth_to_working_uint8(d, CFG)
    holes = d.copy()
    rng = np.random.default_rng(0)
    holes[rng.random(d.shape) < 0.2] = np.nan
    holes[rng.random(d.shape) < 0.05] = 0.0  # zero depth is a hole too
    assert np.abs(depth_to_working_uint8(holes, CFG).astype(int) - ref).max() <= 2
    big = d.copy()
    big[:60, :80] = np.inf  # a whole region of working pixels with no valid depth
    g = depth_to_working_uint8(big, CFG)
    med = np.median(ref[ref > 0])
    assert abs(int(g[0, 0]) - med) <= 10  # filled with the median of the rest
    assert all(np.all(np.isfinite(v)) for _, v in extract_image_features(smooth_rgb(240, 320), holes))


def test_depth_too_many_holes_raises():
    d = ramp_depth()
    d[: int(0.6 * d.shape[0])] = np.nan
    with pytest.raises(DataError, match=r"59\.4% invalid pixels"):
        extract_image_features(smooth_rgb(), d)


@pytest.mark.parametrize(
    ("rgb", "match"),
    [
        (np.zeros((0, 0, 3), np.uint8), "empty"),
        (np.zeros((100, 100, 3), np.float64), "dtype uint8"),
        (np.zeros((100, 100), np.uint8), r"shape \(H, W, 3\)"),
        (np.zeros((100, 100, 4), np.uint8), r"shape \(H, W, 3\)"),
        (np.zeros((63, 100, 3), np.uint8), "at least 64"),
        (np.zeros((100, 40, 3), np.uint8), "at least 64"),
        ([[0, 0, 0]], "numpy array"),
    ],
)
def test_bad_rgb_raises(rgb, match):
    with pytest.raises(DataError, match=match):
        extract_image_features(rgb)


@pytest.mark.parametrize(
    ("depth", "match"),
    [
        (np.ones((64, 80), np.float32), "registered"),
        (np.ones((128, 160, 1), np.float32), r"shape \(H, W\)"),
        (np.zeros((0, 5)), "empty"),
        (np.full((128, 160), "1.0"), "float array in metres"),
        (np.full((128, 160), 1500, np.uint16), "millimetres"),
        ("depth.png", "numpy array"),
    ],
)
def test_bad_depth_raises(depth, match):
    with pytest.raises(DataError, match=match):
        extract_image_features(smooth_rgb(128, 160), depth)


def test_hog_pooling_keeps_layout():
    # Texture in one quadrant only: that region of the pooled HOG (row-major regions) holds
    # the gradient energy. Catches a wrong reading of OpenCV's block order.
    rng = np.random.default_rng(0)
    for (r, c), region in (((0, 0), 0), ((0, 1), 1), ((1, 0), 2), ((1, 1), 3)):
        img = np.full((240, 320, 3), 90, np.uint8)
        img[r * 120:(r + 1) * 120, c * 160:(c + 1) * 160] = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
        energy = _blocks(img)["hog_color"].reshape(4, -1).sum(axis=1)
        assert int(np.argmax(energy)) == region
        assert energy[region] > 5 * np.delete(energy, region).max()
