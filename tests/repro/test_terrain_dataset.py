"""The simulated dataset: shape, modalities, runs, determinism, round trip (Sec. V-A / V-B)."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain import DataError, features, load_dataset, repro, sim
from convexterrain.repro.terrain_dataset import allocate

from .conftest import SMALL


def test_dataset_structure(small_dataset):
    ds = small_dataset
    assert ds.X.shape[0] == 40 and ds.Y.shape == (40, 2)
    assert ds.modality_names == tuple(features.MODALITIES) and len(ds.modality_names) == 10
    assert ds.modality_sizes == tuple(features.modality_sizes().values())
    assert ds.control_names == ("linear_velocity", "angular_velocity")
    assert ds.terrain_names == tuple(sim.TERRAINS)
    assert np.array_equal(np.bincount(ds.terrain), [8] * 5)
    # One run per terrain: run ids identify runs, and a run has one terrain.
    for r in np.unique(ds.run_ids):
        assert np.unique(ds.terrain[ds.run_ids == r]).size == 1
    assert np.unique(ds.run_ids).size == 5
    assert np.all(np.isfinite(ds.X))
    m = ds.meta
    assert m["seed"] == 5 and m["sim_version"] == repro.SIM_VERSION and m["package_version"]
    assert [t["name"] for t in m["terrains"]] == list(sim.TERRAINS)
    assert len(m["runs"]) == 5 and m["width"] == SMALL["width"]


def test_controls_are_the_expert_at_the_frames(small_dataset):
    ds = small_dataset
    v = ds.Y[:, 0]
    conc, rock = v[ds.terrain == 0].mean(), v[ds.terrain == 4].mean()
    assert conc > rock > 0


def test_save_load_round_trip(small_dataset, tmp_path):
    path = small_dataset.save(tmp_path / "sim.npz")
    back = load_dataset(path)
    for attr in ("X", "Y", "terrain", "run_ids"):
        assert np.array_equal(getattr(back, attr), getattr(small_dataset, attr))
    assert back.modalities == small_dataset.modalities and back.meta == small_dataset.meta
    assert back.control_names == small_dataset.control_names


def _npz_arrays(path):
    with np.load(path, allow_pickle=False) as f:
        return {k: f[k].tobytes() for k in f.files}


def test_same_seed_same_bytes(small_dataset, tmp_path):
    again = repro.simulate_dataset(runs_per_terrain=1, seed=5, n_instances=40, progress=False, n_jobs=2, **SMALL)
    a = _npz_arrays(small_dataset.save(tmp_path / "a.npz"))
    b = _npz_arrays(again.save(tmp_path / "b.npz"))
    assert a == b  # also: a process pool gives the same bytes as one process


def test_runs_do_not_depend_on_the_others_and_seeds_matter(small_dataset):
    """A terrain's rows are the same whatever other terrains are built; another seed changes them."""
    conc = small_dataset.terrain == small_dataset.terrain_names.index("concrete")
    alone = repro.simulate_dataset(runs_per_terrain=1, seed=5, n_instances=8, terrains=["concrete"], progress=False,
                                 **SMALL)
    assert np.array_equal(alone.X, small_dataset.X[conc]) and np.array_equal(alone.Y, small_dataset.Y[conc])
    other = repro.simulate_dataset(runs_per_terrain=1, seed=6, n_instances=8, terrains=["concrete"], progress=False,
                                 **SMALL)
    assert other.X.shape == alone.X.shape
    assert not np.allclose(other.X, alone.X) and not np.allclose(other.Y, alone.Y)


def test_mixed_terrain_in_a_dataset():
    ds = repro.simulate_dataset(runs_per_terrain=1, seed=1, n_instances=6, terrains=["grass+mud", sim.TERRAINS["rock"]],
                              progress=False, **SMALL)
    assert ds.terrain_names == ("grass+mud", "rock") and ds.n_samples == 6


def test_progress_bar_goes_to_stderr(capsys):
    repro.simulate_dataset(runs_per_terrain=1, seed=1, n_instances=2, terrains=["concrete"], progress=True, **SMALL)
    out = capsys.readouterr()
    assert "simulating runs" in out.err and out.out == ""


def test_allocate():
    assert allocate(10, np.array([5, 5, 10])).sum() == 10
    assert allocate(4, np.array([10, 10, 20])).tolist() == [1, 1, 2]
    out = allocate(7, np.array([1, 100, 3]))
    assert out.sum() == 7 and np.all(out <= [1, 100, 3])
    with pytest.raises(DataError):
        allocate(10, np.array([2, 3]))
