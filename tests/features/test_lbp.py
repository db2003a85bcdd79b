"""Uniform LBP: lookup table, hand-computed codes, and the vectorised code against a direct loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from convexterrain.features import lbp_codes, lbp_histogram, uniform_lut
from convexterrain.features.lbp import n_uniform_bins


def test_uniform_lut_p8():
    lut = uniform_lut(8)
    assert lut.shape == (256,) and n_uniform_bins(8) == 59
    uniform = lut < 58
    assert uniform.sum() == 58  # P(P-1) + 2 uniform codes
    assert lut[0] == 0 and lut[255] == 57  # all zeros first, all ones last in code order
    assert lut[0b00000001] == 1 and lut[0b11100001] < 58  # runs of ones, also wrapping round
    assert lut[0b01010101] == 58 and lut[0b00000101] == 58  # 8 and 4 transitions: non-uniform


def test_hand_computed_linear_patch():
    # g = 10 + 30 r + 10 c is linear, so bilinear sampling is exact: the neighbour at angle
    # θ has g_c + 30 (-sin θ) + 10 cos θ, and s = 1 iff cos θ >= 3 sin θ. That holds for
    # θ = 0°, 225°, 270°, 315° (p = 0, 5, 6, 7): code 1 + 32 + 64 + 128 = 225.
    patch = np.array([[10, 20, 30], [40, 50, 60], [70, 80, 90]])
    assert lbp_codes(patch).tolist() == [[225]]


def test_hand_computed_corner_patch():
    # Only the up-right corner is bright. The p = 1 sample (45°, at offset (-0.707, +0.707))
    # interpolates centre 10, right 0, up 0, corner 100 with weights 0.086, 0.207, 0.207,
    # 0.5: 50.9 >= 10. Every other neighbour is 0 < 10. Code 2.
    patch = np.array([[0, 0, 100], [0, 10, 0], [0, 0, 0]])
    assert lbp_codes(patch).tolist() == [[2]]


def test_hand_computed_non_uniform_patch():
    # Cardinals: right 6 >= 5 (p0), up 4 < 5 (p2), left 5 = 5 ties count as 1 (p4), down
    # 9 (p6). Diagonals mix the centre with two cardinals and a 0 corner, e.g. p1:
    # 0.086·5 + 0.207·6 + 0.207·4 + 0.5·0 = 2.5 < 5. Code 1 + 16 + 64 = 81 = 0b01010001:
    # six transitions round the circle, so it falls in the non-uniform bin.
    patch = np.array([[0, 4, 0], [5, 5, 6], [0, 9, 0]])
    assert lbp_codes(patch).tolist() == [[81]]
    assert uniform_lut(8)[81] == 58


def _direct_lbp(img: np.ndarray, points: int, radius: float) -> np.ndarray:
    """Pixel-by-pixel reference with its own bilinear interpolation (slow, obvious)."""
    m = math.ceil(radius)
    h, w = img.shape
    out = np.zeros((h - 2 * m, w - 2 * m), dtype=np.int64)
    for r in range(m, h - m):
        for c in range(m, w - m):
            code = 0
            for p in range(points):
                th = 2 * math.pi * p / points
                y = r - round(radius * math.sin(th), 9)
                x = c + round(radius * math.cos(th), 9)
                y0, x0 = math.floor(y), math.floor(x)
                fy, fx = y - y0, x - x0
                g = 0.0
                for dy, wy in ((0, 1 - fy), (1, fy)):
                    for dx, wx in ((0, 1 - fx), (1, fx)):
                        if wy * wx > 0:
                            g += wy * wx * img[y0 + dy, x0 + dx]
                if g >= img[r, c] - 1e-9:
                    code |= 1 << p
            out[r - m, c - m] = code
    return out


@pytest.mark.parametrize(("points", "radius", "size"), [(8, 1.0, 5), (8, 2.0, 5), (16, 2.0, 7), (4, 1.5, 6)])
def test_vectorised_matches_direct(points, radius, size):
    rng = np.random.default_rng(points * 10 + size)
    img = rng.integers(0, 8, (size, size)).astype(float)  # few grey levels: many ties
    np.testing.assert_array_equal(lbp_codes(img, points, radius), _direct_lbp(img, points, radius))


def test_histogram_normalised_and_flat_image():
    h = lbp_histogram(np.full((20, 20), 7, np.uint8))
    assert h.shape == (59,) and h.sum() == pytest.approx(1.0)
    assert h[57] == 1.0  # flat: every comparison is a tie, s(0) = 1, code 255
    rnd = lbp_histogram(np.random.default_rng(0).integers(0, 256, (50, 50)))
    assert rnd.sum() == pytest.approx(1.0) and np.count_nonzero(rnd) > 40
