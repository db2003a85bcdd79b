"""The physics responds to the ground and the speed, never to the label (TRAL paper Sec. V-A)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from convexterrain import sim
from convexterrain.sim.heightfield import make_heightfield
from convexterrain.sim.run import run_seed
from convexterrain.sim.vehicle import battery_voltage, ride

from .conftest import SMALL, usable


def accel_z_var(run) -> float:
    t, v = run.streams["imu"]
    return float(v[t >= 1.0, 2].var())


def test_rough_terrain_vibrates_more(runs):
    smooth = max(accel_z_var(r) for r in runs["concrete"])
    for name in ("pebble", "rock"):
        assert min(accel_z_var(r) for r in runs[name]) > 5 * smooth, name


def test_rough_terrain_point_cloud_elevation_variance(runs):
    def z_var(run):
        return np.mean([run.render(i).points[:, 2].var() for i in (60, 150, 240)])

    assert z_var(runs["rock"][0]) > 10 * z_var(runs["concrete"][0])


def test_mud_slips_more_than_concrete(runs):
    def slip(run):
        sel = usable(run)
        return run.truth["slip"][sel].mean()

    def odometry_slip(run):
        t, od = run.streams["odometry"]
        wheel, body = od[:, :2].mean(axis=1), od[:, 2]
        sel = (t > 1.0) & (wheel > 0.1)
        return np.mean(1 - body[sel] / wheel[sel])

    assert min(slip(r) for r in runs["mud"]) > 3 * max(slip(r) for r in runs["concrete"])
    assert min(odometry_slip(r) for r in runs["mud"]) > 3 * max(odometry_slip(r) for r in runs["concrete"])


def test_expert_slower_and_detours_on_rock(runs):
    def stats(run):
        v, w = run.controls[usable(run)].T
        return v.mean(), w.std()

    concrete = np.array([stats(r) for r in runs["concrete"]])
    rock = np.array([stats(r) for r in runs["rock"]])
    assert rock[:, 0].max() < 0.7 * concrete[:, 0].min()
    assert rock[:, 1].min() > 1.3 * concrete[:, 1].max()


def test_pebble_speed_smoother_than_rock(runs):
    def jerkiness(run):
        v = run.controls[usable(run), 0]
        return np.abs(np.diff(v)).mean() * 30.0, v.std()

    pebble = np.array([jerkiness(r) for r in runs["pebble"]])
    rock = np.array([jerkiness(r) for r in runs["rock"]])
    assert pebble[:, 0].max() < rock[:, 0].min()
    assert pebble[:, 1].max() < rock[:, 1].min()


def test_label_is_not_used():
    """Same parameters under another name: the same run, bit for bit."""
    renamed = dataclasses.replace(sim.TERRAINS["mud"], name="unnamed")
    seed = run_seed(3, "mud", 0)
    a = sim.simulate_run("mud", seed, duration=4.0, **SMALL)
    b = sim.simulate_run(renamed, seed, duration=4.0, **SMALL)
    assert np.array_equal(a.controls, b.controls)
    assert np.array_equal(a.streams["imu"][1], b.streams["imu"][1])


def test_vibration_grows_with_speed_on_the_same_ground():
    hf = make_heightfield(sim.TERRAINS["pebble"], np.random.default_rng(0), length=12.0)

    def az(v):
        t = np.arange(0, 8.0 / v, 1 / 400)
        rd = ride(hf, t, 0.5 + v * t, np.zeros_like(t), np.zeros_like(t))
        return rd.z_accel[400:].var(), np.var(rd.pitch_rate[400:])

    slow, fast = az(0.3), az(1.0)
    assert fast[0] > 3 * slow[0] and fast[1] > 3 * slow[1]


def test_soft_ground_filters_the_ride():
    """Same relief, softer ground: lower vertical acceleration (tyre in series with the ground)."""
    base = dataclasses.replace(sim.TERRAINS["pebble"], softness_variation=0.0)
    hard = make_heightfield(dataclasses.replace(base, sinkage=0.0), np.random.default_rng(0), length=8.0)
    soft = make_heightfield(dataclasses.replace(base, sinkage=0.04), np.random.default_rng(0), length=8.0)
    t = np.arange(0, 8.0, 1 / 400)
    x = 0.5 + 0.8 * t
    a_hard = ride(hard, t, x, np.zeros_like(t), np.zeros_like(t)).z_accel[400:].var()
    a_soft = ride(soft, t, x, np.zeros_like(t), np.zeros_like(t)).z_accel[400:].var()
    assert a_soft < 0.5 * a_hard


def test_battery_sags_with_power(runs):
    t = np.arange(0, 30, 0.01)
    power = np.where((t > 10) & (t < 20), 200.0, 20.0)
    v = battery_voltage(t, power, soc0=0.8)
    before, during, after = v[t < 10][-1], v[(t > 10) & (t < 20)][-1], v[-1]
    # Sag of about P R / V for the extra 180 W through 0.15 ohm at ~27.8 V, and recovery.
    assert before - during == pytest.approx(180 * 0.15 / 27.8, rel=0.15)
    assert after - during > 0.8 * (before - during)
    assert after < before  # the charge drawn does not come back
    assert np.mean([r.resampled["power"].mean() for r in runs["mud"]]) > np.mean(
        [r.resampled["power"].mean() for r in runs["concrete"]])  # soft ground costs power


@pytest.mark.parametrize("name", ["concrete", "rock"])
def test_straight_line_driving(runs, name):
    for run in runs[name]:
        assert np.abs(run.truth["lateral"]).max() < 2.0
        assert np.abs(run.truth["yaw"]).max() < 1.0
