"""Parameter sweeps: (λ1, λ2) × folds × seeds × methods, locally (joblib) or on a Dask cluster.

A sweep is a list of independent tasks. Each fits one method on the training runs of one
fold and scores it on that fold's test runs. Folds split by **run id**: a run's rows are all
in training or all in test, never both (a run's frames are strongly correlated, so splitting
them would leak the test run into training). The fold assignment is a permutation of the run
ids drawn from the task's seed, cut into ``folds`` near-equal groups.

Results are a CSV file, one row per finished task, appended and flushed **as soon as the task
finishes**, and a JSON manifest beside it (``NAME.manifest.json``: the grid, the dataset's
fingerprint, package versions, git revision). Rerunning the same sweep on the same file skips
the tasks already in it, so an interrupted sweep resumes where it stopped; a different grid or
dataset on an existing file is refused. A task that raises is recorded with ``status=failed``,
its error and its parameters, and the others go on; on resume a failed task is **run again**
(its failed row stays in the file as a record; a task's result is its last row, and only
``status=ok`` rows count as done). Interrupting a sweep (Ctrl-C) closes the backend, which
cancels the tasks not yet finished (on Dask explicitly, then the client disconnects; joblib
aborts its workers), and keeps every row already written (tested on Dask,
``tests/cli/test_sweep.py``).

The results file is CSV (the standard library's ``csv``): appending one row and syncing it is
what resuming needs, and Parquet files cannot be appended to row by row without rewriting
them, so no Parquet writer (nor a pyarrow dependency) is offered; ``pandas.read_csv`` reads the
file.

Methods are names in :data:`METHODS`: ``tral:<solver>`` for TRAL with each solver, and the TRAL
paper's baselines ``nochar``, ``lfd`` and ``smal`` (:mod:`convexterrain.baselines`) at their
default hyper-parameters, on the features as given. A λ a method does not have is not swept:
its tasks run once with that λ recorded as 0 (``nochar`` and ``lfd`` have neither, ``smal``'s
Eq. (3) perception weight is λ1). A method joins with :func:`register_method` and a factory
``(lam1, lam2, seed, max_iter) -> estimator`` whose estimator has ``fit(X, Y, terrain,
modality_sizes)`` and ``predict(X)`` (and, optionally, ``predict_terrain(X)`` and ``objective_``
/ ``n_iter_`` / ``converged_``); when ``fit``, ``predict`` or ``predict_terrain`` take a
``run_ids`` keyword (SMAL's windows and HMM follow each run) they are given the rows' runs.
"""

from __future__ import annotations

import csv
import hashlib
import inspect
import itertools
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ._io import atomic_write
from .data import TerrainDataset
from .errors import DataError
from .provenance import PACKAGES, git_revision, versions

MANIFEST_FORMAT = "convexterrain.sweep/1"


def _tral_factory(solver: str) -> Callable:
    def make(lam1: float, lam2: float, seed: int, max_iter: int):
        from .estimators import TRAL

        return TRAL(lam1=lam1, lam2=lam2, solver=solver, max_iter=max_iter)

    return make


def _nochar(lam1: float, lam2: float, seed: int, max_iter: int):
    from .baselines.nochar import NoChar

    return NoChar()  # lbfgs keeps its own iteration limit: max_iter is TRAL's budget


def _lfd(lam1: float, lam2: float, seed: int, max_iter: int):
    from .baselines.lfd import LfD

    return LfD(random_state=seed)  # the seed also draws the mixture's initialisation


def _smal(lam1: float, lam2: float, seed: int, max_iter: int):
    from .baselines.smal import SMAL

    return SMAL(lam=lam1)


#: Method name -> factory ``(lam1, lam2, seed, max_iter) -> unfitted estimator``.
METHODS: dict[str, Callable] = {f"tral:{s}": _tral_factory(s) for s in ("mm", "paper", "alternating", "fast")}
METHODS.update(nochar=_nochar, lfd=_lfd, smal=_smal)
#: Method name -> the λ it has (a λ not listed is not swept for it; recorded as 0).
LAMBDAS: dict[str, tuple[str, ...]] = {"nochar": (), "lfd": (), "smal": ("lam1",)}


def register_method(name: str, factory: Callable, lambdas: tuple[str, ...] = ("lam1", "lam2")) -> None:
    """Add a method to :data:`METHODS` (see the module docstring for the factory's contract).

    ``lambdas`` names the λ the method has; the others are not swept for it.
    """
    METHODS[name] = factory
    LAMBDAS[name] = tuple(lambdas)


@dataclass(frozen=True)
class Task:
    """One cell of the grid."""

    method: str
    lam1: float
    lam2: float
    fold: int
    seed: int

    @property
    def task_id(self) -> str:
        return f"{self.method}|lam1={self.lam1!r}|lam2={self.lam2!r}|fold={self.fold}|seed={self.seed}"


@dataclass(frozen=True)
class Grid:
    """The sweep's parameters: every combination is one :class:`Task`."""

    methods: tuple[str, ...]
    lam1: tuple[float, ...]
    lam2: tuple[float, ...]
    folds: int
    seeds: tuple[int, ...]
    max_iter: int = 500

    def __post_init__(self) -> None:
        unknown = [m for m in self.methods if m not in METHODS]
        if unknown:
            raise DataError(f"unknown method(s) {', '.join(unknown)}; known: {', '.join(METHODS)}")
        for name in ("methods", "lam1", "lam2", "seeds"):
            if not getattr(self, name):
                raise DataError(f"the sweep grid needs at least one value of {name}")
        for lam in (*self.lam1, *self.lam2):
            if not (math.isfinite(lam) and lam >= 0):
                raise DataError(f"λ values must be finite and non-negative, got {lam!r}")
        if not isinstance(self.folds, int) or self.folds < 2:
            raise DataError(f"folds must be an integer >= 2, got {self.folds!r}")
        if not isinstance(self.max_iter, int) or self.max_iter < 1:
            raise DataError(f"max_iter must be a positive integer, got {self.max_iter!r}")

    def tasks(self) -> list[Task]:
        out = []
        for m in self.methods:
            has = LAMBDAS.get(m, ("lam1", "lam2"))
            lam1 = self.lam1 if "lam1" in has else (0.0,)
            lam2 = self.lam2 if "lam2" in has else (0.0,)
            out += [Task(m, float(a), float(b), f, int(s))
                    for a, b, s, f in itertools.product(lam1, lam2, self.seeds, range(self.folds))]
        return out

    def as_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


def fold_runs(run_ids: np.ndarray, folds: int, seed: int) -> list[np.ndarray]:
    """The test run ids of each fold: a seeded permutation of the distinct runs cut into ``folds`` groups."""
    runs = np.unique(run_ids)
    if runs.size < folds:
        raise DataError(f"{folds} folds by run need at least {folds} runs; the dataset has {runs.size}")
    perm = np.random.default_rng(seed).permutation(runs)
    return [np.sort(part) for part in np.array_split(perm, folds)]


def dataset_fingerprint(ds: TerrainDataset) -> str:
    """SHA-256 of the arrays a sweep uses, so a resumed sweep is known to run on the same data."""
    h = hashlib.sha256()
    for a in (ds.X, ds.Y, ds.terrain, ds.run_ids, np.array(ds.modality_sizes)):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def columns(control_names: Sequence[str]) -> list[str]:
    """The results file's columns for a dataset with these controls."""
    return ["task_id", "method", "lam1", "lam2", "fold", "seed", "status", "error", "n_train", "n_test",
            "objective", "n_iter", "converged", "rmse", *(f"rmse_{c}" for c in control_names),
            "terrain_accuracy", "wall_time_s"]


def call_with_runs(method: Callable, run_ids: np.ndarray, *args: object):
    """``method(*args)``, with ``run_ids=`` when the method takes it (SMAL follows each run)."""
    try:
        takes = "run_ids" in inspect.signature(method).parameters
    except (TypeError, ValueError):  # a builtin without a signature
        takes = False
    return method(*args, run_ids=run_ids) if takes else method(*args)


def run_task(data: dict, task: Task, max_iter: int, folds: int) -> dict:
    """Fit ``task.method`` on the training runs of ``task.fold`` and score it on the test runs.

    ``data`` holds ``X, Y, terrain, run_ids, modality_sizes, control_names`` (plain arrays, so
    that it travels to a Dask worker once). Never raises: a failure is a row with
    ``status = "failed"`` and the error.
    """
    row = {"task_id": task.task_id, **asdict(task), "status": "ok", "error": ""}
    t0 = time.perf_counter()
    try:
        test_runs = fold_runs(data["run_ids"], folds, task.seed)[task.fold]
        test = np.isin(data["run_ids"], test_runs)
        train = ~test
        X, Y, terrain = data["X"], data["Y"], data["terrain"]
        if np.unique(terrain[train]).size < 2:
            raise DataError(f"fold {task.fold} leaves fewer than two terrains in training")
        est = METHODS[task.method](task.lam1, task.lam2, task.seed, max_iter)
        runs = data["run_ids"]
        call_with_runs(est.fit, runs[train], X[train], Y[train], terrain[train], data["modality_sizes"])
        err = call_with_runs(est.predict, runs[test], X[test]) - Y[test]
        row.update(n_train=int(train.sum()), n_test=int(test.sum()), rmse=float(np.sqrt(np.mean(err ** 2))))
        for k, name in enumerate(data["control_names"]):
            row[f"rmse_{name}"] = float(np.sqrt(np.mean(err[:, k] ** 2)))
        if hasattr(est, "predict_terrain"):
            labels = call_with_runs(est.predict_terrain, runs[test], X[test])
            row["terrain_accuracy"] = float(np.mean(labels == terrain[test]))
        for attr, col in (("objective_", "objective"), ("n_iter_", "n_iter"), ("converged_", "converged")):
            if hasattr(est, attr):
                row[col] = getattr(est, attr)
    except Exception as exc:  # a failing task is a result, not the end of the sweep
        row.update(status="failed", error=f"{type(exc).__name__}: {exc}")
    row["wall_time_s"] = time.perf_counter() - t0
    return row


def describe(row: dict) -> str:
    """A task's parameters as ``method=…, lam1=…, lam2=…, fold=…, seed=…``."""
    return ", ".join(f"{k}={row[k]}" for k in ("method", "lam1", "lam2", "fold", "seed"))


def read_results(path: str | os.PathLike) -> list[dict]:
    """The rows of a sweep's results file (numbers parsed back; empty cells as None)."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"no sweep results at {path}")
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    text = {"task_id", "method", "status", "error", "converged"}
    out = []
    for r in rows:
        parsed = {}
        for k, v in r.items():
            if k in text or v == "" or v is None:
                parsed[k] = v if v != "" else None
            else:
                try:
                    parsed[k] = float(v)
                except ValueError:
                    raise DataError(f"{path}: column {k} has a non-numeric value {v!r}") from None
        out.append(parsed)
    return out


def _drop_partial_line(path: Path) -> None:
    """Cut a last line left unfinished by a killed sweep (its task runs again)."""
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with open(path, "r+b") as fh:
            fh.truncate(data.rfind(b"\n") + 1)



def manifest_path(results: Path) -> Path:
    return results.with_name(results.stem + ".manifest.json")



class ResultsFile:
    """The CSV of a sweep with its manifest; rows are appended and flushed one by one."""

    def __init__(self, path: str | os.PathLike, grid: Grid, ds: TerrainDataset, backend: str):
        self.path = Path(path)
        self.columns = columns(ds.control_names)
        self.manifest = {"format": MANIFEST_FORMAT, "grid": grid.as_dict(), "dataset": repr(ds),
                         "dataset_sha256": dataset_fingerprint(ds), "columns": self.columns,
                         "fold_rule": "run ids permuted by numpy default_rng(seed), split into `folds` groups",
                         "versions": versions((*PACKAGES, "joblib", "distributed")),
                         "git_revision": git_revision(), "backend": backend}
        self.done: set[str] = set()
        mpath = manifest_path(self.path)
        if self.path.exists():
            if not mpath.is_file():
                raise DataError(f"{self.path} exists but has no manifest {mpath.name}; not appending to it")
            try:
                old = json.loads(mpath.read_text(encoding="utf-8"))
            except json.JSONDecodeError as exc:
                raise DataError(f"{mpath}: not valid JSON ({exc})") from None
            for key in ("grid", "dataset_sha256", "columns"):
                if old.get(key) != self.manifest[key]:
                    raise DataError(f"{self.path} holds a sweep with another {key.replace('_', ' ')}; use a new "
                                    "results file or the same grid and dataset to resume")
            _drop_partial_line(self.path)
            last = {r["task_id"]: r["status"] for r in read_results(self.path)}  # a task's result is its last row
            self.done = {t for t, status in last.items() if status == "ok"}
            self.manifest["started"] = old.get("started")
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(self.path, "w", newline="", encoding="utf-8") as fh:
                csv.writer(fh, lineterminator="\n").writerow(self.columns)
            self.manifest["started"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        self.write_manifest()

    def append(self, row: dict) -> None:
        with open(self.path, "a", newline="", encoding="utf-8") as fh:
            csv.DictWriter(fh, self.columns, lineterminator="\n", extrasaction="ignore").writerow(
                {k: ("" if row.get(k) is None else row.get(k)) for k in self.columns})
            fh.flush()
            os.fsync(fh.fileno())  # a task that finished is on disk before the next one is waited for
        if row["status"] == "ok":
            self.done.add(row["task_id"])

    def write_manifest(self, **extra: object) -> None:
        self.manifest.update(extra)
        text = json.dumps(self.manifest, indent=2, sort_keys=True)
        atomic_write(manifest_path(self.path), lambda fh: fh.write(text + "\n"), binary=False)


def _dataset_payload(ds: TerrainDataset) -> dict:
    return {"X": ds.X, "Y": ds.Y, "terrain": ds.terrain, "run_ids": ds.run_ids,
            "modality_sizes": tuple(ds.modality_sizes), "control_names": tuple(ds.control_names)}


def _local(payload: dict, tasks: list[Task], grid: Grid, n_jobs: int) -> Iterator[dict]:
    if n_jobs == 1:
        for t in tasks:
            yield run_task(payload, t, grid.max_iter, grid.folds)
        return
    from joblib import Parallel, delayed

    yield from Parallel(n_jobs=n_jobs, return_as="generator_unordered")(
        delayed(run_task)(payload, t, grid.max_iter, grid.folds) for t in tasks)


def _dask(payload: dict, tasks: list[Task], grid: Grid, scheduler: str) -> Iterator[dict]:
    try:
        from distributed import Client, as_completed
    except ImportError:  # pragma: no cover - the extra is part of `test`
        raise DataError("--scheduler needs Dask distributed: pip install 'convexterrain[distributed]'") from None
    try:
        client = Client(scheduler, timeout=10)
    except (OSError, TimeoutError) as exc:
        raise DataError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    futures = []
    try:
        data = client.scatter(payload, broadcast=True)  # the dataset travels once per worker, not per task
        futures = [client.submit(run_task, data, t, grid.max_iter, grid.folds, key=f"sweep-{t.task_id}", pure=False)
                   for t in tasks]
        for fut in as_completed(futures):
            yield fut.result()
    finally:
        # Ctrl-C (or any early exit): the scheduler drops the tasks not yet finished instead of running
        # them for nobody; the close is bounded so that an interrupt stops the sweep promptly.
        unfinished = [f for f in futures if not f.done()]
        if unfinished:
            try:
                client.cancel(unfinished, force=True)
            except Exception:  # noqa: BLE001 - cancelling is best effort; the rows written are already safe
                pass
        client.close(timeout=5)


def run_sweep(ds: TerrainDataset, grid: Grid, out: str | os.PathLike, *, n_jobs: int = 1,
              scheduler: str | None = None, progress: bool = True) -> dict:
    """Run every task of ``grid`` not yet in ``out`` and append each result as it finishes.

    Parameters
    ----------
    ds : the dataset (folds split its run ids).
    grid : the parameters.
    out : results CSV (its manifest is written beside it).
    n_jobs : local worker processes (joblib) when no scheduler is given.
    scheduler : address of a Dask distributed scheduler, e.g. ``tcp://127.0.0.1:8786``.
    progress : a tqdm bar on stderr.

    Returns
    -------
    dict
        ``{"tasks": total, "skipped": already done, "ran": run now, "failed": [task ids]}``; a failed
        task is also reported on stderr with its parameters and error as it finishes.
    """
    from tqdm import tqdm

    if not isinstance(n_jobs, int) or n_jobs < 1:
        raise DataError(f"n_jobs must be a positive integer, got {n_jobs!r}")
    fold_runs(ds.run_ids, grid.folds, grid.seeds[0])  # refuse too few runs before anything starts
    backend = f"dask {scheduler}" if scheduler else f"joblib n_jobs={n_jobs}"
    results = ResultsFile(out, grid, ds, backend)
    all_tasks = grid.tasks()
    todo = [t for t in all_tasks if t.task_id not in results.done]
    payload = _dataset_payload(ds)
    rows: Iterable[dict] = (_dask(payload, todo, grid, scheduler) if scheduler
                            else _local(payload, todo, grid, n_jobs)) if todo else ()
    failed = []
    with tqdm(total=len(todo), desc="sweep", unit="task", file=sys.stderr, disable=not progress) as bar:
        try:
            for row in rows:
                results.append(row)
                if row["status"] != "ok":
                    failed.append(row["task_id"])
                    tqdm.write(f"task failed ({describe(row)}): {row['error']}", file=sys.stderr)
                bar.update(1)
        finally:
            if hasattr(rows, "close"):
                rows.close()  # an interrupt: stop the backend now (cancels what it has not finished)
    summary = {"tasks": len(all_tasks), "skipped": len(all_tasks) - len(todo), "ran": len(todo), "failed": failed}
    results.write_manifest(finished=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                           completed=len(results.done), last_run=summary)
    return summary


__all__ = ["LAMBDAS", "METHODS", "Grid", "ResultsFile", "Task", "columns", "dataset_fingerprint", "fold_runs",
           "describe", "read_results", "register_method", "run_sweep", "run_task"]
