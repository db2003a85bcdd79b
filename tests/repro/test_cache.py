"""The cached default dataset: location, reuse, rebuild when missing, corrupt or stale."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from convexterrain import TerrainDataset
from convexterrain.repro import cache
from convexterrain.repro.terrain_dataset import SIM_VERSION


def test_cache_dir_precedence(monkeypatch, tmp_path):
    monkeypatch.setenv("CONVEXTERRAIN_CACHE", str(tmp_path / "own"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_dir() == tmp_path / "own"
    monkeypatch.delenv("CONVEXTERRAIN_CACHE")
    assert cache.cache_dir() == tmp_path / "xdg" / "convexterrain"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache.cache_dir() == Path(tmp_path / "home") / ".cache" / "convexterrain"


def _tiny(seed: int = 0) -> TerrainDataset:
    rng = np.random.default_rng(seed)
    return TerrainDataset(X=rng.standard_normal((4, 3)), Y=rng.standard_normal((4, 2)), terrain=np.array([0, 0, 1, 1]),
                          terrain_names=("a", "b"), modalities=(("m", 3),),
                          meta={"sim_version": SIM_VERSION, "seed": seed})


def test_cached_dataset_builds_once_and_rebuilds_when_needed(tmp_path):
    path = tmp_path / "d.npz"
    calls = []

    def build():
        calls.append(1)
        return _tiny()

    first = cache.cached_dataset(path, {"seed": 0}, build)
    second = cache.cached_dataset(path, {"seed": 0}, build)
    assert len(calls) == 1 and np.array_equal(first.X, second.X)
    path.write_bytes(b"not an npz")  # corrupt
    third = cache.cached_dataset(path, {"seed": 0}, build)
    assert len(calls) == 2 and np.array_equal(third.X, first.X)
    cache.cached_dataset(path, {"seed": 1}, build)  # stale parameters
    assert len(calls) == 3
    path.unlink()  # missing
    cache.cached_dataset(path, {"seed": 0}, build)
    assert len(calls) == 4


def test_default_dataset_uses_the_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("CONVEXTERRAIN_CACHE", str(tmp_path))
    target = tmp_path / f"tral-sim-v{SIM_VERSION}-seed0.npz"
    ds = _tiny()
    ds = TerrainDataset(X=ds.X, Y=ds.Y, terrain=ds.terrain, terrain_names=ds.terrain_names, modalities=ds.modalities,
                        meta={"sim_version": SIM_VERSION, **cache.DEFAULTS})
    ds.save(target)
    monkeypatch.setattr(cache, "simulate_dataset", lambda **kw: (_ for _ in ()).throw(AssertionError("rebuilt")))
    got = cache.default_dataset(progress=False)
    assert np.array_equal(got.X, ds.X)
