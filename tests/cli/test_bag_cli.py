"""The README's bag path: ``simulate --bag`` then ``import-bag`` gives the simulated dataset back."""

from __future__ import annotations

import numpy as np

from convexterrain import load_dataset
from convexterrain.cli import main


def test_simulate_bag_then_import(tmp_path, capsys):
    sim, bag, out = tmp_path / "sim.npz", tmp_path / "sim.bag", tmp_path / "imported.npz"
    assert main(["simulate", "--out", str(sim), "--runs", "1", "--width", "64", "--height", "64", "--instances", "5",
                 "--bag", str(bag), "--quiet", "--jobs", "1"]) == 0
    assert "sim.labels.csv" in capsys.readouterr().out
    assert main(["import-bag", str(bag), "--labels", str(tmp_path / "sim.labels.csv"), "--out", str(out),
                 "--quiet"]) == 0
    a, b = load_dataset(sim), load_dataset(out)
    assert a.modalities == b.modalities and a.terrain_names == b.terrain_names
    np.testing.assert_allclose(b.X, a.X, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(b.Y, a.Y, rtol=1e-7, atol=1e-8)
    assert main(["import-bag", str(bag), "--labels", str(tmp_path / "sim.labels.csv"), "--out", str(out),
                 "--cmd", "/missing", "--quiet"]) == 2
    assert "/missing" in capsys.readouterr().err
