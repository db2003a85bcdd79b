"""The ten feature modalities of the TRAL paper, extracted from one frame and named.

TRAL paper Sec. V-B lists the feature modalities whose importance Fig. 6 reports: HOG,
colour and LBP of the colour image, HOG and LBP of the depth image, elevation, normal and
variance maps from the point cloud, IMU and wheel odometry. :data:`MODALITIES` fixes their
order; :func:`extract_frame_features` returns them in it, and :func:`modality_sizes` gives
the block lengths TRAL's group norms need, without extracting anything.
"""

from __future__ import annotations

import numpy as np

from ..errors import DataError
from .config import FeatureConfig, resolve
from .geometry import extract_geometry_features, geometry_modality_sizes
from .image import extract_image_features, image_modality_sizes
from .proprioception import extract_imu_features, extract_odometry_features, proprio_modality_sizes

MODALITIES: tuple[str, ...] = ("hog_color", "hog_depth", "color", "lbp_color", "lbp_depth",
                               "elevation", "normal", "variance", "imu", "odometry")


def modality_sizes(config: FeatureConfig | None = None) -> dict[str, int]:
    """Length of every modality block with ``config``, in :data:`MODALITIES` order."""
    c = resolve(config)
    sizes = {**image_modality_sizes(c), **geometry_modality_sizes(c), **proprio_modality_sizes(c)}
    return {name: sizes[name] for name in MODALITIES}


def _unpack(stream: object, name: str, n: tuple[int, ...]) -> tuple:
    if not isinstance(stream, tuple | list) or len(stream) not in n:
        want = " or ".join(str(k) for k in n)
        raise DataError(f"{name} must be a tuple of {want} arrays, got {type(stream).__name__}"
                        + (f" of length {len(stream)}" if isinstance(stream, tuple | list) else ""))
    return tuple(stream)


def extract_frame_features(rgb: np.ndarray, depth: np.ndarray, points: object, imu: tuple, odom: tuple,
                           config: FeatureConfig | None = None) -> list[tuple[str, np.ndarray]]:
    """All ten modalities of one frame, in :data:`MODALITIES` order (TRAL paper Sec. V-B).

    Parameters
    ----------
    rgb : ndarray of shape (H, W, 3), uint8
        Colour image.
    depth : ndarray of shape (H, W), float metres
        Depth image registered to ``rgb`` (required: two modalities come from it).
    points : array_like of shape (M, 3)
        Point cloud in the robot frame (x forward, y left, z up), metres.
    imu : tuple (t, accel, gyro)
        The IMU window ending at this frame, see :func:`extract_imu_features`.
    odom : tuple (t, wheel_speed, body_speed) or (t, wheel_speed, body_speed, commanded_speed)
        The odometry window, see :func:`extract_odometry_features`.
    config : FeatureConfig, optional

    Returns
    -------
    list of (str, ndarray)
        One float64 1-D block per modality; lengths are :func:`modality_sizes`.

    Raises
    ------
    DataError
        Any invalid input; the message names it.
    """
    c = resolve(config)
    if depth is None:
        raise DataError("depth is required by extract_frame_features (hog_depth and lbp_depth come from it); "
                        "use extract_image_features(rgb) for colour-only features")
    t_imu, accel, gyro = _unpack(imu, "imu", (3,))
    odom_args = _unpack(odom, "odom", (3, 4))
    blocks = dict(extract_image_features(rgb, depth, c))
    blocks.update(extract_geometry_features(points, c))
    blocks.update(extract_imu_features(t_imu, accel, gyro, c))
    blocks.update(extract_odometry_features(*odom_args, config=c))
    return [(name, np.asarray(blocks[name], dtype=np.float64)) for name in MODALITIES]


def concatenate(blocks: list[tuple[str, np.ndarray]]) -> tuple[np.ndarray, tuple[tuple[str, int], ...]]:
    """Stack named blocks into one feature vector and its ``(name, size)`` modality list.

    The modality list is what :class:`convexterrain.TerrainDataset` takes as ``modalities``.
    """
    if not blocks:
        raise DataError("no feature blocks to concatenate")
    x = np.concatenate([np.asarray(v, dtype=np.float64).ravel() for _, v in blocks])
    return x, tuple((name, int(np.size(v))) for name, v in blocks)
