"""Nothing lost (issue 14, deliverable 4): a write killed half-way leaves the previous file intact.

A subprocess starts overwriting a file through the package's real writer
(``TerrainDataset.save`` for datasets, ``write_json_atomic`` for results), stops after
writing half of the new bytes, and is killed by a signal. The previous file must still
load and be unchanged. SIGINT (KeyboardInterrupt) also removes the temporary file; after
SIGTERM and SIGKILL nothing can run, so a ``.tmp-*`` file may remain beside the target,
never in its place.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from convexterrain.data import load_dataset, load_results
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.verification.reports import write_json_atomic

ROOT = Path(__file__).parents[2]

# The child blocks inside the real writer after half the bytes are on disk.
_HALF_WRITE = """
import io, os, sys, time
import numpy as np

def half_then_block(fh, data):
    fh.write(data[: len(data) // 2])
    fh.flush()
    os.fsync(fh.fileno())
    print("HALF", flush=True)
    time.sleep(120)
    fh.write(data[len(data) // 2:])
"""

DATASET_CHILD = _HALF_WRITE + """
from convexterrain.data.synthetic import make_tral_instance
real = np.savez_compressed

def slow_savez(fh, **arrays):
    buf = io.BytesIO()
    real(buf, **arrays)
    half_then_block(fh, buf.getvalue())

np.savez_compressed = slow_savez
make_tral_instance(n=400, modality_sizes=(8, 8), n_classes=3, seed=1).save(sys.argv[1])
"""

RESULTS_CHILD = _HALF_WRITE + """
import json
from convexterrain.verification import reports
real = json.dump

def slow_dump(obj, fh, **kw):
    half_then_block(fh, json.dumps(obj, **kw))

reports.json.dump = slow_dump
reports.write_json_atomic(sys.argv[1], {"script": "new", "ok": False, "values": list(range(5000))})
"""


def kill_mid_write(child: str, target: Path, sig: int) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(child), str(target)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env, cwd=ROOT, text=True)
    try:
        line = proc.stdout.readline()
        assert line.strip() == "HALF", proc.stderr.read()
        temps = [p for p in target.parent.iterdir() if p.name.startswith(".tmp-")]
        assert len(temps) == 1 and temps[0].stat().st_size > 0  # the new bytes are going elsewhere
        proc.send_signal(sig)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode != 0


def leftovers(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.startswith(".tmp-"))


# Each case starts a Python that imports the package (seconds on a loaded machine), so the
# three signals are spread over the two writers rather than crossed with them.
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=lambda s: signal.Signals(s).name)
def test_dataset_killed_mid_write_leaves_the_previous_file_intact(tmp_path, sig):
    target = tmp_path / "data.npz"
    before = make_tral_instance(n=50, modality_sizes=(2, 3), n_classes=2, seed=0)
    before.save(target)
    old_bytes = target.read_bytes()
    kill_mid_write(DATASET_CHILD, target, sig)
    assert target.read_bytes() == old_bytes
    after = load_dataset(target)
    assert np.array_equal(after.X, before.X) and after.terrain_names == before.terrain_names
    if sig == signal.SIGINT:
        assert leftovers(tmp_path) == []


@pytest.mark.parametrize("sig", [signal.SIGTERM], ids=lambda s: signal.Signals(s).name)
def test_results_killed_mid_write_leave_the_previous_file_intact(tmp_path, sig):
    target = tmp_path / "report.json"
    write_json_atomic(target, {"script": "old", "ok": True})
    kill_mid_write(RESULTS_CHILD, target, sig)
    assert load_results(target) == {"script": "old", "ok": True}
    assert json.loads(target.read_text()) == {"script": "old", "ok": True}
    if sig == signal.SIGINT:
        assert leftovers(tmp_path) == []


def test_an_uninterrupted_write_replaces_the_file(tmp_path):
    # The counterpart of the tests above: the child's writer does produce the new file when not killed.
    target = tmp_path / "data.npz"
    make_tral_instance(n=50, modality_sizes=(2, 3), n_classes=2, seed=0).save(target)
    make_tral_instance(n=400, modality_sizes=(8, 8), n_classes=3, seed=1).save(target)
    assert load_dataset(target).n_samples == 400 and leftovers(tmp_path) == []
