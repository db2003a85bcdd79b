"""IMU window statistics and band energies; odometry speed and slip."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.features import (
    FeatureConfig,
    band_energies,
    extract_imu_features,
    extract_odometry_features,
    slip_ratio,
)
from convexterrain.features.proprioception import IMU_CHANNELS, IMU_STATS, ODOMETRY_FEATURES

CFG = FeatureConfig()
NCH, NST = len(IMU_CHANNELS), len(IMU_STATS)
NBANDS = len(CFG.imu_bands_hz) - 1


def _imu(freq=7.0, amp=1.0, rate=200.0, seconds=2.0, seed=0, jitter=0.0):
    rng = np.random.default_rng(seed)
    t = np.arange(int(rate * seconds)) / rate
    t = t + jitter * rng.uniform(-0.5, 0.5, t.size) / rate
    accel = np.column_stack([amp * np.sin(2 * np.pi * freq * t), np.zeros(t.size), np.full(t.size, 9.81)])
    gyro = np.column_stack([np.zeros(t.size), 0.2 * np.sin(2 * np.pi * 1.0 * t), np.zeros(t.size)])
    return t, accel, gyro


def _bands(v):
    """(band, channel) matrix of the band energies in an imu block."""
    return v[NCH * NST:].reshape(NBANDS, NCH)


def _stats(v):
    return v[:NCH * NST].reshape(NCH, NST)


def test_imu_block_layout():
    (name, v), = extract_imu_features(*_imu())
    assert name == "imu" and v.shape == (NCH * (NST + NBANDS),)
    st = _stats(v)
    assert st[2, 0] == pytest.approx(9.81) and st[2, 1] == pytest.approx(0.0, abs=1e-9)  # accel_z mean, std
    assert st[0, 1] == pytest.approx(1 / np.sqrt(2), rel=0.02)  # std of a unit sinusoid
    assert st[0, 2] == pytest.approx(-1.0, abs=0.01) and st[0, 3] == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize("freq", [1.0, 3.5, 7.0, 15.0, 30.0])
def test_sinusoid_lands_in_its_band(freq):
    (_, v), = extract_imu_features(*_imu(freq=freq))
    b = _bands(v)[:, 0]  # accel_x
    expected = np.searchsorted(CFG.imu_bands_hz, freq, side="right") - 1
    assert int(np.argmax(b)) == expected
    assert b[expected] == pytest.approx(0.5, rel=0.1)  # amplitude 1: variance 1/2
    assert b[expected] > 0.95 * b.sum()
    assert _bands(v)[0, 4] == pytest.approx(0.02, rel=0.1)  # gyro_y 1 Hz, amplitude 0.2


def test_larger_vibration_gives_larger_band_energy():
    (_, weak), = extract_imu_features(*_imu(freq=12.0, amp=0.5))
    (_, strong), = extract_imu_features(*_imu(freq=12.0, amp=1.5))
    band = np.searchsorted(CFG.imu_bands_hz, 12.0, side="right") - 1
    assert _bands(strong)[band, 0] == pytest.approx(9 * _bands(weak)[band, 0], rel=0.05)  # energy ∝ amplitude²


def test_irregular_timestamps_are_resampled():
    (_, regular), = extract_imu_features(*_imu(freq=7.0))
    (_, jittered), = extract_imu_features(*_imu(freq=7.0, jitter=0.5))
    np.testing.assert_allclose(_bands(jittered), _bands(regular), atol=0.02)


def test_band_energies_parseval():
    rate = 100.0
    x = np.random.default_rng(0).standard_normal(4000)
    e = band_energies(x, rate, (0.0, 10.0, 25.0, 50.0))
    assert e.sum() == pytest.approx(x.var(), rel=0.05)  # bands cover the whole spectrum
    np.testing.assert_allclose(e / e.sum(), [0.2, 0.3, 0.5], atol=0.03)  # white noise: flat


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.arange(5) / 100, np.zeros((5, 3)), np.zeros((5, 3))), "at least 8"),
        ((np.arange(20) / 100, np.zeros((20, 2)), np.zeros((20, 3))), r"accel must have shape \(N, 3\)"),
        ((np.arange(20) / 100, np.zeros((20, 3)), np.zeros((19, 3))), "gyro has 19 samples"),
        ((np.r_[0.0, 0.01, 0.01, np.arange(3, 20) / 100], np.zeros((20, 3)), np.zeros((20, 3))), "duplicate"),
        ((np.arange(20)[::-1] / 100, np.zeros((20, 3)), np.zeros((20, 3))), "strictly increasing"),
        ((np.arange(20) / 100, np.full((20, 3), np.nan), np.zeros((20, 3))), "accel contains 60 NaN"),
    ],
)
def test_bad_imu_raises(args, match):
    with pytest.raises(DataError, match=match):
        extract_imu_features(*args)


def test_slip_ratio_and_guard():
    assert slip_ratio(1.0, 0.8) == pytest.approx(0.2)
    assert slip_ratio(-1.0, -0.8) == pytest.approx(0.2)  # reversing
    s = slip_ratio(np.array([0.0, 1e-4, -0.01, 0.05]), np.array([0.3, 0.3, 0.0, 0.05]))
    assert np.all(np.isfinite(s))
    np.testing.assert_allclose(s, [0.0, 0.0, 0.0, 0.0])  # wheels (nearly) stopped: 0; equal speeds: 0
    assert slip_ratio(0.5, 2.0) == -1.0 and slip_ratio(0.5, -1.0) == 1.0  # clipped


def test_odometry_features():
    t = np.arange(40) / 40.0  # 40 Hz, resampled to 30 Hz
    (name, v), = extract_odometry_features(t, np.ones(40), np.full(40, 0.8))
    f = dict(zip(ODOMETRY_FEATURES, v))
    assert name == "odometry" and v.shape == (len(ODOMETRY_FEATURES),)
    assert f["wheel_mean"] == pytest.approx(1.0) and f["body_mean"] == pytest.approx(0.8)
    assert f["slip_mean"] == pytest.approx(0.2) and f["slip_std"] == pytest.approx(0.0, abs=1e-12)
    assert f["command_error_mean"] == 0.0
    (_, vc), = extract_odometry_features(t, np.ones(40), np.full(40, 0.8), commanded_speed=np.full(40, 1.1))
    assert dict(zip(ODOMETRY_FEATURES, vc))["command_error_mean"] == pytest.approx(0.3)
    (_, v0), = extract_odometry_features(t, np.zeros(40), np.zeros(40))  # standing still
    assert np.all(np.isfinite(v0)) and v0[4] == 0.0


def test_odometry_resampled_in_time_not_by_sample():
    # Dense samples during a fast second half must not outweigh a slow first half.
    t = np.r_[np.linspace(0, 1, 5, endpoint=False), np.linspace(1, 2, 50)]
    wheel = np.where(t < 1, 0.5, 1.5)
    (_, v), = extract_odometry_features(t, wheel, wheel)
    assert v[0] == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.arange(20) / 30, np.ones(20), np.ones(19)), "body_speed has 19 samples"),
        ((np.arange(20) / 30, np.ones((20, 2)), np.ones(20)), r"wheel_speed must be 1-D"),
        ((np.arange(20) / 30, np.ones(20), np.ones(20), np.ones(3)), "commanded_speed has 3"),
        ((np.zeros(20), np.ones(20), np.ones(20)), "duplicate"),
    ],
)
def test_bad_odometry_raises(args, match):
    with pytest.raises(DataError, match=match):
        extract_odometry_features(*args)
