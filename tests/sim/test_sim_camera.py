"""RGB-D rendering: geometry against closed forms on flat ground, noise, point-cloud frame."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from convexterrain import sim
from convexterrain.sim.camera import DEPTH_RANGE, MOUNT_HEIGHT, MOUNT_PITCH_DEG, MOUNT_X, Camera, rotation_zyx
from convexterrain.sim.heightfield import make_heightfield

FLAT = dataclasses.replace(sim.TERRAINS["concrete"], rms_height=1e-6, slope_deg=(0.0, 0.0), undulation=0.0,
                           albedo_contrast=0.0)


@pytest.fixture(scope="module")
def flat():
    hf = make_heightfield(FLAT, np.random.default_rng(0), length=10.0)
    rad = hf.radiance(np.array([0.0, 0.0, 1.0]), 1.0, FLAT.ambient)
    return hf, rad


def test_rotation_is_proper():
    R = rotation_zyx(0.1, -0.2, 0.7)
    assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    # ROS convention: positive pitch turns the nose (x axis) down.
    assert (rotation_zyx(0.0, 0.3, 0.0) @ [1, 0, 0])[2] < 0


def test_flat_ground_depth_matches_closed_form(flat):
    hf, rad = flat
    cam = Camera(96, 72)
    fr = cam.render(hf, rad, (2.0, 0.0, 0.0, 0.0, 0.0, 0.0), np.random.default_rng(1), (0.7, 0.7, 0.7))
    # Ray (u, v, 1) in the camera frame meets z = 0: depth = h / (v cos a + sin a) (a = pitch down).
    a = np.radians(MOUNT_PITCH_DEG)
    exact = MOUNT_HEIGHT / (cam.v * np.cos(a) + np.sin(a))
    valid = fr.depth > 0
    assert valid.mean() > 0.95
    err = fr.depth[valid] - exact[valid]
    sigma = 0.0012 + 0.0019 * (exact[valid] - 0.4) ** 2
    assert np.abs(err / sigma).mean() < 1.2  # noise at the documented level, no bias
    assert abs(np.mean(err / sigma)) < 0.2
    assert fr.depth[valid].min() >= DEPTH_RANGE[0] and fr.depth.max() <= DEPTH_RANGE[1]


def test_point_cloud_in_robot_frame(flat):
    hf, rad = flat
    cam = Camera(96, 72)
    fr = cam.render(hf, rad, (2.0, 0.0, 0.0, 0.0, 0.0, 0.7), np.random.default_rng(1), (0.7, 0.7, 0.7))
    p = fr.points
    assert p.shape == (int((fr.depth > 0).sum()), 3) and p.dtype == np.float32
    assert np.abs(p[:, 2]).max() < 0.03  # flat ground is z = 0 in the robot frame, whatever the yaw
    assert p[:, 0].min() > MOUNT_X and abs(np.median(p[:, 1])) < 0.05  # ahead, centred
    # y is to the left: the left image half (u < 0) has positive y.
    left = cam.u[fr.depth > 0] < 0
    assert p[left, 1].mean() > 0 > p[~left, 1].mean()


def test_a_bump_comes_closer(flat):
    hf, rad = flat
    bumped = dataclasses.replace(hf, height=hf.height.copy())
    j = int((3.0 - hf.x0) / hf.cell)
    i = int((0.0 - hf.y0) / hf.cell)
    bumped.height[i - 10:i + 10, j - 10:j + 10] += 0.15
    cam = Camera(96, 72)
    pose = (2.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    d0 = cam.render(hf, rad, pose, np.random.default_rng(1), (0.7, 0.7, 0.7)).depth
    fr = cam.render(bumped, rad, pose, np.random.default_rng(1), (0.7, 0.7, 0.7))
    changed = np.abs(fr.depth - d0) > 0.05
    assert changed.sum() > 10 and np.all(fr.depth[changed] < d0[changed])  # occluder in front
    assert fr.points[:, 2].max() > 0.12


def test_rgb_shading_and_noise(flat):
    hf, _ = flat
    cam = Camera(64, 64)
    bright = cam.render(hf, hf.radiance(np.array([0.0, 0.0, 1.0]), 1.0, 0.3), (1.0, 0, 0, 0, 0, 0),
                        np.random.default_rng(1), (0.7, 0.7, 0.7)).rgb
    dim = cam.render(hf, hf.radiance(np.array([0.0, 0.0, 1.0]), 0.5, 0.3), (1.0, 0, 0, 0, 0, 0),
                     np.random.default_rng(1), (0.7, 0.7, 0.7)).rgb
    low = cam.render(hf, hf.radiance(np.array([0.0, 0.94, 0.34]), 1.0, 0.3), (1.0, 0, 0, 0, 0, 0),
                     np.random.default_rng(1), (0.7, 0.7, 0.7)).rgb
    assert bright.dtype == np.uint8 and bright.shape == (64, 64, 3)
    assert bright.mean() > dim.mean() + 20  # irradiance
    assert bright.mean() > low.mean() + 10  # Lambert: a low sun lights flat ground less
    assert bright.std() > 0  # sensor noise
