"""RTILE's features (Krebs et al. 2010, Sec. 3.4): appearance (Eq. 25), softness (Eq. 21),
bumpiness (Eqs. 22–24).

The functions take raw sensor streams (image pixels, IMU Euler angles, suspension angles)
and the segment of the stream during which a wheel was in a learning-grid cell; they know
nothing of the grid or the learner.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from ..errors import DataError

#: Low-pass coefficient of Eq. (24), "empirically determined".
LOWPASS_A = 0.3


def appearance(rgb) -> np.ndarray:
    """(ΔRG, ΔGB) = ((R − G)/v, (G − B)/v), v = max(R, G, B) (Eq. 25), shape (..., 2).

    Dividing by the HSV value v removes the brightness, so the feature does not change when
    the illumination scales all three channels. Black (v = 0) has no colour: (0, 0).
    """
    rgb = np.asarray(rgb, dtype=float)
    if rgb.shape[-1:] != (3,):
        raise DataError(f"appearance needs RGB values in the last axis, got shape {rgb.shape}")
    v = rgb.max(axis=-1)
    safe = np.where(v > 0, v, 1.0)
    d = np.stack([(rgb[..., 0] - rgb[..., 1]) / safe, (rgb[..., 1] - rgb[..., 2]) / safe], axis=-1)
    return np.where((v > 0)[..., None], d, 0.0)


def patch_appearance(image, labels, n_labels: int, min_pixels: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (25) of the mean colour of each image patch.

    Parameters
    ----------
    image : ndarray (H, W, 3)
        RGB image (any scale).
    labels : ndarray of int (H, W)
        Patch of every pixel (the grid cell it images), -1 for pixels of no patch.
    n_labels : int
        Number of patches.
    min_pixels : int
        Patches with fewer pixels get NaN features (a sliver of a cell at the image border).

    Returns
    -------
    F : ndarray (n_labels, 2)
        (ΔRG, ΔGB) of the patch's mean R, G, B: the mean colour is taken first so that the
        sensor noise of single dark pixels does not dominate the ratios.
    count : ndarray (n_labels,)
        Pixels per patch.
    """
    image = np.asarray(image, dtype=float)
    labels = np.asarray(labels)
    if image.ndim != 3 or image.shape[2] != 3 or labels.shape != image.shape[:2]:
        raise DataError(f"image (H, W, 3) and labels (H, W) must match, got {image.shape} and {labels.shape}")
    ok = (labels >= 0).ravel()
    lab = labels.ravel()[ok]
    px = image.reshape(-1, 3)[ok]
    count = np.bincount(lab, minlength=n_labels)[:n_labels]
    sums = np.stack([np.bincount(lab, px[:, c], minlength=n_labels)[:n_labels] for c in range(3)], axis=1)
    mean = sums / np.maximum(count, 1)[:, None]
    F = appearance(mean)
    F[count < min_pixels] = np.nan
    return F, count


def angular_acceleration(euler, dt: float) -> np.ndarray:
    """Angular accelerations about the rover's x and y axes from IMU Euler angles (Sec. 3.4.1).

    The MT9-B gives Euler angles, not accelerations (footnote 6), so roll and pitch are
    differentiated twice (second-order central differences, one-sided at the ends).
    ``euler`` is (n, 2) (roll, pitch) or (n, 3) (roll, pitch, yaw; yaw is not used: it is
    coupled with the rover's heading changes). Returns (n, 2).
    """
    e = np.asarray(euler, dtype=float)
    if e.ndim != 2 or e.shape[1] not in (2, 3) or len(e) < 3:
        raise DataError(f"euler must be (n >= 3, 2 or 3) angles, got shape {e.shape}")
    if not dt > 0:
        raise DataError(f"dt must be > 0, got {dt}")
    e = np.unwrap(e[:, :2], axis=0)
    return np.gradient(np.gradient(e, dt, axis=0), dt, axis=0)


def softness(alpha_segment) -> np.ndarray:
    """F_l^softness = (‖α_x‖, ‖α_y‖) (Eq. 21): mean absolute angular accelerations over a segment."""
    a = np.asarray(alpha_segment, dtype=float)
    if a.ndim != 2 or a.shape[1] != 2 or len(a) == 0:
        raise DataError(f"alpha segment must be (n >= 1, 2), got shape {a.shape}")
    return np.abs(a).mean(axis=0)


def suspension_signal(mr_front, mr_back) -> np.ndarray:
    """MR_b = (MR_front − MR_back) / 2 for one side of the rover (Eq. 23)."""
    f, b = np.asarray(mr_front, dtype=float), np.asarray(mr_back, dtype=float)
    if f.shape != b.shape:
        raise DataError(f"front and back suspension angles differ in shape: {f.shape} vs {b.shape}")
    return (f - b) / 2


def lowpass(x, a: float = LOWPASS_A) -> np.ndarray:
    """τ_i = a · MR_b,i + (1 − a) · τ_{i−1} (Eq. 24), τ_0 = MR_b,0; along axis 0."""
    x = np.asarray(x, dtype=float)
    if not 0 < a <= 1:
        raise DataError(f"low-pass coefficient must be in (0, 1], got {a}")
    if x.size == 0:
        return x.copy()
    zi = (1 - a) * x[:1]  # start at the first sample rather than at 0
    y, _ = lfilter([a], [1, -(1 - a)], x, axis=0, zi=zi)
    return y


def bumpiness(tau_segment) -> np.ndarray:
    """F_l^bumpiness = ‖τ − μ_τ‖ (Eq. 22): mean absolute deviation of τ from its mean over the segment.

    Returns a 1-vector. The left and right signals are "indifferently mixed" (Sec. 3.4.2):
    a wheel's segment uses the τ of its own side.
    """
    t = np.asarray(tau_segment, dtype=float).ravel()
    if t.size == 0:
        raise DataError("empty suspension segment")
    return np.array([np.abs(t - t.mean()).mean()])
