"""Simulator parameters of the difficulty sweep: defaults change nothing, each knob its own physics."""

import hashlib
import platform

import cv2
import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.repro.terrain_dataset import plan_runs, simulate_dataset
from convexterrain.repro.tral_difficulty import LEVELS
from convexterrain.repro.tral_protocol import unfamiliar_splits
from convexterrain.repro.tral_sweep import without_held_out_patches
from convexterrain.sim.conditions import SensingConditions, spread_range
from convexterrain.sim.run import run_seed, simulate_run
from convexterrain.sim.terrain import MixedTerrain

TINY = {"runs_per_terrain": 1, "width": 64, "height": 64, "n_instances": 4, "progress": False,
        "terrains": ["concrete", "rock"]}
# sha256 of (X, Y, terrain, run_ids) of simulate_dataset(**TINY), computed with the simulator as it
# was before SensingConditions existed (commit d82ff71), with these exact numpy / OpenCV versions
# on x86_64 (floating point of other builds may differ in the last bit).
BEFORE = ("ca5e49d79ccbc0bf0de1e564920455f402a439db8b8bd264de6cbc4b1279797a", "2.4.6", "4.14.0")
# For other builds, where the last bits may differ: X projected on a fixed direction, Σ|X| and Y,
# recorded from the same data on the build above (where the digest test proves it equals the
# data before the parameters), compared to 1e-8 relative.
BEFORE_X_PROJECTED = (-10.402157601365683, -8.382533921880185, -8.128762537034323, -4.895681661954186)
BEFORE_ABS_X = 333.3174026307962
BEFORE_Y = (1.2409810894565079, -0.014213465868466535, 1.5060418258333477, -0.03687824957518011,
            0.28748281774319806, 0.0012308873453864924, 0.6956262384078427, 0.06270339559230187)


def _digest(ds):
    h = hashlib.sha256()
    for a in (ds.X, ds.Y, ds.terrain, ds.run_ids):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


@pytest.fixture(scope="module")
def tiny_default():
    return simulate_dataset(**TINY)


def test_default_conditions_give_the_same_bytes(tiny_default):
    explicit = simulate_dataset(**TINY, conditions=SensingConditions())
    assert _digest(explicit) == _digest(tiny_default) and explicit.meta == tiny_default.meta
    assert "conditions" not in tiny_default.meta


def test_default_dataset_is_the_one_before_the_parameters(tiny_default):
    digest, np_version, cv_version = BEFORE
    if (np.__version__, cv2.__version__, platform.machine()) == (np_version, cv_version, "x86_64"):
        assert _digest(tiny_default) == digest  # bit for bit on the build the digest was recorded with
    X = tiny_default.X
    direction = np.random.default_rng(0).standard_normal(X.shape[1])
    np.testing.assert_allclose(X @ direction, BEFORE_X_PROJECTED, rtol=1e-8)
    np.testing.assert_allclose(np.abs(X).sum(), BEFORE_ABS_X, rtol=1e-8)
    np.testing.assert_allclose(tiny_default.Y.ravel(), BEFORE_Y, rtol=1e-8)
    assert tiny_default.terrain.tolist() == [0, 0, 1, 1] and tiny_default.run_ids.tolist() == [0, 0, 1, 1]


@pytest.fixture(scope="module")
def grass_runs():
    """One grass run (one frame rendered) under the default and under each knob turned alone."""
    ss = run_seed(0, "grass", 0)

    def run(conditions=None):
        return simulate_run("grass", ss, width=64, height=64, keep_frames=[40], conditions=conditions)

    ones = SensingConditions(camera_noise=1.0, illumination_spread=1.0, mixed_share=0.0, imu_noise=1.0)
    return {"base": run(), "ones": run(ones), "camera": run(SensingConditions(camera_noise=4.0)),
            "imu": run(SensingConditions(imu_noise=4.0)), "light": run(SensingConditions(illumination_spread=2.5))}


def test_multipliers_of_one_leave_a_run_untouched(grass_runs):
    a, b = grass_runs["base"], grass_runs["ones"]
    assert np.array_equal(a.streams["imu"][1], b.streams["imu"][1])
    assert np.array_equal(a.frames[0].rgb, b.frames[0].rgb) and np.array_equal(a.frames[0].depth, b.frames[0].depth)


def test_camera_noise_scales_the_camera_noise_only(grass_runs):
    base, cam = grass_runs["base"], grass_runs["camera"]
    assert np.array_equal(cam.streams["imu"][1], base.streams["imu"][1])
    assert np.array_equal(cam.controls, base.controls)
    # Same draws, 4x the standard deviation: the difference is 3x the default axial noise.
    valid = (cam.frames[0].depth > 0) & (base.frames[0].depth > 0)
    z = base.frames[0].depth[valid]
    ratio = (cam.frames[0].depth[valid] - z) / (0.0012 + 0.0019 * (z - 0.4) ** 2)
    assert 2.7 < np.std(ratio) < 3.3
    assert np.mean(np.abs(cam.frames[0].rgb.astype(float) - base.frames[0].rgb)) > 1.0


def test_imu_noise_scales_the_imu_white_noise_only(grass_runs):
    base, imu = grass_runs["base"], grass_runs["imu"]
    assert np.array_equal(imu.frames[0].rgb, base.frames[0].rgb)
    diff = imu.streams["imu"][1] - base.streams["imu"][1]  # (4 - 1) x the default white noise
    assert np.std(diff[:, 3:]) == pytest.approx(3 * 0.004, rel=0.1)  # gyroscope, 0.004 rad/s
    assert np.all(np.std(diff[:, :3], axis=0) > 3 * 0.04 * 0.9)  # accelerometer, 0.04 + 0.03 |v|


def test_illumination_spread_changes_the_light_only(grass_runs):
    base, light = grass_runs["base"], grass_runs["light"]
    assert np.array_equal(light.streams["imu"][1], base.streams["imu"][1])
    assert not np.array_equal(light.frames[0].rgb, base.frames[0].rgb)


def test_spread_range():
    assert spread_range(0.75, 1.15, 1) == (0.75, 1.15)
    assert spread_range(0.75, 1.15, 2.5) == pytest.approx((0.45, 1.45))
    with pytest.raises(DataError, match="zero"):
        spread_range(0.75, 1.15, 10)


def test_mixed_runs_keep_their_label_and_never_mix_indoors():
    params, tasks, labels, _ = plan_runs(runs_per_terrain=20, n_instances=400, width=64, height=64,
                                         conditions=SensingConditions(mixed_share=0.6))
    names = [p.name for p in params]
    mixed = [(t[0], lab[0]) for t, lab in zip(tasks, labels) if isinstance(t[0], MixedTerrain)]
    assert 0.4 * 80 < len(mixed) < 0.8 * 80  # about 60 % of the 80 outdoor runs
    for ground, label in mixed:
        assert names[label] == ground.a.name != "concrete" and ground.b.name not in ("concrete", ground.a.name)
        assert ground.fraction == 0.3
    _, plain, plain_labels, _ = plan_runs(runs_per_terrain=20, n_instances=400, width=64, height=64)
    assert all(len(t) == 5 for t in plain) and [x.tolist() for x in plain_labels] == [x.tolist() for x in labels]


def test_bad_conditions_are_data_errors():
    with pytest.raises(DataError, match="mixed_share"):
        SensingConditions(mixed_share=1.5)
    with pytest.raises(DataError, match="camera_noise"):
        SensingConditions(camera_noise=-1.0)
    with pytest.raises(DataError, match="conditions"):
        simulate_dataset(**TINY, conditions={"camera_noise": 2})


def test_sweep_levels_start_at_the_default_and_get_harder():
    assert LEVELS[0].is_default
    for field in ("camera_noise", "illumination_spread", "mixed_share", "imu_noise"):
        values = [getattr(c, field) for c in LEVELS]
        assert values == sorted(values) and values[-1] > values[0]


def test_unfamiliar_training_drops_runs_with_patches_of_the_held_out_terrain(runs_dataset):
    ds = runs_dataset
    ds.meta["mixed_runs"] = {"0": "t1", "5": "t2"}  # run 0 (t0) crosses t1 patches, run 5 (t1) t2 patches
    try:
        split = unfamiliar_splits(ds)[1]  # t1 held out
        fixed = without_held_out_patches(ds, split)
        assert not np.any(fixed.train & (ds.run_ids == 0)) and np.any(split.train & (ds.run_ids == 0))
        assert np.array_equal(fixed.train | (ds.run_ids == 0), split.train)
        assert np.array_equal(fixed.test, split.test)
    finally:
        ds.meta.pop("mixed_runs")
