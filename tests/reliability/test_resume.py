"""Interrupted reproductions resume (issue 14, deliverable 4): ``repro/checkpoint.py``.

Each reproduction is started in a subprocess on its ``--quick`` form and killed by a
signal as soon as its first unit (fold, test, track) is on disk: SIGINT for TRAL, SIGTERM
for RTILE, SIGKILL for PU. Rerun with the same arguments it must say it resumes, and
its results must equal those of an uninterrupted run started beside it: bit for bit,
except the columns that are wall-clock times. A rerun with other arguments must refuse.
The :class:`Checkpoint` rules themselves are tested in-process.
"""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import subprocess
import sys
import time
from argparse import Namespace
from pathlib import Path

import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.data.fuzz import check_loader, mutations
from convexterrain.repro.checkpoint import Checkpoint, array_digest, load_unit, pins_from_args

ROOT = Path(__file__).parents[2]
# A child started from a background job inherits SIGINT ignored; restore Python's handler
# so that SIGINT is a KeyboardInterrupt, as at a terminal.
CHILD = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
         "from convexterrain.cli import main; sys.exit(main(sys.argv[1:]))")
TIME_COLUMNS = {"train_time_s", "predict_time_per_sample_s", "solver_time_s", "train_time_s_mean"}


def _start(argv: list[str]) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
           "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, "-c", CHILD, *argv], cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


def _units(out: Path) -> list[Path]:
    d = out / "checkpoint"
    return sorted(p for p in d.glob("*.npz") if not p.name.startswith(".tmp-")) if d.is_dir() else []


def interrupt_then_resume(argv: list[str], out: Path, ref: Path, sig: int) -> tuple[list[str], str]:
    """Run ``argv --out out`` until its first unit is saved, send ``sig``, rerun; an uninterrupted
    run into ``ref`` goes on beside it. Returns (units present after the kill, the rerun's stderr)."""
    reference = _start([*argv, "--out", str(ref)])
    proc = _start([*argv, "--out", str(out)])
    deadline = time.monotonic() + 300
    while not _units(out):
        assert proc.poll() is None, f"finished before it could be interrupted: {proc.stderr.read()}"
        assert time.monotonic() < deadline, "no unit saved within 300 s"
        time.sleep(0.02)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == (130 if sig == signal.SIGINT else -sig), err
    left = [p.stem for p in _units(out)]
    assert left, "the finished unit was lost"
    resumed = _start([*argv, "--out", str(out)])
    _, err = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, err
    _, ref_err = reference.communicate(timeout=600)
    assert reference.returncode == 0, ref_err
    assert not (out / "checkpoint").exists(), "a finished run keeps no checkpoint"
    return left, err


def _csv_without_times(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return [{k: v for k, v in row.items() if k not in TIME_COLUMNS} for row in csv.DictReader(fh)]


def test_tral_resumes_after_sigint(tmp_path):
    out, ref = tmp_path / "out", tmp_path / "ref"
    left, err = interrupt_then_resume(["reproduce", "tral", "--quick", "--quiet"], out, ref, signal.SIGINT)
    assert f"resuming from {len(left)} finished units" in err
    for name in ("runs.csv", "importance.csv", "paper_numbers.csv"):
        assert (out / name).read_bytes() == (ref / name).read_bytes(), name
    for name in ("fits.csv", "table1.csv", "table2.csv"):
        assert _csv_without_times(out / name) == _csv_without_times(ref / name), name
    assert len(_csv_without_times(out / "fits.csv")) == len(_csv_without_times(ref / "fits.csv")) > 0


def test_tral_difficulty_sweep_resumes_after_sigint(tmp_path):
    out, ref = tmp_path / "out", tmp_path / "ref"
    left, err = interrupt_then_resume(["reproduce", "tral", "--quick", "--difficulty-only", "--quiet"], out, ref,
                                      signal.SIGINT)
    assert all(k.startswith("sweep-") for k in left) and f"resuming from {len(left)} finished units" in err
    for name in ("sweep_runs.csv", "sweep_fits.csv", "sweep.csv"):
        assert _csv_without_times(out / name) == _csv_without_times(ref / name), name
    assert len(_csv_without_times(out / "sweep_runs.csv")) > 0


def test_rtile_resumes_after_sigterm_and_refuses_other_arguments(tmp_path):
    out, ref = tmp_path / "out", tmp_path / "ref"
    argv = ["reproduce", "rtile", "--quick", "--no-progress"]
    reference = _start([*argv, "--out", str(ref)])
    proc = _start([*argv, "--out", str(out)])
    while not _units(out):
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=120)
    assert proc.returncode == -signal.SIGTERM
    left = [p.stem for p in _units(out)]
    # Another seed into the same directory must not mix with the saved units.
    other = _start([*argv, "--out", str(out), "--seed", "1"])
    _, err = other.communicate(timeout=120)
    assert other.returncode == 2 and "different run" in err and "seed" in err and "--fresh" in err, err
    assert [p.stem for p in _units(out)] == left
    resumed = _start([*argv, "--out", str(out)])
    _, err = resumed.communicate(timeout=600)
    assert resumed.returncode == 0 and f"resuming from {len(left)} finished units" in err, err
    assert reference.wait(timeout=600) == 0
    for name in ("results.json", "tables.txt", "paper_numbers.json"):
        assert (out / name).read_bytes() == (ref / name).read_bytes(), name


def test_pu_resumes_after_sigkill(tmp_path):
    out, ref = tmp_path / "out", tmp_path / "ref"
    left, err = interrupt_then_resume(["reproduce", "pu", "--quick", "--quiet"], out, ref, signal.SIGKILL)
    assert f"resuming from {len(left)} finished units" in err
    assert (out / "measures.csv").read_bytes() == (ref / "measures.csv").read_bytes()
    mine, theirs = (json.loads((d / "results.json").read_text()) for d in (out, ref))
    for r in (mine, theirs):
        r["manifest"].pop("wall_time_s")
    assert mine == theirs
    with np.load(out / "maps.npz") as a, np.load(ref / "maps.npz") as b:
        assert sorted(a.files) == sorted(b.files) and all(np.array_equal(a[k], b[k]) for k in a.files)


# --------------------------------------------------------------- the Checkpoint rules
def _args(**kw) -> Namespace:
    return Namespace(**{"seed": 0, "quick": True, "out": "x", "quiet": True, "jobs": 2, **kw})


def test_pins_are_the_result_changing_arguments():
    pins = pins_from_args(_args(), dataset_sha256="abc")
    assert pins == {"arguments": {"quick": True, "seed": 0}, "dataset_sha256": "abc"}
    assert array_digest(np.arange(3)) != array_digest(np.arange(3.0)) != array_digest(np.arange(4.0))


def test_units_round_trip_and_a_rerun_sees_them(tmp_path):
    ck = Checkpoint(tmp_path, "t", pins_from_args(_args()))
    arrays = {"ij": np.arange(6).reshape(3, 2), "mask": np.array([True, False]), "x": np.array([np.nan, 1e-300])}
    value = {"rows": [{"a": np.float64(0.1), "b": np.int64(3), "t": (1, 2)}], "nan": float("nan")}
    back, got = ck.save("fold-familiar-0", value, arrays)
    assert back["rows"] == [{"a": 0.1, "b": 3, "t": [1, 2]}] and np.isnan(back["nan"])
    assert all(np.array_equal(got[k], arrays[k], equal_nan=True) and got[k].dtype == arrays[k].dtype
               for k in arrays)
    calls = []
    again = Checkpoint(tmp_path, "t", pins_from_args(_args(jobs=1, quiet=False)))  # unpinned arguments differ
    assert again.resumed == 1 and again.done() == ["fold-familiar-0"]
    assert again.unit("fold-familiar-0", lambda: calls.append(1))[0]["rows"] == back["rows"] and not calls
    assert again.unit("other", lambda: {"v": 2})[0] == {"v": 2} and "other" in again
    again.clear()
    assert not (tmp_path / "checkpoint").exists()


def test_other_pins_refuse_and_fresh_discards(tmp_path):
    Checkpoint(tmp_path, "t", pins_from_args(_args(), dataset_sha256="a")).save("u", 1)
    for pins, named in ((pins_from_args(_args(seed=1), dataset_sha256="a"), "seed: 0 -> 1"),
                        (pins_from_args(_args(), dataset_sha256="b"), "dataset_sha256: 'a' -> 'b'")):
        with pytest.raises(DataError, match="different run") as exc:
            Checkpoint(tmp_path, "t", pins)
        assert named in str(exc.value) and "--fresh" in str(exc.value)
    with pytest.raises(DataError, match="reproduction"):
        Checkpoint(tmp_path, "other", pins_from_args(_args(), dataset_sha256="a"))
    fresh = Checkpoint(tmp_path, "t", pins_from_args(_args(seed=1)), fresh=True)
    assert fresh.resumed == 0 and "u" not in fresh


def test_units_of_other_code_refuse(tmp_path, monkeypatch):
    # Units computed at one git revision are not mixed with another revision's (the pin is the revision).
    import convexterrain.repro.checkpoint as checkpoint

    monkeypatch.setattr(checkpoint, "git_revision", lambda: "a" * 40)
    Checkpoint(tmp_path, "t", pins_from_args(_args())).save("u", 1)
    assert Checkpoint(tmp_path, "t", pins_from_args(_args())).resumed == 1
    monkeypatch.setattr(checkpoint, "git_revision", lambda: "b" * 40)
    with pytest.raises(DataError, match="different run") as exc:
        Checkpoint(tmp_path, "t", pins_from_args(_args()))
    assert f"git_revision: {'a' * 40!r} -> {'b' * 40!r}" in str(exc.value)


def test_a_killed_write_and_damaged_units(tmp_path):
    ck = Checkpoint(tmp_path, "t", {})
    (ck.dir / ".tmp-abc.npz").write_bytes(b"half a unit")  # what SIGKILL during a save leaves
    assert ck.done() == [] and Checkpoint(tmp_path, "t", {}).resumed == 0
    ck.save("u", {"v": [1.5]}, {"a": np.ones(3)})
    ck.path("u").write_bytes(ck.path("u").read_bytes()[:-40])
    with pytest.raises(DataError, match="u.npz"):
        ck.load("u")
    with pytest.raises(DataError, match="key"):
        ck.path("../escape")
    with pytest.raises(DataError, match="objects"):
        ck.save("obj", 1, {"a": np.array([{}], dtype=object)})


def test_unit_loader_fuzzed(tmp_path):
    ck = Checkpoint(tmp_path, "t", {})
    ck.save("u", {"stats": {"n": 3, "f": 0.25}}, {"ij": np.arange(8).reshape(4, 2), "m": np.ones(4, bool)})
    valid = ck.path("u").read_bytes()
    buf = io.BytesIO()
    np.savez(buf, value=np.frombuffer(b'{"format": "other"}', np.uint8))
    cases = [valid, b"", buf.getvalue(), *mutations(valid, 150, seed=3)]
    outcomes = [check_loader(load_unit, data, ".npz", tmp_path) for data in cases]
    assert [o.kind for o in outcomes[:3]] == ["loaded", "refused", "refused"]
    assert all(o.ok for o in outcomes), next(o.detail for o in outcomes if not o.ok)
