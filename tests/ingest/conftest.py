"""Small simulated runs and the dataset the direct pipeline makes of them."""

from __future__ import annotations

import pytest

from convexterrain.repro.terrain_dataset import plan_runs, simulate_dataset
from convexterrain.sim.run import simulate_run

PLAN = {"runs_per_terrain": 1, "width": 96, "height": 72, "n_instances": 6, "terrains": ["grass", "mud"]}


@pytest.fixture(scope="session")
def direct():
    """The dataset of ``simulate_dataset`` and the (run, kept frames) it was built from."""
    ds = simulate_dataset(**PLAN, progress=False)
    _, tasks, _, _ = plan_runs(**PLAN)
    runs = [(simulate_run(p, ss, width=w, height=h), keep) for p, ss, w, h, keep in tasks]
    return ds, runs
