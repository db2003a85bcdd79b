"""``FeatureConfig``: every size and numerical guard of the feature extractors in one place.

The defaults give a total feature dimension d = 561 over the ten modalities of the TRAL
paper (Sec. V-B), in line with the d ≈ 500 the paper's closing note works with; see
:func:`convexterrain.features.modality_sizes` for the per-modality split.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from ..errors import DataError


def _is_int(v: object) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)


@dataclass(frozen=True)
class FeatureConfig:
    """Sizes and guards of the feature extractors (TRAL paper Sec. V-B).

    Parameters
    ----------
    work_size : (int, int)
        ``(width, height)`` of the working resolution. Every colour / depth image is
        resized to it (``cv2.INTER_AREA``, which low-pass filters) before HOG, colour
        and LBP, so that the feature lengths do not depend on the camera resolution and
        the extraction is fast. Texture finer than the down-sampling factor (4 px for a
        640 × 480 input) is averaged out; images of another aspect ratio are stretched.
    hog_cell, hog_block, hog_stride : int
        HOG cell size, block size and block stride in working-resolution pixels.
    hog_bins : int
        Orientation bins per cell (unsigned gradients, 0–180°).
    hog_pool : (int, int)
        ``(columns, rows)`` of the grid the HOG block descriptors are averaged over. The
        HOG block length is ``(hog_block / hog_cell)² · hog_bins``; pooling keeps
        ``hog_pool[0] · hog_pool[1]`` of them, coarse spatial layout instead of all blocks.
    hue_bins, sat_bins : int
        Bins of the saturation-weighted hue histogram and of the saturation histogram.
    lbp_points : int
        Number P of circular neighbours of the LBP (the histogram has P(P-1)+3 bins).
    lbp_radius : float
        Radius R of the LBP circle, in working-resolution pixels.
    depth_range : (float, float)
        Metres mapped linearly to grey levels 0..255 (values outside are clipped) before
        HOG and LBP on depth. The default 0.2–5 m covers a structured-light camera; one
        grey level is then 1.9 cm.
    depth_max_invalid : float
        Largest tolerated fraction of invalid depth pixels (NaN, ±Inf, ≤ 0); more raises.
    grid_cell : float
        Side of an elevation-map cell in metres.
    grid_x, grid_y : (float, float)
        Extent of the elevation map in the robot frame (x forward, y left), metres. Each
        extent must be a whole number of cells.
    min_points : int
        Cells with fewer points are empty (the PU lidar paper ignores cells with fewer
        than five points so that the per-cell covariance is well defined).
    max_points : int or None
        Point clouds larger than this are thinned by a fixed stride before gridding (the
        per-cell statistics of a 0.2 m cell are stable with far fewer points than a
        640 × 480 depth image gives); ``None`` keeps all points.
    grid_pool : (int, int)
        ``(x, y)`` grid the elevation and height-deviation maps are averaged down to.
    slope_bins_deg : tuple of float
        Edges (degrees) of the histogram of cell slopes in the ``normal`` block.
    imu_rate_hz : float
        Uniform rate an IMU window is resampled to (linear interpolation) before its
        statistics and spectrum. Higher than the paper's 30 Hz frame rate on purpose: the
        vibration bands reach 40 Hz.
    imu_bands_hz : tuple of float
        Edges of the spectral bands; the last edge must not exceed ``imu_rate_hz / 2``.
    imu_min_samples : int
        Fewest raw samples an IMU or odometry window may have.
    proprio_rate_hz : float
        Rate odometry streams are resampled to (the paper's 30 Hz).
    slip_eps : float
        Wheel speeds with ``|v| < slip_eps`` (m/s) give slip 0: the ratio is meaningless
        when the wheels (almost) do not turn.
    """

    work_size: tuple[int, int] = (160, 120)
    hog_cell: int = 8
    hog_block: int = 16
    hog_stride: int = 8
    hog_bins: int = 9
    hog_pool: tuple[int, int] = (2, 2)
    hue_bins: int = 16
    sat_bins: int = 8
    lbp_points: int = 8
    lbp_radius: float = 1.0
    depth_range: tuple[float, float] = (0.2, 5.0)
    depth_max_invalid: float = 0.5
    grid_cell: float = 0.2
    grid_x: tuple[float, float] = (0.4, 2.8)
    grid_y: tuple[float, float] = (-1.2, 1.2)
    min_points: int = 5
    max_points: int | None = 30000
    grid_pool: tuple[int, int] = (4, 4)
    slope_bins_deg: tuple[float, ...] = (0.0, 5.0, 10.0, 15.0, 20.0, 30.0, 45.0, 90.0)
    imu_rate_hz: float = 100.0
    imu_bands_hz: tuple[float, ...] = (0.0, 2.0, 5.0, 10.0, 20.0, 40.0)
    imu_min_samples: int = 8
    proprio_rate_hz: float = 30.0
    slip_eps: float = 0.05

    def __post_init__(self) -> None:
        # Normalise numpy integers and lists to plain ints and tuples (OpenCV and the
        # caches want them); object.__setattr__ because the dataclass is frozen.
        for name in ("hog_cell", "hog_block", "hog_stride", "hog_bins", "hue_bins", "sat_bins", "lbp_points",
                     "min_points", "imu_min_samples", "max_points"):
            v = getattr(self, name)
            if _is_int(v):
                object.__setattr__(self, name, int(v))
        for name in ("work_size", "hog_pool", "grid_pool", "depth_range", "grid_x", "grid_y", "slope_bins_deg",
                     "imu_bands_hz"):
            v = getattr(self, name)
            try:
                v = tuple(int(x) if _is_int(x) else float(x) for x in v)
            except (TypeError, ValueError):
                raise DataError(f"FeatureConfig.{name} must be a sequence of numbers, got {v!r}") from None
            object.__setattr__(self, name, v)
        for name in ("lbp_radius", "depth_max_invalid", "grid_cell", "imu_rate_hz", "proprio_rate_hz", "slip_eps"):
            v = getattr(self, name)
            if not isinstance(v, numbers.Real) or isinstance(v, bool):
                raise DataError(f"FeatureConfig.{name} must be a number, got {v!r}")
            object.__setattr__(self, name, float(v))
        w, h = self.work_size
        for name in ("hog_cell", "hog_block", "hog_stride", "hog_bins", "hue_bins", "sat_bins", "lbp_points",
                     "min_points", "imu_min_samples"):
            v = getattr(self, name)
            if not _is_int(v) or v < 1:
                raise DataError(f"FeatureConfig.{name} must be a positive integer, got {v!r}")
        for name in ("work_size", "hog_pool", "grid_pool"):
            v = getattr(self, name)
            if len(v) != 2 or not all(_is_int(s) and s >= 1 for s in v):
                raise DataError(f"FeatureConfig.{name} must be two positive integers, got {v!r}")
        if w < 16 or h < 16:
            raise DataError(f"FeatureConfig.work_size must be at least 16 x 16, got {self.work_size}")
        if self.hog_block % self.hog_cell or self.hog_block % self.hog_stride:
            raise DataError(f"hog_block ({self.hog_block}) must be a multiple of hog_cell ({self.hog_cell}) "
                            f"and of hog_stride ({self.hog_stride})")
        b, st = self.hog_block, self.hog_stride
        if (w - b) % st or (h - b) % st or min(w, h) < b:
            raise DataError(f"work_size {self.work_size} minus hog_block {self.hog_block} must be a non-negative "
                            f"multiple of hog_stride {self.hog_stride} (OpenCV HOGDescriptor requirement)")
        if self.hog_pool[0] > self.hog_blocks[0] or self.hog_pool[1] > self.hog_blocks[1]:
            raise DataError(f"hog_pool {self.hog_pool} is finer than the {self.hog_blocks} HOG blocks")
        if not 2 <= self.lbp_points <= 16:
            raise DataError(f"lbp_points must be in 2..16 (a 2^P lookup table is built), got {self.lbp_points}")
        if not (math.isfinite(self.lbp_radius) and 0 < self.lbp_radius <= min(w, h) / 4):
            raise DataError(f"lbp_radius must be positive and at most a quarter of the working size, "
                            f"got {self.lbp_radius}")
        lo, hi = self.depth_range
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
            raise DataError(f"depth_range must be 0 <= lo < hi (metres), got {self.depth_range}")
        if not 0 <= self.depth_max_invalid < 1:
            raise DataError(f"depth_max_invalid must be in [0, 1), got {self.depth_max_invalid}")
        if not (math.isfinite(self.grid_cell) and self.grid_cell > 0):
            raise DataError(f"grid_cell must be a positive length in metres, got {self.grid_cell}")
        for name in ("grid_x", "grid_y"):
            a, b = getattr(self, name)
            n = (b - a) / self.grid_cell
            if not (b > a and abs(n - round(n)) < 1e-6):
                raise DataError(f"FeatureConfig.{name} = {(a, b)} must be increasing and a whole number of "
                                f"grid_cell = {self.grid_cell} m cells")
        nx, ny = self.grid_shape
        if self.grid_pool[0] > nx or self.grid_pool[1] > ny:
            raise DataError(f"grid_pool {self.grid_pool} is finer than the {self.grid_shape} grid")
        if self.max_points is not None and (not _is_int(self.max_points) or self.max_points < self.min_points):
            raise DataError(f"max_points must be None or an integer >= min_points, got {self.max_points!r}")
        for name, top in (("slope_bins_deg", 90.0), ("imu_bands_hz", self.imu_rate_hz / 2)):
            e = getattr(self, name)
            if len(e) < 2 or any(b <= a for a, b in zip(e[:-1], e[1:])) or e[0] < 0 or e[-1] > top:
                raise DataError(f"FeatureConfig.{name} must be >= 2 increasing edges in [0, {top:g}], got {e!r}")
        for name in ("imu_rate_hz", "proprio_rate_hz", "slip_eps"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise DataError(f"FeatureConfig.{name} must be positive, got {v!r}")

    @property
    def hog_blocks(self) -> tuple[int, int]:
        """Number of HOG blocks ``(columns, rows)`` at the working resolution."""
        w, h = self.work_size
        return ((w - self.hog_block) // self.hog_stride + 1, (h - self.hog_block) // self.hog_stride + 1)

    @property
    def hog_block_len(self) -> int:
        """Length of one HOG block descriptor."""
        return (self.hog_block // self.hog_cell) ** 2 * self.hog_bins

    @property
    def grid_shape(self) -> tuple[int, int]:
        """Number of elevation-map cells ``(nx, ny)``."""
        return (round((self.grid_x[1] - self.grid_x[0]) / self.grid_cell),
                round((self.grid_y[1] - self.grid_y[0]) / self.grid_cell))


DEFAULT_CONFIG = FeatureConfig()


def resolve(config: FeatureConfig | None) -> FeatureConfig:
    """Return ``config`` or the defaults; refuse anything that is not a ``FeatureConfig``."""
    if config is None:
        return DEFAULT_CONFIG
    if not isinstance(config, FeatureConfig):
        raise DataError(f"config must be a FeatureConfig or None, got {type(config).__name__}")
    return config
