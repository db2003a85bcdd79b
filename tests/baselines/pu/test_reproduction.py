"""``convexterrain reproduce pu --quick``: runs end to end and writes its results and figures."""

from __future__ import annotations

import json

import numpy as np

from convexterrain.cli import main
from convexterrain.features.lidar_cells import ABLATIONS


def test_quick_reproduction_writes_consistent_results(tmp_path, capsys):
    out = tmp_path / "pu"
    assert main(["reproduce", "pu", "--quick", "--quiet", "--out", str(out)]) == 0
    for name in ("results.json", "measures.csv", "maps.npz", "table1.md", "fig6.png", "fig4_forest_robot1.png",
                 "fig5_campus_robot2.png"):
        assert (out / name).stat().st_size > 0, name
    res = json.loads((out / "results.json").read_text())
    man = res["manifest"]
    assert man["quick"] and man["seed"] == 0 and "numpy" in man["versions"] and man["parameters"]["d_M"] == 20.0
    for robot, n_tests in (("robot1", 2), ("robot2", 1)):
        r = res["experiments"][robot]["results"]
        assert set(r) == {f"{c}/{a}" for c in ("PNB", "POS") for a in ABLATIONS}
        for entry in r.values():
            assert len(entry["tracks"]) == n_tests and entry["terrain_models"] >= 1
            tot = entry["combined"]
            # The combined counts are the sums over the tracks; the measures follow from them.
            for k in ("tp", "fp", "tn", "fn", "ignored"):
                assert tot[k] == sum(t[k] for t in entry["tracks"].values())
            if tot["tp"] + tot["fn"]:
                assert np.isclose(tot["recall"], tot["tp"] / (tot["tp"] + tot["fn"]))
    assert "Precision" in (out / "table1.md").read_text()
    assert "robot2,PNB,Full,campus" in capsys.readouterr().out
