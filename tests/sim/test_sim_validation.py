"""Bad input is refused with a DataError that says what is wrong."""

from __future__ import annotations

import pytest

from convexterrain import DataError, repro, sim

from .conftest import SMALL


@pytest.mark.parametrize("kwargs, match", [
    ({"terrains": ["concrete", "sand"]}, "unknown terrain 'sand'"),
    ({"terrains": []}, "terrains is empty"),
    ({"terrains": "rock"}, "sequence"),
    ({"terrains": ["rock", "rock"]}, "duplicate"),
    ({"runs_per_terrain": 0}, "runs_per_terrain must be at least 1"),
    ({"runs_per_terrain": 1.5}, "runs_per_terrain must be an integer"),
    ({"width": 32}, "width = 32 is below the minimum resolution of 64"),
    ({"height": 63}, "height = 63 is below the minimum resolution of 64"),
    ({"n_instances": 100000}, "usable frames"),
    ({"n_instances": 3}, "n_instances must be at least 5"),
    ({"seed": -1}, "seed must be at least 0"),
    ({"n_jobs": 0}, "n_jobs must be at least 1"),
])
def test_simulate_dataset_refuses(kwargs, match):
    args = {"runs_per_terrain": 1, "n_instances": 10, "progress": False, **SMALL, **kwargs}
    with pytest.raises(DataError, match=match):
        repro.simulate_dataset(**args)


@pytest.mark.parametrize("kwargs, match", [
    ({"terrain": "lava"}, "unknown terrain"),
    ({"terrain": 3}, "terrain must be a name"),
    ({"seed": -2}, "seed must be a non-negative int"),
    ({"seed": "x"}, "seed must be"),
    ({"duration": 0.5}, "duration must be between 1 and 60"),
    ({"width": 10}, "below the minimum resolution"),
    ({"keep_frames": [0, 10000]}, "keep_frames must lie in"),
    ({"keep_frames": [[1]]}, "keep_frames must be"),
])
def test_simulate_run_refuses(kwargs, match):
    args = {"terrain": "concrete", "seed": 0, "duration": 2.0, **SMALL, **kwargs}
    with pytest.raises(DataError, match=match):
        sim.simulate_run(**args)


def test_render_index_out_of_range():
    run = sim.simulate_run("concrete", 0, duration=2.0, **SMALL)
    with pytest.raises(DataError, match="out of range"):
        run.render(run.n_frames)
    fr = run.render(run.n_frames - 1)
    assert fr.rgb.shape == (SMALL["height"], SMALL["width"], 3)
