"""``convexterrain bench`` on tiny sizes: rows check agreement and the files are written."""

import json

import numpy as np

from convexterrain import bench
from convexterrain.cli import build_parser


def test_bench_rows_and_files(tmp_path):
    rows = bench.bench_tral(120, 2, 1, slow=False) + bench.bench_predict(2, 1000, 1)
    fast_rows = [r for r in rows if r.method == "fast"]
    assert len(fast_rows) == 2 and all(r.agrees for r in fast_rows)
    assert all(np.isfinite(r.seconds) and r.seconds > 0 for r in rows)
    csv_path, md_path = bench.write(rows, tmp_path, quick=True)
    text = md_path.read_text()
    assert "full TRAL" in text and "Machine:" in text and "| fast |" in text
    assert csv_path.read_text().count("\n") == len(rows) + 1
    manifest = json.loads((tmp_path / "bench_manifest.json").read_text())
    assert manifest["quick"] is True and "numpy" in manifest["versions"]


def test_bench_agreement_flags_a_wrong_answer():
    rows = bench._finish("s", [("ref", 1.0, 10.0, 0.0, ""), ("wrong", 0.5, 10.1, 0.0, "")], "ref")
    assert [r.agrees for r in rows] == [True, False] and rows[1].ratio == 0.5


def test_bench_subcommand_is_registered():
    args = build_parser().parse_args(["bench", "--quick", "--out", "x"])
    assert args.quick and args.out == "x"
