"""The sweep: folds by run, append-as-you-go, resume, failures, and Dask equal to joblib."""

from __future__ import annotations

import json

import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.cli import main
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.sweep import METHODS, Grid, Task, fold_runs, read_results, register_method, run_sweep, run_task

GRID = Grid(methods=("tral:mm",), lam1=(0.0, 0.1), lam2=(0.1,), folds=2, seeds=(0,), max_iter=20)


@pytest.fixture(scope="module")
def ds():
    return make_tral_instance(n=120, modality_sizes=(4, 3, 5, 2), n_classes=3, n_controls=2, seed=1)


def _strip(rows):
    return sorted(({k: v for k, v in r.items() if k != "wall_time_s"} for r in rows), key=lambda r: r["task_id"])


def test_folds_split_by_run(ds):
    parts = fold_runs(ds.run_ids, 3, seed=4)
    allruns = np.concatenate(parts)
    assert np.array_equal(np.sort(allruns), np.unique(ds.run_ids))  # a partition of the runs
    row = run_task({"X": ds.X, "Y": ds.Y, "terrain": ds.terrain, "run_ids": ds.run_ids,
                    "modality_sizes": ds.modality_sizes, "control_names": ds.control_names},
                   Task("tral:mm", 0.1, 0.1, 1, 4), max_iter=5, folds=3)
    assert row["status"] == "ok"
    assert row["n_test"] == int(np.isin(ds.run_ids, parts[1]).sum()) and row["n_train"] + row["n_test"] == 120
    with pytest.raises(DataError, match="at least 30 runs"):
        fold_runs(ds.run_ids, 30, 0)


def test_resume_runs_only_what_is_missing(tmp_path, ds):
    out = tmp_path / "s.csv"
    first = run_sweep(ds, GRID, out, progress=False)
    assert first == {"tasks": 4, "skipped": 0, "ran": 4, "failed": []}
    full = read_results(out)
    lines = out.read_text().splitlines(keepends=True)
    # An interrupted sweep: the last task lost, the one before it cut mid-line.
    out.write_text("".join(lines[:-2]) + lines[-2][:15])
    again = run_sweep(ds, GRID, out, progress=False)
    assert again["skipped"] == 2 and again["ran"] == 2
    assert _strip(read_results(out)) == _strip(full)
    manifest = json.loads((tmp_path / "s.manifest.json").read_text())
    assert manifest["completed"] == 4 and manifest["grid"]["lam1"] == [0.0, 0.1] and manifest["dataset_sha256"]
    other = Grid(methods=("tral:mm",), lam1=(1.0,), lam2=(0.1,), folds=2, seeds=(0,), max_iter=20)
    with pytest.raises(DataError, match="another grid"):
        run_sweep(ds, other, out, progress=False)


def test_a_failing_task_is_recorded_and_others_go_on(tmp_path, ds, capsys):
    class Broken:
        def __init__(self, lam1, lam2, seed, max_iter):
            self.lam1 = lam1

        def fit(self, *args):
            if self.lam1 > 0:
                raise RuntimeError("boom")
            return self

        def predict(self, X):
            return np.zeros((X.shape[0], 2))

    register_method("test:broken", Broken)
    try:
        grid = Grid(methods=("test:broken",), lam1=(0.0, 0.5), lam2=(0.0,), folds=2, seeds=(0,))
        summary = run_sweep(ds, grid, tmp_path / "b.csv", progress=False)
        rows = read_results(tmp_path / "b.csv")
    finally:
        METHODS.pop("test:broken")
    assert len(summary["failed"]) == 2 and all("lam1=0.5" in t for t in summary["failed"])
    bad = [r for r in rows if r["status"] == "failed"]
    assert len(bad) == 2 and all("boom" in r["error"] for r in bad)
    assert sum(r["status"] == "ok" for r in rows) == 2


def test_dask_local_cluster_equals_local_backend(tmp_path, ds):
    distributed = pytest.importorskip("distributed")
    run_sweep(ds, GRID, tmp_path / "local.csv", progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, host="127.0.0.1",
                                  protocol="tcp", dashboard_address="127.0.0.1:0") as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        run_sweep(ds, GRID, tmp_path / "dask.csv", scheduler=cluster.scheduler_address, progress=False)
    assert _strip(read_results(tmp_path / "dask.csv")) == _strip(read_results(tmp_path / "local.csv"))


def test_sweep_cli_and_plot(tmp_path, ds, capsys):
    data = ds.save(tmp_path / "d.npz")
    out = tmp_path / "cli.csv"
    args = ["sweep", "--data", str(data), "--lam1-grid", "0,0.1", "--lam2-grid", "0.1", "--folds", "2",
            "--max-iter", "20", "--out", str(out), "--json"]
    assert main(args) == 0
    assert json.loads(capsys.readouterr().out)["ran"] == 4
    assert main(args) == 0 and json.loads(capsys.readouterr().out)["skipped"] == 4
    assert main(["plot", str(out), "--out", str(tmp_path / "s.png")]) == 0
    assert (tmp_path / "s.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["sweep", "--data", str(data), "--out", str(out), "--methods", "nope"]) == 2
    assert "unknown method" in capsys.readouterr().err


class _Flaky:
    """Fails while ``broken`` is set (for lam1 > 0), as a task hit by a transient fault would."""

    broken = True

    def __init__(self, lam1, lam2, seed, max_iter):
        self.lam1 = lam1

    def fit(self, *args):
        if self.lam1 > 0 and _Flaky.broken:
            raise RuntimeError("worker lost")
        return self

    def predict(self, X):
        return np.zeros((X.shape[0], 2))


def test_a_failed_task_runs_again_on_resume(tmp_path, ds, capsys):
    register_method("test:flaky", _Flaky)
    grid = Grid(methods=("test:flaky",), lam1=(0.0, 0.5), lam2=(0.0,), folds=2, seeds=(0,))
    out = tmp_path / "f.csv"
    try:
        _Flaky.broken = True
        first = run_sweep(ds, grid, out, progress=False)
        err = capsys.readouterr().err
        _Flaky.broken = False
        again = run_sweep(ds, grid, out, progress=False)
        third = run_sweep(ds, grid, out, progress=False)
    finally:
        METHODS.pop("test:flaky")
    assert len(first["failed"]) == 2
    assert "task failed (method=test:flaky, lam1=0.5, lam2=0.0, fold=0, seed=0): RuntimeError: worker lost" in err
    assert again == {"tasks": 4, "skipped": 2, "ran": 2, "failed": []}
    assert third["ran"] == 0
    rows = read_results(out)
    assert [r["status"] for r in rows].count("failed") == 2 and [r["status"] for r in rows].count("ok") == 4


def test_ctrl_c_stops_a_dask_sweep_and_keeps_its_rows(tmp_path, ds):
    """SIGINT to a `convexterrain sweep --scheduler` process: it exits promptly (130) with the rows it wrote."""
    import os
    import signal
    import subprocess
    import sys
    import time

    distributed = pytest.importorskip("distributed")
    big = make_tral_instance(n=1200, modality_sizes=(40, 40, 40), n_classes=3, n_controls=2, seed=3)
    data = big.save(tmp_path / "big.npz")
    out = tmp_path / "int.csv"
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, host="127.0.0.1",
                                  protocol="tcp", dashboard_address="127.0.0.1:0") as cluster:
        # The child restores Python's SIGINT handler: a process started from a background job inherits it ignored.
        code = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
                "from convexterrain.cli import main; sys.exit(main(sys.argv[1:]))")
        args = ["sweep", "--data", str(data), "--out", str(out), "--scheduler", cluster.scheduler_address,
                "--methods", "tral:alternating", "--lam1-grid", "0.1,0.2,0.3", "--lam2-grid", "0.1,0.2,0.3",
                "--folds", "2", "--max-iter", "3"]
        proc = subprocess.Popen([sys.executable, "-c", code, *args], cwd=root, stderr=subprocess.PIPE, text=True,
                                env={**os.environ, "PYTHONPATH": root})
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if out.is_file() and len(out.read_text().splitlines()) >= 2:  # header + one finished task
                break
            time.sleep(0.1)
        assert proc.poll() is None, proc.stderr.read()
        proc.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        rc = proc.wait(timeout=30)
        stopped_after = time.monotonic() - t0
        err = proc.stderr.read()
        # The cluster does not go on computing the sweep for nobody: its tasks are released.
        while time.monotonic() < t0 + 20 and any(str(k).startswith("sweep-") for k in cluster.scheduler.tasks):
            time.sleep(0.1)
        left = [k for k in cluster.scheduler.tasks if str(k).startswith("sweep-")]
    assert rc == 130 and "interrupted" in err, err
    assert stopped_after < 15, stopped_after
    assert not left, left
    rows = read_results(out)
    assert 1 <= len(rows) < 18 and all(r["status"] == "ok" for r in rows)
