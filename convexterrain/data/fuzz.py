"""Fuzzing of file loaders: any bytes in, a result or a ``DataError`` out, nothing else.

A loader is a callable taking a path. :func:`check_loader` writes some bytes to a file,
calls the loader and classifies what happened; any exception other than
:class:`~convexterrain.errors.DataError` (a numpy traceback, a ``zipfile`` error, a
``KeyError``...) is returned as a failure with its traceback. :func:`mutations` derives
damaged variants of a valid file: bit flips, overwritten, inserted and deleted runs,
truncations, and, for zip containers such as ``.npz``, members replaced by other valid
members, by pickled objects, or by damaged ones (the damage that survives the zip CRC).

The tests (``tests/reliability/test_file_fuzzing.py``) run a bounded number of cases per
loader of :data:`TARGETS`; ``verification/fuzz_loaders.py`` runs many more. Covering a new
loader is one entry there: a name, the loader's import path, a function returning the
bytes of one valid file, and the file suffix. Loaders are imported when used, so a loader
from a layer above ``data`` (models, bags) can be listed without an upward import.
"""

from __future__ import annotations

import functools
import importlib
import io
import json
import os
import pickle
import tempfile
import traceback
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DataError

Loader = Callable[[Path], object]


@dataclass(frozen=True)
class Outcome:
    """What one fuzz case did: ``kind`` is ``"loaded"``, ``"refused"`` (DataError) or ``"crashed"``."""

    kind: str
    detail: str = ""

    @property
    def ok(self) -> bool:
        return self.kind != "crashed"


def check_loader(loader: Loader, data: bytes, suffix: str, directory: str | os.PathLike | None = None) -> Outcome:
    """Write ``data`` to a fresh file with ``suffix`` and call ``loader`` on it.

    A ``DataError`` must name the file; one that does not counts as a crash, since the
    contract is an error that says which file is wrong.
    """
    fd, name = tempfile.mkstemp(suffix=suffix, dir=directory)
    path = Path(name)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        try:
            loader(path)
        except DataError as exc:
            if path.name not in str(exc):
                return Outcome("crashed", f"DataError does not name the file: {exc}")
            return Outcome("refused", str(exc))
        except Exception:  # the point of fuzzing: anything else is a finding
            return Outcome("crashed", traceback.format_exc())
        return Outcome("loaded")
    finally:
        path.unlink(missing_ok=True)


def _byte_mutation(data: bytes, rng: np.random.Generator) -> bytes:
    b = bytearray(data)
    op = int(rng.integers(6))
    n = len(b)
    if n == 0 or op == 0:  # random bytes of a similar length
        return rng.integers(0, 256, int(rng.integers(0, max(2 * n, 64)))).astype(np.uint8).tobytes()
    i = int(rng.integers(n))
    k = int(rng.integers(1, min(64, n) + 1))
    if op == 1:  # bit flips
        for j in rng.integers(0, n, k):
            b[int(j)] ^= 1 << int(rng.integers(8))
    elif op == 2:  # overwrite a run
        b[i:i + k] = rng.integers(0, 256, k).astype(np.uint8).tobytes()
    elif op == 3:  # insert a run
        b[i:i] = rng.integers(0, 256, k).astype(np.uint8).tobytes()
    elif op == 4:  # delete a run
        del b[i:i + k]
    else:  # truncate
        del b[i:]
    return bytes(b)


def _npy_bytes(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, a, allow_pickle=True)
    return buf.getvalue()


def _member_mutation(data: bytes, rng: np.random.Generator) -> bytes | None:
    """Replace one member of a zip container; None if ``data`` is not a readable zip."""
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            members = {info.filename: z.read(info) for info in z.infolist()}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError):
        return None
    if not members:
        return None
    names = sorted(members)
    target = names[int(rng.integers(len(names)))]
    op = int(rng.integers(6))
    if op == 0:  # a pickled object where an array belongs: must never be unpickled
        members[target] = _npy_bytes(np.array([{"payload": os.getcwd}, None], dtype=object))
    elif op == 1:  # another member's content under this name (wrong dtype / shape)
        members[target] = members[names[int(rng.integers(len(names)))]]
    elif op == 2:  # member removed
        del members[target]
    elif op == 3:  # damaged inside the container (survives the zip CRC)
        members[target] = _byte_mutation(members[target], rng)
    elif op == 4:  # strings of numbers where numbers belong
        members[target] = _npy_bytes(np.array([["1.5", "2"], ["3", "4"]]))
    else:  # the header declares an enormous array
        members[target] = _npy_bytes(np.zeros(3)).replace(b"(3,)", b"(10000000000000,)", 1)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as z:
        for name, content in members.items():
            # A fixed time stamp: writestr(name) stamps the current time, and the mutations
            # of a seed must be the same bytes whenever they are made (a flaky test found it).
            z.writestr(zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0)), content)
    return out.getvalue()


def mutations(valid: bytes, n: int, seed: int = 0) -> Iterator[bytes]:
    """``n`` damaged variants of ``valid`` (deterministic for a seed): byte-level, and member-level for zips."""
    rng = np.random.default_rng(seed)
    is_zip = valid[:4] == b"PK\x03\x04"
    for _ in range(n):
        out = _member_mutation(valid, rng) if is_zip and rng.random() < 0.5 else None
        yield _byte_mutation(valid, rng) if out is None else out


def pickled_file() -> bytes:
    """A plain pickle: what ``np.load(..., allow_pickle=True)`` would execute."""
    return pickle.dumps({"payload": os.getcwd})


def fuzz(loader: Loader, valid: bytes, suffix: str, n: int, seed: int = 0,
         directory: str | os.PathLike | None = None) -> list[Outcome]:
    """Run ``loader`` on the valid bytes, a pickle, empty and ``n`` mutated files; return every outcome."""
    cases = [valid, pickled_file(), b"", *mutations(valid, n, seed)]
    return [check_loader(loader, data, suffix, directory) for data in cases]


def valid_dataset_bytes() -> bytes:
    """A small valid ``TerrainDataset`` ``.npz``, in memory."""
    from .synthetic import make_tral_instance

    ds = make_tral_instance(n=12, modality_sizes=(2, 3), n_classes=2, seed=0)
    buf = io.BytesIO()
    ds._write_npz(buf)
    return buf.getvalue()


def valid_results_bytes() -> bytes:
    """A small valid results JSON, as the package's writers produce (non-finite numbers as strings)."""
    return json.dumps({"script": "verification/check_convexity.py", "ok": True, "lam1": 0.1,
                       "figures": {"bound": "inf", "history": [3.5, 2.0, 1.25]}}).encode()


def valid_model_bytes() -> bytes:
    """A small valid model file (``convexterrain.model/1``) of a fitted TRAL, in memory."""
    from ..estimators import TRAL
    from ..model_io import save_model
    from .synthetic import make_tral_instance

    ds = make_tral_instance(n=30, modality_sizes=(2, 3), n_classes=2, seed=0)
    est = TRAL(solver="mm", max_iter=5).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)
    with tempfile.TemporaryDirectory() as tmp:
        return save_model(est, Path(tmp) / "model.npz").read_bytes()


def valid_baseline_model_bytes(name: str) -> bytes:
    """A small valid model file of a fitted baseline: ``"nochar"``, ``"lfd"``, ``"smal"`` or ``"pu"`` (PNB)."""
    from ..baselines import pu
    from ..baselines.lfd import LfD
    from ..baselines.nochar import NoChar
    from ..baselines.smal import SMAL
    from ..model_io import save_model
    from .synthetic import make_tral_instance

    if name == "pu":
        rng = np.random.default_rng(0)
        est = pu.PositiveNaiveBayes(n_words=8).fit(rng.integers(-1, 8, (40, 4)), rng.random(40) < 0.4,
                                                   local_map=np.repeat([0, 1], 20))
    else:
        ds = make_tral_instance(n=40, modality_sizes=(2, 3), n_classes=3, seed=0)
        est = {"nochar": NoChar(), "lfd": LfD(n_components=2, n_pca=2), "smal": SMAL(window=2)}[name]
        est.fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)
    with tempfile.TemporaryDirectory() as tmp:
        return save_model(est, Path(tmp) / "model.npz").read_bytes()


def valid_pu_maps_bytes() -> bytes:
    """A small valid PU ``maps.npz`` (the traversability maps ``reproduce pu`` saves)."""
    buf = io.BytesIO()
    np.savez_compressed(buf, r_ij=np.array([[0, 0], [0, 1], [2, 1]]), r_truth=np.array([True, False, True]),
                        r_labelled=np.array([True, False, False]), r_PNB=np.array([0.9, 0.1, 0.6]))
    return buf.getvalue()


def valid_rtile_results_bytes() -> bytes:
    """A small valid RTILE ``results.json`` (paths, a prediction map and the layout)."""
    run = {"path": [[0.0, 0.0], [1.0, 0.5]], "prediction_map": [[0.1, -0.2], [0.0, 0.3]]}
    lay = {"patches": [[0.5, 2.0, -1.0, 1.0]], "area": [-1.0, 3.0, -2.0, 2.0], "map_extent": [-1.0, 3.0, -2.0, 2.0]}
    return json.dumps({"test3": {"default": [{"path": [[0.0, 0.0], [2.0, 0.0]]}], "rtile": [run]},
                       "test4": {"default": [], "rtile": [run]}, "layout": {"test3": lay}}).encode()


def valid_labels_bytes() -> bytes:
    """A small valid ``LABELS.csv`` (``start,end,terrain``, seconds of the bag's clock)."""
    return b"start,end,terrain\n0.0,12.5,grass\n12.5,30.0,concrete\n"


def valid_study_bytes() -> bytes:
    """A small convergence-study CSV as ``verification.study.write_csv`` writes it."""
    from ..verification.study import write_csv

    rows = [{"problem": "p", "lam1": 0.1, "lam2": 0.1, "solver": s, "iteration": it, "time": 0.01 * it,
             "objective": 3.0 - it, "gap": 2.0 - it if s == "mm" else float("nan"), "increase": int(it == 2)}
            for s in ("mm", "paper") for it in range(3)]
    with tempfile.TemporaryDirectory() as tmp:
        return write_csv(rows, Path(tmp) / "study.csv").read_bytes()


def valid_repro_rtile_results_bytes() -> bytes:
    """A small ``results.json`` of ``reproduce rtile``: one default and one RTILE run per test."""
    run = {"sections": [{"M_soft": 0.2, "M_dist": 4.0}], "path": [[0.0, 0.0], [0.5, 0.01], [1.0, 0.02]]}
    test = {"default": [run], "rtile": [{**run, "prediction_map": [[0.0, -0.5], [1.25, 0.0]]}]}
    return json.dumps({"test1": [], "test3": test, "test4": test, "summary": {}}).encode()


def _pu_names() -> tuple[dict, tuple, tuple]:
    from ..repro.pu import ABLATIONS, CLASSIFIERS, EXPERIMENTS

    return EXPERIMENTS, tuple(CLASSIFIERS), tuple(ABLATIONS)


def valid_pu_results_bytes() -> bytes:
    """A small ``results.json`` of ``reproduce pu`` (an undefined precision stored as "nan")."""
    experiments, classifiers, ablations = _pu_names()
    m = {"tp": 3, "fp": 0, "tn": 4, "fn": 1, "precision": "nan", "recall": 0.75, "specificity": 1.0}
    exp = {robot: {"train": train, "tests": [t[0] for t in tests],
                   "results": {f"{c}/{a}": {"tracks": {t[0]: m for t in tests}, "combined": m}
                               for c in classifiers for a in ablations}}
           for robot, (train, tests) in experiments.items()}
    return json.dumps({"experiments": exp, "tracks": {}, "manifest": {"seed": 0}}).encode()


def valid_pu_paper_bytes() -> bytes:
    """A ``paper_numbers.json`` of the PU reproduction: Table I."""
    _, classifiers, ablations = _pu_names()
    return json.dumps({"table1": {c: {m: {a: 0.9 for a in ablations} for m in ("precision", "recall", "specificity")}
                                  for c in classifiers}}).encode()


def valid_repro_pu_maps_bytes() -> bytes:
    """A small ``maps.npz`` of the PU reproduction (one drawn track of 3 cells)."""
    from ..repro.pu import FIGURE_TRACKS

    r = FIGURE_TRACKS[0]
    buf = io.BytesIO()
    np.savez_compressed(buf, **{f"{r}_ij": np.array([[0, 0], [0, 1], [1, 1]]), f"{r}_truth": np.array([1, 0, 1], bool),
                                f"{r}_labelled": np.array([1, 0, 0], bool), f"{r}_PNB": np.array([0.9, 0.1, 0.7]),
                                f"{r}_POS": np.array([0.8, 0.2, 0.6]), f"{r}_aerial": np.zeros((2, 2, 3), np.uint8)})
    return buf.getvalue()


def valid_unit_bytes() -> bytes:
    """A checkpoint unit of an interrupted reproduction (``repro/checkpoint.py``)."""
    from ..repro.checkpoint import Checkpoint

    with tempfile.TemporaryDirectory() as tmp:
        ck = Checkpoint(tmp, "fuzz", {})
        ck.save("u", {"runs": [{"rmse": 0.25, "run": 3}]}, {"ij": np.arange(6).reshape(3, 2)})
        return ck.path("u").read_bytes()


@functools.lru_cache(maxsize=1)
def _fuzz_bag() -> tuple[bytes, tuple]:
    # Two short simulated runs at 64 x 64 written as a ROS 1 bag (3 MB), and their label segments.
    from ..ingest.writer import write_runs_bag
    from ..repro.terrain_dataset import plan_runs
    from ..sim.run import simulate_run

    _, tasks, _, _ = plan_runs(runs_per_terrain=1, width=64, height=64, n_instances=4, terrains=["grass", "mud"])
    runs = [(simulate_run(p, ss, width=w, height=h), keep[:2]) for p, ss, w, h, keep in tasks]
    with tempfile.TemporaryDirectory() as tmp:
        segments = write_runs_bag(Path(tmp) / "runs.bag", runs)
        return (Path(tmp) / "runs.bag").read_bytes(), tuple(segments)


def valid_bag_bytes() -> bytes:
    """A small ROS 1 bag of two simulated runs, as ``ingest.writer.write_runs_bag`` writes it."""
    return _fuzz_bag()[0]


def import_fuzz_bag(path: Path) -> object:
    """``ingest.import_bag`` of a (mutated) :func:`valid_bag_bytes` file, with that bag's label segments."""
    from ..ingest.rosbag import import_bag

    return import_bag(path, list(_fuzz_bag()[1]))


@dataclass(frozen=True)
class FuzzTarget:
    """One loader to fuzz: ``loader`` is ``"module:function"``, ``valid()`` the bytes of a valid file.

    ``test_cases`` is how many mutated files the test suite tries (the long script takes
    ``--cases``); a loader that does real work on every file it accepts gets fewer.
    """

    name: str
    loader: str
    valid: Callable[[], bytes] = field(repr=False)
    suffix: str
    test_cases: int = 250

    def load(self) -> Loader:
        module, func = self.loader.split(":")
        return getattr(importlib.import_module(module), func)


#: Every loader of the package that reads a file (one line each).
TARGETS: list[FuzzTarget] = [
    FuzzTarget("dataset", "convexterrain.data.dataset:load_dataset", valid_dataset_bytes, ".npz"),
    FuzzTarget("results", "convexterrain.data.results:load_results", valid_results_bytes, ".json"),
    FuzzTarget("model", "convexterrain.model_io:load_model", valid_model_bytes, ".npz"),
    FuzzTarget("labels", "convexterrain.ingest.labels:read_labels", valid_labels_bytes, ".csv"),
    *(FuzzTarget(f"model-{b}", "convexterrain.model_io:load_model", functools.partial(valid_baseline_model_bytes, b),
                 ".npz") for b in ("nochar", "lfd", "smal", "pu")),
    FuzzTarget("pu-maps", "convexterrain.plots:read_pu_maps", valid_pu_maps_bytes, ".npz"),
    FuzzTarget("rtile-results", "convexterrain.plots:read_rtile_results", valid_rtile_results_bytes, ".json"),
    FuzzTarget("study", "convexterrain.verification.study:read_csv", valid_study_bytes, ".csv"),
    FuzzTarget("rtile_results", "convexterrain.repro.rtile:read_results", valid_repro_rtile_results_bytes, ".json"),
    FuzzTarget("pu_results", "convexterrain.repro.pu:read_results", valid_pu_results_bytes, ".json"),
    FuzzTarget("pu_paper", "convexterrain.repro.pu:read_paper_numbers", valid_pu_paper_bytes, ".json"),
    FuzzTarget("pu_maps", "convexterrain.repro.pu:read_maps", valid_repro_pu_maps_bytes, ".npz"),
    FuzzTarget("checkpoint_unit", "convexterrain.repro.checkpoint:load_unit", valid_unit_bytes, ".npz"),
    # A bag whose damage the reader cannot see (image bytes) is imported whole: 0.4 s a file.
    FuzzTarget("bag", "convexterrain.data.fuzz:import_fuzz_bag", valid_bag_bytes, ".bag", test_cases=12),
]
