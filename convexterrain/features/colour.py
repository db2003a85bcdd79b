"""Colour descriptors: HSV histograms and chromaticity / value moments (TRAL paper Sec. V-B).

The block is laid out as (see :func:`colour_layout`)

``hue``        saturation-weighted hue histogram, ``hue_bins`` bins, sums to 1;
``saturation`` saturation histogram, ``sat_bins`` bins, sums to 1;
``chroma``     mean, standard deviation and signed cube root of the third central moment
               of the chromaticities r = R/(R+G+B) and g = G/(R+G+B) (6 values);
``value``      mean and standard deviation of V = max(R, G, B) / 255 (2 values).

Invariance by design: scaling all of R, G, B by one factor k (a global brightness change
that does not saturate) leaves hue, saturation (V - min)/V and chromaticity unchanged, so
``hue``, ``saturation`` and ``chroma`` are brightness invariant up to 8-bit rounding;
``value`` is deliberately not, so that the block still sees brightness. Hue is weighted by
saturation because the hue of a grey pixel is undefined (noise); the weight is itself
brightness invariant.
"""

from __future__ import annotations

import cv2
import numpy as np

from .config import FeatureConfig


def colour_layout(config: FeatureConfig) -> dict[str, slice]:
    """Named slices of the colour block; ``hue``, ``saturation``, ``chroma`` are brightness invariant."""
    h, s = config.hue_bins, config.sat_bins
    return {"hue": slice(0, h), "saturation": slice(h, h + s), "chroma": slice(h + s, h + s + 6),
            "value": slice(h + s + 6, h + s + 8)}


def colour_size(config: FeatureConfig) -> int:
    """Length of the colour block."""
    return config.hue_bins + config.sat_bins + 8


def _moments(x: np.ndarray) -> list[float]:
    if x.size == 0:
        return [0.0, 0.0, 0.0]
    mu = float(x.mean())
    d = x - mu
    return [mu, float(np.sqrt(np.mean(d * d))), float(np.cbrt(np.mean(d * d * d)))]


def colour_features(rgb: np.ndarray, config: FeatureConfig) -> np.ndarray:
    """Colour descriptor of a uint8 RGB image (any size; the pipeline passes the working image).

    Returns
    -------
    ndarray of shape (hue_bins + sat_bins + 8,)
        See the module docstring for the layout. A fully grey image has an all-zero hue
        histogram (no saturated pixel to vote).
    """
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)  # H in [0, 180), S and V in [0, 255]
    hue = hsv[..., 0].ravel().astype(np.int64)
    sat = hsv[..., 1].ravel().astype(np.float64)
    val = hsv[..., 2].ravel().astype(np.float64) / 255.0

    hb = np.minimum(hue * config.hue_bins // 180, config.hue_bins - 1)
    hue_hist = np.bincount(hb, weights=sat, minlength=config.hue_bins)
    total = hue_hist.sum()
    hue_hist = hue_hist / total if total > 0 else hue_hist

    sb = np.minimum(sat.astype(np.int64) * config.sat_bins // 256, config.sat_bins - 1)
    sat_hist = np.bincount(sb, minlength=config.sat_bins) / sb.size

    px = rgb.reshape(-1, 3).astype(np.float64)
    s = px.sum(axis=1)
    ok = s > 0  # black pixels have no chromaticity
    r = px[ok, 0] / s[ok]
    g = px[ok, 1] / s[ok]
    chroma = _moments(r) + _moments(g)
    value = [float(val.mean()), float(val.std())]
    return np.concatenate([hue_hist, sat_hist, chroma, value])
