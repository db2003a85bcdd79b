"""IMU and wheel-odometry features of one time window (TRAL paper Sec. V-B).

The paper feeds "IMU and wheel odometry" into the feature vector and resamples the
proprioceptive streams (5–100 Hz) by linear interpolation on timestamps (Sec. V-A). Here a
window is resampled onto a uniform grid first, so that statistics weight time, not
samples, and the spectrum is that of a uniformly sampled signal:

* IMU at ``imu_rate_hz`` (default 100 Hz, above the paper's 30 Hz frame rate because the
  vibration bands reach 40 Hz; a 30 Hz grid would fold them below 15 Hz);
* odometry at ``proprio_rate_hz`` (the paper's 30 Hz).

IMU block, per channel (accel x, y, z, gyro x, y, z): mean, std, min, max, then the band
energies. The band energy is the variance of the (mean-removed, Hann-windowed) signal that
falls in ``[f_lo, f_hi)``, from the one-sided periodogram scaled so that the bands of the
whole spectrum add up to the variance (Parseval); a sinusoid of amplitude A at f gives
≈ A²/2 in the band holding f. Units (m/s²)² and (rad/s)². A band narrower than the
frequency resolution 1/T of a T-second window can hold no FFT bin and reads 0.

Odometry block: mean and std of wheel speed, of body speed, of slip; largest |slip|; mean
tracking error commanded − body speed (0 without a command).
"""

from __future__ import annotations

import numpy as np

from ..errors import DataError
from ..timeseries import check_stream, check_timestamps, resample_linear, uniform_grid
from .config import FeatureConfig, resolve

IMU_CHANNELS = ("accel_x", "accel_y", "accel_z", "gyro_x", "gyro_y", "gyro_z")
IMU_STATS = ("mean", "std", "min", "max")
ODOMETRY_FEATURES = ("wheel_mean", "wheel_std", "body_mean", "body_std", "slip_mean", "slip_std",
                     "slip_max_abs", "command_error_mean")


def proprio_modality_sizes(config: FeatureConfig | None = None) -> dict[str, int]:
    """Length of the ``imu`` and ``odometry`` blocks."""
    c = resolve(config)
    return {"imu": len(IMU_CHANNELS) * (len(IMU_STATS) + len(c.imu_bands_hz) - 1), "odometry": len(ODOMETRY_FEATURES)}


def band_energies(x: np.ndarray, rate_hz: float, edges: tuple[float, ...]) -> np.ndarray:
    """Energy of a uniformly sampled signal in frequency bands.

    Parameters
    ----------
    x : ndarray of shape (n,) or (n, k)
        Uniformly sampled signal(s), columns are channels.
    rate_hz : float
        Sampling rate.
    edges : tuple of float
        Band edges; band j is ``[edges[j], edges[j+1])``, the last band includes its upper edge.

    Returns
    -------
    ndarray of shape (len(edges) - 1,) or (len(edges) - 1, k)
        Variance per band (see the module docstring for the scaling).
    """
    x = np.asarray(x, dtype=np.float64)
    one = x.ndim == 1
    x = x[:, None] if one else x
    n = x.shape[0]
    w = np.hanning(n + 2)[1:-1]  # no zero end-points, so n = 2 still has weight
    xw = (x - x.mean(axis=0)) * w[:, None]
    spec = np.abs(np.fft.rfft(xw, axis=0)) ** 2
    # One-sided: every bin except DC (and Nyquist for even n) stands for two.
    spec[1:(n + 1) // 2] *= 2.0
    power = spec / (n * n * np.mean(w * w))
    freqs = np.fft.rfftfreq(n, 1.0 / rate_hz)
    e = np.asarray(edges)
    band = np.searchsorted(e, freqs, side="right") - 1
    band[freqs == e[-1]] = len(e) - 2
    keep = (band >= 0) & (band < len(e) - 1)
    out = np.zeros((len(e) - 1, x.shape[1]))
    np.add.at(out, band[keep], power[keep])
    return out[:, 0] if one else out


def extract_imu_features(t: object, accel: object, gyro: object,
                         config: FeatureConfig | None = None) -> list[tuple[str, np.ndarray]]:
    """Window statistics and spectral band energies of one IMU window.

    Parameters
    ----------
    t : array_like of shape (N,)
        Timestamps, seconds, strictly increasing, N >= ``imu_min_samples``.
    accel : array_like of shape (N, 3)
        Linear acceleration, m/s².
    gyro : array_like of shape (N, 3)
        Angular rate, rad/s.
    config : FeatureConfig, optional

    Returns
    -------
    list of (str, ndarray)
        ``[("imu", v)]`` with ``v`` = the 4 statistics of the 6 channels (channel-major:
        ``accel_x`` mean, std, min, max, ``accel_y`` ...), then the band energies
        (band-major: band 0 of the 6 channels, band 1, ...).

    Raises
    ------
    DataError
        Bad timestamps (too few, duplicate, decreasing), shapes, NaN/Inf.
    """
    c = resolve(config)
    ts = check_timestamps(t, "t", min_len=c.imu_min_samples)
    a = check_stream(ts, accel, "accel")
    g = check_stream(ts, gyro, "gyro")
    for name, arr in (("accel", a), ("gyro", g)):
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise DataError(f"{name} must have shape (N, 3), got {arr.shape}")
    grid = uniform_grid(ts, c.imu_rate_hz)
    if grid.size < 2:
        raise DataError(f"IMU window spans {ts[-1] - ts[0]:.4g} s: shorter than one sample at imu_rate_hz = "
                        f"{c.imu_rate_hz} Hz")
    x = resample_linear(ts, np.hstack([a, g]), grid)
    stats = np.stack([x.mean(axis=0), x.std(axis=0), x.min(axis=0), x.max(axis=0)], axis=1)
    bands = band_energies(x, c.imu_rate_hz, c.imu_bands_hz)
    return [("imu", np.concatenate([stats.ravel(), bands.ravel()]))]


def slip_ratio(wheel_speed: np.ndarray, body_speed: np.ndarray, eps: float = 0.05) -> np.ndarray:
    """Longitudinal slip ``1 - body / wheel``, guarded.

    Where ``|wheel| < eps`` the ratio is undefined (wheels stopped) and the slip is 0.
    Values are clipped to [-1, 1]: beyond that (body much faster than the wheels, or
    moving backwards against them) the number only says "skidding".
    """
    w = np.asarray(wheel_speed, dtype=np.float64)
    b = np.asarray(body_speed, dtype=np.float64)
    moving = np.abs(w) >= eps
    s = np.zeros(np.broadcast(w, b).shape)
    s[moving] = 1.0 - np.broadcast_to(b, s.shape)[moving] / np.broadcast_to(w, s.shape)[moving]
    return np.clip(s, -1.0, 1.0)


def extract_odometry_features(t: object, wheel_speed: object, body_speed: object, commanded_speed: object = None,
                              config: FeatureConfig | None = None) -> list[tuple[str, np.ndarray]]:
    """Speed and slip features of one odometry window (resampled to ``proprio_rate_hz``).

    Parameters
    ----------
    t : array_like of shape (N,)
        Timestamps, seconds, strictly increasing, N >= ``imu_min_samples``.
    wheel_speed : array_like of shape (N,)
        Speed from the wheel encoders, m/s.
    body_speed : array_like of shape (N,)
        True (ground-truth or visual-odometry) body speed, m/s.
    commanded_speed : array_like of shape (N,), optional
        Commanded speed, m/s; gives the mean tracking error commanded − body.
    config : FeatureConfig, optional

    Returns
    -------
    list of (str, ndarray)
        ``[("odometry", v)]``, ``v`` ordered as :data:`ODOMETRY_FEATURES`.
    """
    c = resolve(config)
    ts = check_timestamps(t, "t", min_len=c.imu_min_samples)
    streams = [check_stream(ts, wheel_speed, "wheel_speed"), check_stream(ts, body_speed, "body_speed")]
    if commanded_speed is not None:
        streams.append(check_stream(ts, commanded_speed, "commanded_speed"))
    for name, s in zip(("wheel_speed", "body_speed", "commanded_speed"), streams):
        if s.ndim != 1:
            raise DataError(f"{name} must be 1-D (N,), got shape {s.shape}")
    x = resample_linear(ts, np.stack(streams, axis=1), uniform_grid(ts, c.proprio_rate_hz))
    wheel, body = x[:, 0], x[:, 1]
    slip = slip_ratio(wheel, body, c.slip_eps)
    err = float(np.mean(x[:, 2] - body)) if x.shape[1] == 3 else 0.0
    v = [wheel.mean(), wheel.std(), body.mean(), body.std(), slip.mean(), slip.std(), np.abs(slip).max(), err]
    return [("odometry", np.asarray(v, dtype=np.float64))]
