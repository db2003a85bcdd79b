"""Visual features of the colour and depth images: HOG, colour, LBP (TRAL paper Sec. V-B).

Fixed length for any image size: both images are first resized to
``FeatureConfig.work_size`` (``cv2.INTER_AREA``), so every feature length depends on the
configuration only, never on the camera resolution (TRAL needs a fixed d). The choice also
makes extraction fast; its price is that texture finer than the down-sampling factor is
averaged out.

Depth: metres are turned into a grey image for HOG and LBP by clipping to
``config.depth_range`` and mapping that interval linearly onto 0..255. Invalid depth
pixels (NaN, ±Inf, ≤ 0, i.e. structured-light holes) are ignored by the resize: depth and
validity mask are area-averaged separately and divided (normalised averaging), so a
working pixel is the mean of the valid depths under it; a working pixel with no valid depth
under it gets the normalised average of its 5 × 5 working neighbourhood, and, if that is
empty too (a large hole), the median of the filled working pixels. More than
``config.depth_max_invalid`` invalid pixels raises ``DataError``.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import DataError
from .colour import colour_features, colour_size
from .config import FeatureConfig, resolve
from .hog import hog_features, hog_size
from .lbp import lbp_histogram, n_uniform_bins

MIN_IMAGE_SIDE = 64
IMAGE_MODALITIES = ("hog_color", "hog_depth", "color", "lbp_color", "lbp_depth")


def check_rgb(rgb: object) -> np.ndarray:
    """Return ``rgb`` as a C-contiguous (H, W, 3) uint8 array with H, W >= 64, else raise ``DataError``."""
    if not isinstance(rgb, np.ndarray):
        raise DataError(f"rgb must be a numpy array of shape (H, W, 3) and dtype uint8, got {type(rgb).__name__}")
    if rgb.size == 0:
        raise DataError(f"rgb is empty (shape {rgb.shape})")
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise DataError(f"rgb must have shape (H, W, 3), got {rgb.shape}")
    if rgb.dtype != np.uint8:
        raise DataError(f"rgb must have dtype uint8 (0..255), got {rgb.dtype}")
    h, w = rgb.shape[:2]
    if h < MIN_IMAGE_SIDE or w < MIN_IMAGE_SIDE:
        raise DataError(f"rgb is {h} x {w}; both sides must be at least {MIN_IMAGE_SIDE} pixels")
    return np.ascontiguousarray(rgb)


def check_depth(depth: object, shape: tuple[int, int]) -> np.ndarray:
    """Return ``depth`` as float32 (H, W) matching the colour image, else raise ``DataError``."""
    if not isinstance(depth, np.ndarray):
        raise DataError(f"depth must be a numpy array of shape (H, W) in metres, got {type(depth).__name__}")
    if depth.size == 0:
        raise DataError(f"depth is empty (shape {depth.shape})")
    if depth.ndim != 2:
        raise DataError(f"depth must have shape (H, W), got {depth.shape}")
    if depth.dtype.kind != "f":
        # Integer depth is usually millimetres (uint16 from the driver): refuse, not guess.
        raise DataError(f"depth must be a float array in metres, got dtype {depth.dtype} "
                        "(convert integer millimetres with depth / 1000.0)")
    if depth.shape != shape:
        raise DataError(f"depth has shape {depth.shape} but rgb is {shape}; they must be registered pixel to pixel")
    return np.asarray(depth, dtype=np.float32)


def to_working(rgb: np.ndarray, config: FeatureConfig) -> np.ndarray:
    """Resize a colour image to the working resolution (area averaging)."""
    return cv2.resize(rgb, tuple(config.work_size), interpolation=cv2.INTER_AREA)


def _normalised(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    # Ratio of area-averaged (depth x valid) to area-averaged valid; NaN where no valid pixel.
    out = np.full_like(num, np.nan)
    has = den > 1e-6
    out[has] = num[has] / den[has]
    return out


def depth_to_working_uint8(depth: np.ndarray, config: FeatureConfig) -> np.ndarray:
    """Working-resolution grey image of a depth map in metres (see the module docstring).

    Raises
    ------
    DataError
        If more than ``config.depth_max_invalid`` of the pixels are invalid.
    """
    valid = np.isfinite(depth) & (depth > 0)
    frac_invalid = 1.0 - np.count_nonzero(valid) / valid.size
    if frac_invalid > config.depth_max_invalid:
        raise DataError(f"depth has {100 * frac_invalid:.1f}% invalid pixels (NaN, Inf or <= 0); at most "
                        f"{100 * config.depth_max_invalid:.0f}% are accepted (FeatureConfig.depth_max_invalid)")
    size = tuple(config.work_size)
    if frac_invalid == 0.0:
        small = cv2.resize(depth, size, interpolation=cv2.INTER_AREA)
    else:
        mask = valid.astype(np.float32)
        num = cv2.resize(np.where(valid, depth, np.float32(0.0)), size, interpolation=cv2.INTER_AREA)
        den = cv2.resize(mask, size, interpolation=cv2.INTER_AREA)
        small = _normalised(num, den)
        missing = np.isnan(small)
        if missing.any():
            # Working pixels with no valid depth under them: normalised average of their
            # 5 x 5 neighbourhood, and the median where even that is empty.
            near = _normalised(cv2.blur(num, (5, 5)), cv2.blur(den, (5, 5)))
            small[missing] = near[missing]
            missing = np.isnan(small)
            small[missing] = np.median(small[~missing])
    lo, hi = config.depth_range
    scaled = (np.clip(small, lo, hi) - lo) * np.float32(255.0 / (hi - lo))
    return (scaled + 0.5).astype(np.uint8)


def image_modality_sizes(config: FeatureConfig | None = None) -> dict[str, int]:
    """Length of each image feature block (independent of the image size)."""
    c = resolve(config)
    nl = n_uniform_bins(c.lbp_points)
    return {"hog_color": hog_size(c), "hog_depth": hog_size(c), "color": colour_size(c),
            "lbp_color": nl, "lbp_depth": nl}


def extract_image_features(rgb: np.ndarray, depth: np.ndarray | None = None,
                           config: FeatureConfig | None = None) -> list[tuple[str, np.ndarray]]:
    """HOG, colour and LBP features of a colour image and, optionally, its depth image.

    TRAL paper Sec. V-B: HOG, colour descriptors and LBP "from both color and depth
    images". Colour descriptors exist for the colour image only.

    Parameters
    ----------
    rgb : ndarray of shape (H, W, 3), uint8
        Colour image, RGB channel order, H, W >= 64.
    depth : ndarray of shape (H, W), float metres, or None
        Depth registered to ``rgb``; NaN / Inf / non-positive pixels are holes.
    config : FeatureConfig, optional

    Returns
    -------
    list of (str, ndarray)
        ``hog_color, hog_depth, color, lbp_color, lbp_depth`` in that order when depth is
        given, ``hog_color, color, lbp_color`` when it is None. Lengths depend only on the
        configuration (:func:`image_modality_sizes`), not on H and W.

    Raises
    ------
    DataError
        Not an array, empty, wrong dtype or shape, a side below 64, depth not matching
        rgb, or too many invalid depth pixels.
    """
    c = resolve(config)
    rgb = check_rgb(rgb)
    small = to_working(rgb, c)
    grey = cv2.cvtColor(small, cv2.COLOR_RGB2GRAY)  # LBP "on colour" = on its luminance
    out = {"hog_color": hog_features(small, c), "color": colour_features(small, c),
           "lbp_color": lbp_histogram(grey, c.lbp_points, c.lbp_radius)}
    if depth is not None:
        d8 = depth_to_working_uint8(check_depth(depth, rgb.shape[:2]), c)
        out["hog_depth"] = hog_features(d8, c)
        out["lbp_depth"] = lbp_histogram(d8, c.lbp_points, c.lbp_radius)
    return [(name, out[name]) for name in IMAGE_MODALITIES if name in out]
