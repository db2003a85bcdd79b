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


RUNS_HEADER = "protocol,fold,held_out,method,run,terrain,rmse,er_percent\n"


def test_tral_runs_boxes_hold_the_file_and_the_paper(tmp_path):
    runs = tmp_path / "runs.csv"
    runs.write_text(RUNS_HEADER + "familiar,0,,LfD,1,grass,0.1,5.0\nfamiliar,0,,LfD,2,grass,0.3,7.0\n"
                    "familiar,0,,TRAL,1,grass,0.05,2.0\nunfamiliar,0,grass,TRAL,1,grass,0.5,20.0\n")
    (tmp_path / "paper_numbers.csv").write_text(
        "table,protocol,method,paper_label,rmse_mean,rmse_std,er_percent_mean,er_percent_std\n"
        "Table I,familiar,LfD,LfD [59],0.39,0.2,21.35,10.16\n")
    assert detect_kind(runs) == "tral-runs"
    png, drawn = plot_results(runs)
    assert png.name == "runs.png" and png.read_bytes()[:8] == PNG
    assert drawn["protocols"] == ["familiar", "unfamiliar"] and drawn["methods"]["familiar"] == ["LfD", "TRAL"]
    assert drawn["scores"]["familiar"]["LfD"] == {"rmse": [0.1, 0.3], "er_percent": [5.0, 7.0]}
    assert drawn["paper"] == {("familiar", "LfD"): (0.39, 0.2, 21.35, 10.16)}
    runs.write_text(RUNS_HEADER + "familiar,0,,LfD,1,grass,nan,5.0\n")
    with pytest.raises(DataError, match="rmse is nan"):
        plot_results(runs)


def test_pu_maps_show_each_classifier_decision(tmp_path):
    ij = np.array([[0, 0], [0, 1], [1, 0], [3, 2]])
    path = tmp_path / "maps.npz"
    np.savez(path, r_ij=ij, r_truth=np.array([True, True, False, False]), r_labelled=np.ones(4, bool),
             r_PNB=np.array([0.9, 0.2, 0.1, 0.0]))
    assert detect_kind(path) == "pu-maps"
    png, drawn = plot_results(path)
    assert png.read_bytes()[:8] == PNG
    assert drawn["traversable_fraction"] == {"r": {"truth": 0.5, "PNB": 0.25}}
    np.savez(path, r_ij=ij, r_truth=np.ones(4, bool), r_PNB=np.array([0.9, 1.5, 0.1, 0.0]))
    with pytest.raises(DataError, match="outside"):
        plot_results(path)
    np.savez(path, r_ij=np.array([[0, 0], [10**7, 0]]), r_truth=np.ones(2, bool))
    with pytest.raises(DataError, match="spans"):
        plot_results(path)


def test_rtile_paths_and_prediction_map(tmp_path):
    import json

    from convexterrain.repro.rtile import TEST3_AREA, layout

    lay = layout()
    x0, x1, y0, y1 = lay["test3"]["map_extent"]
    assert x0 <= TEST3_AREA[0] and x1 >= TEST3_AREA[1] and y0 <= TEST3_AREA[2] and y1 >= TEST3_AREA[3]
    run = {"path": [[0, 0], [1, 0.5]], "prediction_map": [[0.1, -0.2, 0.0], [0.3, 0.0, 0.0]]}
    doc = {"test3": {"default": [{"path": [[0, 0], [1, 0]]}], "rtile": [run, run]},
           "test4": {"default": [], "rtile": [run]}, "layout": lay}
    path = tmp_path / "results.json"
    path.write_text(json.dumps(doc))
    png, drawn = plot_results(path)
    assert png.read_bytes()[:8] == PNG
    assert drawn["paths"] == {"test3": {"default": 1, "rtile": 2}, "test4": {"default": 0, "rtile": 1}}
    assert drawn["map_shape"] == {"test3": (2, 3), "test4": (2, 3)}
    doc["test3"]["rtile"][0] = {"path": [[0, 0, 0]]}
    path.write_text(json.dumps(doc))
    with pytest.raises(DataError, match="positions"):
        plot_results(path)


@pytest.mark.parametrize("name, text", [("x.json", '{"a": 1}'), ("x.json", "{"), ("x.npz", "not a zip")])
def test_unknown_json_and_npz_are_refused(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(DataError):
        plot_results(p)


def test_wrong_kind_is_one_clear_error(tmp_path):
    p = tmp_path / "p.csv"
    p.write_text("row,run_id,terrain,v\n0,0,grass,1.0\n")
    with pytest.raises(DataError, match="not valid JSON"):
        plot_results(p, kind="rtile")
    with pytest.raises(DataError, match="cannot draw it as 'tral-runs'"):
        plot_results(p, kind="tral-runs")


def test_committed_reproduction_results_are_recognised():
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "paper_repro"
    assert detect_kind(root / "tral" / "results" / "runs.csv") == "tral-runs"
    assert detect_kind(root / "pu" / "results" / "maps.npz") == "pu-maps"
    assert detect_kind(root / "rtile" / "results" / "results.json") == "rtile"
