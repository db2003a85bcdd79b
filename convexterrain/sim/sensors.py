"""Proprioceptive sensors at their native rates, and their resampling to the camera clock.

TRAL paper Sec. V-A: the proprioceptive sensors (wheel odometry, motor speed, IMU, power
consumption, battery status) run at 5–100 Hz and are brought to the 30 Hz camera rate by
"linear interpolation based on data time-stamps". The simulated rates are

==============  ======  =====================================================
stream          rate    values
==============  ======  =====================================================
imu             100 Hz  accel x, y, z (m/s²), gyro x, y, z (rad/s), body frame
odometry         50 Hz  wheel speed left, right (m/s, encoders), body speed (m/s)
motor            50 Hz  motor speed left, right (rad/s at the wheel)
power            20 Hz  electrical power (W)
battery           5 Hz  terminal voltage (V)
command          50 Hz  expert linear (m/s) and angular (rad/s) velocity
==============  ======  =====================================================

Each stream has its own clock with a little timestamp jitter (a sample is stamped when it
is read, not exactly on the period), so the resampling must use the timestamps. The IMU
averages the ride signals over its sampling period (its anti-alias filter) and adds white
noise, a per-run bias and a drivetrain vibration that grows with speed; the body speed
stands for a visual-odometry estimate (noisy, but it sees the slip the encoders cannot).
"""

from __future__ import annotations

import numpy as np

RATES = {"imu": 100.0, "odometry": 50.0, "motor": 50.0, "power": 20.0, "battery": 5.0, "command": 50.0}


def clock(rng: np.random.Generator, duration: float, rate_hz: float, jitter: float = 3e-4) -> np.ndarray:
    """Timestamps ``k / rate`` from 0 until past ``duration``, uniform jitter of ±``jitter`` s (first at 0)."""
    n = int(np.ceil(duration * rate_hz)) + 1
    t = np.arange(n) / rate_hz
    t[1:] += rng.uniform(-jitter, jitter, n - 1)
    return t


def block_mean(x: np.ndarray, factor: int) -> np.ndarray:
    """Average consecutive blocks of ``factor`` samples (a sensor integrating over its period)."""
    n = (x.shape[0] // factor) * factor
    return x[:n].reshape(n // factor, factor, *x.shape[1:]).mean(axis=1)
