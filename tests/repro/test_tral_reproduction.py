"""The TRAL reproduction end to end (``--quick``) and its tables and claim verdicts."""

import csv
import json

import numpy as np
import pytest

from convexterrain.cli import main
from convexterrain.repro.tral_claims import ordering_claims, stability_claim
from convexterrain.repro.tral_difficulty import METHODS as SWEEP_METHODS
from convexterrain.repro.tral_difficulty import QUICK_LEVELS
from convexterrain.repro.tral_outputs import summarise, write_csv
from convexterrain.repro.tral_paper import METHODS, TABLES
from convexterrain.repro.tral_reference import reference_rows


def read(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def quick_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("tral")
    assert main(["reproduce", "tral", "--quick", "--quiet", "--out", str(out)]) == 0
    return out


def test_quick_run_writes_every_output(quick_out):
    for name in ("manifest.json", "paper_numbers.csv", "runs.csv", "fits.csv", "importance.csv", "timing.json",
                 "table1.csv", "table1.md", "table2.csv", "table2.md", "fig4.png", "fig5.png", "fig6.png",
                 "claims.md", "claims.json", "paired.csv", "paired.md", "sweep_runs.csv", "sweep.csv",
                 "sweep_paired.csv", "sweep.png"):
        assert (quick_out / name).stat().st_size > 0, name
    manifest = json.loads((quick_out / "manifest.json").read_text())
    assert manifest["quick"] and manifest["tral"]["solver"] == "mm" and "numpy" in manifest["versions"]


def test_tables_are_the_means_of_the_runs_beside_the_paper(quick_out):
    runs = read(quick_out / "runs.csv")
    for table, protocol in (("table1.csv", "familiar"), ("table2.csv", "unfamiliar")):
        rows = {r["method"]: r for r in read(quick_out / table)}
        assert list(rows) == list(METHODS + reference_rows(protocol))
        for m, r in rows.items():
            mine = [float(x["rmse"]) for x in runs if x["protocol"] == protocol and x["method"] == m]
            assert float(r["rmse_mean"]) == pytest.approx(np.mean(mine))
            if m in METHODS:
                assert float(r["paper_rmse_mean"]) == TABLES[protocol][m][0]
                assert float(r["paper_er_percent_mean"]) == TABLES[protocol][m][2]
            else:
                assert r["paper_rmse_mean"] == "" and r["label"].endswith("†")
        assert "not in the paper" in (quick_out / table.replace(".csv", ".md")).read_text()
        assert all("/" in rows[m]["certified_folds"] for m in ("lambda12=0", "lambda1=0", "lambda2=0", "TRAL"))


def test_paired_statistics_are_the_runs_paired(quick_out):
    runs = read(quick_out / "runs.csv")
    pairs = read(quick_out / "paired.csv")
    n_methods = {p: len(METHODS + reference_rows(p)) for p in ("familiar", "unfamiliar")}
    for protocol, k in n_methods.items():
        mine = [r for r in pairs if r["protocol"] == protocol]
        assert len(mine) == k * (k - 1) // 2  # every pair of methods, once
        row = next(r for r in mine if {r["a"], r["b"]} == {"TRAL", "Ridge"})
        mine_runs = [x for x in runs if x["protocol"] == protocol]
        a = {(x["fold"], x["run"]): float(x["rmse"]) for x in mine_runs if x["method"] == row["a"]}
        b = {(x["fold"], x["run"]): float(x["rmse"]) for x in mine_runs if x["method"] == row["b"]}
        assert a.keys() == b.keys() and int(row["n"]) == len(a)
        assert float(row["mean_difference"]) == pytest.approx(np.mean([a[k] - b[k] for k in a]))
        assert float(row["ci_low"]) <= float(row["mean_difference"]) <= float(row["ci_high"])
        assert float(row["p_value"]) <= float(row["p_holm"]) <= 1.0
    assert "Holm" in (quick_out / "paired.md").read_text()


def test_difficulty_sweep_has_its_levels_and_methods(quick_out):
    summary = read(quick_out / "sweep.csv")
    assert {int(r["level"]) for r in summary} == set(QUICK_LEVELS)
    for protocol in ("familiar", "unfamiliar"):
        methods = {r["method"] for r in summary if r["protocol"] == protocol}
        assert methods == {m for m in SWEEP_METHODS if protocol == "familiar" or m != "OracleMean"}
    runs = read(quick_out / "sweep_runs.csv")
    for r in summary:
        mine = [float(x["rmse"]) for x in runs if int(x["level"]) == int(r["level"])
                and x["protocol"] == r["protocol"] and x["method"] == r["method"]]
        assert float(r["rmse_mean"]) == pytest.approx(np.mean(mine))
    manifest = json.loads((quick_out / "manifest.json").read_text())
    assert sorted(int(k) for k in manifest["difficulty_sweep"]["levels"]) == list(QUICK_LEVELS)


def test_unfamiliar_folds_never_trained_on_their_terrain(quick_out):
    fits = [f for f in read(quick_out / "fits.csv") if f["protocol"] == "unfamiliar"]
    runs = read(quick_out / "runs.csv")
    for f in fits:
        tested = {r["terrain"] for r in runs if r["protocol"] == "unfamiliar" and r["fold"] == f["fold"]}
        assert tested == {f["held_out"]}


def test_from_results_redraws_without_refitting(quick_out):
    (quick_out / "fig4.png").unlink()
    assert main(["reproduce", "tral", "--from-results", "--quiet", "--out", str(quick_out)]) == 0
    assert (quick_out / "fig4.png").exists()


def test_ordering_verdicts():
    def table(values):
        return [{"method": m, "rmse_mean": v, "er_percent_mean": v} for m, v in zip(METHODS, values)]

    paper_order = table([7, 6, 5, 4, 3, 2, 1])  # the paper's ranking of Table I, both metrics
    verdicts = {c["claim"]: c["verdict"] for c in ordering_claims({"familiar": paper_order})}
    assert set(verdicts.values()) == {"agrees"}
    swapped = table([7, 6, 5, 4, 3, 0.5, 1])  # λ2 = 0 beats full TRAL
    verdicts = {c["claim"]: c["verdict"] for c in ordering_claims({"familiar": swapped})}
    assert verdicts["Table I: full TRAL has the lowest RMSE"] == "disagrees"
    assert verdicts["Table I: every TRAL variant beats every baseline (RMSE)"] == "agrees"


def test_stability_verdict(tmp_path):
    write_csv(tmp_path / "lambda_sweep.csv", [{"lam": 0.05, "rmse_mean": 0.100}, {"lam": 5.0, "rmse_mean": 0.109},
                                              {"lam": 500.0, "rmse_mean": 0.5}])
    assert stability_claim(tmp_path)["verdict"] == "agrees"  # 9 % inside the interval; 500 is outside
    write_csv(tmp_path / "lambda_sweep.csv", [{"lam": 0.05, "rmse_mean": 0.100}, {"lam": 5.0, "rmse_mean": 0.12}])
    assert stability_claim(tmp_path)["verdict"] == "disagrees"


def test_summarise_std_over_runs():
    runs = [{"protocol": "familiar", "method": "LfD", "rmse": x, "er_percent": 10 * x} for x in (1.0, 2.0, 3.0)]
    fits = [{"protocol": "familiar", "method": "LfD", "train_time_s": 2.0}]
    (row,) = summarise(runs, fits, "familiar")
    assert row["rmse_mean"] == 2.0 and row["rmse_std"] == pytest.approx(1.0)
    assert row["er_percent_std"] == pytest.approx(10.0) and row["train_time_s_mean"] == 2.0
