"""``convexterrain reproduce rtile --quick``: Tests 1, 3 and 4 end to end on the simulated rover."""

from __future__ import annotations

import json

import numpy as np

from convexterrain.cli import main


def test_quick_reproduction_writes_tables_figures_and_manifest(tmp_path, capsys):
    out = tmp_path / "rtile"
    assert main(["reproduce", "rtile", "--quick", "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "Table 3" in printed and "Table 4" in printed and "Table 5" in printed
    for name in ("results.json", "tables.txt", "manifest.json", "fig18_test3_paths.png",
                 "fig19_test3_prediction_map.png", "fig20_test4_paths.png", "fig21_test4_prediction_map.png"):
        assert (out / name).stat().st_size > 0, name
    res = json.loads((out / "results.json").read_text())
    (t1,) = res["test1"]
    assert t1["sequence"] == "ABCD"
    # every appearance row of the table is a distribution over the local classes
    for row in t1["table"]:
        assert abs(sum(row["softness"]) - 100) < 0.2 and abs(sum(row["bumpiness"]) - 100) < 0.2
    # the table is the association counts, normalised per appearance class
    counts = np.array(t1["association"]["softness"])
    for row in t1["table"]:
        k = row["appearance_class"]
        np.testing.assert_allclose(row["softness"], np.round(100 * counts[k] / counts[k].sum(), 1))
    # run A (concrete) and run C (brown carpet) look different from everything else
    runs = [set(row["runs"]) for row in t1["table"]]
    assert {"A"} in runs and {"C"} in runs
    for test in ("test3", "test4"):
        for kind in ("default", "rtile"):
            (r,) = res[test][kind]
            assert all(s["M_dist"] > 3 and s["M_soft"] > 0 for s in r["sections"])
    man = json.loads((out / "manifest.json").read_text())
    assert man["quick"] and man["seed"] == 0 and "numpy" in man["versions"]


def test_transition_cells_of_the_dual_resolution():
    from convexterrain.repro.rtile_agent import transition_cells

    cls = np.array([[1, 1, 2, 2],
                    [1, 0, 2, -1],
                    [1, 0, 1, 1],
                    [0, -1, -1, 0]])
    got = {tuple(c) for c in transition_cells(cls)}
    # (1, 1): neighbours 1 and 2; (2, 1): 0, 1 only -> not; (3, 0): 1 only -> not
    assert got == {(1, 1)}


def test_the_learner_reads_sensors_not_the_world():
    import ast
    from pathlib import Path

    import convexterrain.baselines.rtile as rtile_pkg
    import convexterrain.repro.rtile_agent as agent_mod

    files = [Path(agent_mod.__file__)] + sorted(Path(rtile_pkg.__file__).parent.glob("*.py"))
    for f in files:
        tree = ast.parse(f.read_text())
        names = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
        assert not names & {"world", "terrain_id", "terrains", "reflectance", "ground"}, f.name
