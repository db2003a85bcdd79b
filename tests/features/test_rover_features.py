"""RTILE's features: appearance (Eq. 25), softness (Eq. 21), bumpiness (Eqs. 22–24)."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.features.rover import (
    angular_acceleration,
    appearance,
    bumpiness,
    lowpass,
    patch_appearance,
    softness,
    suspension_signal,
)


def test_appearance_eq_25_values_and_brightness_invariance():
    np.testing.assert_allclose(appearance([0.8, 0.4, 0.2]), [0.5, 0.25])
    np.testing.assert_allclose(appearance([0.2, 0.4, 0.8]), [-0.25, -0.5])
    np.testing.assert_allclose(appearance([0.0, 0.0, 0.0]), [0.0, 0.0])
    rgb = np.random.default_rng(0).uniform(0.05, 0.5, (50, 3))
    np.testing.assert_allclose(appearance(rgb), appearance(1.9 * rgb))  # v removes the brightness
    assert np.all(np.abs(appearance(rgb)) <= 1)
    with pytest.raises(DataError):
        appearance(np.ones((4, 2)))


def test_patch_appearance_is_eq_25_of_the_mean_colour():
    rng = np.random.default_rng(1)
    img = rng.uniform(0, 1, (6, 8, 3))
    labels = np.full((6, 8), -1)
    labels[:3, :4] = 0
    labels[3:, 4:] = 1
    labels[0, 7] = 2  # one pixel only
    F, count = patch_appearance(img, labels, 3, min_pixels=2)
    np.testing.assert_array_equal(count, [12, 12, 1])
    np.testing.assert_allclose(F[0], appearance(img[:3, :4].reshape(-1, 3).mean(axis=0)))
    np.testing.assert_allclose(F[1], appearance(img[3:, 4:].reshape(-1, 3).mean(axis=0)))
    assert np.isnan(F[2]).all()


def test_angular_acceleration_and_softness_eq_21():
    dt = 0.02
    t = np.arange(200) * dt
    euler = np.stack([0.5 * 3.0 * t**2, -0.5 * 1.5 * t**2, 0.3 * t], axis=1)  # constant α = (3, −1.5)
    a = angular_acceleration(euler, dt)
    np.testing.assert_allclose(a[2:-2], np.tile([3.0, -1.5], (196, 1)), atol=1e-9)
    np.testing.assert_allclose(softness(a[2:-2]), [3.0, 1.5])
    with pytest.raises(DataError):
        angular_acceleration(euler[:2], dt)


def test_suspension_lowpass_and_bumpiness_eqs_22_to_24():
    np.testing.assert_allclose(suspension_signal([0.2, 0.4], [0.0, 0.1]), [0.1, 0.15])
    x = np.random.default_rng(2).standard_normal(50)
    y = lowpass(x, 0.3)
    ref = [x[0]]
    for v in x[1:]:
        ref.append(0.3 * v + 0.7 * ref[-1])
    np.testing.assert_allclose(y, ref)
    assert bumpiness(np.full(10, 0.3))[0] == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(bumpiness(np.tile([0.1, -0.1], 10)), [0.1])
    with pytest.raises(DataError):
        lowpass(x, 1.5)
