"""Figures are drawn from saved files, and show what the files hold."""

from __future__ import annotations

import numpy as np
import pytest

import convexterrain as ct
from convexterrain import DataError
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.model_io import save_model
from convexterrain.plots import detect_kind, plot_results
from convexterrain.sweep import Grid, read_results, run_sweep

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def fitted():
    ds = make_tral_instance(n=120, modality_sizes=(4, 3, 5, 2), n_classes=3, n_controls=2, seed=1)
    return ds, ct.TRAL(max_iter=30).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)


def test_model_importance_figure(tmp_path, fitted):
    ds, est = fitted
    path = save_model(est, tmp_path / "m.npz", modality_names=ds.modality_names)
    png, drawn = plot_results(path)
    assert png.name == "m.importance.png" and png.read_bytes()[:8] == PNG
    assert drawn["modalities"] == list(ds.modality_names)
    assert np.allclose(drawn["terrain"], est.modality_importance_["terrain"])


def test_sweep_boxes_hold_the_file_values(tmp_path, fitted):
    ds, _ = fitted
    grid = Grid(methods=("tral:mm",), lam1=(0.0, 0.1), lam2=(0.1,), folds=2, seeds=(0, 1), max_iter=10)
    run_sweep(ds, grid, tmp_path / "s.csv", progress=False)
    png, drawn = plot_results(tmp_path / "s.csv")
    rows = read_results(tmp_path / "s.csv")
    for key, values in zip(drawn["groups"], drawn["rmse"]):
        expected = [r["rmse"] for r in rows if (r["method"], r["lam1"], r["lam2"]) == key]
        assert sorted(values) == sorted(expected) and len(values) == 4
    assert png.read_bytes()[:8] == PNG


def test_predictions_and_convergence_files(tmp_path):
    pred = tmp_path / "p.csv"
    pred.write_text("row,run_id,terrain,v,w\n0,0,grass,1.0,0.1\n1,0,mud,0.5,-0.2\n")
    png, drawn = plot_results(pred)
    assert drawn["terrains"] == ["grass", "mud"] and np.array_equal(drawn["values"], [[1.0, 0.1], [0.5, -0.2]])
    conv = tmp_path / "c.csv"
    conv.write_text("problem,lam1,lam2,solver,iteration,time,objective,gap,increase\n"
                    "p,0.1,0.1,mm,0,0.0,2.0,1.0,0\np,0.1,0.1,mm,1,0.1,1.5,0.5,0\n")
    assert detect_kind(conv) == "convergence" and plot_results(conv)[0].read_bytes()[:8] == PNG


def test_unknown_file_is_refused(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("a,b\n1,2\n")
    with pytest.raises(DataError, match="not a results file"):
        plot_results(p)
