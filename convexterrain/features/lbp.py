"""Uniform local binary patterns, vectorised over pixels (TRAL paper Sec. V-B, its ref. [57]).

LBP(P, R) of a pixel compares the grey value ``g_c`` with P samples ``g_p`` on a circle of
radius R around it and packs the comparisons ``s(g_p - g_c)``, with ``s(x) = 1`` if
``x >= 0``, into a P-bit code ``sum_p s(g_p - g_c) 2^p``. A code is *uniform* if its bits
change at most twice going once round the circle; there are P(P-1)+2 uniform codes and
every other code shares one last bin, so the histogram has P(P-1)+3 bins (59 for P = 8).

Conventions: neighbour ``p`` sits at angle ``2πp/P`` counter-clockwise from the +x
(column) axis as seen on screen, i.e. at ``(row, col) = (r - R sin θ, c + R cos θ)``
(rows grow downwards); off-grid samples are bilinearly interpolated; pixels closer than
``ceil(R)`` to the border have no full circle and are left out.

The loop runs over the P neighbours only; each step is whole-image array arithmetic.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


def n_uniform_bins(points: int) -> int:
    """Number of histogram bins of uniform LBP with ``points`` neighbours: P(P-1)+3."""
    return points * (points - 1) + 3


@lru_cache(maxsize=8)
def uniform_lut(points: int) -> np.ndarray:
    """Map each P-bit code to its uniform-LBP bin.

    Uniform codes get bins ``0 .. P(P-1)+1`` in increasing code order; every non-uniform
    code gets the last bin ``P(P-1)+2``.
    """
    codes = np.arange(1 << points, dtype=np.int64)
    rotated = ((codes >> 1) | ((codes & 1) << (points - 1)))  # circular shift by one bit
    transitions = np.zeros_like(codes)
    x = codes ^ rotated
    for _ in range(points):  # popcount over P bits
        transitions += x & 1
        x >>= 1
    uniform = transitions <= 2
    lut = np.full(codes.shape, n_uniform_bins(points) - 1, dtype=np.int64)
    lut[uniform] = np.arange(int(uniform.sum()))
    lut.setflags(write=False)
    return lut


def _offsets(points: int, radius: float) -> list[tuple[float, float]]:
    # Rounded so that the axis-aligned neighbours fall exactly on pixels (cos(π/2) is
    # 6e-17, not 0, and would otherwise blend in a neighbour with a tiny weight).
    out = []
    for p in range(points):
        theta = 2.0 * np.pi * p / points
        out.append((round(-radius * np.sin(theta), 9), round(radius * np.cos(theta), 9)))
    return out


def lbp_codes(image: np.ndarray, points: int = 8, radius: float = 1.0) -> np.ndarray:
    """LBP code of every pixel that has a full circle of neighbours.

    Parameters
    ----------
    image : ndarray of shape (H, W)
        Grey image (any real dtype; compared as float64).
    points, radius : int, float
        P and R of LBP(P, R).

    Returns
    -------
    ndarray of shape (H - 2m, W - 2m), int64
        Codes in ``0 .. 2^P - 1`` for the interior pixels, ``m = ceil(R)``.
    """
    img = np.asarray(image, dtype=np.float64)
    m = int(np.ceil(radius - 1e-9))
    h, w = img.shape
    hh, ww = h - 2 * m, w - 2 * m
    if hh < 1 or ww < 1:
        raise ValueError(f"image {img.shape} too small for LBP radius {radius}")
    center = img[m:m + hh, m:m + ww]
    codes = np.zeros((hh, ww), dtype=np.int64)
    for p, (dy, dx) in enumerate(_offsets(points, radius)):
        y0, x0 = int(np.floor(dy)), int(np.floor(dx))
        fy, fx = dy - y0, dx - x0

        def shifted(oy: int, ox: int) -> np.ndarray:
            return img[m + oy:m + oy + hh, m + ox:m + ox + ww]

        sample = (1 - fy) * (1 - fx) * shifted(y0, x0)
        if fx > 0:
            sample = sample + (1 - fy) * fx * shifted(y0, x0 + 1)
        if fy > 0:
            sample = sample + fy * (1 - fx) * shifted(y0 + 1, x0)
            if fx > 0:
                sample = sample + fy * fx * shifted(y0 + 1, x0 + 1)
        # A small tolerance makes ties robust to interpolation round-off (a flat region
        # must give all ones, as the definition s(0) = 1 says).
        codes |= (sample >= center - 1e-9).astype(np.int64) << p
    return codes


def lbp_histogram(image: np.ndarray, points: int = 8, radius: float = 1.0) -> np.ndarray:
    """Normalised histogram (sums to 1) of uniform LBP(P, R) over the image's interior pixels."""
    bins = uniform_lut(points)[lbp_codes(image, points, radius)]
    hist = np.bincount(bins.ravel(), minlength=n_uniform_bins(points)).astype(np.float64)
    return hist / hist.sum()
