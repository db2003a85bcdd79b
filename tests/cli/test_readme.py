"""The README's new-user commands, run in order as a new user would (on smaller settings).

The lines between the README's ``new-user-commands`` markers are run through the CLI in a
fresh folder. To keep the suite fast the test shrinks the sizes (fewer, smaller runs; a few
iterations) and replaces the two ``dask`` shell lines by a ``distributed.LocalCluster`` on
loopback whose address takes the place of ``tcp://127.0.0.1:8786``. Everything else is the
README's text.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from convexterrain import load_dataset
from convexterrain.cli import main

README = Path(__file__).resolve().parents[2] / "README.md"
SMALLER = {
    "--runs 2 --width 160 --height 120": "--runs 1 --width 64 --height 64 --instances 10",
    "--max-iter 300": "--max-iter 3",
    "--max-iter 30": "--max-iter 2",
    "--lam1-grid 0.1,1 --lam2-grid 0.1 --folds 3": "--lam1-grid 0.1 --lam2-grid 0.1 --folds 2",
}


def readme_commands(marker: str = "new-user-commands") -> list[str]:
    text = README.read_text(encoding="utf-8")
    block = re.search(rf"<!-- {marker}.*?```bash\n(.*?)```", text, re.S)
    assert block, f"README lost its {marker} block"
    return [ln.strip() for ln in block.group(1).splitlines() if ln.strip() and not ln.startswith("#")]


def test_readme_new_user_path(tmp_path, monkeypatch, capsys):
    distributed = pytest.importorskip("distributed")
    monkeypatch.chdir(tmp_path)
    lines = readme_commands()
    assert [ln.split()[1] for ln in lines if ln.startswith("convexterrain")] == [
        "simulate", "fit", "predict", "verify", "fit", "predict", "import-bag", "sweep", "plot", "plot"]
    for a in SMALLER:
        assert any(a in ln for ln in lines), f"the README no longer has {a!r}: update SMALLER"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, host="127.0.0.1",
                                  protocol="tcp", dashboard_address="127.0.0.1:0") as cluster:
        for line in lines:
            if line.startswith("dask "):
                continue  # the LocalCluster stands in for the scheduler and worker
            for a, b in {**SMALLER, "tcp://127.0.0.1:8786": cluster.scheduler_address}.items():
                line = line.replace(a, b)
            argv = shlex.split(line)
            assert argv[0] == "convexterrain"
            code = main(argv[1:])
            # verify --model exits 1 when 3 iterations do not reach a certified partial optimum: an honest answer.
            assert code == 0 or (argv[1] == "verify" and code == 1), (line, capsys.readouterr())
    # The imported bag gives back the simulated dataset (stamps are rounded to nanoseconds in a bag).
    a, b = load_dataset(tmp_path / "runs.npz"), load_dataset(tmp_path / "imported.npz")
    assert a.modalities == b.modalities and a.terrain_names == b.terrain_names
    np.testing.assert_allclose(b.X, a.X, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(b.Y, a.Y, rtol=1e-7, atol=1e-8)
    for name in ("runs.npz", "runs.bag", "runs.labels.csv", "model.npz", "pred.csv", "nochar.npz", "imported.npz",
                 "sweep.csv", "sweep.manifest.json", "sweep.png", "model.importance.png"):
        assert (tmp_path / name).is_file(), name
    from convexterrain.sweep import read_results

    methods = {r["method"] for r in read_results(tmp_path / "sweep.csv") if r["status"] == "ok"}
    assert methods == {"tral:mm", "nochar", "smal"}


def test_readme_reproduction_plots(tmp_path, monkeypatch):
    """The plot lines for the saved reproductions, run from a checkout (paper_repro/ is the committed runs)."""
    root = README.parent
    monkeypatch.chdir(tmp_path)
    lines = readme_commands("reproduction-plots")
    assert len(lines) == 3
    for line in lines:
        argv = shlex.split(line.replace("paper_repro/", f"{root}/paper_repro/"))
        assert argv[:2] == ["convexterrain", "plot"] and main(argv[1:]) == 0, line
        assert (tmp_path / argv[-1]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
