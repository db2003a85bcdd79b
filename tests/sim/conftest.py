"""Shared small simulations (module-independent, cached per session to keep the suite fast)."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain import sim
from convexterrain.sim.run import run_seed

SMALL = {"width": 96, "height": 72}


@pytest.fixture(scope="session")
def runs():
    """Two streams-only runs per terrain, keyed by terrain name (seeds as in a dataset)."""
    return {name: [sim.simulate_run(name, run_seed(11, name, j), **SMALL) for j in range(2)]
            for name in ("concrete", "mud", "pebble", "rock")}


def usable(run) -> np.ndarray:
    """Frames with a full second of streams before them (as the dataset uses)."""
    return run.frame_times >= 1.0
