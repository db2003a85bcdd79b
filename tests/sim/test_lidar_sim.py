"""The lidar scene simulator: ray casting, robots' ground truth, the operator (PU paper Sec. V)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from convexterrain import DataError
from convexterrain.sim.lidar import Lidar
from convexterrain.sim.lidar_operator import footprint_cells, plan_path
from convexterrain.sim.lidar_robot import ROBOT1, ROBOT2, traversable_cells
from convexterrain.sim.lidar_scene import Canvas
from convexterrain.sim.lidar_track import record_track
from convexterrain.sim.lidar_worlds import campus_scene


@pytest.fixture(scope="module")
def campus():
    return campus_scene(0)


def flat_canvas(size=(40.0, 40.0)):
    c = Canvas("flat", size, 0.1, np.random.default_rng(0))
    c.surface(np.ones(c.X.shape, bool), "asphalt", firm=True, rel_sd=0.0)
    return c


def test_returns_on_flat_ground_are_where_geometry_puts_them():
    scene = flat_canvas().scene()
    lidar = Lidar(n_beams=32, n_azimuth=64, range_sigma=0.0, remission_sigma=0.0)
    pts, rem = lidar.scan(scene, np.array([20.0, 20.0, 1.3]), np.random.default_rng(0))
    np.testing.assert_allclose(pts[:, 2], 0.0, atol=1e-9)
    r = np.hypot(pts[:, 0] - 20, pts[:, 1] - 20)
    el = lidar.elevations()
    expected = 1.3 / np.tan(-el[el < 0])
    expected = expected[(expected / np.cos(el[el < 0]) <= 20) & (np.hypot(expected, 1.3) >= 1.0)]
    assert np.allclose(np.sort(np.unique(np.round(r, 6))), np.sort(np.round(expected, 6)))
    # Lambertian remission: reflectance times the cosine of the incidence.
    d = (pts - [20, 20, 1.3]) / np.linalg.norm(pts - [20, 20, 1.3], axis=1, keepdims=True)
    np.testing.assert_allclose(rem, 0.10 * np.abs(d[:, 2]), rtol=1e-9)


def test_range_noise_has_the_specified_spread():
    scene = flat_canvas().scene()
    lidar = Lidar(n_beams=32, n_azimuth=256, remission_sigma=0.0)
    o = np.array([20.0, 20.0, 1.3])
    pts, _ = lidar.scan(scene, o, np.random.default_rng(1))
    d = (pts - o) / np.linalg.norm(pts - o, axis=1, keepdims=True)
    true_t = 1.3 / -d[:, 2]
    err = np.linalg.norm(pts - o, axis=1) - true_t
    assert err.std() == pytest.approx(0.02, rel=0.1) and abs(err.mean()) < 0.003


def test_walls_stop_rays_and_grass_returns_inside_its_layer():
    c = flat_canvas()
    c.column(c.box(25.0, 26.0, 0.0, 40.0), 3.0, "wall")
    grass = c.box(0.0, 18.0, 0.0, 40.0)
    c.vegetation(grass, 0.4, 15.0, woody=False)
    scene = c.scene()
    pts, rem = Lidar(n_azimuth=720, range_sigma=0.0).scan(scene, np.array([20.0, 20.0, 1.3]),
                                                          np.random.default_rng(2))
    assert pts[:, 0].max() <= 25.0 + 0.1  # nothing behind the wall
    on_wall = pts[:, 0] > 24.8
    assert on_wall.sum() > 50 and np.all(pts[on_wall, 2] <= 3.0 + 1e-6)
    in_grass = pts[:, 0] < 17.9
    z = pts[in_grass, 2]
    assert z.min() >= -1e-9 and z.max() <= 0.4 + 1e-9
    assert np.mean(z > 0.05) > 0.8  # dense grass: most rays stop in the blades, not on the soil
    assert np.std(z) > 0.04
    # Remission per material: grass (0.52) is brighter than asphalt (0.10) at any incidence.
    asphalt = (pts[:, 0] > 18.1) & (pts[:, 0] < 24.8)
    assert rem[in_grass].mean() > 2 * rem[asphalt].max()


def test_robots_ground_truth_follows_their_limits(campus):
    scene = campus
    r1, r2 = traversable_cells(scene, ROBOT1, 0.5), traversable_cells(scene, ROBOT2, 0.5)
    street, curb, meadow, tree_free_wall = (60, 58), (60, 51), (40, 100), (160, 112)
    assert r1[street] and r2[street]
    assert r1[curb] and not r2[curb]  # 14 cm: Robot1 climbs it, Robot2 does not
    assert r1[meadow] and not r2[meadow]  # tall grass
    assert not r1[tree_free_wall] and not r2[tree_free_wall]  # the building
    assert r2.sum() < r1.sum()
    with pytest.raises(DataError, match="whole multiple"):
        traversable_cells(scene, ROBOT1, 0.25 + 0.03)


def test_operator_drives_only_where_the_robot_can_go(campus):
    scene = campus
    for robot, route in ((ROBOT1, "robot1_train"), (ROBOT2, "robot2_campus")):
        poses = plan_path(scene, robot, scene.routes[route])
        trav = traversable_cells(scene, robot, 0.5)
        cells = np.floor(poses[:, :2] / 0.5).astype(int)
        assert trav[cells[:, 0], cells[:, 1]].all()
        assert np.all(np.hypot(*np.diff(poses[:, :2], axis=0).T) < 0.11)
    # Robot2 is sent to the meadow: the way-point is skipped, the rest is driven.
    poses = plan_path(scene, ROBOT2, [(5, 29), (20, 50), (40, 29)])
    assert np.hypot(*(poses[-1, :2] - [40, 29])) < 1.0 and poses[:, 1].max() < 40
    with pytest.raises(DataError, match="fewer than two"):
        plan_path(scene, ROBOT2, [(20, 50), (25, 48)])


def test_footprint_cells_cover_the_robot():
    poses = np.array([[10.25, 10.25, 0.0]])
    cells = footprint_cells(poses, ROBOT2, 0.5)  # 0.6 m x 0.45 m centred in cell (20, 20)
    assert {tuple(c) for c in cells.tolist()} == {(19, 20), (20, 20), (21, 20)}


def test_a_short_track_is_registered_and_labelled(campus):
    scene = campus
    # Returns on the side of a column lie up to half a step outside its pixel: compare with
    # the surfaces within 0.2 m.
    lo, hi = ndimage.minimum_filter(scene.ground, 5), ndimage.maximum_filter(scene.top, 5)
    tr = record_track(scene, ROBOT1, "robot1_train", Lidar(n_azimuth=128), max_length=2.0, seed=0)
    assert len(tr.points) == 4 and np.allclose(tr.s, [0.5, 1.0, 1.5, 2.0])
    for pts, rem, fp in zip(tr.points, tr.remission, tr.footprint):
        assert pts.shape[1] == 3 and len(rem) == len(pts) and np.all((rem >= 0) & (rem <= 1))
        i, j = (np.clip(np.floor(pts[:, k] / scene.res).astype(int), 0, n - 1) for k, n in enumerate(scene.shape))
        # Registered: world points lie on the scene's surfaces (ground to the top of objects).
        assert np.all(pts[:, 2] >= lo[i, j] - 0.1) and np.all(pts[:, 2] <= hi[i, j] + 0.1)
        assert len(fp) >= 4
    with pytest.raises(DataError, match="no route"):
        record_track(scene, ROBOT1, "moon", max_length=1.0)
