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
    assert "not implemented" in fits["fast"]["error"]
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
