"""Histogram of oriented gradients with OpenCV, block descriptors pooled to a coarse grid.

TRAL paper Sec. V-B uses HOG (its ref. [56], Dalal & Triggs) on the colour and the depth
image. ``cv2.HOGDescriptor`` computes the L2-Hys normalised block descriptors over one
window the size of the working image; keeping every block would give thousands of
features (266 blocks × 36 with the defaults), so the blocks are averaged over a
``hog_pool`` grid of image regions, which keeps the coarse layout (e.g. ground texture in
the lower half vs. the upper half) at a size TRAL can use.
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from .config import FeatureConfig


@lru_cache(maxsize=8)
def _descriptor(work_size: tuple[int, int], block: int, stride: int, cell: int, bins: int) -> cv2.HOGDescriptor:
    return cv2.HOGDescriptor(work_size, (block, block), (stride, stride), (cell, cell), bins)


def hog_size(config: FeatureConfig) -> int:
    """Length of one HOG feature block."""
    return config.hog_pool[0] * config.hog_pool[1] * config.hog_block_len


def _region_index(n: int, parts: int) -> np.ndarray:
    # Block i goes to region floor(i * parts / n): near-equal contiguous groups.
    return np.arange(n) * parts // n


def hog_features(image: np.ndarray, config: FeatureConfig) -> np.ndarray:
    """Pooled HOG of a working-resolution uint8 image (grey or 3-channel).

    Parameters
    ----------
    image : ndarray of shape (h, w) or (h, w, 3), uint8
        Image already at ``config.work_size`` (``w, h``). For three channels OpenCV takes,
        per pixel, the gradient of the channel with the largest magnitude.
    config : FeatureConfig

    Returns
    -------
    ndarray of shape (hog_pool[1] * hog_pool[0] * block_len,)
        Region-major (rows of regions top to bottom, then columns left to right), each
        region the mean of its block descriptors.
    """
    c = config
    hog = _descriptor(tuple(c.work_size), c.hog_block, c.hog_stride, c.hog_cell, c.hog_bins)
    flat = hog.compute(image)
    nbx, nby = c.hog_blocks
    # OpenCV lays the blocks of a window out column by column (x outer, y inner).
    blocks = flat.reshape(nbx, nby, c.hog_block_len).astype(np.float64)
    px, py = c.hog_pool
    rx, ry = _region_index(nbx, px), _region_index(nby, py)
    pooled = np.zeros((py, px, c.hog_block_len))
    counts = np.zeros((py, px, 1))
    np.add.at(pooled, (ry[None, :], rx[:, None]), blocks)
    np.add.at(counts, (ry[None, :], rx[:, None]), 1.0)
    return (pooled / counts).ravel()
