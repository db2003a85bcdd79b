"""Terrain parameters and heightfields (TRAL paper Sec. V-A terrain descriptions)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from convexterrain import DataError, sim
from convexterrain.sim.heightfield import make_heightfield, smoothed, spectral_noise
from convexterrain.sim.terrain import resolve_terrain


def test_terrains_order_and_frozen():
    assert list(sim.TERRAINS) == ["concrete", "grass", "mud", "pebble", "rock"]
    p = sim.TERRAINS["rock"]
    assert isinstance(p, sim.TerrainParams)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.rms_height = 1.0


def test_resolve_and_mix():
    assert resolve_terrain("mud") is sim.TERRAINS["mud"]
    m = resolve_terrain("grass+mud")
    assert isinstance(m, sim.MixedTerrain) and m.name == "grass+mud" and m.fraction == 0.5
    assert sim.mix("rock", "pebble", fraction=0.3).b is sim.TERRAINS["pebble"]
    with pytest.raises(DataError, match="unknown terrain 'sand'"):
        resolve_terrain("sand")
    with pytest.raises(DataError, match="fraction"):
        sim.mix("rock", "mud", fraction=1.5)
    with pytest.raises(DataError, match="hurst"):
        dataclasses.replace(sim.TERRAINS["rock"], hurst=1.5)


def test_spectral_noise_follows_power_law():
    """Spectral synthesis: the log-log slope of the radial spectrum is -(2 + 2H) in the band."""
    rng = np.random.default_rng(0)
    hurst, cell = 0.7, 0.02
    f = spectral_noise(rng, (256, 256), cell, lambda k: np.maximum(k, 1e-9) ** (-(1 + hurst)) * (k > 0.5))
    spec = np.abs(np.fft.fft2(f)) ** 2
    ky, kx = np.meshgrid(np.fft.fftfreq(256, cell), np.fft.fftfreq(256, cell), indexing="ij")
    k = np.hypot(kx, ky).ravel()
    band = (k > 2) & (k < 20)
    slope = np.polyfit(np.log(k[band]), np.log(spec.ravel()[band]), 1)[0]
    assert abs(f.std() - 1) < 1e-6
    assert slope == pytest.approx(-(2 + 2 * hurst), abs=0.15)


def _relief(name: str) -> float:
    hf = make_heightfield(sim.TERRAINS[name], np.random.default_rng(2), length=8.0)
    detail = hf.height - smoothed(hf.height, 0.5, hf.cell)  # remove slope and hills
    return float(detail.std())


def test_relief_ordering():
    r = {name: _relief(name) for name in ("concrete", "grass", "pebble", "rock")}
    assert r["concrete"] < 0.3 * min(r["grass"], r["pebble"], r["rock"])
    assert r["rock"] > r["grass"]


def test_stones_and_cover():
    hf = make_heightfield(sim.TERRAINS["pebble"], np.random.default_rng(3), length=5.0)
    flat = make_heightfield(dataclasses.replace(sim.TERRAINS["pebble"], stone_density=0.0),
                            np.random.default_rng(3), length=5.0)
    assert (hf.height - flat.height).max() > 0.01  # pebbles stand above the ground
    grass = make_heightfield(sim.TERRAINS["grass"], np.random.default_rng(3), length=5.0)
    cover = grass.height - grass.support
    assert cover.min() >= 0 and cover.mean() > 0.005  # blades above the load-bearing ground
    assert np.array_equal(hf.support, hf.height)  # no cover on pebbles
    assert 0 <= grass.albedo.min() and grass.albedo.max() <= 1
    assert grass.albedo[..., 1].mean() > grass.albedo[..., 0].mean()  # green


def test_mixture_has_both_terrains():
    hf = make_heightfield(sim.mix("concrete", "mud", 0.5), np.random.default_rng(4), length=10.0)
    assert hf.mix is not None
    frac = float((hf.mix > 0.5).mean())
    assert 0.3 < frac < 0.7
    sink = hf.sinkage
    assert sink[hf.mix > 0.99].mean() > 10 * sink[hf.mix < 0.01].mean() + 1e-4
    assert hf.param("sinkage", np.array([0.0]), np.array([0.0])).shape == (1,)


def test_heightfield_deterministic():
    a = make_heightfield(sim.TERRAINS["rock"], np.random.default_rng(9), length=4.0)
    b = make_heightfield(sim.TERRAINS["rock"], np.random.default_rng(9), length=4.0)
    c = make_heightfield(sim.TERRAINS["rock"], np.random.default_rng(10), length=4.0)
    assert np.array_equal(a.height, b.height) and np.array_equal(a.albedo, b.albedo)
    assert not np.array_equal(a.height, c.height)
