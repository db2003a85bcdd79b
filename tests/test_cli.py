import json
import subprocess
import sys

from convexterrain.cli import main


def test_demo_json_compares_solvers(capsys):
    assert main(["demo", "--json", "--solvers", "paper,mm,fast"]) == 0
    rep = json.loads(capsys.readouterr().out)
    fits = rep["fits"]
    assert fits["mm"]["increases"] == 0 and fits["mm"]["status"] == "converged"
    assert fits["mm"]["objective"] < fits["paper"]["objective"]
    assert fits["fast"]["objective"] <= fits["paper"]["objective"]
    assert abs(sum(fits["mm"]["modality_importance"]["terrain"]) - 1) < 1e-12


def test_demo_table(capsys):
    assert main(["demo", "--solvers", "mm"]) == 0
    out = capsys.readouterr().out
    assert "modality importance" in out and "F(V,U)" in out


def test_missing_dataset_is_a_clean_error(capsys, tmp_path):
    assert main(["fit", "--data", str(tmp_path / "nope.npz")]) == 2
    assert "no dataset" in capsys.readouterr().err


def test_console_entry_point_runs():
    out = subprocess.run(
        [sys.executable, "-m", "convexterrain.cli", "--help"], capture_output=True, text=True, check=True
    )
    assert "simulate" in out.stdout and "verify" in out.stdout


def test_simulate_writes_a_loadable_dataset(tmp_path, capsys):
    from convexterrain import load_dataset

    out = tmp_path / "sim.npz"
    args = ["simulate", "--out", str(out), "--runs", "1", "--seed", "3", "--instances", "10"]
    assert main([*args, "--width", "96", "--height", "72", "--quiet", "--jobs", "1"]) == 0
    ds = load_dataset(out)
    assert ds.n_samples == 10 and len(ds.modalities) == 10 and ds.meta["seed"] == 3
    assert "wrote" in capsys.readouterr().out


def test_simulate_bad_arguments_are_clean_errors(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path / "x.npz"), "--runs", "0", "--quiet"]) == 2
    assert "runs_per_terrain" in capsys.readouterr().err
