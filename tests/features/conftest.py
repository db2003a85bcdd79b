"""Synthetic inputs shared by the feature tests (small, deterministic)."""

from __future__ import annotations

import numpy as np
import pytest


def smooth_rgb(h: int = 128, w: int = 160, seed: int = 0) -> np.ndarray:
    """A colourful, slowly varying image with mid-range brightness (no clipping under scaling)."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w] / max(h, w)
    phase = rng.uniform(0, 2 * np.pi, 3)
    chans = [120 + 60 * np.sin(2 * np.pi * (xx + 0.7 * yy) + p) for p in phase]
    return np.clip(np.stack(chans, axis=-1), 0, 255).astype(np.uint8)


def ramp_depth(h: int = 128, w: int = 160) -> np.ndarray:
    """Depth of a ground plane seen from a forward camera: far at the top, near at the bottom."""
    yy = np.mgrid[0:h, 0:w][0]
    return (0.8 + 3.0 * (1.0 - yy / h)).astype(np.float32)


def plane_points(slope_deg: float = 0.0, noise: float = 0.0, n_side: int = 120, seed: int = 0,
                 axis: int = 0, z0: float = 0.0) -> np.ndarray:
    """Points on a plane over the default grid extent, tilted about y (axis 0) or x (axis 1)."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.linspace(0.41, 2.79, n_side), np.linspace(-1.19, 1.19, n_side), indexing="ij")
    x, y = x.ravel(), y.ravel()
    z = z0 + np.tan(np.radians(slope_deg)) * (x if axis == 0 else y) + noise * rng.standard_normal(x.size)
    return np.column_stack([x, y, z])


@pytest.fixture
def frame() -> dict:
    """One small frame with every input of ``extract_frame_features``."""
    rng = np.random.default_rng(1)
    t_imu = np.arange(100) / 100.0
    accel = np.column_stack([np.sin(2 * np.pi * 7 * t_imu), np.zeros(100), 9.81 + 0.1 * rng.standard_normal(100)])
    gyro = 0.05 * rng.standard_normal((100, 3))
    t_odo = np.arange(30) / 30.0
    return {"rgb": smooth_rgb(96, 128), "depth": ramp_depth(96, 128), "points": plane_points(5.0, 0.01),
            "imu": (t_imu, accel, gyro), "odom": (t_odo, np.ones(30), np.full(30, 0.8))}
