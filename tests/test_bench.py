"""``convexterrain bench --quick`` end to end (the acceptance run of issue 9), and the row logic."""

import json

import numpy as np

from convexterrain import bench
from convexterrain.cli import build_parser, main


def test_bench_quick_runs_and_writes_its_files(tmp_path, capsys):
    # The whole --quick plan through the CLI: exit code 0 means no fast row disagreed.
    assert main(["bench", "--quick", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    text = (tmp_path / "BENCHMARKS.md").read_text()
    for section in ("### Eq. (3)", "### full TRAL, paper λ", "### full TRAL, λ zeroing", "### fit time versus n",
                    "### λ path", "### prediction"):
        assert section in text, section
    # The optional peers are not run by --quick, and the table says so.
    assert "| skglm | — |" in text and "| celer | — |" in text and "skipped by --quick" in text
    rows = (tmp_path / "bench.csv").read_text().splitlines()
    header, body = rows[0].split(","), [r for r in rows[1:] if r]
    assert header[:3] == ["section", "method", "seconds"] and len(body) >= 15
    fast = [r for r in body if ",fast," in r]
    assert len(fast) == 3 and all(",True," in r for r in fast)  # fast reached the row's best F
    assert "converged" in text and "certified" in text
    manifest = json.loads((tmp_path / "bench_manifest.json").read_text())
    assert manifest["quick"] is True and "numpy" in manifest["versions"]


def test_bench_agreement_flags_a_wrong_answer():
    rows = bench._finish("s", [("ref", 1.0, 10.0, 0.0, ""), ("wrong", 0.5, 10.1, 0.0, "")], "ref")
    assert [r.agrees for r in rows] == [True, False] and rows[1].ratio == 0.5


def test_bench_markdown_marks_skipped_and_disagreeing_rows():
    rows = bench._finish("s", [("ref", 1.0, 10.0, 0.0, ""), ("wrong", 0.5, 10.1, 0.0, ""),
                               ("peer", float("nan"), float("nan"), 0.0, "not installed")], "ref")
    md = bench.to_markdown(rows, "# h")
    assert "| wrong | 0.5 | 0.5× | ref | 10.1 | **no** |" in md and "| peer | — | — |" in md
    assert np.isnan(rows[2].ratio)


def test_bench_subcommand_is_registered():
    args = build_parser().parse_args(["bench", "--quick", "--out", "x"])
    assert args.quick and args.out == "x"


def test_scaling_memmap_row_is_written_read_and_deleted(tmp_path, monkeypatch):
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    rows = bench.bench_scaling([400], 2, 128, memmap_ns=(700,))
    memmap = rows[-1]
    assert memmap.method == "n = 700" and "float64 memmap" in memmap.note and "one pass" in memmap.note
    assert np.isfinite(memmap.seconds) and np.isfinite(memmap.objective) and "converged" in memmap.note
    assert list(tmp_path.iterdir()) == []  # the temporary directory is gone
    # The same rows in memory give the same statistics, hence the same fit.
    in_memory = bench.bench_scaling([400, 700], 2, 128)[-1]
    assert in_memory.objective == memmap.objective


def test_scaling_memmap_row_is_skipped_without_disk_space(tmp_path, monkeypatch):
    import collections
    import shutil

    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    monkeypatch.setattr(shutil, "disk_usage", lambda p: collections.namedtuple("u", "total used free")(1, 1, 10**6))
    row = bench.bench_scaling([400], 2, 128, memmap_ns=(4_000_000,))[-1]
    assert "memmap not run" in row.note and "GiB free" in row.note and np.isnan(row.seconds)


def test_bench_only_runs_the_named_sections(tmp_path, capsys):
    assert main(["bench", "--quick", "--only", "path", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    text = (tmp_path / "BENCHMARKS.md").read_text()
    assert "### λ path" in text and "### Eq. (3)" not in text and "### full TRAL" not in text
    assert main(["bench", "--quick", "--only", "nope", "--out", str(tmp_path)]) == 2
