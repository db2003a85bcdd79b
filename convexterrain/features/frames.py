"""One feature row per camera frame from native-rate streams (TRAL paper Sec. V-A, V-B).

The single path from "a camera frame at time t and the proprioceptive streams around it"
to the row of X. The simulator's dataset builder (:mod:`convexterrain.repro`) and the bag
importer (:mod:`convexterrain.ingest`) both call :func:`frame_features`, so a recorded run
and a simulated one become rows in the same way:

* the IMU and odometry windows are the native samples in ``(t - window_s, t]``; the
  extractors resample them themselves (:mod:`.proprioception`);
* a modality whose sensor is absent (``depth``, ``points`` or ``odom`` is ``None``) is left
  out; the others keep :data:`~convexterrain.features.MODALITIES` order.
"""

from __future__ import annotations

import numpy as np

from .config import FeatureConfig, resolve
from .geometry import extract_geometry_features
from .image import extract_image_features
from .pipeline import MODALITIES
from .proprioception import extract_imu_features, extract_odometry_features

#: Seconds of proprioception before a frame that feed its features (simulated and recorded runs alike).
WINDOW_S = 1.0
#: Modalities that need each optional sensor.
DEPTH_MODALITIES = ("hog_depth", "lbp_depth")
CLOUD_MODALITIES = ("elevation", "normal", "variance")
ODOMETRY_MODALITIES = ("odometry",)


def stream_window(t: np.ndarray, values: np.ndarray, t_end: float, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples of a stream with timestamps in ``(t_end - seconds, t_end]``."""
    sel = (t > t_end - seconds) & (t <= t_end)
    return t[sel], values[sel]


def frame_features(t: float, rgb: np.ndarray, depth: np.ndarray | None, points: object | None,
                   imu: tuple[np.ndarray, np.ndarray, np.ndarray],
                   odom: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
                   window_s: float, config: FeatureConfig | None = None) -> list[tuple[str, np.ndarray]]:
    """The modality blocks of the frame at time ``t`` (TRAL paper Sec. V-B).

    Parameters
    ----------
    t : float
        Frame timestamp, seconds.
    rgb : (H, W, 3) uint8
        Colour image.
    depth : (H, W) float metres, or None
        Registered depth image; ``None`` leaves out ``hog_depth`` and ``lbp_depth``.
    points : (M, 3) robot-frame point cloud, or None
        ``None`` leaves out ``elevation``, ``normal`` and ``variance``.
    imu : (t, accel (N, 3), gyro (N, 3))
        The whole IMU stream; its window ending at ``t`` is used.
    odom : (t, wheel_speed (N,), body_speed (N,)), or None
        The whole odometry stream; ``None`` leaves out ``odometry``.
    window_s : float
        Seconds of proprioception before the frame that feed its features.
    config : FeatureConfig, optional

    Returns
    -------
    list of (str, ndarray)
        The blocks present, in :data:`~convexterrain.features.MODALITIES` order.
    """
    c = resolve(config)
    blocks = dict(extract_image_features(rgb, depth, c))
    if points is not None:
        blocks.update(extract_geometry_features(points, c))
    t_imu, accel, gyro = imu
    t_w, ag = stream_window(t_imu, np.hstack([accel, gyro]), t, window_s)
    blocks.update(extract_imu_features(t_w, ag[:, :3], ag[:, 3:], c))
    if odom is not None:
        t_od, wheel, body = odom
        t_w, wb = stream_window(t_od, np.column_stack([wheel, body]), t, window_s)
        blocks.update(extract_odometry_features(t_w, wb[:, 0], wb[:, 1], config=c))
    return [(name, np.asarray(blocks[name], dtype=np.float64)) for name in MODALITIES if name in blocks]
