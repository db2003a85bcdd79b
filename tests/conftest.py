"""Shared fixtures: small generated TRAL instances."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import settings

from convexterrain import TerrainDataset
from convexterrain.data.synthetic import make_tral_instance

# CI draws a fixed sequence of examples, so a submission's verdict does not depend on the
# draw; elsewhere hypothesis explores at random (and remembers failures in its database).
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture
def small():
    """n=120, 4 modalities (2 informative), c=3, r=2, raw (uncentred) arrays."""
    ds = make_tral_instance(n=120, modality_sizes=(4, 3, 5, 2), n_classes=3, n_controls=2, seed=1)
    return ds.X, ds.Y, ds.Z, ds.modality_sizes


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


# ----------------------------------------------- terrain runs (TRAL baselines and protocols)
def make_runs_dataset(n_terrains: int = 4, runs: int = 4, length: int = 12, sizes: tuple[int, ...] = (3, 4, 2),
                      separation: float = 6.0, seed: int = 0) -> TerrainDataset:
    """Runs of one terrain each; the first modality carries the terrain, controls depend on it."""
    rng = np.random.default_rng(seed)
    d = sum(sizes)
    centres = np.zeros((n_terrains, d))
    centres[:, : sizes[0]] = separation * rng.standard_normal((n_terrains, sizes[0]))
    speed = np.linspace(1.5, 0.4, n_terrains)
    X, Y, terrain, run_ids = [], [], [], []
    for t in range(n_terrains):
        for k in range(runs):
            X.append(centres[t] + rng.standard_normal((length, d)))
            Y.append(np.column_stack([speed[t] + 0.02 * rng.standard_normal(length),
                                      0.05 * rng.standard_normal(length)]))
            terrain += [t] * length
            run_ids += [t * runs + k] * length
    return TerrainDataset(X=np.vstack(X), Y=np.vstack(Y), terrain=np.array(terrain),
                          terrain_names=tuple(f"t{t}" for t in range(n_terrains)),
                          modalities=tuple((f"m{j}", s) for j, s in enumerate(sizes)), run_ids=np.array(run_ids))


@pytest.fixture(scope="session")
def runs_dataset() -> TerrainDataset:
    return make_runs_dataset()
