"""A small simulated dataset shared by the dataset-builder tests."""

from __future__ import annotations

import pytest

from convexterrain import repro

SMALL = {"width": 96, "height": 72}


@pytest.fixture(scope="session")
def small_dataset():
    """A dataset of one run per terrain, 40 instances."""
    return repro.simulate_dataset(runs_per_terrain=1, seed=5, n_instances=40, progress=False, **SMALL)
