"""The rover world and the CRAB rover: geometry of Table 1, the camera, and the physics of the readings."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.features.rover import angular_acceleration, appearance, bumpiness, lowpass, suspension_signal
from convexterrain.sim.rover import Rover, RoverGeometry, SensorNoise
from convexterrain.sim.rover_world import RoverWorld


def test_patches_cover_the_background_in_order():
    w = RoverWorld("concrete", [("grass_carpet", (0, 2, 0, 2)), ("asphalt", (1, 3, 1, 3))])
    names = [w.terrains[i].name for i in w.terrain_id([[0.5, 0.5], [1.5, 1.5], [2.5, 2.5], [5, 5]])]
    assert names == ["grass_carpet", "asphalt", "asphalt", "concrete"]
    with pytest.raises(DataError, match="unknown rover terrain"):
        RoverWorld("lava")
    with pytest.raises(DataError, match="x1 > x0"):
        RoverWorld("concrete", [("asphalt", (2, 1, 0, 1))])


def test_ground_is_deterministic_and_sticks_have_their_height():
    w = RoverWorld("brown_carpet_sticks", seed=4)
    x = np.linspace(0, 2.1, 2101)
    pts = np.stack([x, np.zeros_like(x)], axis=1)
    h1, tau = w.ground(pts)
    h2, _ = RoverWorld("brown_carpet_sticks", seed=4).ground(pts)
    np.testing.assert_array_equal(h1, h2)
    assert h1.max() == pytest.approx(0.024, abs=2e-3)
    on = h1 > 0.02
    runs = np.flatnonzero(np.diff(on.astype(int)) == 1)
    assert len(runs) == 3 and np.allclose(np.diff(x[runs]), 0.70, atol=0.01)  # 70 cm apart
    assert (tau == w.terrains[0].soil_tau).all()


def test_rover_geometry_is_table_1():
    g = RoverGeometry()
    off = g.wheel_offsets
    assert off.shape == (6, 2)
    assert np.ptp(off[:, 0]) == pytest.approx(0.648)
    assert np.ptp(off[:, 1]) + g.wheel_width == pytest.approx(0.773)
    assert (g.wheel_diameter, g.mass, g.speed_autonomous) == (0.196, 37.25, 0.06)


def test_camera_field_of_view_is_43_degrees():
    r = Rover(RoverWorld("concrete"), (0, 0, 0))
    rays = r.camera.rays().reshape(r.camera.height, r.camera.width, 3)
    t = np.radians(r.camera.tilt_deg)
    axis, right = np.array([np.cos(t), 0.0, -np.sin(t)]), np.array([0.0, -1.0, 0.0])
    row = rays[r.camera.height // 2]
    ang = np.degrees(np.arctan2(row @ right, row @ axis))  # horizontal angle in the camera frame
    edge = np.degrees(np.arctan(np.tan(np.radians(21.5)) * (1 - 1 / r.camera.width)))  # pixel centres
    np.testing.assert_allclose([ang.min(), ang.max()], [-edge, edge], atol=1e-9)
    pts = r.ground_points()
    assert (pts[:, 0] > 0.5).all()  # the ground ahead of the rover


def _drive(terrain, v, seed=0, seconds=20.0):
    r = Rover(RoverWorld(terrain, seed=seed), (0.0, 0.2, 0.0), seed=seed)
    r.drive(v, 0.0, seconds)
    return r.streams.arrays()


def test_softer_ground_and_lower_speed_give_smaller_shocks():
    def shock(terrain, v):
        s = _drive(terrain, v)
        return np.abs(angular_acceleration(s["euler"], 0.02)).mean()

    hard, soft, softer = shock("concrete", 0.1), shock("grass_carpet", 0.1), shock("grass_carpet_3", 0.1)
    assert hard > soft > softer
    assert shock("concrete", 0.06) < hard


def test_sticks_raise_the_bumpiness():
    def bump(terrain):
        s = _drive(terrain, 0.1)
        tau = lowpass(suspension_signal(s["mr"][:, 0], s["mr"][:, 1]))
        return bumpiness(tau)[0]

    assert bump("brown_carpet_sticks") > 5 * bump("grass_carpet")


def test_images_change_brightness_not_appearance():
    # without a colour cast, the illumination only scales the image and Eq. (25) removes it
    r = Rover(RoverWorld("grass_carpet", seed=1), (0, 0, 0), seed=3, noise=SensorNoise(colour_cast=0.0))
    img1, _ = r.take_image()
    img2, _ = r.take_image()
    m1, m2 = img1.reshape(-1, 3).mean(axis=0), img2.reshape(-1, 3).mean(axis=0)
    assert abs(m1.sum() - m2.sum()) / m1.sum() > 0.01  # the illumination differs
    np.testing.assert_allclose(appearance(m1), appearance(m2), atol=0.01)
    assert img1.min() >= 0 and img1.max() <= 1
